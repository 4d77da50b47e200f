//! Data of the paper's Figs. 2-7.
