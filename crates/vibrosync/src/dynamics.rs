//! The equations of motion: state layout, mass-matrix assembly and solve, right-hand side,
//! and the energies. One place for all of it.
//!
//! # Model
//!
//! A rigid body with small motions q = (x, y, z, psi, theta, rz) about the reference point G
//! (any subset active) carries N rotors with axes parallel to the body's z axis. Rotor i has its
//! centre at p_i = (a_i, b_i, c_i) in the body frame and an eccentric point mass m_i at radius
//! r_i, at geometric angle beta_i = s_i phi_i (s_i = +1 or -1). A body point p moves by
//! u = T_p q = (x, y, z) + (psi, theta, rz) x p (rotation matrix (A.2) linearized,
//! [`crate::model::point_map`]). Dropping the O(m_i r_i^2) terms of the mass's axial velocity
//! (model-notes §1), the kinetic energy is
//!
//! ```text
//! T = 1/2 qd^T M_b qd + sum_i [ 1/2 J_0i phid_i^2 + phid_i b_i(phi_i)^T qd ]
//! b_i = s_i m_i r_i T_i^T (-sin beta_i, cos beta_i, 0) + s_i J_0i e_rz
//!     = s_i m_i r_i (-sin b, cos b, 0, -c_i cos b, -c_i sin b, a_i cos b + b_i sin b) + s_i J_0i e_rz
//! ```
//!
//! (the last term: the rotor turns with the body's rotation about z, its absolute rate is
//! s_i phid_i + rzd) with M_b the constant body mass matrix of [`crate::model::Machine::body_mass_matrix`]
//! and J_0i = j_0i + m_i r_i^2. Lagrange's equations (8) then give
//!
//! ```text
//! M_b qdd + sum_i b_i phidd_i = -C qd - K q + sum_i m_i r_i phid_i^2 T_i^T (cos b, sin b, 0)
//! J_0i phidd_i + b_i^T qdd   = T_ei - f_i phid_i - T_fi tanh(phid_i / w_f) - s_i m_i g r_i cos beta_i
//! ```
//!
//! with the coupled stiffness and damping matrices K and C of the supports
//! ([`crate::model::Body::stiffness_matrix`]). For the paper's geometry (two co-rotating rotors
//! at c = +-l0, four DOFs, per-DOF springs) this is eq. (9) plus the (m1 - m2) l0 coupling terms
//! that (9) omits (model-notes §1); a test checks this term by term.
//! The coupled mass matrix [[M_b, B], [B^T, diag J_0]] is symmetric positive definite. It is
//! solved by block elimination: M_b is constant, so its inverse is computed once; each
//! evaluation forms W = M_b^-1 B and the N x N Schur complement S = diag J_0 - B^T W (also
//! symmetric positive definite), Cholesky-solves S phidd = f_phi - B^T M_b^-1 f_q and recovers
//! qdd = M_b^-1 f_q - W phidd. That is O(n_b^2 N + n_b N^2 + N^3) with no assembly of the full
//! matrix; a test checks it against the Cholesky solve of the assembled matrix
//! ([`Dynamics::mass_matrix`], [`cholesky_solve`]).
//!
//! The evaluation works in compact coordinates: the four (x, y, psi, theta) when z and rz are
//! inactive (the paper's machines: no work on coordinates that cannot move), else all six; the
//! supports' matrix products are skipped when K and C are diagonal.

use crate::model::{Mat6, Model, NDOF};
use crate::motor::supply::{Start, SupplyFactors};
use crate::motor::{MotorOutput, PreparedMotor};
use std::ops::Range;

/// Where each part of the state lives in the state vector.
#[derive(Debug, Clone)]
pub struct Layout {
    /// Number of active body DOFs.
    pub nb: usize,
    /// Number of rotors.
    pub nr: usize,
    /// Full-coordinate index (0..6 over x, y, z, psi, theta, rz) of each active body DOF.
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

/// [`Dynamics::switched_on_since`] advanced through the schedule as time goes on
/// ([`Dynamics::since_tracker`]).
#[derive(Debug, Clone)]
pub struct SinceTracker {
    next: usize,
    on: Vec<bool>,
    since: Vec<f64>,
}

impl SinceTracker {
    /// The time each motor was last switched from off to on at or before `t` (events at `t`
    /// applied), as [`Dynamics::switched_on_since`]; `t` must not decrease between calls.
    pub fn at(&mut self, dynamics: &Dynamics, t: f64) -> &[f64] {
        let schedule = dynamics.model.run().schedule();
        while let Some(e) = schedule.get(self.next).filter(|e| e.t <= t) {
            if e.on && !self.on[e.motor] {
                self.since[e.motor] = e.t;
            }
            self.on[e.motor] = e.on;
            self.next += 1;
        }
        &self.since
    }
}

/// Scratch space for one right-hand-side evaluation, owned by the caller (no allocation in the
/// hot loop).
#[derive(Debug, Clone)]
pub struct Workspace {
    /// b_i and M_b^-1 b_i in four compact body coordinates, per rotor (machines of more than
    /// 8 rotors; smaller ones use stack arrays).
    b4: Vec<[f64; 4]>,
    w4: Vec<[f64; 4]>,
    /// The same in six.
    b6: Vec<[f64; NDOF]>,
    w6: Vec<[f64; NDOF]>,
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
    /// The supply of each motor during a start ramp as (U / U_n, f / f_n) (`None`: the rated
    /// supply), set by [`Dynamics::set_supply`]; read only when some motor has a start ramp.
    pub supply: Vec<Option<SupplyFactors>>,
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
    /// a_i, b_i (position across the shaft).
    ax: f64,
    by: f64,
    /// c_i (axial position).
    cz: f64,
    /// s_i J_0i (the coupling to the body's rotation about z).
    sj0: f64,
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
    /// Whether the compact coordinates are all six (z or rz active) rather than
    /// (x, y, psi, theta).
    six: bool,
    /// Inverse of the active block, embedded in compact coordinates (zero rows and columns for
    /// inactive DOFs; the upper-left 4 x 4 when `six` is false).
    minv: Mat6,
    /// Whether M_b^-1 splits into the (x, theta) and (y, psi) blocks (four compact
    /// coordinates, no psi-theta coupling, sum m_i a_i b_i = 0, as for rotors on the body's
    /// axis): matrix-vector products then touch 8 entries instead of 16.
    minv_blocks: bool,
    /// Support stiffness and damping in compact coordinates (zero for inactive DOFs).
    stiff: Mat6,
    damp: Mat6,
    /// Whether K and C are diagonal (per-DOF springs only).
    support_diagonal: bool,
    /// State offset of each compact coordinate's position (`usize::MAX`: inactive).
    dof_slot: [usize; NDOF],
    rotors: Vec<RotorConst>,
    /// The motors, prepared by their kinds.
    motors: Vec<PreparedMotor>,
    /// Each motor's start ramp after a switch-on ([`crate::motor::supply`]).
    starts: Vec<Option<Start>>,
    /// Whether any motor has a start ramp (else the supply is the rated one throughout and
    /// the evaluation never looks at time).
    ramped: bool,
    /// Whether the machine has the paper's shape, for which [`Dynamics::mechanics_pair`] is
    /// the right-hand side: two rotors, the four compact coordinates (x, y, psi, theta) all
    /// active and in that order in the state, M_b^-1 in its two blocks, K and C diagonal, no
    /// friction torque.
    pair: bool,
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
        let machine = model.machine();
        let body = machine.body();
        let six = body.has(crate::model::Dof::Z) || body.has(crate::model::Dof::Rz);
        let full_mass = machine.body_mass_matrix();
        let body_mass = machine.active(&full_mass);
        // Active DOFs are never z or rz when `six` is false, so the index exists.
        let compact = |full: usize| compact_index(six, full).unwrap_or(usize::MAX);
        let embed = |m: &Mat6| -> Mat6 {
            let mut out = [[0.0; NDOF]; NDOF];
            for &dr in &layout.dof_index {
                for &dc in &layout.dof_index {
                    out[compact(dr)][compact(dc)] = m[dr][dc];
                }
            }
            out
        };
        let minv = embedded_inverse(&layout, &body_mass, six);
        let (stiff, damp) = (
            embed(&body.stiffness_matrix()),
            embed(&body.damping_matrix()),
        );
        let support_diagonal = is_diagonal(&stiff) && is_diagonal(&damp);
        let mut dof_slot = [usize::MAX; NDOF];
        for (r, &ir) in layout.dof_index.iter().enumerate() {
            dof_slot[compact(ir)] = layout.q(r);
        }
        let rotors = model
            .machine()
            .rotors()
            .iter()
            .map(|r| RotorConst {
                mr: r.mass * r.radius,
                smr: r.direction * r.mass * r.radius,
                dir: r.direction,
                ax: r.position[0],
                by: r.position[1],
                cz: r.position[2],
                sj0: r.direction * r.total_inertia(),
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
        let minv_blocks = !six && is_two_block(&minv);
        let starts: Vec<Option<Start>> = model
            .machine()
            .motors()
            .iter()
            .map(|m| m.supply.start)
            .collect();
        let ramped = starts.iter().any(Option::is_some);
        let mut d = Dynamics {
            model,
            layout,
            body_mass,
            six,
            minv,
            minv_blocks,
            stiff,
            damp,
            support_diagonal,
            dof_slot,
            rotors,
            motors,
            starts,
            ramped,
            pair: false,
        };
        d.pair = d.has_pair_shape();
        d
    }

    /// The same equations without the kernel specialized to the paper's shape (for tests that
    /// compare it with the general one, bit for bit).
    #[doc(hidden)]
    pub fn without_specialized_kernels(mut self) -> Self {
        self.pair = false;
        self
    }

    /// Whether the kernel specialized to the paper's shape evaluates the mechanics (two rotors
    /// on the four coordinates x, y, psi, theta with diagonal supports and no friction torque),
    /// for benchmarks and tests.
    pub fn specialized(&self) -> bool {
        self.pair
    }

    /// Whether [`Dynamics::mechanics_pair`] applies (the field `pair`).
    fn has_pair_shape(&self) -> bool {
        let l = &self.layout;
        !self.six
            && l.nr == 2
            && l.nb == 4
            && self.dof_slot[..4] == [0, 1, 2, 3]
            && self.minv_blocks
            && self.support_diagonal
            && self.rotors.iter().all(|r| r.friction == 0.0)
    }

    /// Whether some motor's supply ramps after its switch-on ([`crate::motor::supply::Start`]):
    /// then the right-hand side depends on time through [`Workspace::supply`].
    pub fn ramped(&self) -> bool {
        self.ramped
    }

    /// Sets `ws.supply` for time `t`: each motor's supply `t - since[k]` after its switch-on
    /// (`since[k]`: the time it was last switched from off to on; -infinity: long ago).
    pub fn set_supply(&self, t: f64, since: &[f64], ws: &mut Workspace) {
        for ((slot, start), &t0) in ws.supply.iter_mut().zip(&self.starts).zip(since) {
            *slot = start.and_then(|s| s.factors(t - t0));
        }
    }

    /// The time each motor was last switched from off to on at or before `t` (events at `t`
    /// applied; -infinity for a motor never switched on): the start of its supply ramp.
    pub fn switched_on_since(&self, t: f64) -> Vec<f64> {
        let n = self.motors.len();
        let mut since = vec![f64::NEG_INFINITY; n];
        let mut on = vec![false; n];
        for e in self.model.run().schedule().iter().filter(|e| e.t <= t) {
            if e.on && !on[e.motor] {
                since[e.motor] = e.t;
            }
            on[e.motor] = e.on;
        }
        since
    }

    /// A [`SinceTracker`] at the start of the schedule: [`Self::switched_on_since`] for
    /// non-decreasing times in one pass over the schedule (no scan per sample or interval,
    /// which would cost events x samples).
    pub fn since_tracker(&self) -> SinceTracker {
        let n = self.motors.len();
        SinceTracker {
            next: 0,
            on: vec![false; n],
            since: vec![f64::NEG_INFINITY; n],
        }
    }

    /// The ends of the start ramps within (0, duration): where the supply's slope jumps, so
    /// that the integration steps to them ([`crate::simulate::run_schedule`]).
    pub fn ramp_ends(&self) -> Vec<f64> {
        let n = self.motors.len();
        let mut on = vec![false; n];
        let mut ends = Vec::new();
        for e in self.model.run().schedule() {
            if e.on && !on[e.motor] {
                if let Some(s) = self.starts[e.motor] {
                    let end = e.t + s.duration();
                    if end > 0.0 && end < self.model.run().duration() {
                        ends.push(end);
                    }
                }
            }
            on[e.motor] = e.on;
        }
        ends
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
        let minv = embedded_inverse(&self.layout, &m, self.six);
        if !symmetric || !minv.iter().flatten().all(|v| v.is_finite()) {
            return Err(bad("must be symmetric positive definite"));
        }
        self.minv = minv;
        self.minv_blocks = !self.six && is_two_block(&self.minv);
        self.body_mass = m;
        self.pair = self.has_pair_shape();
        Ok(())
    }

    /// Scratch space sized for this model.
    pub fn workspace(&self) -> Workspace {
        let nr = self.layout.nr;
        let nm = self.model.machine().motors().len();
        Workspace {
            b4: vec![[0.0; 4]; if nr > 8 { nr } else { 0 }],
            w4: vec![[0.0; 4]; if nr > 8 { nr } else { 0 }],
            b6: vec![[0.0; NDOF]; if nr > 8 { nr } else { 0 }],
            w6: vec![[0.0; NDOF]; if nr > 8 { nr } else { 0 }],
            r: vec![0.0; nr],
            s: vec![0.0; nr * nr],
            torque: vec![0.0; nm],
            power: vec![(0.0, 0.0); nm],
            motor_out: vec![MotorOutput::default(); nm],
            supply: vec![None; nm],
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
            ws.motor_out[k] = match (self.ramped, ws.supply[k]) {
                (true, Some(f)) => m.at_supply(f).outputs(on[k], y),
                _ => m.outputs(on[k], y),
            };
        }
    }

    /// Motor state derivatives into `dy` and torques into `ws.torque` (and, with the energy
    /// accumulators, the powers into `ws.power`), each by its kind ([`PreparedMotor::rhs`]).
    #[inline]
    fn motor_torques(&self, on: &[bool], y: &[f64], dy: &mut [f64], ws: &mut Workspace) {
        let energy = self.layout.with_energy;
        if self.ramped {
            return self.motor_torques_ramped(on, y, dy, ws);
        }
        let each = self.motors.iter().zip(on).zip(&mut ws.torque);
        for (((m, &on), torque), power) in each.zip(&mut ws.power) {
            *torque = m.rhs(on, y, dy, energy, power);
        }
    }

    /// [`Dynamics::motor_torques`] with the supplies of `ws.supply` (start ramps).
    #[inline(never)]
    fn motor_torques_ramped(&self, on: &[bool], y: &[f64], dy: &mut [f64], ws: &mut Workspace) {
        let energy = self.layout.with_energy;
        for (k, m) in self.motors.iter().enumerate() {
            let (torque, power) = (&mut ws.torque[k], &mut ws.power[k]);
            *torque = match ws.supply[k] {
                Some(f) => m.at_supply(f).rhs(on[k], y, dy, energy, power),
                None => m.rhs(on[k], y, dy, energy, power),
            };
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
            let b = coupling_full(rc, y[l.phi(i)]).0;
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
        if self.pair && !self.layout.with_energy && !self.ramped && self.motors.len() == 2 {
            // The paper's shape with two motors at their rated supply: the motors' equations
            // with the energy flag known to be off, their torques handed over directly.
            let mut unused = (0.0, 0.0);
            let t0 = self.motors[0].rhs(on[0], y, dy, false, &mut unused);
            let t1 = self.motors[1].rhs(on[1], y, dy, false, &mut unused);
            ws.torque[..2].copy_from_slice(&[t0, t1]);
            self.mechanics_pair::<false>(y, dy, &[t0, t1]);
            return;
        }
        self.motor_torques(on, y, dy, ws);
        // Machines with up to 8 rotors get scratch arrays of a size known at compile time (the
        // loops unroll, no bounds checks); larger ones use the workspace. One body of code.
        let (support_power, shaft_power) = match (self.six, self.layout.nr) {
            _ if self.pair && self.layout.with_energy => {
                self.mechanics_pair::<true>(y, dy, &ws.torque)
            }
            _ if self.pair => self.mechanics_pair::<false>(y, dy, &ws.torque),
            (false, 1..=8) => self.mechanics_n::<4>(y, dy, &ws.torque),
            (true, 1..=8) => self.mechanics_n::<NDOF>(y, dy, &ws.torque),
            (false, _) => self.mechanics::<4>(
                y, dy, &ws.torque, &mut ws.b4, &mut ws.w4, &mut ws.r, &mut ws.s,
            ),
            (true, _) => self.mechanics::<NDOF>(
                y, dy, &ws.torque, &mut ws.b6, &mut ws.w6, &mut ws.r, &mut ws.s,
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

    /// [`Dynamics::minv_times`] where M_b^-1 is in its two blocks (`minv_blocks`): the same
    /// arithmetic without the test.
    #[inline(always)]
    fn minv_blocks_times(&self, v: &[f64; 4]) -> [f64; 4] {
        let m = &self.minv;
        [
            m[0][0] * v[0] + m[0][3] * v[3],
            m[1][1] * v[1] + m[1][2] * v[2],
            m[2][1] * v[1] + m[2][2] * v[2],
            m[3][0] * v[0] + m[3][3] * v[3],
        ]
    }

    /// M_b^-1 v in compact coordinates.
    #[inline(always)]
    fn minv_times<const D: usize>(&self, v: &[f64; D]) -> [f64; D] {
        let m = &self.minv;
        let mut out = [0.0; D];
        if D == 4 && self.minv_blocks {
            out[0] = m[0][0] * v[0] + m[0][3] * v[3];
            out[1] = m[1][1] * v[1] + m[1][2] * v[2];
            out[2] = m[2][1] * v[1] + m[2][2] * v[2];
            out[3] = m[3][0] * v[0] + m[3][3] * v[3];
        } else {
            for (r, o) in out.iter_mut().enumerate() {
                *o = dot(&m[r][..D], v);
            }
        }
        out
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

    /// [`Dynamics::solve_motor_states`] with the supplies of `ws.supply` (start ramps).
    pub fn solve_motor_states_supplied(&self, on: &[bool], a: f64, z: &mut [f64], ws: &Workspace) {
        if !self.ramped {
            return self.solve_motor_states(on, a, z);
        }
        for (k, m) in self.motors.iter().enumerate() {
            match ws.supply[k] {
                Some(f) => m.at_supply(f).solve_implicit(on[k], a, z),
                None => m.solve_implicit(on[k], a, z),
            }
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

    /// [`Dynamics::mechanics_fixed`] for the machine's number of rotors (1 to 8): scratch
    /// arrays of a size known at compile time (the loops unroll, no bounds checks); larger
    /// machines use the workspace. One body of code, in D compact coordinates.
    #[inline(always)]
    fn mechanics_n<const D: usize>(&self, y: &[f64], dy: &mut [f64], t: &[f64]) -> (f64, f64) {
        match self.layout.nr {
            1 => self.mechanics_fixed::<1, D>(y, dy, t),
            2 => self.mechanics_fixed::<2, D>(y, dy, t),
            3 => self.mechanics_fixed::<3, D>(y, dy, t),
            4 => self.mechanics_fixed::<4, D>(y, dy, t),
            5 => self.mechanics_fixed::<5, D>(y, dy, t),
            6 => self.mechanics_fixed::<6, D>(y, dy, t),
            7 => self.mechanics_fixed::<7, D>(y, dy, t),
            _ => self.mechanics_fixed::<8, D>(y, dy, t),
        }
    }

    /// [`Dynamics::mechanics`] for a machine of the paper's shape (the field `pair`): the same
    /// arithmetic in the same order, so the same results bit for bit (tests), with the state
    /// read and written in place, the two rotors unrolled, and none of the branches and index
    /// lookups of the general shape. The support and shaft dissipation powers (returned, for
    /// the energy accumulators) are computed only with `POWERS`; without, (0, 0).
    #[inline(never)]
    fn mechanics_pair<const POWERS: bool>(
        &self,
        y: &[f64],
        dy: &mut [f64],
        torque: &[f64],
    ) -> (f64, f64) {
        // The layout of this shape: q 0..4, qd 4..8, phi 8..10, omega 10..12 (the motors'
        // states after them); one bounds check each for the state, its derivative and the
        // torques.
        let y: &[f64; 12] = y[..12].try_into().expect("the pair's layout");
        let dy: &mut [f64; 12] = (&mut dy[..12]).try_into().expect("the pair's layout");
        let (rc0, rc1) = (&self.rotors[0], &self.rotors[1]);
        let torque = [torque[rc0.motor], torque[rc1.motor]];
        let q: [f64; 4] = [y[0], y[1], y[2], y[3]];
        let qd: [f64; 4] = [y[4], y[5], y[6], y[7]];
        let mut f = [0.0; 4];
        let mut support_power = 0.0;
        for d in 0..4 {
            let (c, k) = (self.damp[d][d], self.stiff[d][d]);
            f[d] = -c * qd[d] - k * q[d];
            if POWERS {
                support_power += c * qd[d] * qd[d];
            }
        }
        let (phis, omegas) = ([y[8], y[9]], [y[10], y[11]]);
        let mut shaft_power = 0.0;
        let mut b = [[0.0; 4]; 2];
        let mut w = [[0.0; 4]; 2];
        let mut r = [0.0; 2];
        for (i, rc) in [rc0, rc1].into_iter().enumerate() {
            let om = omegas[i];
            let (bi, sn, co) = coupling::<4>(rc, phis[i]);
            let fc = centrifugal::<4>(rc, rc.mr * om * om, sn, co);
            for d in 0..4 {
                f[d] += fc[d];
            }
            b[i] = bi;
            w[i] = self.minv_blocks_times(&bi);
            let friction = 0.0;
            r[i] = torque[i] - rc.damping * om - friction - rc.gravity * co;
            if POWERS {
                shaft_power += rc.damping * om * om + friction * om;
            }
        }
        let u = self.minv_blocks_times(&f);
        r[0] -= dot(&b[0], &u);
        let s00 = rc0.j0 - dot(&b[0], &w[0]);
        r[1] -= dot(&b[1], &u);
        let s01 = 0.0 - dot(&b[1], &w[0]);
        let s11 = rc1.j0 - dot(&b[1], &w[1]);
        let inv_det = 1.0 / (s00 * s11 - s01 * s01);
        let (r0, r1) = (r[0], r[1]);
        let x0 = (s11 * r0 - s01 * r1) * inv_det;
        let x1 = (s00 * r1 - s01 * r0) * inv_det;
        let mut qdd = u;
        for (a, wv) in qdd.iter_mut().zip(&w[0]) {
            *a -= wv * x0;
        }
        for (a, wv) in qdd.iter_mut().zip(&w[1]) {
            *a -= wv * x1;
        }
        dy[..4].copy_from_slice(&qd);
        dy[4..8].copy_from_slice(&qdd);
        dy[8..10].copy_from_slice(&omegas);
        dy[10] = x0;
        dy[11] = x1;
        (support_power, shaft_power)
    }

    /// [`Dynamics::mechanics`] with stack scratch of compile-time size N.
    #[inline(never)]
    fn mechanics_fixed<const N: usize, const D: usize>(
        &self,
        y: &[f64],
        dy: &mut [f64],
        torque: &[f64],
    ) -> (f64, f64) {
        let mut b = [[0.0; D]; N];
        let mut w = [[0.0; D]; N];
        let mut r = [0.0; N];
        let mut s = [[0.0; N]; N];
        self.mechanics::<D>(y, dy, torque, &mut b, &mut w, &mut r, s.as_flattened_mut())
    }

    /// Body and rotor accelerations into `dy` from the motor torques; returns the support and
    /// shaft dissipation powers. `b`, `w`, `r`, `s` are scratch of N, N, N and N x N entries;
    /// D = 4 or 6 compact coordinates.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn mechanics<const D: usize>(
        &self,
        y: &[f64],
        dy: &mut [f64],
        torque: &[f64],
        b: &mut [[f64; D]],
        w: &mut [[f64; D]],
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
        // Body coordinates and velocities in compact coordinates (zero when inactive).
        let mut q = [0.0; D];
        let mut qd = [0.0; D];
        for d in 0..D {
            let o = self.dof_slot[d];
            if o != usize::MAX {
                q[d] = y[o];
                qd[d] = y[o + l.nb];
            }
        }
        // Generalized forces (support, centrifugal) and rotor right-hand sides.
        let mut f = [0.0; D];
        let mut support_power = 0.0;
        if self.support_diagonal {
            for d in 0..D {
                let (c, k) = (self.damp[d][d], self.stiff[d][d]);
                f[d] = -c * qd[d] - k * q[d];
                support_power += c * qd[d] * qd[d];
            }
        } else {
            for d in 0..D {
                let cq = dot(&self.damp[d][..D], &qd);
                f[d] = -cq - dot(&self.stiff[d][..D], &q);
                support_power += cq * qd[d];
            }
        }
        let (phis, omegas) = (&y[l.phi(0)..l.phi(0) + nr], &y[l.omega(0)..l.omega(0) + nr]);
        let mut shaft_power = 0.0;
        for i in 0..nr {
            let rc = &rotors[i];
            let om = omegas[i];
            let (bi, sn, co) = coupling::<D>(rc, phis[i]);
            let fc = centrifugal::<D>(rc, rc.mr * om * om, sn, co);
            for d in 0..D {
                f[d] += fc[d];
            }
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
            r[i] -= dot(&b[i], &u);
            for k in 0..=i {
                let diag = if i == k { rotors[i].j0 } else { 0.0 };
                let v = diag - dot(&b[i], &w[k]);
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
        for d in 0..D {
            let o = self.dof_slot[d];
            if o != usize::MAX {
                dy[o] = qd[d];
                dy[o + l.nb] = qdd[d];
            }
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
        for (i, rc) in self.rotors.iter().enumerate() {
            let w = y[l.omega(i)];
            let bfull = coupling_full(rc, y[l.phi(i)]).0;
            t += 0.5 * rc.j0 * w * w;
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
        let k = self.model.machine().body().stiffness_matrix();
        for (r, &dr) in l.dof_index.iter().enumerate() {
            for (c, &dc) in l.dof_index.iter().enumerate() {
                v += 0.5 * y[l.q(r)] * k[dr][dc] * y[l.q(c)];
            }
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

    /// The body block `block` (0: coordinates, 1: velocities) of a state vector, or of its
    /// derivative (1: accelerations), in full coordinates (inactive DOFs are zero).
    pub fn body_rates(&self, y: &[f64], block: usize) -> [f64; NDOF] {
        let mut q = [0.0; NDOF];
        for (j, &d) in self.layout.dof_index.iter().enumerate() {
            q[d] = y[block * self.layout.nb + j];
        }
        q
    }

    /// Full body coordinates (x, y, z, psi, theta, rz) from the state (inactive DOFs are zero).
    pub fn body_coordinates(&self, y: &[f64]) -> [f64; NDOF] {
        let mut q = [0.0; NDOF];
        for (j, &d) in self.layout.dof_index.iter().enumerate() {
            q[d] = y[self.layout.q(j)];
        }
        q
    }
}

/// b_i in full coordinates (x, y, z, psi, theta, rz) and (sin beta_i, cos beta_i) at rotor
/// angle `phi` (module docs).
#[inline(always)]
fn coupling_full(rc: &RotorConst, phi: f64) -> ([f64; NDOF], f64, f64) {
    let (s, co) = crate::fastmath::sin_cos(rc.dir * phi);
    let smr = rc.smr;
    (
        [
            -smr * s,
            smr * co,
            0.0,
            -smr * rc.cz * co,
            -smr * rc.cz * s,
            smr * (rc.ax * co + rc.by * s) + rc.sj0,
        ],
        s,
        co,
    )
}

/// Index of full coordinate `full` (x, y, z, psi, theta, rz) among the compact coordinates:
/// itself with all six, else its place in (x, y, psi, theta) (`None` for z and rz).
fn compact_index(six: bool, full: usize) -> Option<usize> {
    if six {
        Some(full)
    } else {
        [Some(0), Some(1), None, Some(2), Some(3), None][full]
    }
}

/// The full coordinates kept in D compact ones.
#[inline(always)]
fn compact<const D: usize>(full: &[f64; NDOF]) -> [f64; D] {
    let mut out = [0.0; D];
    if D == 4 {
        out[0] = full[0];
        out[1] = full[1];
        out[2] = full[3];
        out[3] = full[4];
    } else {
        out.copy_from_slice(&full[..D]);
    }
    out
}

/// b_i in D compact coordinates and (sin beta_i, cos beta_i).
#[inline(always)]
fn coupling<const D: usize>(rc: &RotorConst, phi: f64) -> ([f64; D], f64, f64) {
    let (b, s, co) = coupling_full(rc, phi);
    (compact::<D>(&b), s, co)
}

/// The generalized force of rotor i's centrifugal force, m_i r_i phid_i^2 T_i^T (cos b,
/// sin b, 0) with `mw2` = m_i r_i phid_i^2, in D compact coordinates.
#[inline(always)]
fn centrifugal<const D: usize>(rc: &RotorConst, mw2: f64, s: f64, co: f64) -> [f64; D] {
    let mwc = mw2 * rc.cz;
    compact::<D>(&[
        mw2 * co,
        mw2 * s,
        0.0,
        -(mwc * s),
        mwc * co,
        mw2 * (rc.ax * s - rc.by * co),
    ])
}

/// Whether a full-coordinate matrix has zeros outside the (x, theta) and (y, psi) blocks (of
/// the four compact coordinates x, y, psi, theta).
fn is_two_block(m: &Mat6) -> bool {
    let outside = [(0, 1), (0, 2), (1, 3), (2, 3)];
    outside
        .iter()
        .all(|&(r, c)| m[r][c] == 0.0 && m[c][r] == 0.0)
}

/// Whether a matrix is diagonal.
fn is_diagonal(m: &Mat6) -> bool {
    (0..NDOF).all(|r| (0..NDOF).all(|c| r == c || m[r][c] == 0.0))
}

#[inline(always)]
fn dot<const D: usize>(a: &[f64], b: &[f64; D]) -> f64 {
    let mut s = 0.0;
    for k in 0..D {
        s += a[k] * b[k];
    }
    s
}

/// Displacement (x_p, y_p, z_p) of a body point at body coordinates `q` (x, y, z, psi,
/// theta, rz): (x, y, z) + (psi, theta, rz) x p (model-notes §5).
pub fn point_displacement(q: &[f64; NDOF], p: &[f64; 3]) -> [f64; 3] {
    [
        q[0] + q[4] * p[2] - q[5] * p[1],
        q[1] - q[3] * p[2] + q[5] * p[0],
        q[2] + q[3] * p[1] - q[4] * p[0],
    ]
}

/// The constant 6 x 6 body mass matrix in full coordinates (x, y, z, psi, theta, rz)
/// ([`crate::model::Machine::body_mass_matrix`]).
pub fn full_body_mass(model: &Model) -> Mat6 {
    model.machine().body_mass_matrix()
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

/// Inverse of the active-DOF body mass matrix, embedded in compact coordinates (all six, or
/// x, y, psi, theta when `six` is false).
fn embedded_inverse(layout: &Layout, body_mass: &[f64], six: bool) -> Mat6 {
    let nb = layout.nb;
    let inv = spd_inverse(body_mass, nb);
    let compact = |full: usize| compact_index(six, full).unwrap_or(usize::MAX);
    let mut minv = [[0.0; NDOF]; NDOF];
    for (r, &ir) in layout.dof_index.iter().enumerate() {
        for (c, &ic) in layout.dof_index.iter().enumerate() {
            minv[compact(ir)][compact(ic)] = inv[r * nb + c];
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
