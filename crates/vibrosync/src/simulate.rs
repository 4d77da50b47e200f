//! Time-domain simulation: integrates the model interval by interval between switching
//! events, samples the dense output on a uniform grid, and books the energy.

use crate::dynamics::{acc, Dynamics, Workspace};
use crate::error::Result;
use crate::integrator::{
    Ark436, DenseStep, Dop853, Dp54, Integrator, OdeSystem, Rk4, SplitSystem, Stats,
};
use crate::model::{Method, Model, SolverOptions, TimeScale};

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
    run_schedule_held(dynamics, integrator, None, &[], sample)
}

/// [`run_schedule`] with the memory budget checked against `held` samples kept by the caller
/// (`None`: every sample of the run).
/// `only`: the time spans whose samples are wanted (empty: every sample); the others are
/// neither interpolated nor handed to `sample`.
fn run_schedule_held(
    dynamics: &Dynamics<'_>,
    integrator: &mut dyn Integrator,
    held: Option<usize>,
    only: &[[f64; 2]],
    sample: &mut Sampler<'_>,
) -> Result<(Vec<f64>, f64)> {
    let model = dynamics.model;
    check_budget_held(dynamics, held)?;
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
    // Whether sample time `ts` is wanted; the spans come in time order, as the samples do.
    let mut span = 0usize;
    let mut wanted = |ts: f64| {
        if only.is_empty() {
            return true;
        }
        while only.get(span).is_some_and(|w| ts > w[1] + SPAN_SLACK) {
            span += 1;
        }
        only.get(span).is_some_and(|w| ts >= w[0] - SPAN_SLACK)
    };

    // The schedule is sorted by time: one pass over it for the whole run (no search per
    // interval, which would cost events x intervals).
    let schedule = model.run().schedule();
    let mut next_event = 0usize;
    let mut since = dynamics.since_tracker();
    for w in boundaries.windows(2) {
        let (ta, tb) = (w[0], w[1]);
        // Apply the events at ta.
        while next_event < schedule.len() && schedule[next_event].t < ta {
            next_event += 1;
        }
        while next_event < schedule.len() && schedule[next_event].t == ta {
            let e = &schedule[next_event];
            switching_loss += dynamics.apply_switch(e.motor, e.on, &mut y);
            sys.on[e.motor] = e.on;
            next_event += 1;
        }
        let on_now = sys.on.clone();
        if dynamics.ramped() {
            sys.since.clear();
            sys.since.extend_from_slice(since.at(dynamics, ta));
        }
        // A sample exactly at ta belongs to this interval (after the events).
        while next_sample < n_samples && (next_sample as f64) * dt <= ta + 1e-12 {
            let ts = next_sample as f64 * dt;
            if (ts - ta).abs() <= 1e-12 && wanted(ta) {
                sample(ta, &y, &on_now);
            }
            next_sample += 1;
        }
        let done = integrator.integrate(&mut sys, ta, tb, &mut y, &mut |d: &dyn DenseStep| {
            while next_sample < n_samples {
                let ts = next_sample as f64 * dt;
                if ts > d.t_end() + 1e-9 * dt || (ts >= tb - 1e-12 && tb < model.run().duration()) {
                    break;
                }
                if wanted(ts) {
                    d.eval(ts.clamp(d.t_start(), d.t_end()), &mut ybuf);
                    sample(ts, &ybuf, &on_now);
                }
                next_sample += 1;
            }
        });
        match done {
            Err(crate::Error::Integration { t, reason }) if reason.starts_with("non-finite") => {
                let why = explain_non_finite(dynamics, &mut sys, &y, t);
                return Err(crate::Error::Integration {
                    t,
                    reason: format!("{reason}: {why}"),
                });
            }
            other => other?,
        }
    }
    Ok((y, switching_loss))
}

/// Slack of the ends of the spans of [`run_schedule_held`]'s `only`, s (that of the steady
/// windows, [`crate::analysis::analyze_window`]).
const SPAN_SLACK: f64 = 1e-9;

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
    check_in_memory(dynamics.model)?;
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
    record_run(dynamics, true, observe)
}

/// [`simulate_dynamics`] without the body's accelerations in the trajectory: it saves the
/// evaluation of the right-hand side at every sample that they cost (about one per sample
/// beside the integration's), for callers that do not need the measured vibration
/// ([`crate::measure`]: the windows' `measured` is then `None`). Everything else is the same,
/// bit for bit.
pub fn simulate_dynamics_without_accelerations(
    dynamics: &Dynamics<'_>,
) -> Result<SimulationResult> {
    record_run(dynamics, false, &mut |_| {})
}

/// The samples within `spans` only (time intervals in time order, ends included to 1e-9 s):
/// for callers that need only part of a run, e.g. the steady windows of
/// [`crate::analysis::steady_windows`], whose analysis ([`crate::analysis::analyze_windows`])
/// gives on them what it gives on the whole trajectory, bit for bit (the sweeps). The other
/// samples are neither interpolated nor kept, and the memory budget is checked against the
/// spans' samples. `accelerations` as in [`simulate_dynamics_without_accelerations`] (false:
/// none).
pub fn simulate_spans(
    dynamics: &Dynamics<'_>,
    accelerations: bool,
    spans: &[[f64; 2]],
) -> Result<SimulationResult> {
    let model = dynamics.model;
    let nr = model.machine().rotors().len();
    let nm = model.machine().motors().len();
    let dt = model.run().sample_interval();
    let held: usize = spans
        .iter()
        .map(|w| ((w[1] - w[0]).max(0.0) / dt).ceil() as usize + 2)
        .sum();
    let mut traj = Trajectory::empty(nr, nm);
    traj.t.reserve(held);
    traj.q.reserve(held);
    // No span, no sample: an empty list would mean every sample to `run_schedule_held`.
    let none = [[f64::NEG_INFINITY, f64::NEG_INFINITY]];
    let spans = if spans.is_empty() { &none[..] } else { spans };
    let (y, energy, stats, method) =
        record_samples(dynamics, accelerations, Some(held), spans, &mut |s| {
            traj.push(s)
        })?;
    Ok(SimulationResult {
        trajectory: traj,
        energy,
        stats,
        method,
        final_state: y,
    })
}

/// The largest number of samples a run keeps in memory ([`simulate`] and the other functions
/// that return a whole [`Trajectory`]): 2e7, about 5 GB for two rotors. A run streamed sample by
/// sample ([`simulate_streamed`], `vibrosync simulate`) has no such limit.
pub const MAX_IN_MEMORY_SAMPLES: usize = 20_000_000;

/// Refuses a run whose whole trajectory would exceed [`MAX_IN_MEMORY_SAMPLES`], naming the
/// product `duration * sample_rate` and the way out (streaming).
fn check_in_memory(model: &Model) -> Result<()> {
    let run = model.run();
    let n = run.duration() / run.sample_interval();
    if n > MAX_IN_MEMORY_SAMPLES as f64 {
        return Err(crate::Error::Budget(format!(
            "duration * sample_rate = {} s * {} Hz = {n:.4e} samples: more than the {:.0e} \
             samples a run keeps in memory; lower sample_rate or duration, or stream the run \
             (`vibrosync simulate`, or the library's stream::run_streamed, writes the \
             trajectory to disk as it goes, without this limit)",
            run.duration(),
            1.0 / run.sample_interval(),
            MAX_IN_MEMORY_SAMPLES as f64
        )));
    }
    Ok(())
}

/// One sample of a run as the recorder produces it ([`simulate_streamed`]): the row of a
/// [`Trajectory`] ([`Trajectory::push`] appends it, [`Trajectory::sample`] reads one back).
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a> {
    /// Time, s.
    pub t: f64,
    /// Body coordinates (x, y, z, psi, theta, rz); inactive DOFs zero.
    pub q: [f64; crate::model::NDOF],
    /// Body velocities; inactive DOFs zero.
    pub qd: [f64; crate::model::NDOF],
    /// Body accelerations, where the run records them.
    pub qdd: Option<[f64; crate::model::NDOF]>,
    /// Rotor angles, rad.
    pub phi: &'a [f64],
    /// Rotor speeds, rad/s.
    pub omega: &'a [f64],
    /// Motor torques, N m.
    pub torque: &'a [f64],
    /// Motor currents, A ([`Trajectory::current`]).
    pub current: &'a [f64],
    /// Electrical input power per motor, W.
    pub power_in: &'a [f64],
    /// Copper losses per motor, W.
    pub copper_loss: &'a [f64],
}

impl Trajectory {
    /// An empty trajectory of `nr` rotors and `nm` motors.
    pub fn empty(nr: usize, nm: usize) -> Trajectory {
        Trajectory {
            nr,
            nm,
            ..Default::default()
        }
    }

    /// Appends one sample (its accelerations only where it has them).
    pub fn push(&mut self, s: &Sample<'_>) {
        self.t.push(s.t);
        self.q.push(s.q);
        self.qd.push(s.qd);
        if let Some(a) = s.qdd {
            self.qdd.push(a);
        }
        self.phi.extend_from_slice(s.phi);
        self.omega.extend_from_slice(s.omega);
        self.torque.extend_from_slice(s.torque);
        self.current.extend_from_slice(s.current);
        self.power_in.extend_from_slice(s.power_in);
        self.copper_loss.extend_from_slice(s.copper_loss);
    }

    /// Removes every sample (the buffers are kept for reuse).
    pub fn clear(&mut self) {
        self.t.clear();
        self.q.clear();
        self.qd.clear();
        self.qdd.clear();
        self.phi.clear();
        self.omega.clear();
        self.torque.clear();
        self.current.clear();
        self.power_in.clear();
        self.copper_loss.clear();
    }

    /// Sample `s` as a [`Sample`]; the rates (velocities, accelerations, powers) are zero or
    /// empty where the trajectory did not keep them ([`Self::has_rates`]).
    pub fn sample(&self, s: usize) -> Sample<'_> {
        let (nr, nm) = (self.nr, self.nm);
        let per_motor = |v: &'_ [f64]| -> std::ops::Range<usize> {
            if v.len() >= (s + 1) * nm {
                s * nm..(s + 1) * nm
            } else {
                0..0
            }
        };
        Sample {
            t: self.t[s],
            q: self.q[s],
            qd: self.qd.get(s).copied().unwrap_or_default(),
            qdd: self.qdd.get(s).copied(),
            phi: &self.phi[s * nr..(s + 1) * nr],
            omega: &self.omega[s * nr..(s + 1) * nr],
            torque: &self.torque[s * nm..(s + 1) * nm],
            current: &self.current[s * nm..(s + 1) * nm],
            power_in: &self.power_in[per_motor(&self.power_in)],
            copper_loss: &self.copper_loss[per_motor(&self.copper_loss)],
        }
    }
}

/// What a streamed run ([`simulate_streamed`]) returns: everything of a [`SimulationResult`]
/// but the samples, which went to the sink.
#[derive(Debug, Clone)]
pub struct StreamedRun {
    /// Number of samples given to the sink.
    pub samples: usize,
    /// Energy balance.
    pub energy: EnergyBalance,
    /// Integrator counters.
    pub stats: Stats,
    /// Integrator name.
    pub method: &'static str,
    /// Final state vector.
    pub final_state: Vec<f64>,
}

/// [`simulate`] with every sample handed to `sink` as it is produced, in time order, and none
/// kept: memory does not grow with the run's length, and the run has no sample limit
/// ([`MAX_IN_MEMORY_SAMPLES`]). The samples are those of [`simulate`], bit for bit, with the
/// accelerations. `held` is the number of samples the caller itself keeps (e.g. the steady
/// windows of [`crate::stream`]): the memory budget (`limits.max_memory_mb`) is checked
/// against it instead of the whole run.
pub fn simulate_streamed(
    model: &Model,
    held: usize,
    sink: &mut dyn FnMut(&Sample<'_>),
) -> Result<StreamedRun> {
    let dynamics = Dynamics::new(model);
    let mut samples = 0usize;
    let (y, energy, stats, method) = record_samples(&dynamics, true, Some(held), &[], &mut |s| {
        samples += 1;
        sink(s)
    })?;
    Ok(StreamedRun {
        samples,
        energy,
        stats,
        method,
        final_state: y,
    })
}

/// The run of [`simulate_dynamics_observed`], with the accelerations recorded or not.
fn record_run(
    dynamics: &Dynamics<'_>,
    accelerations: bool,
    observe: &mut dyn FnMut(f64),
) -> Result<SimulationResult> {
    check_in_memory(dynamics.model)?;
    let model = dynamics.model;
    let nr = model.machine().rotors().len();
    let nm = model.machine().motors().len();
    let mut traj = Trajectory::empty(nr, nm);
    let n_samples = model.run().n_samples();
    traj.t.reserve(n_samples);
    traj.q.reserve(n_samples);
    let (y, energy, stats, method) =
        record_samples(dynamics, accelerations, None, &[], &mut |s| {
            traj.push(s);
            observe(s.t);
        })?;
    Ok(SimulationResult {
        trajectory: traj,
        energy,
        stats,
        method,
        final_state: y,
    })
}

/// Runs `dynamics` over its schedule and hands every sample to `sink`; returns the final
/// state, the energy balance, the counters and the method's name. `held`: the samples the
/// caller keeps for the memory budget (`None`: all of them).
fn record_samples(
    dynamics: &Dynamics<'_>,
    accelerations: bool,
    held: Option<usize>,
    only: &[[f64; 2]],
    sink: &mut dyn FnMut(&Sample<'_>),
) -> Result<(Vec<f64>, EnergyBalance, Stats, &'static str)> {
    let model = dynamics.model;
    let mut integrator = integrator_for(model.run().solver());
    let y_start = dynamics.initial_state();
    let nr = model.machine().rotors().len();
    let nm = model.machine().motors().len();
    let mut ws2 = dynamics.workspace();
    let mut ws3 = dynamics.workspace();
    let mut dy = vec![0.0; dynamics.layout.len];
    let (mut phi, mut omega) = (vec![0.0; nr], vec![0.0; nr]);
    let (mut torque, mut current) = (vec![0.0; nm], vec![0.0; nm]);
    let (mut power_in, mut copper_loss) = (vec![0.0; nm], vec![0.0; nm]);
    // Samples come in time order: the switch-on times advance with them (one pass over the
    // schedule for the whole run).
    let mut since = dynamics.since_tracker();
    let (y, switching_loss) = run_schedule_held(
        dynamics,
        integrator.as_mut(),
        held,
        only,
        &mut |t, state, on| {
            if dynamics.ramped() {
                dynamics.set_supply(t, since.at(dynamics, t), &mut ws2);
            }
            dynamics.motor_outputs(on, state, &mut ws2);
            let qdd = if accelerations {
                // One more evaluation of the right-hand side at the sample, in its own
                // workspace (the integration never sees it).
                dynamics.rhs(on, state, &mut dy, &mut ws3);
                Some(dynamics.body_rates(&dy, 1))
            } else {
                None
            };
            for i in 0..nr {
                phi[i] = state[dynamics.layout.phi(i)];
                omega[i] = state[dynamics.layout.omega(i)];
            }
            for k in 0..nm {
                torque[k] = ws2.motor_out[k].torque;
                current[k] = ws2.motor_out[k].current_rms;
                power_in[k] = ws2.motor_out[k].power_in;
                copper_loss[k] = ws2.motor_out[k].copper_loss;
            }
            sink(&Sample {
                t,
                q: dynamics.body_coordinates(state),
                qd: dynamics.body_rates(state, 1),
                qdd,
                phi: &phi,
                omega: &omega,
                torque: &torque,
                current: &current,
                power_in: &power_in,
                copper_loss: &copper_loss,
            });
        },
    )?;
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
    Ok((y, energy, integrator.stats(), integrator.name()))
}

// ---------------------------------------------------------------------------------------------
// The work budget (docs/limits.md): every run is estimated before it starts.

static ALLOW_LONG: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

/// Lets every run of this process exceed the work budget, as `limits.allow_long = true` in
/// each scenario (the command line's `--allow-long`). The step budget `solver.max_steps`
/// still applies.
pub fn set_allow_long(allow: bool) {
    ALLOW_LONG.store(allow, std::sync::atomic::Ordering::Relaxed);
}

/// Whether [`set_allow_long`] lifted the budget for this process.
pub fn allow_long() -> bool {
    ALLOW_LONG.load(std::sync::atomic::Ordering::Relaxed)
}

/// Estimated cost of one evaluation of the right-hand side per state, s: measured ~60 ns on
/// `paper-fig9` (28 states, 119 260 evaluations in 0.20 s), rounded up.
pub const SECONDS_PER_STATE_EVALUATION: f64 = 1e-7;
/// Estimated cost of one evaluation of the right-hand side per pair of rotors, s (the rotors
/// couple through the body's inertia): measured on 64 rotors (582 states, 65 680 evaluations
/// in 10.95 s: 1.67e-4 s per evaluation, 5.8e-5 s of it by the states' share), rounded up.
pub const SECONDS_PER_ROTOR_PAIR_EVALUATION: f64 = 3e-8;

/// The work of a run estimated from the model before it starts.
#[derive(Debug, Clone, serde::Serialize)]
pub struct WorkEstimate {
    /// Steps of the integrator (a lower bound for the adaptive methods: the stability limit of
    /// the fastest eigenvalue and the largest step; accuracy may need more).
    pub steps: f64,
    /// Right-hand-side evaluations per step of the method.
    pub evaluations_per_step: f64,
    /// States of the integrated system.
    pub states: usize,
    /// Estimated computing time, s: steps x evaluations x (states x
    /// [`SECONDS_PER_STATE_EVALUATION`] + rotors^2 x [`SECONDS_PER_ROTOR_PAIR_EVALUATION`]).
    pub seconds: f64,
    /// Samples kept in memory.
    pub samples: usize,
    /// Estimated memory of the samples, MB.
    pub memory_mb: f64,
    /// Spectral radius of the Jacobian of the (explicit part of the) right-hand side at the
    /// start with every motor on, 1/s (power iteration).
    pub spectral_radius: f64,
    /// The fastest of the model's named time scales.
    pub fastest: Option<TimeScale>,
    /// What limits the step: `"solver.max_step"`, `"solver.step"` or `"stability"`.
    pub step_limit: &'static str,
}

/// The named time scales of the model, fastest first ([`Machine::time_scales`]).
///
/// [`Machine::time_scales`]: crate::model::Machine::time_scales
pub fn time_scales(model: &Model) -> Vec<TimeScale> {
    model.machine().time_scales()
}

/// [`estimate_work`] of a model's own equations.
pub fn estimate_model_work(model: &Model) -> WorkEstimate {
    estimate_work(&Dynamics::new(model))
}

/// The spectral radius of the Jacobian of the right-hand side (its explicit part for an IMEX
/// method) at the start of the run with every motor on at the rated supply, 1/s: 40 steps of
/// power iteration on finite-difference products J v in the states' nominal scales; the
/// rotor angles are moved 0.7 rad off the start so that gravity's torque has a slope.
/// Infinite when the right-hand side is not finite there.
fn spectral_radius(dynamics: &Dynamics<'_>, explicit_only: bool) -> f64 {
    let n = dynamics.layout.len;
    let mut sys = System::new(
        dynamics,
        vec![true; dynamics.model.machine().motors().len()],
    );
    let mut y0 = dynamics.initial_state();
    for i in 0..dynamics.layout.nr {
        y0[dynamics.layout.phi(i)] += 0.7;
    }
    let scales: Vec<f64> = (0..n)
        .map(|i| sys.scale(i).max(y0[i].abs()).max(1e-12))
        .collect();
    let mut f = |y: &[f64], out: &mut [f64]| {
        if explicit_only {
            let mut fi = vec![0.0; n];
            sys.rhs_split(0.0, y, out, &mut fi);
        } else {
            sys.rhs(0.0, y, out);
        }
    };
    let mut f0 = vec![0.0; n];
    f(&y0, &mut f0);
    if f0.iter().any(|v| !v.is_finite()) {
        return f64::INFINITY;
    }
    // A deterministic start vector with a share of every state.
    let mut v: Vec<f64> = (0..n)
        .map(|i| 1.0 + 0.37 * ((i * 7919) % 13) as f64)
        .collect();
    let norm = |v: &[f64]| v.iter().map(|x| x * x).sum::<f64>().sqrt();
    let nv = norm(&v);
    v.iter_mut().for_each(|x| *x /= nv);
    let (mut y, mut f1) = (vec![0.0; n], vec![0.0; n]);
    let eps = 1e-7;
    let mut logs = Vec::new();
    for _ in 0..40 {
        for i in 0..n {
            y[i] = y0[i] + eps * v[i] * scales[i];
        }
        f(&y, &mut f1);
        for i in 0..n {
            v[i] = (f1[i] - f0[i]) / (eps * scales[i]);
        }
        let nv = norm(&v);
        if !nv.is_finite() {
            return f64::INFINITY;
        }
        if nv == 0.0 {
            return 0.0;
        }
        logs.push(nv.ln());
        v.iter_mut().for_each(|x| *x /= nv);
    }
    // The mean growth over the last 20 products (a complex pair makes single ratios swing).
    let tail = &logs[logs.len() - 20..];
    (tail.iter().sum::<f64>() / tail.len() as f64).exp()
}

/// Estimates the work of running `dynamics` over its schedule ([`WorkEstimate`]).
pub fn estimate_work(dynamics: &Dynamics<'_>) -> WorkEstimate {
    let model = dynamics.model;
    let run = model.run();
    let solver = run.solver();
    let states = dynamics.layout.len;
    let intervals = run.event_times().len() as f64 + 1.0;
    let implicit = solver.method == Method::Ark436;
    let scales: Vec<TimeScale> = time_scales(model)
        .into_iter()
        .filter(|s| !(implicit && s.electrical))
        .collect();
    let named = scales.first().map_or(0.0, |s| s.rate);
    let rho = spectral_radius(dynamics, implicit);
    let rate = rho.max(named);
    // Stability limits h |lambda| of the methods' regions along the negative real axis
    // (Hairer & Wanner, Solving ODEs II, §IV.2): rk4 2.8, dp54 3.3, dop853 6; the explicit
    // part of ark436 about 3.
    let (evals, stability) = match solver.method {
        Method::Dop853 => (12.0, 6.0),
        Method::Dp54 => (6.0, 3.3),
        Method::Ark436 => (6.0, 3.0),
        Method::Rk4 => (4.0, 2.8),
    };
    let d = run.duration();
    let (steps, step_limit) = if solver.method == Method::Rk4 {
        (d / solver.step + intervals, "solver.step")
    } else if rate / stability > 1.0 / solver.max_step {
        (d * rate / stability + intervals, "stability")
    } else {
        (d / solver.max_step + intervals, "solver.max_step")
    };
    let samples = (d / run.sample_interval() + 1e-9).floor() as usize + 1;
    let nr = model.machine().rotors().len() as f64;
    let nm = model.machine().motors().len() as f64;
    // The trajectory keeps per sample: t, q, qd, qdd (6 each), phi and omega per rotor,
    // torque, current, input power and copper loss per motor; 8 bytes each.
    let memory_mb = samples as f64 * 8.0 * (19.0 + 2.0 * nr + 4.0 * nm) / 1e6;
    WorkEstimate {
        steps,
        evaluations_per_step: evals,
        states,
        seconds: steps
            * evals
            * (states as f64 * SECONDS_PER_STATE_EVALUATION
                + nr * nr * SECONDS_PER_ROTOR_PAIR_EVALUATION),
        samples,
        memory_mb,
        spectral_radius: rho,
        fastest: scales.into_iter().next(),
        step_limit,
    }
}

/// The estimate in words, for a refusal: steps, what sets them, time and memory.
fn describe_estimate(model: &Model, w: &WorkEstimate) -> String {
    let solver = model.run().solver();
    let why = match w.step_limit {
        "solver.step" => format!("rk4 with solver.step = {:e} s", solver.step),
        "solver.max_step" => format!("solver.max_step = {:e} s", solver.max_step),
        _ => format!(
            "the fastest eigenvalue, |lambda| = {:.3e} 1/s{}",
            w.spectral_radius
                .max(w.fastest.as_ref().map_or(0.0, |s| s.rate)),
            w.fastest
                .as_ref()
                .map(|s| format!(
                    " (largest named time scale: {} = {:.3e} 1/s)",
                    s.what, s.rate
                ))
                .unwrap_or_default()
        ),
    };
    format!(
        "estimated {:.3e} steps over {} s, set by {why}; about {:.3e} s of computing \
         ({} states, {} evaluations per step) and {:.1} MB of samples",
        w.steps,
        model.run().duration(),
        w.seconds,
        w.states,
        w.evaluations_per_step,
        w.memory_mb
    )
}

/// Refuses a run whose estimate exceeds its budget: the step budget `solver.max_steps` always
/// (the run could not finish), the time and memory budgets of `[limits]` unless
/// `limits.allow_long` or [`set_allow_long`].
pub fn check_budget(dynamics: &Dynamics<'_>) -> Result<WorkEstimate> {
    check_budget_held(dynamics, None)
}

/// [`check_budget`] with the memory budget checked against `held` samples (a streamed run keeps
/// only its steady windows; `None`: every sample).
fn check_budget_held(dynamics: &Dynamics<'_>, held: Option<usize>) -> Result<WorkEstimate> {
    let model = dynamics.model;
    let w = estimate_work(dynamics);
    // The memory the budget is checked against: every sample, or those the caller keeps.
    let (held_mb, held_note) = match held {
        Some(h) => {
            let mb = w.memory_mb * h.min(w.samples) as f64 / w.samples.max(1) as f64;
            let note = format!(
                "; {mb:.1} MB of them held in memory ({} samples: the rest is streamed)",
                h.min(w.samples)
            );
            (mb, note)
        }
        None => (w.memory_mb, String::new()),
    };
    let lim = model.run().limits();
    let max_steps = model.run().solver().max_steps;
    let what = || describe_estimate(model, &w);
    let remedy =
        "raise solver.max_step (adaptive methods) or solver.step (rk4), shorten duration, \
                  or correct the input that sets the fastest time scale";
    if !w.steps.is_finite() || w.steps > max_steps as f64 {
        return Err(crate::Error::Budget(format!(
            "{}: more than the step budget solver.max_steps = {max_steps}; {remedy}",
            what()
        )));
    }
    if lim.allow_long || allow_long() {
        return Ok(w);
    }
    if w.seconds > lim.max_seconds {
        return Err(crate::Error::Budget(format!(
            "{}: over the time budget limits.max_seconds = {} s; {remedy}, or run anyway with \
             --allow-long (or limits.allow_long = true)",
            what(),
            lim.max_seconds
        )));
    }
    if held_mb > lim.max_memory_mb {
        return Err(crate::Error::Budget(format!(
            "{}{held_note}: over the memory budget limits.max_memory_mb = {} MB; lower \
             sample_rate or duration, or run anyway with --allow-long (or limits.allow_long = \
             true)",
            what(),
            lim.max_memory_mb
        )));
    }
    Ok(w)
}

/// The name of state `i` of the layout, in the scenario's terms.
fn state_name(dynamics: &Dynamics<'_>, i: usize) -> String {
    let l = &dynamics.layout;
    let m = dynamics.model.machine();
    let dof = |j: usize| m.body().dofs[j].name();
    if i < l.nb {
        format!("body {}", dof(i))
    } else if i < 2 * l.nb {
        format!("body d{}/dt", dof(i - l.nb))
    } else if i < 2 * l.nb + l.nr {
        format!("rotor[{}] angle phi", i - 2 * l.nb)
    } else if i < 2 * l.nb + 2 * l.nr {
        format!("rotor[{}] speed omega", i - 2 * l.nb - l.nr)
    } else if let Some((k, r)) = l
        .motor_states
        .iter()
        .enumerate()
        .find(|(_, r)| r.contains(&i))
    {
        let mo = &m.motors()[k];
        let info = mo.params.states(mo.model).get(i - r.start);
        format!("motor[{k}] {}", info.map_or("electrical state", |s| s.name))
    } else {
        "an energy accumulator".into()
    }
}

/// A "non-finite state" failure made specific: the state that went non-finite (or whose rate
/// is not finite, or else the fastest-changing one) at the last accepted state `y`, and the
/// model's fastest time scale, the input most likely responsible.
fn explain_non_finite(
    dynamics: &Dynamics<'_>,
    sys: &mut System<'_, '_>,
    y: &[f64],
    t: f64,
) -> String {
    let n = dynamics.layout.len;
    let mut dy = vec![0.0; n];
    sys.rhs(t, y, &mut dy);
    let state = if let Some(i) = (0..n).find(|&i| !y[i].is_finite()) {
        format!("{} = {}", state_name(dynamics, i), y[i])
    } else if let Some(i) = (0..n).find(|&i| !dy[i].is_finite()) {
        format!("the rate of {} is {}", state_name(dynamics, i), dy[i])
    } else {
        let i = (0..n)
            .max_by(|&a, &b| (dy[a].abs() / sys.scale(a)).total_cmp(&(dy[b].abs() / sys.scale(b))))
            .unwrap_or(0);
        format!(
            "the fastest-changing state is {} (rate {:.3e})",
            state_name(dynamics, i),
            dy[i]
        )
    };
    let w = estimate_work(dynamics);
    let solver = dynamics.model.run().solver();
    let rate = w
        .spectral_radius
        .max(w.fastest.as_ref().map_or(0.0, |s| s.rate));
    let unstable = if solver.method == Method::Rk4 && solver.step * rate > 2.8 {
        format!(
            "; rk4's fixed step solver.step = {:e} s times the fastest eigenvalue |lambda| = \
             {rate:.3e} 1/s is {:.3}, beyond its stability limit 2.8: lower solver.step below \
             {:.3e} s or use an adaptive method",
            solver.step,
            solver.step * rate,
            2.8 / rate
        )
    } else {
        String::new()
    };
    let culprit = time_scales(dynamics.model)
        .into_iter()
        .next()
        .map(|s| {
            format!(
                "; most likely responsible: {} = {:.3e} 1/s, the model's fastest time scale",
                s.what, s.rate
            )
        })
        .unwrap_or_default();
    format!("{state}{unstable}{culprit}")
}
