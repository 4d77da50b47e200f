//! Sweep throughput (points per second).

fn main() {}
