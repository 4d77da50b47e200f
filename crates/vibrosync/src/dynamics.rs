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
//! The coupled mass matrix [[M_b, B], [B^T, diag J_0]] is symmetric positive definite. It is
//! solved by block elimination: M_b is constant, so its inverse is computed once; each
//! evaluation forms W = M_b^-1 B and the N x N Schur complement S = diag J_0 - B^T W (also
//! symmetric positive definite), Cholesky-solves S phidd = f_phi - B^T M_b^-1 f_q and recovers
//! qdd = M_b^-1 f_q - W phidd. That is O(n_b^2 N + n_b N^2 + N^3) with no assembly of the full
//! matrix; a test checks it against the Cholesky solve of the assembled matrix
//! ([`Dynamics::mass_matrix`], [`cholesky_solve`]).

use crate::model::Model;
use crate::motor::{MotorOutput, PreparedMotor};
use std::ops::Range;

/// Where each part of the state lives in the state vector.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Number of active body DOFs.
    pub nb: usize,
    /// Number of rotors.
    pub nr: usize,
    /// Full-coordinate index (0..4) of each active body DOF.
    pub dof_index: Vec<usize>,
    /// The electrical states of each motor (empty for a motor without states: quasi-static),
    /// as many as its kind's dynamic model has ([`crate::motor::Kind::STATES`]).
    pub motor_states: Vec<Range<usize>>,
    /// Rotor driven by each motor.
    pub motor_rotor: Vec<usize>,
    /// Offset of the energy accumulators (equal to `len` when they are not integrated).
    pub energy: usize,
    /// Whether the energy accumulators are part of the state.
    pub with_energy: bool,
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
    /// Layout of a model's state, with the energy accumulators.
    pub fn new(model: &Model) -> Layout {
        Layout::with_energy(model, true)
    }

    /// Layout of a model's state; `with_energy = false` leaves the accumulators out (the
    /// physical state only: 2 n_b + 2 N + the electrical states of the motors).
    pub fn with_energy(model: &Model, with_energy: bool) -> Layout {
        let nb = model.machine().body().dofs.len();
        let nr = model.machine().rotors().len();
        let mut off = 2 * nb + 2 * nr;
        let motor_states = model
            .machine()
            .motors()
            .iter()
            .map(|m| {
                let o = off;
                off += m.params.states(m.model).len();
                o..off
            })
            .collect();
        let energy = off;
        let len = if with_energy {
            energy + acc::PER_MOTOR + 3 * model.machine().motors().len()
        } else {
            energy
        };
        let motor_rotor = (0..model.machine().motors().len())
            .map(|k| {
                model
                    .machine()
                    .rotors()
                    .iter()
                    .position(|r| r.motor == k)
                    .unwrap_or(0)
            })
            .collect();
        Layout {
            nb,
            nr,
            dof_index: model
                .machine()
                .body()
                .dofs
                .iter()
                .map(|d| d.index())
                .collect(),
            motor_states,
            motor_rotor,
            energy,
            with_energy,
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
    /// b_i in full body coordinates, per rotor.
    b: Vec<[f64; 4]>,
    /// M_b^-1 b_i in full body coordinates, per rotor.
    w: Vec<[f64; 4]>,
    /// Rotor right-hand sides, then the rotor accelerations (N).
    r: Vec<f64>,
    /// Schur complement S = diag J_0 - B^T W, then its Cholesky factor (N x N).
    s: Vec<f64>,
    /// Electromagnetic torque per motor of the last evaluation, N m.
    torque: Vec<f64>,
    /// (electrical input, copper losses) per motor of the last evaluation, W (only when the
    /// energy accumulators are integrated).
    power: Vec<(f64, f64)>,
    /// Motor outputs (torque, current, powers) filled by [`Dynamics::motor_outputs`].
    pub motor_out: Vec<MotorOutput>,
}

/// Per-rotor constants of the right-hand side, computed once.
#[derive(Debug, Clone, Copy)]
struct RotorConst {
    /// m_i r_i.
    mr: f64,
    /// s_i m_i r_i.
    smr: f64,
    /// s_i.
    dir: f64,
    /// c_i (axial position).
    cz: f64,
    /// J_0i.
    j0: f64,
    /// f_i.
    damping: f64,
    /// T_fi (0: no friction term evaluated).
    friction: f64,
    /// s_i m_i g r_i.
    gravity: f64,
    /// Driving motor.
    motor: usize,
}

/// The equations of motion of a model, ready to evaluate.
#[derive(Debug, Clone)]
pub struct Dynamics<'m> {
    /// The model.
    pub model: &'m Model,
    /// State layout.
    pub layout: Layout,
    /// Constant body mass matrix on the active DOFs, row-major nb x nb.
    body_mass: Vec<f64>,
    /// Inverse of the active block, embedded in full coordinates (zero rows and columns for
    /// inactive DOFs).
    minv: [[f64; 4]; 4],
    /// Whether M_b^-1 splits into the (x, theta) and (y, psi) blocks (no psi-theta coupling,
    /// sum m_i a_i b_i = 0, as for rotors on the body's axis): matrix-vector products then
    /// touch 8 entries instead of 16.
    minv_blocks: bool,
    /// Support damping and stiffness in full coordinates (zero for inactive DOFs).
    support: [(f64, f64); 4],
    /// State offset of each full coordinate's position (`usize::MAX`: inactive).
    dof_slot: [usize; 4],
    rotors: Vec<RotorConst>,
    /// The motors, prepared by their kinds.
    motors: Vec<PreparedMotor>,
}

impl<'m> Dynamics<'m> {
    /// Prepares the equations of a model, with the energy accumulators in the state.
    pub fn new(model: &'m Model) -> Self {
        Dynamics::with_energy(model, true)
    }

    /// Prepares the equations of a model; `with_energy = false` integrates the physical state
    /// only (benchmarks, sweeps that do not report the energy balance).
    pub fn with_energy(model: &'m Model, with_energy: bool) -> Self {
        let layout = Layout::with_energy(model, with_energy);
        let full = full_body_mass(model);
        let nb = layout.nb;
        let mut body_mass = vec![0.0; nb * nb];
        for (r, &ir) in layout.dof_index.iter().enumerate() {
            for (c, &ic) in layout.dof_index.iter().enumerate() {
                body_mass[r * nb + c] = full[ir][ic];
            }
        }
        let minv = embedded_inverse(&layout, &body_mass);
        let mut support = [(0.0, 0.0); 4];
        let mut dof_slot = [usize::MAX; 4];
        for (r, &ir) in layout.dof_index.iter().enumerate() {
            support[ir] = (
                model.machine().body().damping[ir],
                model.machine().body().stiffness[ir],
            );
            dof_slot[ir] = layout.q(r);
        }
        let rotors = model
            .machine()
            .rotors()
            .iter()
            .map(|r| RotorConst {
                mr: r.mass * r.radius,
                smr: r.direction * r.mass * r.radius,
                dir: r.direction,
                cz: r.position[2],
                j0: r.total_inertia(),
                damping: r.shaft_damping,
                friction: r.friction_torque,
                gravity: r.direction * r.mass * model.machine().gravity() * r.radius,
                motor: r.motor,
            })
            .collect();
        let motors = model
            .machine()
            .motors()
            .iter()
            .enumerate()
            .map(|(k, m)| {
                let omega = layout.omega(layout.motor_rotor[k]);
                m.params
                    .prepare(m.model, layout.motor_states[k].start, omega)
            })
            .collect();
        let minv_blocks = is_two_block(&minv);
        Dynamics {
            model,
            layout,
            body_mass,
            minv,
            minv_blocks,
            support,
            dof_slot,
            rotors,
            motors,
        }
    }

    /// The constant body mass matrix on the active DOFs, row-major n_b x n_b.
    pub fn body_mass(&self) -> &[f64] {
        &self.body_mass
    }

    /// Replaces the body mass matrix (row-major n_b x n_b, symmetric positive definite): for
    /// studies that change a term of the equations, e.g. drop the (m1 - m2) l0 couplings. A
    /// matrix of the wrong size, or one that is not symmetric positive definite, is refused and
    /// the equations stay as they were.
    pub fn set_body_mass(&mut self, m: Vec<f64>) -> crate::Result<()> {
        let nb = self.layout.nb;
        let bad = |rule: &str| {
            crate::Error::InvalidSettings(vec![crate::FieldError {
                path: "body mass matrix".into(),
                value: format!("{} entries", m.len()),
                rule: rule.into(),
            }])
        };
        if m.len() != nb * nb {
            return Err(bad(&format!("must have n_b x n_b = {} entries", nb * nb)));
        }
        let symmetric = (0..nb).all(|r| (0..nb).all(|c| m[r * nb + c] == m[c * nb + r]));
        let minv = embedded_inverse(&self.layout, &m);
        if !symmetric || !minv.iter().flatten().all(|v| v.is_finite()) {
            return Err(bad("must be symmetric positive definite"));
        }
        self.minv = minv;
        self.minv_blocks = is_two_block(&self.minv);
        self.body_mass = m;
        Ok(())
    }

    /// Scratch space sized for this model.
    pub fn workspace(&self) -> Workspace {
        let nr = self.layout.nr;
        let nm = self.model.machine().motors().len();
        Workspace {
            b: vec![[0.0; 4]; nr],
            w: vec![[0.0; 4]; nr],
            r: vec![0.0; nr],
            s: vec![0.0; nr * nr],
            torque: vec![0.0; nm],
            power: vec![(0.0, 0.0); nm],
            motor_out: vec![MotorOutput::default(); nm],
        }
    }

    /// Initial state: body at rest in its static equilibrium, rotors at their initial angles and
    /// speeds, motor states zero, accumulators zero.
    pub fn initial_state(&self) -> Vec<f64> {
        let mut y = vec![0.0; self.layout.len];
        for (i, r) in self.model.machine().rotors().iter().enumerate() {
            y[self.layout.phi(i)] = r.initial_angle;
            y[self.layout.omega(i)] = r.initial_speed;
        }
        y
    }

    /// Nominal magnitude of each state component, used as the absolute floor of the error
    /// scale: 1e-3 m or rad for the body, 1 rad, 100 rad/s, the motor kind's scales
    /// ([`crate::motor::StateInfo`]: 1 Wb, 1 A), 1 J.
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
        for (m, states) in self.model.machine().motors().iter().zip(&l.motor_states) {
            for (info, slot) in m.params.states(m.model).iter().zip(states.clone()) {
                s[slot] = info.scale;
            }
        }
        s
    }

    /// Torque, current and powers of every motor at state `y` into `ws.motor_out` (the state
    /// derivatives are not needed here and not written).
    pub fn motor_outputs(&self, on: &[bool], y: &[f64], ws: &mut Workspace) {
        for (k, m) in self.motors.iter().enumerate() {
            ws.motor_out[k] = m.outputs(on[k], y);
        }
    }

    /// Motor state derivatives into `dy` and torques into `ws.torque` (and, with the energy
    /// accumulators, the powers into `ws.power`), each by its kind ([`PreparedMotor::rhs`]).
    #[inline]
    fn motor_torques(&self, on: &[bool], y: &[f64], dy: &mut [f64], ws: &mut Workspace) {
        let energy = self.layout.with_energy;
        let each = self.motors.iter().zip(on).zip(&mut ws.torque);
        for (((m, &on), torque), power) in each.zip(&mut ws.power) {
            *torque = m.rhs(on, y, dy, energy, power);
        }
    }

    /// The coupled mass matrix [[M_b, B], [B^T, diag J_0]] at state `y`, row-major
    /// (n_b + N)^2 (for tests and diagnostics; [`Dynamics::rhs`] never assembles it).
    pub fn mass_matrix(&self, y: &[f64]) -> Vec<f64> {
        let l = &self.layout;
        let (nb, nr) = (l.nb, l.nr);
        let n = nb + nr;
        let mut a = vec![0.0; n * n];
        for r in 0..nb {
            for c in 0..nb {
                a[r * n + c] = self.body_mass[r * nb + c];
            }
        }
        for (i, rc) in self.rotors.iter().enumerate() {
            let b = coupling(rc, y[l.phi(i)]).0;
            for j in 0..nb {
                let v = b[l.dof_index[j]];
                a[j * n + nb + i] = v;
                a[(nb + i) * n + j] = v;
            }
            a[(nb + i) * n + nb + i] = rc.j0;
        }
        a
    }

    /// The right-hand side dy/dt = f(y) with the supply switches `on` (one per motor).
    pub fn rhs(&self, on: &[bool], y: &[f64], dy: &mut [f64], ws: &mut Workspace) {
        self.motor_torques(on, y, dy, ws);
        // Machines with up to 8 rotors get scratch arrays of a size known at compile time (the
        // loops unroll, no bounds checks); larger ones use the workspace. One body of code.
        let (support_power, shaft_power) = match self.layout.nr {
            1 => self.mechanics_fixed::<1>(y, dy, &ws.torque),
            2 => self.mechanics_fixed::<2>(y, dy, &ws.torque),
            3 => self.mechanics_fixed::<3>(y, dy, &ws.torque),
            4 => self.mechanics_fixed::<4>(y, dy, &ws.torque),
            5 => self.mechanics_fixed::<5>(y, dy, &ws.torque),
            6 => self.mechanics_fixed::<6>(y, dy, &ws.torque),
            7 => self.mechanics_fixed::<7>(y, dy, &ws.torque),
            8 => self.mechanics_fixed::<8>(y, dy, &ws.torque),
            _ => self.mechanics(
                y, dy, &ws.torque, &mut ws.b, &mut ws.w, &mut ws.r, &mut ws.s,
            ),
        };
        let l = &self.layout;
        if l.with_energy {
            // The motor powers come from the same evaluation as the torques (motor_torques).
            let e = l.energy;
            dy[e + acc::SUPPORT] = support_power;
            dy[e + acc::SHAFT] = shaft_power;
            for (k, &(power_in, copper)) in ws.power.iter().enumerate() {
                dy[e + acc::PER_MOTOR + 3 * k] = power_in;
                dy[e + acc::PER_MOTOR + 3 * k + 1] = copper;
                dy[e + acc::PER_MOTOR + 3 * k + 2] = ws.torque[k] * y[self.motors[k].omega()];
            }
        }
    }

    /// M_b^-1 v in full coordinates.
    #[inline(always)]
    fn minv_times(&self, v: &[f64; 4]) -> [f64; 4] {
        let m = &self.minv;
        if self.minv_blocks {
            [
                m[0][0] * v[0] + m[0][3] * v[3],
                m[1][1] * v[1] + m[1][2] * v[2],
                m[2][1] * v[1] + m[2][2] * v[2],
                m[3][0] * v[0] + m[3][3] * v[3],
            ]
        } else {
            matvec4(m, v)
        }
    }

    /// The right-hand side split for an IMEX method ([`crate::integrator::Ark436`]): `fi`
    /// gets the equations of the motors' electrical states (zero elsewhere), which for the
    /// rotor speed in `y` are affine in those states ([`crate::motor::Prepared::solve_implicit`]);
    /// `fe` gets everything else, with zero rows for the motor states (body, rotors and energy
    /// accumulators are explicit). fe + fi = [`Dynamics::rhs`].
    pub fn rhs_split(
        &self,
        on: &[bool],
        y: &[f64],
        fe: &mut [f64],
        fi: &mut [f64],
        ws: &mut Workspace,
    ) {
        self.rhs(on, y, fe, ws);
        fi.fill(0.0);
        for r in &self.layout.motor_states {
            fi[r.clone()].copy_from_slice(&fe[r.clone()]);
            fe[r.clone()].fill(0.0);
        }
    }

    /// Solves the implicit stage equation z - a f_I(z) = r of every motor's electrical states in
    /// place: `z` holds r on entry and the states on return; its other components (the rotor
    /// speeds among them) are read, not changed. Each kind solves its own block
    /// ([`crate::motor::Prepared::solve_implicit`]: for the induction motor one 2 x 2 complex
    /// solve); motors without states have nothing to solve.
    pub fn solve_motor_states(&self, on: &[bool], a: f64, z: &mut [f64]) {
        for (k, m) in self.motors.iter().enumerate() {
            m.solve_implicit(on[k], a, z);
        }
    }

    /// After an accepted step: lets each motor reset decayed states to exact zeros (the flux
    /// floor of a switched-off induction motor, [`crate::motor::induction::FLUX_FLOOR`]);
    /// returns whether `y` changed.
    pub fn after_step(&self, on: &[bool], y: &mut [f64]) -> bool {
        let mut changed = false;
        for (k, m) in self.motors.iter().enumerate() {
            changed |= m.after_step(on[k], y);
        }
        changed
    }

    /// [`Dynamics::mechanics`] with stack scratch of compile-time size N.
    #[inline(never)]
    fn mechanics_fixed<const N: usize>(
        &self,
        y: &[f64],
        dy: &mut [f64],
        torque: &[f64],
    ) -> (f64, f64) {
        let mut b = [[0.0; 4]; N];
        let mut w = [[0.0; 4]; N];
        let mut r = [0.0; N];
        let mut s = [[0.0; N]; N];
        self.mechanics(y, dy, torque, &mut b, &mut w, &mut r, s.as_flattened_mut())
    }

    /// Body and rotor accelerations into `dy` from the motor torques; returns the support and
    /// shaft dissipation powers. `b`, `w`, `r`, `s` are scratch of N, N, N and N x N entries.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn mechanics(
        &self,
        y: &[f64],
        dy: &mut [f64],
        torque: &[f64],
        b: &mut [[f64; 4]],
        w: &mut [[f64; 4]],
        r: &mut [f64],
        s: &mut [f64],
    ) -> (f64, f64) {
        let l = &self.layout;
        let nr = r.len();
        let (rotors, b, w, s) = (
            &self.rotors[..nr],
            &mut b[..nr],
            &mut w[..nr],
            &mut s[..nr * nr],
        );
        // Body coordinates and velocities in full coordinates (zero when inactive).
        let mut q = [0.0; 4];
        let mut qd = [0.0; 4];
        for d in 0..4 {
            let o = self.dof_slot[d];
            if o != usize::MAX {
                q[d] = y[o];
                qd[d] = y[o + l.nb];
            }
        }
        // Generalized forces (support, centrifugal) and rotor right-hand sides.
        let mut f = [0.0; 4];
        let mut support_power = 0.0;
        for d in 0..4 {
            let (c, k) = self.support[d];
            f[d] = -c * qd[d] - k * q[d];
            support_power += c * qd[d] * qd[d];
        }
        let (phis, omegas) = (&y[l.phi(0)..l.phi(0) + nr], &y[l.omega(0)..l.omega(0) + nr]);
        let mut shaft_power = 0.0;
        for i in 0..nr {
            let rc = &rotors[i];
            let om = omegas[i];
            let (bi, sn, co) = coupling(rc, phis[i]);
            let mw2 = rc.mr * om * om;
            f[0] += mw2 * co;
            f[1] += mw2 * sn;
            f[2] -= mw2 * rc.cz * sn;
            f[3] += mw2 * rc.cz * co;
            b[i] = bi;
            w[i] = self.minv_times(&bi);
            let friction = if rc.friction != 0.0 {
                rc.friction * (om / crate::model::FRICTION_SPEED).tanh()
            } else {
                0.0
            };
            r[i] = torque[rc.motor] - rc.damping * om - friction - rc.gravity * co;
            shaft_power += rc.damping * om * om + friction * om;
        }
        // Block elimination (module docs): u = M_b^-1 f, S x = r - B^T u, qdd = u - W x.
        let u = self.minv_times(&f);
        for i in 0..nr {
            r[i] -= dot4(&b[i], &u);
            for k in 0..=i {
                let diag = if i == k { rotors[i].j0 } else { 0.0 };
                let v = diag - dot4(&b[i], &w[k]);
                s[i * nr + k] = v;
                s[k * nr + i] = v;
            }
        }
        if nr == 2 {
            // Closed form of the 2 x 2 SPD solve.
            let (s00, s01, s11) = (s[0], s[1], s[3]);
            let inv_det = 1.0 / (s00 * s11 - s01 * s01);
            let (r0, r1) = (r[0], r[1]);
            r[0] = (s11 * r0 - s01 * r1) * inv_det;
            r[1] = (s00 * r1 - s01 * r0) * inv_det;
        } else {
            cholesky_solve(s, r, nr);
        }
        let mut qdd = u;
        for i in 0..nr {
            for (a, wv) in qdd.iter_mut().zip(&w[i]) {
                *a -= wv * r[i];
            }
        }
        for (j, &d) in l.dof_index.iter().enumerate() {
            dy[l.q(j)] = qd[d];
            dy[l.qd(j)] = qdd[d];
        }
        dy[l.phi(0)..l.phi(0) + nr].copy_from_slice(omegas);
        dy[l.omega(0)..l.omega(0) + nr].copy_from_slice(r);
        (support_power, shaft_power)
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
        for (i, rot) in self.model.machine().rotors().iter().enumerate() {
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
            v += 0.5 * self.model.machine().body().stiffness[l.dof_index[j]] * q * q;
        }
        for (i, rot) in self.model.machine().rotors().iter().enumerate() {
            let beta = rot.direction * y[l.phi(i)];
            v += rot.mass * self.model.machine().gravity() * rot.radius * beta.sin();
        }
        v
    }

    /// Magnetic energy of all motors, J.
    pub fn magnetic_energy(&self, y: &[f64]) -> f64 {
        self.motors.iter().map(|m| m.magnetic_energy(y)).sum()
    }

    /// Applies a switching event to the state: switching a motor off disconnects its supply,
    /// which its kind turns into a jump of its states ([`crate::motor::Prepared::switch_off`]:
    /// the induction motor's stator current, a DC motor's armature current drop to zero at
    /// once, model-notes §4). Returns the magnetic energy released by the jump (J), which the
    /// energy balance books as switching loss. Switching on applies the supply to the present
    /// states (no jump).
    pub fn apply_switch(&self, motor: usize, on: bool, y: &mut [f64]) -> f64 {
        if on {
            return 0.0;
        }
        self.motors[motor].switch_off(y)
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

/// b_i in full coordinates and (sin beta_i, cos beta_i) at rotor angle `phi`.
#[inline]
fn coupling(rc: &RotorConst, phi: f64) -> ([f64; 4], f64, f64) {
    let (s, co) = crate::fastmath::sin_cos(rc.dir * phi);
    let smr = rc.smr;
    (
        [-smr * s, smr * co, -smr * rc.cz * co, -smr * rc.cz * s],
        s,
        co,
    )
}

/// Whether a full-coordinate matrix has zeros outside the (x, theta) and (y, psi) blocks.
fn is_two_block(m: &[[f64; 4]; 4]) -> bool {
    let outside = [(0, 1), (0, 2), (1, 3), (2, 3)];
    outside
        .iter()
        .all(|&(r, c)| m[r][c] == 0.0 && m[c][r] == 0.0)
}

#[inline]
fn matvec4(m: &[[f64; 4]; 4], v: &[f64; 4]) -> [f64; 4] {
    [
        dot4(&m[0], v),
        dot4(&m[1], v),
        dot4(&m[2], v),
        dot4(&m[3], v),
    ]
}

#[inline]
fn dot4(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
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
    let b = &model.machine().body();
    let mut m = [[0.0; 4]; 4];
    m[0][0] = b.mass;
    m[1][1] = b.mass;
    m[2][2] = b.inertia[0];
    m[3][3] = b.inertia[1];
    for r in model.machine().rotors() {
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

/// Inverse of the active-DOF body mass matrix, embedded in full coordinates.
fn embedded_inverse(layout: &Layout, body_mass: &[f64]) -> [[f64; 4]; 4] {
    let nb = layout.nb;
    let inv = spd_inverse(body_mass, nb);
    let mut minv = [[0.0; 4]; 4];
    for (r, &ir) in layout.dof_index.iter().enumerate() {
        for (c, &ic) in layout.dof_index.iter().enumerate() {
            minv[ir][ic] = inv[r * nb + c];
        }
    }
    minv
}

/// Inverse of a symmetric positive definite matrix (row-major n x n), by Cholesky solves of
/// the unit vectors (called once per model).
pub fn spd_inverse(a: &[f64], n: usize) -> Vec<f64> {
    let mut inv = vec![0.0; n * n];
    for c in 0..n {
        let mut f = vec![0.0; n];
        f[c] = 1.0;
        let mut m = a.to_vec();
        cholesky_solve(&mut m, &mut f, n);
        for r in 0..n {
            inv[r * n + c] = f[r];
        }
    }
    inv
}
