//! The averaged ("small parameter") theory of Section 3 of the paper: from the machine's
//! parameters alone, whether two co-rotating rotors on a common axis synchronize, at which
//! phase difference, at which speed, whether that state is stable and how strong it is.
//!
//! Equation numbers are the paper's; docs/theory.md derives every formula and documents each
//! correction of a misprint. [`Formulas::AsPrinted`] switches the corrected formulas back to
//! the printed ones so that figures can be compared with the paper.
//!
//! Conventions: ER 1 is `model.machine().rotors()[0]` at z = l0 and ER 2 is `model.machine().rotors()[1]` at z = -l0
//! (the sign of l0 does not enter the theory); 2alpha = phi_1 - phi_2 as in the simulator;
//! m0 = m_1, eta = m_2 / m_1.

pub mod figures;
pub mod general;
pub mod json;
pub mod poly;

use crate::error::{Error, Result};
use crate::model::{Dof, Model};
use crate::motor::MotorParams;
use poly::Complex;
use serde::Serialize;
use std::f64::consts::PI;

/// Which form of the formulas with misprints is used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Formulas {
    /// The corrected formulas (docs/theory.md).
    #[default]
    Corrected,
    /// The formulas exactly as printed in the paper (for comparison only).
    AsPrinted,
}

/// Settings of the steady-state search.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Options {
    /// Corrected or as-printed formulas.
    pub formulas: Formulas,
    /// Number of grid points of the speed scan.
    pub scan_points: usize,
    /// Lower end of the operating range as a multiple of the highest natural frequency of the
    /// body (the theory assumes operation far above resonance).
    pub min_speed_ratio: f64,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            formulas: Formulas::Corrected,
            scan_points: 4000,
            min_speed_ratio: 1.2,
        }
    }
}

/// The parameters of a machine of the paper's geometry (two rotors on the body's z axis), in the
/// paper's notation: what the averaged theory works on ([`crate::model::Machine`] is the
/// general validated machine).
#[derive(Debug, Clone, Serialize)]
pub struct TwoRotorMachine {
    /// M: body mass including the eccentric masses, kg.
    pub mass: f64,
    /// J_psi, J_theta: tilt inertias including m_i l0^2, kg m^2.
    pub inertia: [f64; 2],
    /// k_x, k_y, k_psi, k_theta.
    pub stiffness: [f64; 4],
    /// f_x, f_y, f_psi, f_theta (damping coefficients).
    pub damping: [f64; 4],
    /// m0 = m_1, kg.
    pub m0: f64,
    /// eta = m_2 / m_1.
    pub eta: f64,
    /// r, m.
    pub radius: f64,
    /// l0 > 0, m.
    pub l0: f64,
    /// j_01, j_02, kg m^2.
    pub rotor_inertia: [f64; 2],
    /// f_1, f_2, N m s/rad.
    pub shaft_damping: [f64; 2],
    /// Coulomb friction torques T_f1, T_f2, N m (constant at speed: they add to the residual
    /// torques of eq. (21) and leave the slopes of eq. (20) unchanged).
    pub friction_torque: [f64; 2],
    /// The motors driving ER 1 and ER 2 (any kind: the theory uses only their steady
    /// torque-speed curves, [`MotorParams::steady_torque`]).
    pub motors: [MotorParams; 2],
}

fn not_applicable(reason: impl Into<String>) -> Error {
    Error::TheoryNotApplicable(reason.into())
}

impl TwoRotorMachine {
    /// Reads the paper's parameters from a model, or says why the model is not of the paper's
    /// geometry: two co-rotating rotors of equal radius on the body's z axis at z = +l0 and
    /// -l0, each driven by its own motor, with all four body DOFs x, y, psi, theta active.
    pub fn from_model(model: &Model) -> Result<TwoRotorMachine> {
        if model.machine().rotors().len() != 2 {
            return Err(not_applicable(format!(
                "it needs exactly two rotors, the model has {}",
                model.machine().rotors().len()
            )));
        }
        if model.machine().motors().len() != 2 {
            return Err(not_applicable(format!(
                "it needs two motors, the model has {}",
                model.machine().motors().len()
            )));
        }
        let body = model.machine().body();
        for d in [Dof::X, Dof::Y, Dof::Psi, Dof::Theta] {
            if !body.has(d) {
                return Err(not_applicable(format!(
                    "it needs all four body DOFs x, y, psi, theta; '{}' is not active",
                    d.name()
                )));
            }
        }
        for d in [Dof::Z, Dof::Rz] {
            if body.has(d) {
                return Err(not_applicable(format!(
                    "it has the four body DOFs x, y, psi, theta only; '{}' is active",
                    d.name()
                )));
            }
        }
        if body.has_supports() {
            return Err(not_applicable(
                "it needs uncoupled per-DOF springs; the machine has [[support]] elements",
            ));
        }
        if body.products.iter().any(|&p| p != 0.0) {
            return Err(not_applicable(
                "it needs a diagonal inertia tensor; the machine has off-diagonal entries",
            ));
        }
        let (r1, r2) = (&model.machine().rotors()[0], &model.machine().rotors()[1]);
        if r1.motor == r2.motor {
            return Err(not_applicable("each rotor must be driven by its own motor"));
        }
        let z = r1.position[2];
        let scale = z.abs().max(r2.position[2].abs()).max(1e-3);
        for (i, r) in model.machine().rotors().iter().enumerate() {
            if r.position[0].abs() > 1e-9 * scale || r.position[1].abs() > 1e-9 * scale {
                return Err(not_applicable(format!(
                    "the rotors must sit on the body's z axis (x = y = 0); rotor[{i}] is at ({}, {})",
                    r.position[0], r.position[1]
                )));
            }
        }
        if z == 0.0 || (z + r2.position[2]).abs() > 1e-9 * scale {
            return Err(not_applicable(format!(
                "the rotors must sit symmetrically about G at z = +l0 and -l0 (l0 != 0); they are at z = {} and {}",
                z, r2.position[2]
            )));
        }
        if r1.direction != r2.direction {
            return Err(not_applicable(
                "the rotors must turn in the same direction (the paper's rotors co-rotate)",
            ));
        }
        if (r1.radius - r2.radius).abs() > 1e-12 * r1.radius {
            return Err(not_applicable(format!(
                "the rotors must have the same eccentric radius r; they have {} and {}",
                r1.radius, r2.radius
            )));
        }
        Ok(TwoRotorMachine {
            mass: model.machine().body().mass,
            inertia: [body.inertia[0], body.inertia[1]],
            stiffness: [0, 1, 3, 4].map(|j| body.stiffness[j]),
            damping: [0, 1, 3, 4].map(|j| body.damping[j]),
            m0: r1.mass,
            eta: r2.mass / r1.mass,
            radius: r1.radius,
            l0: z.abs(),
            rotor_inertia: [r1.inertia, r2.inertia],
            shaft_damping: [r1.shaft_damping, r2.shaft_damping],
            friction_torque: [r1.friction(f64::INFINITY), r2.friction(f64::INFINITY)],
            motors: [
                model.machine().motors()[r1.motor].params,
                model.machine().motors()[r2.motor].params,
            ],
        })
    }

    /// The same machine with other dimensionless parameters: m0 = r_m M (the body mass M,
    /// hence the natural frequencies, kept), m_2 = eta m0 and l0 = r_psi l_psi (eq. 14). The
    /// result may not be buildable (see [`TwoRotorMachine::buildable`]).
    pub fn with_dimensionless(&self, r_m: f64, eta: f64, r_psi: f64) -> TwoRotorMachine {
        let mut m = self.clone();
        m.m0 = r_m * self.mass;
        m.eta = eta;
        m.l0 = r_psi * self.l_psi();
        m
    }

    /// Inertia of body DOF j (0..4): M, M, J_psi, J_theta.
    pub fn dof_inertia(&self, j: usize) -> f64 {
        if j < 2 {
            self.mass
        } else {
            self.inertia[j - 2]
        }
    }

    /// r_m = m0 / M (eq. 14).
    pub fn r_m(&self) -> f64 {
        self.m0 / self.mass
    }
    /// l_psi = sqrt(J_psi / M) (eq. 14).
    pub fn l_psi(&self) -> f64 {
        (self.inertia[0] / self.mass).sqrt()
    }
    /// l_theta = sqrt(J_theta / M) (eq. 14).
    pub fn l_theta(&self) -> f64 {
        (self.inertia[1] / self.mass).sqrt()
    }
    /// r_psi = l0 / l_psi (eq. 14).
    pub fn r_psi(&self) -> f64 {
        self.l0 / self.l_psi()
    }
    /// r_theta = l0 / l_theta (eq. 14).
    pub fn r_theta(&self) -> f64 {
        self.l0 / self.l_theta()
    }

    /// Whether the body without the eccentric masses keeps positive mass and tilt inertias:
    /// M > m0 (1 + eta) and J > m0 (1 + eta) l0^2 (the condition behind eq. 35).
    pub fn buildable(&self) -> bool {
        let me = self.m0 * (1.0 + self.eta);
        self.mass > me && self.inertia.iter().all(|&j| j > me * self.l0 * self.l0)
    }

    /// J_0i = j_0i + m_i r^2 (eq. 9), i = 0, 1.
    pub fn rotor_total_inertia(&self, i: usize) -> f64 {
        let m = if i == 0 { self.m0 } else { self.eta * self.m0 };
        self.rotor_inertia[i] + m * self.radius * self.radius
    }
}

/// r_psi_max of eq. (35): corrected, r_psi_max^2 = 1 / (r_m (1 + eta)); as printed,
/// r_psi_max^2 = (1 + r_m (1 + eta)) / (r_m (1 + eta)), which holds for r_m = m0 / m.
pub fn r_psi_max(r_m: f64, eta: f64, formulas: Formulas) -> f64 {
    let a = r_m * (1.0 + eta);
    match formulas {
        Formulas::Corrected => (1.0 / a).sqrt(),
        Formulas::AsPrinted => ((1.0 + a) / a).sqrt(),
    }
}

/// The steady forced response of one body DOF at the speed omega_m0 (eqs. 13, 14).
#[derive(Debug, Clone, Serialize)]
pub struct DofResponse {
    /// x, y, psi or theta.
    pub dof: &'static str,
    /// omega_i = sqrt(k_i / inertia_i) (eq. 14), rad/s.
    pub natural_frequency: f64,
    /// xi_i = f_i / (2 sqrt(inertia_i k_i)) (eq. 14); infinite without a spring.
    pub xi: f64,
    /// mu_i = 1 - (omega_i / omega_m0)^2 (eq. 14).
    pub mu: f64,
    /// gamma_i = atan2(2 xi_i omega_i / omega_m0, mu_i) (eq. 14, atan2), rad.
    pub gamma: f64,
    /// Coefficient of cos in W_c0, W_c (Appendix B): cos(gamma_i) / |D_i| with
    /// |D_i| = sqrt(mu_i^2 + (2 xi_i omega_i / omega_m0)^2) (corrected) or cos(gamma_i) / mu_i
    /// with the principal arctan (as printed).
    pub cos_term: f64,
    /// The same for sin (W_s0, W_s).
    pub sin_term: f64,
}

/// The dimensionless parameters of eq. (14) and Appendix B at one speed.
#[derive(Debug, Clone, Serialize)]
pub struct Coefficients {
    /// omega_m0, rad/s (not serialized: [`Quantities`] carries it).
    #[serde(skip)]
    pub omega_m0: f64,
    /// r_m = m0 / M (eq. 14).
    pub r_m: f64,
    /// eta = m_2 / m_1 (eq. 14).
    pub eta: f64,
    /// r_psi = l0 / l_psi (eq. 14).
    pub r_psi: f64,
    /// r_theta = l0 / l_theta (eq. 14).
    pub r_theta: f64,
    /// l_psi = sqrt(J_psi / M) (eq. 14), m.
    pub l_psi: f64,
    /// l_theta = sqrt(J_theta / M) (eq. 14), m.
    pub l_theta: f64,
    /// The four DOFs x, y, psi, theta.
    pub dofs: Vec<DofResponse>,
    /// W_c0 (Appendix B).
    #[serde(rename = "W_c0")]
    pub w_c0: f64,
    /// W_c (Appendix B).
    #[serde(rename = "W_c")]
    pub w_c: f64,
    /// W_s0 (Appendix B).
    #[serde(rename = "W_s0")]
    pub w_s0: f64,
    /// W_s (Appendix B).
    #[serde(rename = "W_s")]
    pub w_s: f64,
}

/// Eq. (14) and Appendix B (B.1) at the speed `omega` (rad/s):
/// W_c0 = -r_m sum_i w_i c_i, W_c = -r_m eta sum_i s_i w_i c_i, W_s0 = r_m sum_i w_i s'_i,
/// W_s = r_m eta sum_i s_i w_i s'_i, with weights w = (1, 1, r_psi^2, r_theta^2), signs
/// s = (+, +, -, -), and c_i, s'_i the [`DofResponse`] cos and sin terms.
pub fn coefficients(m: &TwoRotorMachine, omega: f64, formulas: Formulas) -> Coefficients {
    coefficients_with(m, omega, formulas, true)
}

/// [`coefficients`] with or without the per-DOF details (`dofs`: natural frequency, xi, mu,
/// gamma = atan2): the speed scans need only the sums W_c0, W_c, W_s0, W_s, and the details
/// (an allocation and an atan2 per DOF) were most of a theory point's cost.
fn coefficients_with(
    m: &TwoRotorMachine,
    omega: f64,
    formulas: Formulas,
    details: bool,
) -> Coefficients {
    let names = ["x", "y", "psi", "theta"];
    let r_psi = m.r_psi();
    let r_theta = m.r_theta();
    let weight = [1.0, 1.0, r_psi * r_psi, r_theta * r_theta];
    let sign = [1.0, 1.0, -1.0, -1.0];
    let r_m = m.r_m();
    let (mut wc0, mut wc, mut ws0, mut ws) = (0.0, 0.0, 0.0, 0.0);
    let mut dofs = Vec::with_capacity(if details { 4 } else { 0 });
    for j in 0..4 {
        let inertia = m.dof_inertia(j);
        let k = m.stiffness[j];
        let f = m.damping[j];
        let wn = (k / inertia).sqrt();
        let xi = if k > 0.0 {
            f / (2.0 * (inertia * k).sqrt())
        } else {
            f64::INFINITY
        };
        let mu = 1.0 - (wn / omega).powi(2);
        // 2 xi_i omega_i / omega_m0 = f_i / (inertia_i omega_m0), defined without a spring too.
        let s = f / (inertia * omega);
        let (ct, st) = match formulas {
            Formulas::Corrected => {
                let d2 = mu * mu + s * s;
                (mu / d2, s / d2)
            }
            Formulas::AsPrinted => {
                let g = (s / mu).atan();
                (g.cos() / mu, g.sin() / mu)
            }
        };
        wc0 += weight[j] * ct;
        wc += sign[j] * weight[j] * ct;
        ws0 += weight[j] * st;
        ws += sign[j] * weight[j] * st;
        if details {
            dofs.push(DofResponse {
                dof: names[j],
                natural_frequency: wn,
                xi,
                mu,
                gamma: s.atan2(mu),
                cos_term: ct,
                sin_term: st,
            });
        }
    }
    Coefficients {
        omega_m0: omega,
        r_m,
        eta: m.eta,
        r_psi,
        r_theta,
        l_psi: m.l_psi(),
        l_theta: m.l_theta(),
        dofs,
        w_c0: -r_m * wc0,
        w_c: -r_m * m.eta * wc,
        w_s0: r_m * ws0,
        w_s: r_m * m.eta * ws,
    }
}

/// T_e0i and k_e0i of eq. (17) at omega_m0 (zero for a motor that is off): the steady
/// torque-speed curve of the motor's kind and its stiffness -omega dT/domega (eq. 18 for an
/// induction motor, k (U - k omega) / R for a DC motor).
pub fn motor_torque(m: &TwoRotorMachine, i: usize, on: bool, omega: f64) -> (f64, f64) {
    if on {
        let p = &m.motors[i];
        (p.steady_torque(omega), p.steady_torque_slope(omega))
    } else {
        (0.0, 0.0)
    }
}

/// T_e0i of [`motor_torque`] alone (the speed scan's residuals need no stiffness: computing
/// it there and dropping it costs a third of the scan where the compiler does not inline
/// the slope away).
fn motor_torque_only(m: &TwoRotorMachine, i: usize, on: bool, omega: f64) -> f64 {
    if on {
        m.motors[i].steady_torque(omega)
    } else {
        0.0
    }
}

/// The residual torques of eq. (21): (T_R1, T_R2), with
/// T_R1 = T_e01 - f_1 omega - m0 r^2 omega^2 W_s0 / 2 and
/// T_R2 = T_e02 - f_2 omega - m0 r^2 omega^2 eta^2 W_s0 / 2.
pub fn residual_torques(
    m: &TwoRotorMachine,
    on: [bool; 2],
    omega: f64,
    c: &Coefficients,
) -> (f64, f64) {
    let t = m.m0 * m.radius * m.radius * omega * omega;
    let te1 = motor_torque_only(m, 0, on[0], omega);
    let te2 = motor_torque_only(m, 1, on[1], omega);
    (
        te1 - m.shaft_damping[0] * omega - m.friction_torque[0] - 0.5 * t * c.w_s0,
        te2 - m.shaft_damping[1] * omega - m.friction_torque[1] - 0.5 * t * m.eta * m.eta * c.w_s0,
    )
}

/// u_1 and u_2 of eq. (19)-(20) at (omega_m0, 2alpha):
/// u_1 = (T_e01 + T_e02)/(m0 r^2 w) - (f_1 + f_2)/(m0 r^2) - w W_s0 (1 + eta^2)/2 - w W_s cos 2alpha,
/// u_2 = (T_e01 - T_e02)/(m0 r^2 w) - (f_1 - f_2)/(m0 r^2) - w W_s0 (1 - eta^2)/2 - w W_c sin 2alpha.
pub fn u(
    m: &TwoRotorMachine,
    on: [bool; 2],
    omega: f64,
    two_alpha: f64,
    c: &Coefficients,
) -> [f64; 2] {
    let mr2 = m.m0 * m.radius * m.radius;
    let te1 = motor_torque_only(m, 0, on[0], omega);
    let te2 = motor_torque_only(m, 1, on[1], omega);
    let eta2 = m.eta * m.eta;
    [
        (te1 + te2) / (mr2 * omega)
            - (m.shaft_damping[0] + m.shaft_damping[1]) / mr2
            - (m.friction_torque[0] + m.friction_torque[1]) / (mr2 * omega)
            - 0.5 * omega * c.w_s0 * (1.0 + eta2)
            - omega * c.w_s * two_alpha.cos(),
        (te1 - te2) / (mr2 * omega)
            - (m.shaft_damping[0] - m.shaft_damping[1]) / mr2
            - (m.friction_torque[0] - m.friction_torque[1]) / (mr2 * omega)
            - 0.5 * omega * c.w_s0 * (1.0 - eta2)
            - omega * c.w_c * two_alpha.sin(),
    ]
}

/// Everything the theory says at one point (omega_m0, 2alpha) of one motor configuration.
/// Field names are the paper's.
#[allow(non_snake_case)]
#[derive(Debug, Clone, Serialize)]
pub struct Quantities {
    /// omega_m0, rad/s.
    pub omega_m0: f64,
    /// omega_m0 in r/min.
    pub speed_rpm: f64,
    /// 2alpha in [0, 360), deg.
    pub two_alpha_deg: f64,
    /// 2alpha in (-180, 180], deg.
    pub two_alpha_deg_pm180: f64,
    /// Eq. (14) and Appendix B.
    #[serde(flatten)]
    pub coefficients: Coefficients,
    /// T_e0i of eq. (17): the motor's steady torque (eq. 18 for an induction motor), N m.
    pub T_e0: [f64; 2],
    /// k_e0i of eq. (17): its stiffness -omega dT_e0/domega (eq. 18 for an induction motor), N m.
    pub k_e0: [f64; 2],
    /// T_C = m0 r^2 omega^2 W_c (eq. 21), N m.
    pub T_C: f64,
    /// T_R1 (eq. 21), N m.
    pub T_R1: f64,
    /// T_R2 (eq. 21), N m.
    pub T_R2: f64,
    /// T_D = T_R1 - T_R2 (eq. 21), N m.
    pub T_D: f64,
    /// T_L = m0 r^2 omega^2 [(1 + eta^2) W_s0 + 2 W_s cos 2alpha] / 2 (eq. 23, corrected), N m.
    pub T_L: f64,
    /// zeta = |T_C / T_L| (eq. 23); infinite where T_L = 0 (no support damping: nothing loads
    /// the synchronization, and the JSON outputs write it as `null`).
    pub zeta: f64,
    /// rho_1 (eq. 20).
    pub rho1: f64,
    /// rho_2 (eq. 20).
    pub rho2: f64,
    /// kappa_1 (eq. 20).
    pub kappa1: f64,
    /// kappa_2 (eq. 20).
    pub kappa2: f64,
    /// A of eq. (19)-(20).
    pub A: [[f64; 2]; 2],
    /// The matrix b_ij of B = -omega_m0 (b_ij) (eq. 20).
    pub b: [[f64; 2]; 2],
    /// u_1, u_2 of eq. (20) (zero at a steady state).
    pub u: [f64; 2],
    /// C = A'^-1 B' of eq. (25).
    pub C: [[f64; 3]; 3],
    /// H_0 of eq. (27).
    pub H0: f64,
    /// H_1 of eq. (27).
    pub H1: f64,
    /// H_2 of eq. (27).
    pub H2: f64,
    /// H_3 of eq. (27).
    pub H3: f64,
    /// H_0' of eq. (28).
    pub H0p: f64,
    /// H_1' of eq. (28).
    pub H1p: f64,
    /// H_2' of eq. (28).
    pub H2p: f64,
    /// H_3' of eq. (28).
    pub H3p: f64,
    /// (c_1, c_2, c_3) of eq. (26) from the full H_i (27).
    pub c: [f64; 3],
    /// (c_1, c_2, c_3) from the simplified H_i' (28).
    pub c_simplified: [f64; 3],
    /// Routh-Hurwitz (29) on the full polynomial.
    pub routh_hurwitz: bool,
    /// Routh-Hurwitz (29) on the simplified polynomial (28), i.e. (30).
    pub routh_hurwitz_simplified: bool,
    /// W_c cos 2alpha0 > 0 (eq. 33).
    pub stability_33: bool,
    /// Eigenvalues of C (eq. 25) as [re, im], 1/s.
    pub eigenvalues: Vec<[f64; 2]>,
    /// All eigenvalues of C in the open left half plane.
    pub stable: bool,
}

fn routh(c: [f64; 3]) -> bool {
    c[0] > 0.0 && c[2] > 0.0 && c[0] * c[1] > c[2]
}

/// Evaluates eqs. (17)-(29) at (omega_m0, 2alpha) for the motor configuration `on`.
///
/// rho_1 = J_01/(m0 r^2) + W_c0/2, rho_2 = J_02/(m0 r^2) + eta^2 W_c0/2 (corrected; printed:
/// 1 - W_c0/2 and eta - eta^2 W_c0/2); kappa_1 = k_e01/(m0 r^2 w^2) + f_1/(m0 r^2 w) + W_s0,
/// kappa_2 = k_e02/(m0 r^2 w^2) + f_2/(m0 r^2 w) + eta^2 W_s0 (printed: eta W_s0);
/// b_11 = kappa_1 + kappa_2 + 2 W_s cos 2alpha, b_22 = kappa_1 + kappa_2 - 2 W_s cos 2alpha
/// (printed with the signs swapped). H_0..H_3 are as printed in (27), which is what the
/// corrected A and B give (docs/theory.md).
#[allow(non_snake_case)]
pub fn quantities(
    m: &TwoRotorMachine,
    on: [bool; 2],
    omega: f64,
    two_alpha: f64,
    formulas: Formulas,
) -> Quantities {
    let co = coefficients(m, omega, formulas);
    let (wc, ws, wc0, ws0) = (co.w_c, co.w_s, co.w_c0, co.w_s0);
    let eta = m.eta;
    let mr2 = m.m0 * m.radius * m.radius;
    let t0 = mr2 * omega * omega;
    let (te1, ke1) = motor_torque(m, 0, on[0], omega);
    let (te2, ke2) = motor_torque(m, 1, on[1], omega);
    let (tr1, tr2) = residual_torques(m, on, omega, &co);
    let (c2, s2) = (two_alpha.cos(), two_alpha.sin());
    let t_c = t0 * wc;
    let load = (1.0 + eta * eta) * ws0 + 2.0 * ws * c2;
    let t_l = match formulas {
        Formulas::Corrected => 0.5 * t0 * load,
        Formulas::AsPrinted => 0.5 * t0 * ws0 * load,
    };
    let zeta = 2.0 * wc.abs() / load.abs();
    let (rho1, rho2, kappa2_w) = match formulas {
        Formulas::Corrected => (
            m.rotor_total_inertia(0) / mr2 + 0.5 * wc0,
            m.rotor_total_inertia(1) / mr2 + 0.5 * eta * eta * wc0,
            eta * eta * ws0,
        ),
        Formulas::AsPrinted => (1.0 - 0.5 * wc0, eta - 0.5 * eta * eta * wc0, eta * ws0),
    };
    let kappa1 = ke1 / t0 + m.shaft_damping[0] / (mr2 * omega) + ws0;
    let kappa2 = ke2 / t0 + m.shaft_damping[1] / (mr2 * omega) + kappa2_w;
    let A = [
        [rho1 + rho2 + wc * c2, rho1 - rho2 + ws * s2],
        [rho1 - rho2 - ws * s2, rho1 + rho2 - wc * c2],
    ];
    let sw = match formulas {
        Formulas::Corrected => 1.0,
        Formulas::AsPrinted => -1.0,
    };
    let b = [
        [
            kappa1 + kappa2 + sw * 2.0 * ws * c2,
            kappa1 - kappa2 - 2.0 * wc * s2,
        ],
        [
            kappa1 - kappa2 + 2.0 * wc * s2,
            kappa1 + kappa2 - sw * 2.0 * ws * c2,
        ],
    ];
    // Eq. (25): C = A'^-1 B'.
    let bp = [
        [-omega * b[0][0], -omega * b[0][1], 2.0 * omega * ws * s2],
        [-omega * b[1][0], -omega * b[1][1], -2.0 * omega * wc * c2],
        [0.0, omega, 0.0],
    ];
    let C = match poly::inverse2(&A) {
        Some(ai) => {
            let ap_inv = [
                [ai[0][0], ai[0][1], 0.0],
                [ai[1][0], ai[1][1], 0.0],
                [0.0, 0.0, 1.0],
            ];
            poly::mul3(&ap_inv, &bp)
        }
        None => [[f64::NAN; 3]; 3],
    };
    // Eq. (27).
    let H0 = 4.0 * rho1 * rho2 - wc * wc * c2 * c2 + ws * ws * s2 * s2;
    let H1 = rho1 * kappa2 + rho2 * kappa1 - ws * wc;
    let H2 = 2.0 * kappa1 * kappa2
        + (rho1 + rho2) * wc * c2
        + (rho1 - rho2) * ws * s2
        + wc * wc * (1.0 + s2 * s2)
        - ws * ws * (1.0 + c2 * c2);
    let H3 = (kappa1 + kappa2) * wc * c2 + (kappa1 - kappa2) * ws * s2 + 2.0 * ws * wc;
    // Eq. (28).
    let H0p = 4.0 * rho1 * rho2 - wc * wc * c2 * c2;
    let H1p = rho1 * kappa2 + rho2 * kappa1;
    let H2p = 2.0 * kappa1 * kappa2 + (rho1 + rho2) * wc * c2 + wc * wc * (1.0 + s2 * s2);
    let H3p = (kappa1 + kappa2) * wc * c2;
    let cs = |h0: f64, h1: f64, h2: f64, h3: f64| {
        [
            4.0 * omega * h1 / h0,
            2.0 * omega * omega * h2 / h0,
            2.0 * omega.powi(3) * h3 / h0,
        ]
    };
    let c = cs(H0, H1, H2, H3);
    let c_simplified = cs(H0p, H1p, H2p, H3p);
    let eig: Vec<Complex> = if C[0][0].is_finite() {
        poly::cubic_roots(poly::char_poly3(&C)).to_vec()
    } else {
        vec![(f64::NAN, f64::NAN); 3]
    };
    let stable = eig.iter().all(|z| z.0 < 0.0);
    let tad = crate::units::wrap_360(two_alpha.to_degrees());
    Quantities {
        omega_m0: omega,
        speed_rpm: crate::units::rpm(omega),
        two_alpha_deg: tad,
        two_alpha_deg_pm180: crate::units::wrap_pm180(tad),
        T_e0: [te1, te2],
        k_e0: [ke1, ke2],
        T_C: t_c,
        T_R1: tr1,
        T_R2: tr2,
        T_D: tr1 - tr2,
        T_L: t_l,
        zeta,
        rho1,
        rho2,
        kappa1,
        kappa2,
        A,
        b,
        u: u(m, on, omega, two_alpha, &co),
        C,
        H0,
        H1,
        H2,
        H3,
        H0p,
        H1p,
        H2p,
        H3p,
        c,
        c_simplified,
        routh_hurwitz: routh(c),
        routh_hurwitz_simplified: routh(c_simplified),
        stability_33: wc * c2 > 0.0,
        eigenvalues: eig.iter().map(|z| [z.0, z.1]).collect(),
        stable,
        coefficients: co,
    }
}

/// Which solution of u_2 = 0 (eq. 21) a steady state lies on.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Branch {
    /// 2alpha = arcsin(T_D / T_C), in [-90, 90] deg (the branch (21) prints).
    Principal,
    /// 2alpha = 180 deg - arcsin(T_D / T_C), in [90, 270] deg.
    Supplementary,
}

/// Motion type of the body that a phase difference means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Motion {
    /// |2alpha| < 45 deg: the rotors act together, the body translates (spatial circle motion).
    Circle,
    /// |2alpha - 180| < 45 deg: the rotors oppose, the body tilts (spatial cone motion).
    Cone,
    /// In between.
    Mixed,
}

impl Motion {
    /// Motion type of a phase difference in degrees.
    pub fn of(two_alpha_deg: f64) -> Motion {
        let a = crate::units::wrap_pm180(two_alpha_deg).abs();
        if a < 45.0 {
            Motion::Circle
        } else if a > 135.0 {
            Motion::Cone
        } else {
            Motion::Mixed
        }
    }
}

/// One solution of u_1 = 0, u_2 = 0 (Section 3.3).
#[derive(Debug, Clone, Serialize)]
pub struct SteadyState {
    /// The branch of (21).
    pub branch: Branch,
    /// The motion type.
    pub motion: Motion,
    /// Everything at (omega_m0*, 2alpha_0).
    #[serde(flatten)]
    pub quantities: Quantities,
}

/// The theory for one motor configuration.
#[derive(Debug, Clone, Serialize)]
pub struct Configuration {
    /// Which motors are on (by model motor index of ER 1's and ER 2's motors).
    pub motors_on: [bool; 2],
    /// Names of the motors that are on.
    pub motors_on_names: Vec<String>,
    /// The schedule intervals [t0, t1] with this configuration, s.
    pub intervals: Vec<[f64; 2]>,
    /// The operating range searched, rad/s.
    pub speed_range: [f64; 2],
    /// All steady states in the operating range, by increasing speed.
    pub steady_states: Vec<SteadyState>,
    /// Index of the stable steady state with the highest speed, if any.
    pub stable_index: Option<usize>,
    /// Smallest |T_D / T_C| over the operating range (> 1: (22) fails at every speed). With a
    /// motor off this is a weak bound; `sync_ratio` is the value at the running speed.
    pub min_sync_ratio: f64,
    /// The running speed without the phase-dependent load: the highest root of u_1 = 0 with
    /// cos 2alpha = 0, rad/s (NaN when there is none).
    pub running_speed: f64,
    /// |T_D / T_C| at the running speed: above 1, (22) fails there and no synchronized state is
    /// to be expected near it.
    pub sync_ratio: f64,
    /// A sentence that sums up the result.
    pub verdict: String,
}

impl Configuration {
    /// The stable steady state, if any.
    pub fn stable(&self) -> Option<&SteadyState> {
        self.stable_index.map(|i| &self.steady_states[i])
    }
}

/// The operating range searched for a motor configuration: from `min_speed_ratio` times the
/// highest natural frequency to the highest no-load speed of the motors that are on (an
/// induction motor's synchronous speed).
pub fn operating_range(m: &TwoRotorMachine, on: [bool; 2], opts: &Options) -> Option<[f64; 2]> {
    let hi = (0..2)
        .filter(|&i| on[i])
        .map(|i| m.motors[i].no_load_speed())
        .fold(f64::NAN, f64::max);
    if !hi.is_finite() {
        return None;
    }
    let wn = (0..4)
        .map(|j| (m.stiffness[j] / m.dof_inertia(j)).sqrt())
        .fold(0.0, f64::max);
    let lo = (opts.min_speed_ratio * wn).max(0.01 * hi);
    let hi = hi * (1.0 - 1e-9);
    (lo < hi).then_some([lo, hi])
}

/// 2alpha on a branch at speed omega, or `None` where |T_D / T_C| > 1 (eq. 21).
fn branch_angle(
    m: &TwoRotorMachine,
    on: [bool; 2],
    omega: f64,
    branch: Branch,
    formulas: Formulas,
) -> (Option<f64>, f64) {
    let (a, ratio, _) = principal_angle(m, on, omega, formulas);
    (a.map(|a| on_branch(a, branch)), ratio)
}

/// The principal angle arcsin((T_R1 - T_R2) / T_C) of eq. (21) at `omega` (`None` where
/// |T_D / T_C| > 1), |T_D / T_C|, and the coefficients it was computed with (of
/// [`branch_angle`], which is this on one branch).
fn principal_angle(
    m: &TwoRotorMachine,
    on: [bool; 2],
    omega: f64,
    formulas: Formulas,
) -> (Option<f64>, f64, Coefficients) {
    let co = coefficients_with(m, omega, formulas, false);
    let (tr1, tr2) = residual_torques(m, on, omega, &co);
    let t_c = m.m0 * m.radius * m.radius * omega * omega * co.w_c;
    let ratio = (tr1 - tr2) / t_c;
    if !ratio.is_finite() || ratio.abs() > 1.0 {
        return (None, ratio.abs(), co);
    }
    (Some(ratio.asin()), ratio.abs(), co)
}

/// 2alpha on `branch` of eq. (21) from its principal angle `a`.
fn on_branch(a: f64, branch: Branch) -> f64 {
    match branch {
        Branch::Principal => a,
        Branch::Supplementary => PI - a,
    }
}

/// Solves u_1 = 0, u_2 = 0 for (omega_m0*, 2alpha_0) in the operating range: for each branch of
/// (21), u_1 is scanned over speed and its sign changes refined by bisection. Each solution
/// carries its stability.
pub fn configuration(m: &TwoRotorMachine, on: [bool; 2], opts: &Options) -> Configuration {
    let mut cfg = Configuration {
        motors_on: on,
        motors_on_names: vec![],
        intervals: vec![],
        speed_range: [f64::NAN; 2],
        steady_states: vec![],
        stable_index: None,
        min_sync_ratio: f64::INFINITY,
        running_speed: f64::NAN,
        sync_ratio: f64::NAN,
        verdict: String::new(),
    };
    let Some(range) = operating_range(m, on, opts) else {
        let hi = (0..2)
            .filter(|&i| on[i])
            .map(|i| m.motors[i].no_load_speed())
            .fold(f64::NAN, f64::max);
        cfg.verdict = if hi.is_finite() {
            let wn = (0..4)
                .map(|j| (m.stiffness[j] / m.dof_inertia(j)).sqrt())
                .fold(0.0, f64::max);
            format!(
                "no operating range for the averaged theory: the highest no-load speed {:.1} r/min is below {} times the highest natural frequency {:.1} r/min (the theory holds far above resonance only)",
                crate::units::rpm(hi),
                opts.min_speed_ratio,
                crate::units::rpm(wn)
            )
        } else {
            "no motor is on: the rotors coast to rest, there is no synchronized state".into()
        };
        return cfg;
    };
    cfg.speed_range = range;
    let n = opts.scan_points.max(10);
    let grid: Vec<f64> = (0..n)
        .map(|k| range[0] + (range[1] - range[0]) * k as f64 / (n - 1) as f64)
        .collect();
    let g = |omega: f64, br: Branch| -> (Option<f64>, f64) {
        let (ta, ratio) = branch_angle(m, on, omega, br, opts.formulas);
        match ta {
            Some(ta) => {
                let co = coefficients_with(m, omega, opts.formulas, false);
                (Some(u(m, on, omega, ta, &co)[0]), ratio)
            }
            None => (None, ratio),
        }
    };
    // Running speed: highest sign change of u_1 with cos 2alpha = 0, refined by bisection.
    let u1_free = |w: f64| {
        u(
            m,
            on,
            w,
            0.5 * PI,
            &coefficients_with(m, w, opts.formulas, false),
        )[0]
    };
    if let Some(k) = (0..n - 1)
        .rev()
        .find(|&k| u1_free(grid[k]) * u1_free(grid[k + 1]) <= 0.0)
    {
        let (mut a, mut b) = (grid[k], grid[k + 1]);
        let fa = u1_free(a);
        for _ in 0..100 {
            let mid = 0.5 * (a + b);
            if u1_free(mid) * fa > 0.0 {
                a = mid;
            } else {
                b = mid;
            }
        }
        cfg.running_speed = 0.5 * (a + b);
        cfg.sync_ratio = branch_angle(m, on, cfg.running_speed, Branch::Principal, opts.formulas).1;
    }
    let mut found: Vec<(f64, Branch)> = vec![];
    // The grid's principal angles and coefficients once for both branches (what `g` computes
    // at each point, twice per branch: the same numbers).
    let pre: Vec<(Option<f64>, f64, Coefficients)> = grid
        .iter()
        .map(|&w| principal_angle(m, on, w, opts.formulas))
        .collect();
    for br in [Branch::Principal, Branch::Supplementary] {
        let vals: Vec<Option<f64>> = grid
            .iter()
            .zip(&pre)
            .map(|(&w, (a, ratio, co))| {
                cfg.min_sync_ratio = cfg.min_sync_ratio.min(*ratio);
                a.map(|a| u(m, on, w, on_branch(a, br), co)[0])
            })
            .collect();
        for k in 0..n - 1 {
            let (Some(va), Some(vb)) = (vals[k], vals[k + 1]) else {
                continue;
            };
            if va == 0.0 {
                found.push((grid[k], br));
                continue;
            }
            if va * vb >= 0.0 {
                continue;
            }
            let (mut a, mut b, mut fa) = (grid[k], grid[k + 1], va);
            let mut ok = true;
            for _ in 0..100 {
                let mid = 0.5 * (a + b);
                if mid <= a || mid >= b {
                    break;
                }
                match g(mid, br).0 {
                    Some(fm) => {
                        if fm == 0.0 {
                            a = mid;
                            b = mid;
                            break;
                        }
                        if fa * fm < 0.0 {
                            b = mid;
                        } else {
                            a = mid;
                            fa = fm;
                        }
                    }
                    None => {
                        ok = false;
                        break;
                    }
                }
            }
            if ok {
                found.push((0.5 * (a + b), br));
            }
        }
    }
    found.sort_by(|x, y| x.0.total_cmp(&y.0));
    for (omega, br) in found {
        if let (Some(ta), _) = branch_angle(m, on, omega, br, opts.formulas) {
            let q = quantities(m, on, omega, ta, opts.formulas);
            cfg.steady_states.push(SteadyState {
                branch: br,
                motion: Motion::of(q.two_alpha_deg),
                quantities: q,
            });
        }
    }
    cfg.stable_index = cfg
        .steady_states
        .iter()
        .enumerate()
        .filter(|(_, s)| s.quantities.stable)
        .max_by(|a, b| a.1.quantities.omega_m0.total_cmp(&b.1.quantities.omega_m0))
        .map(|(i, _)| i);
    cfg.verdict = match cfg.stable() {
        Some(s) => format!(
            "synchronized: stable state at {:.3} r/min, 2alpha = {:.3} deg ({} motion)",
            s.quantities.speed_rpm,
            s.quantities.two_alpha_deg,
            match s.motion {
                Motion::Circle => "spatial circle",
                Motion::Cone => "spatial cone",
                Motion::Mixed => "mixed",
            }
        ),
        None if cfg.sync_ratio > 1.0 => format!(
            "no synchronized state: |T_D| > |T_C| at the running speed {:.1} r/min (|T_D/T_C| = {:.3}), condition (22) fails",
            crate::units::rpm(cfg.running_speed),
            cfg.sync_ratio
        ),
        None if cfg.steady_states.is_empty() => {
            "no synchronized state: u1 = 0 and u2 = 0 have no common solution in the operating range".into()
        }
        None => "no stable synchronized state: every solution of u1 = u2 = 0 is unstable".into(),
    };
    cfg
}

/// The theory for every motor configuration that a model's schedule visits.
#[derive(Debug, Clone, Serialize)]
pub struct Analysis {
    /// Scenario name.
    pub scenario: String,
    /// Formulas used.
    pub formulas: Formulas,
    /// The machine's parameters.
    pub machine: TwoRotorMachine,
    /// r_psi_max (eq. 35, corrected).
    pub r_psi_max: f64,
    /// r_psi_max as printed in eq. (35).
    pub r_psi_max_as_printed: f64,
    /// One entry per distinct motor configuration, in order of first appearance.
    pub configurations: Vec<Configuration>,
}

/// Runs the theory for each motor configuration of the model's schedule, or says why the
/// theory does not apply to the model.
///
/// ```
/// use vibrosync::theory::{analyze, Motion, Options};
/// let model = vibrosync::scenarios::builtin("paper-fig9")?.validate()?;
/// let a = analyze(&model, &Options::default())?;
/// // The schedule visits motor1 alone and both motors: with both on, the stable state of
/// // r_psi = 0.6 is the cone motion at 2alpha = 180 deg, 896 r/min (Section 4).
/// let both = a.configurations.iter().find(|c| c.motors_on == [true, true]).unwrap();
/// let s = both.stable().expect("a stable state");
/// assert_eq!(s.motion, Motion::Cone);
/// assert!((s.quantities.two_alpha_deg - 180.0).abs() < 0.01);
/// assert!((s.quantities.speed_rpm - 896.0).abs() < 0.01);
/// # Ok::<(), vibrosync::Error>(())
/// ```
pub fn analyze(model: &Model, opts: &Options) -> Result<Analysis> {
    let machine = TwoRotorMachine::from_model(model)?;
    let motor_of = [
        model.machine().rotors()[0].motor,
        model.machine().rotors()[1].motor,
    ];
    let mut configurations: Vec<Configuration> = vec![];
    for (iv, all) in model.run().intervals() {
        let on = [all[motor_of[0]], all[motor_of[1]]];
        if let Some(c) = configurations.iter_mut().find(|c| c.motors_on == on) {
            c.intervals.push([iv[0], iv[1]]);
            continue;
        }
        let mut c = configuration(&machine, on, opts);
        c.intervals.push([iv[0], iv[1]]);
        c.motors_on_names = (0..2)
            .filter(|&i| on[i])
            .map(|i| model.machine().motors()[motor_of[i]].name.clone())
            .collect();
        configurations.push(c);
    }
    let (r_m, eta) = (machine.r_m(), machine.eta);
    Ok(Analysis {
        scenario: model.name().to_string(),
        formulas: opts.formulas,
        r_psi_max: r_psi_max(r_m, eta, Formulas::Corrected),
        r_psi_max_as_printed: r_psi_max(r_m, eta, Formulas::AsPrinted),
        machine,
        configurations,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The speed scan computes each grid point's principal angle and coefficients once for both
    /// branches; what it gives must be the values of the per-branch evaluation
    /// ([`branch_angle`], then the coefficients again for u), bit for bit.
    #[test]
    fn the_shared_scan_gives_each_branchs_values_bit_for_bit() {
        for (r_psi, eta) in [(0.6, 1.0), (1.1, 0.8), (1.0, 0.9), (1.8, 0.5)] {
            let mut spec = crate::scenarios::builtin("paper-fig9").unwrap();
            spec.rotors[0].axial_r_psi = Some(r_psi);
            spec.rotors[1].axial_r_psi = Some(-r_psi);
            spec.rotors[1].mass = eta * spec.rotors[0].mass;
            let model = spec.validate().unwrap();
            let m = TwoRotorMachine::from_model(&model).unwrap();
            let opts = Options::default();
            for on in [[true, true], [true, false], [false, true]] {
                let range = operating_range(&m, on, &opts).unwrap();
                for k in 0..=300 {
                    let w = range[0] + (range[1] - range[0]) * k as f64 / 300.0;
                    let (a, ratio, co) = principal_angle(&m, on, w, opts.formulas);
                    for br in [Branch::Principal, Branch::Supplementary] {
                        let (ta, r) = branch_angle(&m, on, w, br, opts.formulas);
                        let want = ta.map(|ta| {
                            u(
                                &m,
                                on,
                                w,
                                ta,
                                &coefficients_with(&m, w, opts.formulas, false),
                            )[0]
                            .to_bits()
                        });
                        let got = a.map(|a| u(&m, on, w, on_branch(a, br), &co)[0].to_bits());
                        assert_eq!(want, got, "r_psi {r_psi}, eta {eta}, {on:?}, omega {w}");
                        assert_eq!(r.to_bits(), ratio.to_bits());
                    }
                }
            }
        }
    }
}
