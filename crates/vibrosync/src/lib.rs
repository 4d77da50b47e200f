//! # vibrosync
//!
//! Self-synchronization of eccentric rotors driven by motors (induction or DC) on an elastically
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
/// The induction motor under its former path: the kind is [`motor::induction`], the types
/// shared by all kinds are in [`motor`].
pub mod induction_motor {
    pub use crate::motor::induction::*;
    pub use crate::motor::{MotorModel, MotorOutput};
}
pub mod integrator;
pub mod model;
pub mod motor;
pub mod scenarios;
pub mod simulate;
pub mod spec;
pub mod sweep;
pub mod theory;

pub use error::{Error, FieldError, Result};
pub use model::Model;
pub use spec::Spec;
