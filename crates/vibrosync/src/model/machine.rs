//! The machine: the rigid body on its supports, the rotors, the motors and the named body
//! points. Validated once ([`crate::Spec::validate`]) and immutable afterwards: its fields are
//! private and read through accessors; a changed machine is a new one
//! ([`crate::model::Model::variant`]).

use crate::motor::{MotorModel, MotorParams};
use serde::Serialize;

/// A body degree of freedom. The paper uses all four.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Dof {
    /// Translation along the body x axis, m.
    X,
    /// Translation along the body y axis (vertical when gravity is on), m.
    Y,
    /// psi: rotation about the x axis, rad.
    Psi,
    /// theta: rotation about the y axis, rad.
    Theta,
}

impl Dof {
    /// All supported degrees of freedom, in state order.
    pub const ALL: [Dof; 4] = [Dof::X, Dof::Y, Dof::Psi, Dof::Theta];

    /// Index in the full (x, y, psi, theta) vector.
    pub fn index(self) -> usize {
        self as usize
    }

    /// Name as written in scenarios.
    pub fn name(self) -> &'static str {
        ["x", "y", "psi", "theta"][self as usize]
    }

    /// Unit of the coordinate.
    pub fn unit(self) -> &'static str {
        ["m", "m", "rad", "rad"][self as usize]
    }
}

/// The rigid body on its springs.
#[derive(Debug, Clone, Serialize)]
pub struct Body {
    /// Active degrees of freedom, in state order.
    pub dofs: Vec<Dof>,
    /// M: total mass including the eccentric masses, kg.
    pub mass: f64,
    /// J_psi, J_theta: total tilt inertias including the eccentric masses at their centres.
    pub inertia: [f64; 2],
    /// k_x, k_y, k_psi, k_theta.
    pub stiffness: [f64; 4],
    /// f_x, f_y, f_psi, f_theta (damping coefficients).
    pub damping: [f64; 4],
}

impl Body {
    /// Diagonal inertia of a degree of freedom: M for x and y, J for the tilts.
    pub fn diagonal_inertia(&self, d: Dof) -> f64 {
        match d {
            Dof::X | Dof::Y => self.mass,
            Dof::Psi => self.inertia[0],
            Dof::Theta => self.inertia[1],
        }
    }

    /// Undamped natural frequency omega_i = sqrt(k_i / inertia_i) of the uncoupled DOF (eq. 14), rad/s.
    pub fn natural_frequency(&self, d: Dof) -> f64 {
        (self.stiffness[d.index()] / self.diagonal_inertia(d)).sqrt()
    }

    /// Damping ratio xi_i = f_i / (2 sqrt(inertia_i k_i)) of the uncoupled DOF (eq. 14).
    pub fn damping_ratio(&self, d: Dof) -> f64 {
        let k = self.stiffness[d.index()];
        if k > 0.0 {
            self.damping[d.index()] / (2.0 * (self.diagonal_inertia(d) * k).sqrt())
        } else {
            f64::INFINITY
        }
    }

    /// Whether a degree of freedom is active.
    pub fn has(&self, d: Dof) -> bool {
        self.dofs.contains(&d)
    }
}

/// One eccentric rotor.
#[derive(Debug, Clone, Serialize)]
pub struct Rotor {
    /// m_i, kg.
    pub mass: f64,
    /// r, m.
    pub radius: f64,
    /// Centre in the body frame, m.
    pub position: [f64; 3],
    /// +1 or -1: the geometric angle of the mass is `direction * phi`.
    pub direction: f64,
    /// j_0i, kg m^2 (without the eccentric mass).
    pub inertia: f64,
    /// f_i, N m s/rad.
    pub shaft_damping: f64,
    /// Coulomb friction torque T_f, N m (applied as T_f tanh(omega / FRICTION_SPEED)).
    pub friction_torque: f64,
    /// Index of the driving motor.
    pub motor: usize,
    /// phi_i(0), rad.
    pub initial_angle: f64,
    /// dphi_i/dt(0), rad/s.
    pub initial_speed: f64,
}

/// Speed scale of the friction smoothing T_f tanh(omega / FRICTION_SPEED), rad/s: at the
/// operating speed (~94 rad/s for the paper's rig) tanh = 1 to 1e-80, at rest the torque vanishes
/// (no stick-slip discontinuity for the integrator).
pub const FRICTION_SPEED: f64 = 0.5;

impl Rotor {
    /// Friction torque opposing the rotation at speed `omega`, N m.
    pub fn friction(&self, omega: f64) -> f64 {
        self.friction_torque * (omega / FRICTION_SPEED).tanh()
    }

    /// J_0i = j_0i + m_i r^2 (eq. 9).
    pub fn total_inertia(&self) -> f64 {
        self.inertia + self.mass * self.radius * self.radius
    }
}

/// One motor, of any kind ([`crate::motor`]).
#[derive(Debug, Clone, Serialize)]
pub struct Motor {
    /// Name from the scenario.
    pub name: String,
    /// Time-domain model.
    pub model: MotorModel,
    /// Kind and electrical parameters.
    pub params: MotorParams,
}

/// A named body point.
#[derive(Debug, Clone, Serialize)]
pub struct BodyPoint {
    /// Name.
    pub name: String,
    /// Position in the body frame, m.
    pub position: [f64; 3],
}

/// The validated machine: body, rotors, motors and named points.
#[derive(Debug, Clone, Serialize)]
pub struct Machine {
    pub(super) name: String,
    pub(super) description: String,
    pub(super) gravity: f64,
    pub(super) body: Body,
    pub(super) rotors: Vec<Rotor>,
    pub(super) motors: Vec<Motor>,
    pub(super) points: Vec<BodyPoint>,
}

impl Machine {
    /// Scenario name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Scenario description.
    pub fn description(&self) -> &str {
        &self.description
    }
    /// Gravity along -y, m/s^2 (0 = off).
    pub fn gravity(&self) -> f64 {
        self.gravity
    }
    /// The body on its supports.
    pub fn body(&self) -> &Body {
        &self.body
    }
    /// The rotors, in scenario order.
    pub fn rotors(&self) -> &[Rotor] {
        &self.rotors
    }
    /// The motors, in scenario order.
    pub fn motors(&self) -> &[Motor] {
        &self.motors
    }
    /// The named body points.
    pub fn points(&self) -> &[BodyPoint] {
        &self.points
    }
    /// l_psi = sqrt(J_psi / M) (eq. 14), m.
    pub fn l_psi(&self) -> f64 {
        (self.body.inertia[0] / self.body.mass).sqrt()
    }
}
