//! The equations of motion: state layout, mass-matrix assembly and solve, right-hand side,
//! and the energies. One place for all of it.
//!
//! # Model
//!
//! A rigid body with small motions q = (x, y, psi, theta) (any subset active) carries N rotors.
//! Rotor i has its centre at (a_i, b_i, c_i) in the body frame and an eccentric point mass m_i
//! at radius r_i, at geometric angle beta_i = s_i phi_i (s_i = +1 or -1). A body point
//! (a, b, c) moves by (x + c theta, y - c psi, b psi - a theta) (rotation matrix (A.2)).
//! Dropping the O(m_i r_i^2) terms of the mass's axial velocity (model-notes §1), the kinetic
//! energy is
//!
//! ```text
//! T = 1/2 qd^T M_b qd + sum_i [ 1/2 J_0i phid_i^2 + phid_i b_i(phi_i)^T qd ]
//! b_i = s_i m_i r_i (-sin beta_i, cos beta_i, -c_i cos beta_i, -c_i sin beta_i)
//! ```
//!
//! with M_b = diag(M, M, J_psi, J_theta) plus the couplings sum m_i c_i (x-theta),
//! -sum m_i c_i (y-psi) and -sum m_i a_i b_i (psi-theta); J_0i = j_0i + m_i r_i^2. Lagrange's
//! equations (8) then give
//!
//! ```text
//! M_b qdd + sum_i b_i phidd_i = -F qd - K q + sum_i m_i r_i phid_i^2 (cos b, sin b, -c sin b, c cos b)
//! J_0i phidd_i + b_i^T qdd   = T_ei - f_i phid_i - T_fi tanh(phid_i / w_f) - s_i m_i g r_i cos beta_i
//! ```
//!
//! which for the paper's geometry (two co-rotating rotors at c = +-l0) is eq. (9) plus the
//! (m1 - m2) l0 coupling terms that (9) omits (model-notes §1); a test checks this term by term.
//! The coupled mass matrix [[M_b, B], [B^T, diag J_0]] is symmetric positive definite; it is
//! assembled and Cholesky-factored in caller-owned scratch at every evaluation.

use crate::induction_motor::{MotorModel, MotorOutput};
use crate::model::Model;

/// Where each part of the state lives in the state vector.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Number of active body DOFs.
    pub nb: usize,
    /// Number of rotors.
    pub nr: usize,
    /// Full-coordinate index (0..4) of each active body DOF.
    pub dof_index: Vec<usize>,
    /// Offset of the flux block of each motor (`None` for quasi-static motors).
    pub flux: Vec<Option<usize>>,
    /// Rotor driven by each motor.
    pub motor_rotor: Vec<usize>,
    /// Offset of the energy accumulators.
    pub energy: usize,
    /// Total state length.
    pub len: usize,
}

/// Indices of the energy accumulators after `Layout::energy`.
pub mod acc {
    /// Support damping dissipation, J.
    pub const SUPPORT: usize = 0;
    /// Shaft damping dissipation, J.
    pub const SHAFT: usize = 1;
    /// Per motor `k`: electrical input at `2 + 3k`, copper losses at `3 + 3k`, shaft work at `4 + 3k`.
    pub const PER_MOTOR: usize = 2;
}

impl Layout {
    /// Layout of a model's state.
    pub fn new(model: &Model) -> Layout {
        let nb = model.body.dofs.len();
        let nr = model.rotors.len();
        let mut off = 2 * nb + 2 * nr;
        let flux = model
            .motors
            .iter()
            .map(|m| match m.model {
                MotorModel::Dynamic => {
                    let o = off;
                    off += 4;
                    Some(o)
                }
                MotorModel::QuasiStatic => None,
            })
            .collect();
        let energy = off;
        let len = energy + acc::PER_MOTOR + 3 * model.motors.len();
        let motor_rotor = (0..model.motors.len())
            .map(|k| model.rotors.iter().position(|r| r.motor == k).unwrap_or(0))
            .collect();
        Layout {
            nb,
            nr,
            dof_index: model.body.dofs.iter().map(|d| d.index()).collect(),
            flux,
            motor_rotor,
            energy,
            len,
        }
    }
    /// Body coordinate j (active index).
    pub fn q(&self, j: usize) -> usize {
        j
    }
    /// Body velocity j.
    pub fn qd(&self, j: usize) -> usize {
        self.nb + j
    }
    /// Rotor angle i.
    pub fn phi(&self, i: usize) -> usize {
        2 * self.nb + i
    }
    /// Rotor speed i.
    pub fn omega(&self, i: usize) -> usize {
        2 * self.nb + self.nr + i
    }
}

/// Scratch space for one right-hand-side evaluation, owned by the caller (no allocation in the
/// hot loop).
#[derive(Debug, Clone)]
pub struct Workspace {
    a: Vec<f64>,
    f: Vec<f64>,
    b: Vec<[f64; 4]>,
    /// Motor outputs of the last evaluation.
    pub motor_out: Vec<MotorOutput>,
}

/// The equations of motion of a model, ready to evaluate.
#[derive(Debug, Clone)]
pub struct Dynamics<'m> {
    /// The model.
    pub model: &'m Model,
    /// State layout.
    pub layout: Layout,
    /// Constant body mass matrix on the active DOFs, row-major nb x nb.
    pub body_mass: Vec<f64>,
}

impl<'m> Dynamics<'m> {
    /// Prepares the equations of a model.
    pub fn new(model: &'m Model) -> Self {
        let layout = Layout::new(model);
        let full = full_body_mass(model);
        let nb = layout.nb;
        let mut body_mass = vec![0.0; nb * nb];
        for (r, &ir) in layout.dof_index.iter().enumerate() {
            for (c, &ic) in layout.dof_index.iter().enumerate() {
                body_mass[r * nb + c] = full[ir][ic];
            }
        }
        Dynamics {
            model,
            layout,
            body_mass,
        }
    }

    /// Scratch space sized for this model.
    pub fn workspace(&self) -> Workspace {
        let n = self.layout.nb + self.layout.nr;
        Workspace {
            a: vec![0.0; n * n],
            f: vec![0.0; n],
            b: vec![[0.0; 4]; self.layout.nr],
            motor_out: vec![MotorOutput::default(); self.model.motors.len()],
        }
    }

    /// Initial state: body at rest in its static equilibrium, rotors at their initial angles and
    /// speeds, fluxes zero, accumulators zero.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut y = vec![0.0; self.layout.len];
        for (i, r) in self.model.rotors.iter().enumerate() {
            y[self.layout.phi(i)] = r.initial_angle;
            y[self.layout.omega(i)] = r.initial_speed;
        }
        y
    }

    /// Nominal magnitude of each state component, used as the absolute floor of the error
    /// scale: 1e-3 m or rad for the body, 1 rad, 100 rad/s, 1 Wb, 1 J.
    pub fn nominal_scales(&self) -> Vec<f64> {
        let l = &self.layout;
        let mut s = vec![1.0; l.len];
        for j in 0..l.nb {
            s[l.q(j)] = 1e-3;
            s[l.qd(j)] = 1e-1;
        }
        for i in 0..l.nr {
            s[l.phi(i)] = 1.0;
            s[l.omega(i)] = 100.0;
        }
        s
    }

    /// Motor torque, current and powers for the current state and supply switches.
    fn motor_outputs(&self, on: &[bool], y: &[f64], dy: &mut [f64], out: &mut [MotorOutput]) {
        for (k, m) in self.model.motors.iter().enumerate() {
            // Rotor driven by this motor (validation guarantees exactly one).
            let ri = self.layout.motor_rotor[k];
            let w = y[self.layout.omega(ri)];
            out[k] = match (m.model, self.layout.flux[k]) {
                (MotorModel::Dynamic, Some(o)) => {
                    let psi = [y[o], y[o + 1], y[o + 2], y[o + 3]];
                    let mut d = [0.0; 4];
                    let r = m.params.flux_derivative(on[k], w, &psi, &mut d);
                    dy[o..o + 4].copy_from_slice(&d);
                    r
                }
                _ => {
                    if on[k] {
                        let ss = m.params.steady_state(w);
                        MotorOutput {
                            torque: m.params.torque_eq18(w),
                            ..ss
                        }
                    } else {
                        MotorOutput::default()
                    }
                }
            };
        }
    }

    /// The right-hand side dy/dt = f(y) with the supply switches `on` (one per motor).
    pub fn rhs(&self, on: &[bool], y: &[f64], dy: &mut [f64], ws: &mut Workspace) {
        let l = &self.layout;
        let (nb, nr) = (l.nb, l.nr);
        let n = nb + nr;
        let body = &self.model.body;
        let g = self.model.gravity;
        self.motor_outputs(on, y, dy, &mut ws.motor_out);

        // Assemble the coupled mass matrix and the force vector.
        for r in 0..nb {
            for c in 0..nb {
                ws.a[r * n + c] = self.body_mass[r * nb + c];
            }
        }
        let mut support_power = 0.0;
        for j in 0..nb {
            let d = l.dof_index[j];
            let (q, qd) = (y[l.q(j)], y[l.qd(j)]);
            ws.f[j] = -body.damping[d] * qd - body.stiffness[d] * q;
            support_power += body.damping[d] * qd * qd;
        }
        let mut shaft_power = 0.0;
        for (i, rot) in self.model.rotors.iter().enumerate() {
            let beta = rot.direction * y[l.phi(i)];
            let w = y[l.omega(i)];
            let (s, co) = beta.sin_cos();
            let mr = rot.mass * rot.radius;
            let cz = rot.position[2];
            let smr = rot.direction * mr;
            let bfull = [-smr * s, smr * co, -smr * cz * co, -smr * cz * s];
            let cent = [
                mr * w * w * co,
                mr * w * w * s,
                -mr * w * w * cz * s,
                mr * w * w * cz * co,
            ];
            ws.b[i] = bfull;
            for j in 0..nb {
                let d = l.dof_index[j];
                ws.a[j * n + nb + i] = bfull[d];
                ws.a[(nb + i) * n + j] = bfull[d];
                ws.f[j] += cent[d];
            }
            for k in 0..nr {
                ws.a[(nb + i) * n + nb + k] = if k == i { rot.total_inertia() } else { 0.0 };
            }
            let torque = ws.motor_out[rot.motor].torque;
            ws.f[nb + i] = torque
                - rot.shaft_damping * w
                - rot.friction(w)
                - rot.direction * rot.mass * g * rot.radius * co;
            shaft_power += rot.shaft_damping * w * w + rot.friction(w) * w;
        }
        cholesky_solve(&mut ws.a, &mut ws.f, n);

        for j in 0..nb {
            dy[l.q(j)] = y[l.qd(j)];
            dy[l.qd(j)] = ws.f[j];
        }
        for i in 0..nr {
            dy[l.phi(i)] = y[l.omega(i)];
            dy[l.omega(i)] = ws.f[nb + i];
        }
        let e = l.energy;
        dy[e + acc::SUPPORT] = support_power;
        dy[e + acc::SHAFT] = shaft_power;
        for (k, _) in self.model.motors.iter().enumerate() {
            let ri = l.motor_rotor[k];
            let o = &ws.motor_out[k];
            dy[e + acc::PER_MOTOR + 3 * k] = o.power_in;
            dy[e + acc::PER_MOTOR + 3 * k + 1] = o.copper_loss;
            dy[e + acc::PER_MOTOR + 3 * k + 2] = o.torque * y[l.omega(ri)];
        }
    }

    /// Kinetic energy 1/2 v^T M(phi) v of body and rotors, J.
    pub fn kinetic_energy(&self, y: &[f64]) -> f64 {
        let l = &self.layout;
        let nb = l.nb;
        let mut t = 0.0;
        for r in 0..nb {
            for c in 0..nb {
                t += 0.5 * y[l.qd(r)] * self.body_mass[r * nb + c] * y[l.qd(c)];
            }
        }
        for (i, rot) in self.model.rotors.iter().enumerate() {
            let w = y[l.omega(i)];
            let beta = rot.direction * y[l.phi(i)];
            let (s, co) = beta.sin_cos();
            let smr = rot.direction * rot.mass * rot.radius;
            let cz = rot.position[2];
            let bfull = [-smr * s, smr * co, -smr * cz * co, -smr * cz * s];
            t += 0.5 * rot.total_inertia() * w * w;
            for j in 0..nb {
                t += w * bfull[l.dof_index[j]] * y[l.qd(j)];
            }
        }
        t
    }

    /// Potential energy of the supports and, with gravity, of the eccentric masses, J.
    pub fn potential_energy(&self, y: &[f64]) -> f64 {
        let l = &self.layout;
        let mut v = 0.0;
        for j in 0..l.nb {
            let q = y[l.q(j)];
            v += 0.5 * self.model.body.stiffness[l.dof_index[j]] * q * q;
        }
        for (i, rot) in self.model.rotors.iter().enumerate() {
            let beta = rot.direction * y[l.phi(i)];
            v += rot.mass * self.model.gravity * rot.radius * beta.sin();
        }
        v
    }

    /// Magnetic energy of all dynamic motors, J.
    pub fn magnetic_energy(&self, y: &[f64]) -> f64 {
        self.model
            .motors
            .iter()
            .zip(&self.layout.flux)
            .filter_map(|(m, o)| {
                o.map(|o| {
                    m.params
                        .magnetic_energy(&[y[o], y[o + 1], y[o + 2], y[o + 3]])
                })
            })
            .sum()
    }

    /// Applies a switching event to the state: switching a dynamic motor off disables the
    /// inverter output, so the stator current drops to zero at once (open stator, model-notes
    /// §4). Returns the magnetic energy released by the jump (J), which the energy balance
    /// books as switching loss.
    pub fn apply_switch(&self, motor: usize, on: bool, y: &mut [f64]) -> f64 {
        if on {
            return 0.0;
        }
        match self.layout.flux[motor] {
            Some(o) => {
                let p = &self.model.motors[motor].params;
                let psi = [y[o], y[o + 1], y[o + 2], y[o + 3]];
                let before = p.magnetic_energy(&psi);
                let after_psi = p.open_stator_flux(&psi);
                y[o..o + 4].copy_from_slice(&after_psi);
                before - p.magnetic_energy(&after_psi)
            }
            None => 0.0,
        }
    }

    /// Full body coordinates (x, y, psi, theta) from the state (inactive DOFs are zero).
    pub fn body_coordinates(&self, y: &[f64]) -> [f64; 4] {
        let mut q = [0.0; 4];
        for (j, &d) in self.layout.dof_index.iter().enumerate() {
            q[d] = y[self.layout.q(j)];
        }
        q
    }
}

/// Displacement (x_p, y_p, z_p) of a body point at body coordinates `p` (model-notes §5).
pub fn point_displacement(q: &[f64; 4], p: &[f64; 3]) -> [f64; 3] {
    [
        q[0] + q[3] * p[2],
        q[1] - q[2] * p[2],
        q[2] * p[1] - q[3] * p[0],
    ]
}

/// The constant 4x4 body mass matrix in full coordinates (x, y, psi, theta).
pub fn full_body_mass(model: &Model) -> [[f64; 4]; 4] {
    let b = &model.body;
    let mut m = [[0.0; 4]; 4];
    m[0][0] = b.mass;
    m[1][1] = b.mass;
    m[2][2] = b.inertia[0];
    m[3][3] = b.inertia[1];
    for r in &model.rotors {
        let [a, bb, c] = r.position;
        m[0][3] += r.mass * c;
        m[3][0] += r.mass * c;
        m[1][2] -= r.mass * c;
        m[2][1] -= r.mass * c;
        m[2][3] -= r.mass * a * bb;
        m[3][2] -= r.mass * a * bb;
    }
    m
}

/// Solves A x = f in place for symmetric positive definite A (row-major n x n), overwriting
/// A with its Cholesky factor and f with x.
pub fn cholesky_solve(a: &mut [f64], f: &mut [f64], n: usize) {
    for j in 0..n {
        let mut d = a[j * n + j];
        for k in 0..j {
            d -= a[j * n + k] * a[j * n + k];
        }
        let d = d.sqrt();
        a[j * n + j] = d;
        for i in j + 1..n {
            let mut s = a[i * n + j];
            for k in 0..j {
                s -= a[i * n + k] * a[j * n + k];
            }
            a[i * n + j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = f[i];
        for k in 0..i {
            s -= a[i * n + k] * f[k];
        }
        f[i] = s / a[i * n + i];
    }
    for i in (0..n).rev() {
        let mut s = f[i];
        for k in i + 1..n {
            s -= a[k * n + i] * f[k];
        }
        f[i] = s / a[i * n + i];
    }
}
