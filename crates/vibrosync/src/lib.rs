//! # vibrosync
//!
//! Self-synchronization of eccentric rotors driven by induction motors on an elastically
//! supported rigid body, after Chen, Kong, Zhang, Li and Wen, "On the Synchronization of Two
//! Eccentric Rotors with Common Rotational Axis: Theory and Experiment", Shock and Vibration
//! (2016). Equation numbers in the documentation are the paper's.
//!
//! Data flow: scenario TOML → [`spec::Spec`] → [`spec::Spec::validate`] → [`model::Model`] →
//! [`simulate::simulate`] → [`simulate::Trajectory`] → [`analysis::analyze_run`] →
//! [`analysis::Summary`].

pub mod analysis;
pub mod bench;
pub mod check;
pub mod design;
pub mod dynamics;
pub mod error;
pub mod fastmath;
pub mod induction_motor;
pub mod integrator;
pub mod model;
pub mod scenarios;
pub mod simulate;
pub mod spec;
pub mod sweep;
pub mod theory;
pub mod trajectory_table;

pub use error::{Error, FieldError, Result};
pub use model::Model;
pub use spec::Spec;
