//! Time-domain simulation: integrates the model interval by interval between switching
//! events, samples the dense output on a uniform grid, and books the energy.

use crate::dynamics::{acc, Dynamics, Workspace};
use crate::error::Result;
use crate::integrator::{
    Ark436, DenseStep, Dop853, Dp54, Integrator, OdeSystem, Rk4, SplitSystem, Stats,
};
use crate::model::{Method, Model, SolverOptions};

/// Sampled time response of a run.
#[derive(Debug, Clone, Default)]
pub struct Trajectory {
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Body coordinates (x, y, z, psi, theta, rz) per sample; inactive DOFs are zero.
    pub q: Vec<[f64; crate::model::NDOF]>,
    /// Rotor angles phi_i per sample (row-major: sample * nr + i), rad.
    pub phi: Vec<f64>,
    /// Rotor speeds per sample (sample * nr + i), rad/s.
    pub omega: Vec<f64>,
    /// Motor torques per sample (sample * nm + k), N m.
    pub torque: Vec<f64>,
    /// Motor currents per sample (sample * nm + k): stator RMS current of an induction motor,
    /// |armature current| of a DC motor, A.
    pub current: Vec<f64>,
    /// Body velocities d/dt (x, y, z, psi, theta, rz) per sample (inactive DOFs zero); empty
    /// where the recorder did not keep them (e.g. [`crate::bench`]).
    pub qd: Vec<[f64; crate::model::NDOF]>,
    /// Body accelerations d^2/dt^2 (x, ..., rz) per sample, from the right-hand side at the
    /// sample (inactive DOFs zero); empty where not kept.
    pub qdd: Vec<[f64; crate::model::NDOF]>,
    /// Electrical input power per sample and motor (sample * nm + k), W; empty where not kept.
    pub power_in: Vec<f64>,
    /// Copper losses per sample and motor (sample * nm + k), W; empty where not kept.
    pub copper_loss: Vec<f64>,
    /// Number of rotors.
    pub nr: usize,
    /// Number of motors.
    pub nm: usize,
}

impl Trajectory {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }
    /// Whether there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
    /// Angle of rotor `i` at sample `s`.
    pub fn phi(&self, s: usize, i: usize) -> f64 {
        self.phi[s * self.nr + i]
    }
    /// Speed of rotor `i` at sample `s`.
    pub fn omega(&self, s: usize, i: usize) -> f64 {
        self.omega[s * self.nr + i]
    }
    /// Torque of motor `k` at sample `s`.
    pub fn torque(&self, s: usize, k: usize) -> f64 {
        self.torque[s * self.nm + k]
    }
    /// Current of motor `k` at sample `s`.
    pub fn current(&self, s: usize, k: usize) -> f64 {
        self.current[s * self.nm + k]
    }
    /// Whether the velocities, accelerations and powers were kept for every sample (the input
    /// of [`crate::measure`]).
    pub fn has_rates(&self) -> bool {
        let n = self.len();
        self.qd.len() == n
            && self.qdd.len() == n
            && self.power_in.len() == n * self.nm
            && self.copper_loss.len() == n * self.nm
    }
}

/// Energy bookkeeping of a whole run, J.
#[derive(Debug, Clone, Copy, Default, serde::Serialize)]
pub struct EnergyBalance {
    /// Electrical input of all motors (quasi-static motors: steady-state input power).
    pub electrical_input_j: f64,
    /// Copper losses (stator and rotor windings, armatures).
    pub copper_loss_j: f64,
    /// Mechanical work of the motor torques on the shafts.
    pub motor_shaft_work_j: f64,
    /// Dissipation in the shaft (bearing) damping and friction.
    pub shaft_damping_j: f64,
    /// Dissipation in the support damping.
    pub support_damping_j: f64,
    /// Magnetic energy released at switch-off (stators or armature circuits opened).
    pub switching_loss_j: f64,
    /// Change of kinetic energy (body and rotors).
    pub delta_kinetic_j: f64,
    /// Change of potential energy (springs, and gravity when on).
    pub delta_potential_j: f64,
    /// Change of magnetic energy of the motors.
    pub delta_magnetic_j: f64,
    /// input - (all losses + all changes of stored energy).
    pub closure_error_j: f64,
    /// |closure error| / electrical input.
    pub relative_closure_error: f64,
    /// Mechanical balance: shaft work - (dampings + changes of kinetic and potential energy).
    pub mechanical_closure_error_j: f64,
}

/// Everything a run produces.
#[derive(Debug, Clone)]
pub struct SimulationResult {
    /// Sampled response.
    pub trajectory: Trajectory,
    /// Energy balance.
    pub energy: EnergyBalance,
    /// Integrator counters.
    pub stats: Stats,
    /// Integrator name.
    pub method: &'static str,
    /// Final state vector.
    pub final_state: Vec<f64>,
}

/// The model as an [`OdeSystem`] with a fixed set of supply switches (also the period map of
/// [`crate::stability`]).
pub(crate) struct System<'a, 'm> {
    dynamics: &'a Dynamics<'m>,
    pub(crate) on: Vec<bool>,
    ws: Workspace,
    scales: Vec<f64>,
    /// When each motor was last switched on (the start of its supply ramp; -infinity: the
    /// ramps are over, the rated supply).
    since: Vec<f64>,
}

impl<'a, 'm> System<'a, 'm> {
    /// The equations `dynamics` with the switches `on`, the error scales its nominal ones.
    pub(crate) fn new(dynamics: &'a Dynamics<'m>, on: Vec<bool>) -> Self {
        let since = vec![f64::NEG_INFINITY; on.len()];
        System {
            dynamics,
            on,
            ws: dynamics.workspace(),
            scales: dynamics.nominal_scales(),
            since,
        }
    }
}

impl OdeSystem for System<'_, '_> {
    fn dim(&self) -> usize {
        self.dynamics.layout.len
    }
    fn rhs(&mut self, t: f64, y: &[f64], dy: &mut [f64]) {
        if self.dynamics.ramped() {
            self.dynamics.set_supply(t, &self.since, &mut self.ws);
        }
        self.dynamics.rhs(&self.on, y, dy, &mut self.ws);
    }
    fn scale(&self, i: usize) -> f64 {
        self.scales[i]
    }
    fn after_step(&mut self, _t: f64, y: &mut [f64]) -> bool {
        // E.g. the flux floor of a switched-off induction motor (its rotor flux would decay
        // into subnormal numbers that make every evaluation ~3x slower): the motor kinds decide.
        self.dynamics.after_step(&self.on, y)
    }
    fn relative(&self, i: usize) -> bool {
        // Rotor angles: absolute accuracy (the phase must not loosen as phi grows).
        let l = &self.dynamics.layout;
        !(l.phi(0)..l.phi(0) + l.nr).contains(&i)
    }
    fn as_split(&mut self) -> Option<&mut dyn SplitSystem> {
        Some(self)
    }
}

/// The equations of the motors' electrical states are the implicit part (affine in those
/// states for a given rotor speed, e.g. the flux equations of an induction motor), everything
/// else is explicit.
impl SplitSystem for System<'_, '_> {
    fn rhs_split(&mut self, t: f64, y: &[f64], fe: &mut [f64], fi: &mut [f64]) {
        if self.dynamics.ramped() {
            self.dynamics.set_supply(t, &self.since, &mut self.ws);
        }
        self.dynamics.rhs_split(&self.on, y, fe, fi, &mut self.ws);
    }
    fn solve_implicit(&mut self, t: f64, a: f64, z: &mut [f64]) {
        if self.dynamics.ramped() {
            self.dynamics.set_supply(t, &self.since, &mut self.ws);
        }
        self.dynamics
            .solve_motor_states_supplied(&self.on, a, z, &self.ws);
    }
}

/// Runs the model with its schedule from t = 0 to its duration, with the run's solver
/// settings (another tolerance is another model: [`Model::with_rtol`]).
///
/// ```
/// let model = vibrosync::scenarios::builtin("paper-fig9")?
///     .validate()?
///     .variant("the first 5 s", |s| {
///         s.duration = 5.0;
///         s.schedule.retain(|e| e.t <= 5.0);
///     })?;
/// let r = vibrosync::simulate::simulate(&model)?;
/// assert_eq!(r.trajectory.len(), 5001); // 1 kHz, both ends
/// // Motor 1 alone runs its rotor up to just below the synchronous speed, 900 r/min.
/// let last = vibrosync::units::rpm(r.trajectory.omega(5000, 0));
/// assert!(last > 880.0 && last < 900.0, "{last}");
/// assert!(r.energy.relative_closure_error < 1e-8);
/// # Ok::<(), vibrosync::Error>(())
/// ```
pub fn simulate(model: &Model) -> Result<SimulationResult> {
    simulate_dynamics(&Dynamics::new(model))
}

/// Receives every sample of [`run_schedule`]: time, state, supply switches.
pub type Sampler<'a> = dyn FnMut(f64, &[f64], &[bool]) + 'a;

/// The integrator of a solver setting.
pub fn integrator_for(solver: &SolverOptions) -> Box<dyn Integrator> {
    let rtol = solver.rtol;
    match solver.method {
        Method::Dp54 => Box::new(Dp54::new(rtol, solver.max_step, solver.max_steps)),
        Method::Dop853 => Box::new(Dop853::new(rtol, solver.max_step, solver.max_steps)),
        Method::Rk4 => Box::new(Rk4::new(solver.step, solver.max_steps)),
        Method::Ark436 => Box::new(Ark436::new(rtol, solver.max_step, solver.max_steps)),
    }
}

/// Integrates prepared equations over the model's schedule, interval by interval, applying the
/// switching events, and calls `sample(t, y, on)` at every sample time (uniform grid of the
/// model's sample interval; a sample at a switching time belongs to the interval after it).
/// Returns the final state and the magnetic energy released by switch-offs, J.
pub fn run_schedule(
    dynamics: &Dynamics<'_>,
    integrator: &mut dyn Integrator,
    sample: &mut Sampler<'_>,
) -> Result<(Vec<f64>, f64)> {
    let model = dynamics.model;
    let mut y = dynamics.initial_state();
    let mut sys = System::new(dynamics, vec![false; model.machine().motors().len()]);
    let n_samples =
        (model.run().duration() / model.run().sample_interval() + 1e-9).floor() as usize + 1;
    let dt = model.run().sample_interval();
    let mut next_sample = 0usize;
    let mut switching_loss = 0.0;
    let mut boundaries = vec![0.0];
    boundaries.extend(model.run().event_times());
    if dynamics.ramped() {
        // The ends of the start ramps, where the supply's slope jumps: stepped to exactly.
        boundaries.extend(dynamics.ramp_ends());
        boundaries.sort_by(f64::total_cmp);
        boundaries.dedup();
    }
    boundaries.push(model.run().duration());
    let mut ybuf = vec![0.0; y.len()];

    for w in boundaries.windows(2) {
        let (ta, tb) = (w[0], w[1]);
        // Apply the events at ta.
        for e in model.run().schedule().iter().filter(|e| e.t == ta) {
            switching_loss += dynamics.apply_switch(e.motor, e.on, &mut y);
            sys.on[e.motor] = e.on;
        }
        let on_now = sys.on.clone();
        if dynamics.ramped() {
            sys.since = dynamics.switched_on_since(ta);
        }
        // A sample exactly at ta belongs to this interval (after the events).
        while next_sample < n_samples && (next_sample as f64) * dt <= ta + 1e-12 {
            let ts = next_sample as f64 * dt;
            if (ts - ta).abs() <= 1e-12 {
                sample(ta, &y, &on_now);
            }
            next_sample += 1;
        }
        integrator.integrate(&mut sys, ta, tb, &mut y, &mut |d: &dyn DenseStep| {
            while next_sample < n_samples {
                let ts = next_sample as f64 * dt;
                if ts > d.t_end() + 1e-9 * dt || (ts >= tb - 1e-12 && tb < model.run().duration()) {
                    break;
                }
                d.eval(ts.clamp(d.t_start(), d.t_end()), &mut ybuf);
                sample(ts, &ybuf, &on_now);
                next_sample += 1;
            }
        })?;
    }
    Ok((y, switching_loss))
}

/// All states sampled on the model's output grid (the benchmark's output: no derived
/// quantities, no files).
#[derive(Debug, Clone, Default)]
pub struct StateRecord {
    /// Number of states per sample.
    pub dim: usize,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// States, row-major (sample * dim + state).
    pub y: Vec<f64>,
}

impl StateRecord {
    /// State `i` at sample `s`.
    pub fn get(&self, s: usize, i: usize) -> f64 {
        self.y[s * self.dim + i]
    }
}

/// Runs prepared equations with a given integrator and records every state at every sample
/// time into `record` (cleared first; its buffers are reused). Returns the final state.
pub fn simulate_states(
    dynamics: &Dynamics<'_>,
    integrator: &mut dyn Integrator,
    record: &mut StateRecord,
) -> Result<Vec<f64>> {
    let dim = dynamics.layout.len;
    record.dim = dim;
    record.t.clear();
    record.y.clear();
    let n = (dynamics.model.run().duration() / dynamics.model.run().sample_interval() + 1e-9)
        .floor() as usize
        + 1;
    record.t.reserve(n);
    record.y.reserve(n * dim);
    let (y, _) = run_schedule(dynamics, integrator, &mut |t, y, _| {
        record.t.push(t);
        record.y.extend_from_slice(y);
    })?;
    Ok(y)
}

/// Runs prepared equations of motion: for studies that change a term of the assembled
/// equations (e.g. switch off the inertial couplings to measure their effect), otherwise use
/// [`simulate`].
pub fn simulate_dynamics(dynamics: &Dynamics<'_>) -> Result<SimulationResult> {
    simulate_dynamics_observed(dynamics, &mut |_| {})
}

/// [`simulate`] with `observe(t)` called after every sample, in time order: progress for a
/// front end, which may also stop a run by unwinding out of `observe` (the Python binding
/// does so on Ctrl-C). The observer sees nothing of the state, so the results are those of
/// [`simulate`], bit for bit.
pub fn simulate_observed(model: &Model, observe: &mut dyn FnMut(f64)) -> Result<SimulationResult> {
    simulate_dynamics_observed(&Dynamics::new(model), observe)
}

/// [`simulate_dynamics`] with `observe(t)` called after every sample ([`simulate_observed`]).
pub fn simulate_dynamics_observed(
    dynamics: &Dynamics<'_>,
    observe: &mut dyn FnMut(f64),
) -> Result<SimulationResult> {
    let model = dynamics.model;
    let mut integrator = integrator_for(model.run().solver());
    let y_start = dynamics.initial_state();
    let nr = model.machine().rotors().len();
    let nm = model.machine().motors().len();
    let n_samples =
        (model.run().duration() / model.run().sample_interval() + 1e-9).floor() as usize + 1;
    let mut traj = Trajectory {
        nr,
        nm,
        ..Default::default()
    };
    traj.t.reserve(n_samples);
    traj.q.reserve(n_samples);
    let mut ws2 = dynamics.workspace();
    let mut ws3 = dynamics.workspace();
    let mut dy = vec![0.0; dynamics.layout.len];
    let (y, switching_loss) = run_schedule(dynamics, integrator.as_mut(), &mut |t, state, on| {
        if dynamics.ramped() {
            dynamics.set_supply(t, &dynamics.switched_on_since(t), &mut ws2);
        }
        dynamics.motor_outputs(on, state, &mut ws2);
        // The accelerations: one more evaluation of the right-hand side at the sample, in its
        // own workspace (the integration never sees it).
        dynamics.rhs(on, state, &mut dy, &mut ws3);
        traj.t.push(t);
        traj.q.push(dynamics.body_coordinates(state));
        traj.qd.push(dynamics.body_rates(state, 1));
        traj.qdd.push(dynamics.body_rates(&dy, 1));
        for i in 0..nr {
            traj.phi.push(state[dynamics.layout.phi(i)]);
            traj.omega.push(state[dynamics.layout.omega(i)]);
        }
        for k in 0..nm {
            traj.torque.push(ws2.motor_out[k].torque);
            traj.current.push(ws2.motor_out[k].current_rms);
            traj.power_in.push(ws2.motor_out[k].power_in);
            traj.copper_loss.push(ws2.motor_out[k].copper_loss);
        }
        observe(t);
    })?;
    // Without the accumulators in the state (Dynamics::with_energy(_, false)) the integrated
    // terms are not known: NaN, never a silent zero.
    let e = dynamics.layout.energy;
    let accumulated = |i: usize| {
        if dynamics.layout.with_energy {
            y[e + i]
        } else {
            f64::NAN
        }
    };
    let mut energy = EnergyBalance {
        support_damping_j: accumulated(acc::SUPPORT),
        shaft_damping_j: accumulated(acc::SHAFT),
        switching_loss_j: switching_loss,
        delta_kinetic_j: dynamics.kinetic_energy(&y) - dynamics.kinetic_energy(&y_start),
        delta_potential_j: dynamics.potential_energy(&y) - dynamics.potential_energy(&y_start),
        delta_magnetic_j: dynamics.magnetic_energy(&y) - dynamics.magnetic_energy(&y_start),
        ..Default::default()
    };
    for k in 0..nm {
        energy.electrical_input_j += accumulated(acc::PER_MOTOR + 3 * k);
        energy.copper_loss_j += accumulated(acc::PER_MOTOR + 3 * k + 1);
        energy.motor_shaft_work_j += accumulated(acc::PER_MOTOR + 3 * k + 2);
    }
    let stored = energy.delta_kinetic_j + energy.delta_potential_j;
    let dissipated = energy.shaft_damping_j + energy.support_damping_j;
    energy.closure_error_j = energy.electrical_input_j
        - (energy.copper_loss_j
            + dissipated
            + energy.switching_loss_j
            + stored
            + energy.delta_magnetic_j);
    energy.relative_closure_error =
        energy.closure_error_j.abs() / energy.electrical_input_j.abs().max(1e-300);
    energy.mechanical_closure_error_j = energy.motor_shaft_work_j - dissipated - stored;
    Ok(SimulationResult {
        trajectory: traj,
        energy,
        stats: integrator.stats(),
        method: integrator.name(),
        final_state: y,
    })
}
