//! The design check: runs the time-domain experiments an engineer would ask for (start-up with
//! all motors on, each motor failing in turn) and turns them into findings. The averaged
//! theory's findings are added where the machine is of the paper's geometry.

use crate::analysis::{analyze_windows, WindowSummary};
use crate::error::Result;
use crate::model::{Model, Source, SwitchEvent};
use crate::simulate::{simulate, SimulationResult};
use crate::spec::SwitchSpec;
use crate::units::wrap_pm180;
use serde::Serialize;

pub use crate::theory::Motion;

/// One time-domain experiment of the check.
#[derive(Debug, Clone, Serialize)]
pub struct Experiment {
    /// What was done, in words.
    pub label: String,
    /// The schedule used.
    pub schedule: Vec<SwitchEvent>,
    /// Duration, s.
    #[serde(rename = "duration_s")]
    pub duration: f64,
    /// The steady window of the interval that matters (the last one).
    pub result: WindowSummary,
    /// Motion type of that window (two rotors).
    pub motion: Option<Motion>,
}

/// The simulated part of the design check.
#[derive(Debug, Clone, Serialize)]
pub struct SimulatedCheck {
    /// The scenario's own schedule, every window.
    pub scenario_windows: Vec<WindowSummary>,
    /// All motors on from t = 0.
    pub startup: Experiment,
    /// The start-up again, rotor k starting (k - 1) x [`START_OFFSET_ALT_RAD`] rad ahead.
    pub startup_alt: Experiment,
    /// Both start-ups end synchronized in the same state (within [`SAME_STATE_DEG`]): the
    /// coupling pulls the rotors into it. `false`: the final phase depends on the start (both
    /// synchronize, in different states), or only one start-up synchronizes. `null` with one
    /// rotor, and when neither start-up synchronizes (nothing to compare).
    pub start_independent: Option<bool>,
    /// Time after start-up when the phase difference stays within `lock_tolerance_deg` of its
    /// final value, s (`None`: it never does within the run).
    pub time_to_lock_s: Option<f64>,
    /// Tolerance of the lock time, deg.
    pub lock_tolerance_deg: f64,
    /// For each motor switched off in turn (after the start-up settled).
    pub motor_failure: Vec<Experiment>,
    /// Free modes of the body that are lightly damped or near the operating speed.
    pub modes: Vec<ModeNote>,
    /// Parameters that came from a default rather than the scenario.
    pub defaults: Vec<String>,
    /// Start-up (the run above) and run-down (one extra coast-down run) through the body's
    /// modes ([`crate::resonance::start_stop`], docs/measured.md §3).
    pub start_stop: crate::resonance::StartStop,
}

/// A natural mode of the supported body seen from the averaged theory's assumptions.
#[derive(Debug, Clone, Serialize)]
pub struct ModeNote {
    /// Its shape in words (`x 1.000, rz -0.272`, [`crate::model::Mode::describe`]).
    pub shape: String,
    /// Natural frequency of the coupled mode, Hz.
    pub natural_frequency_hz: f64,
    /// Modal damping ratio.
    pub damping_ratio: f64,
    /// Natural frequency over the rotation frequency at the steady speed.
    pub frequency_ratio: f64,
    /// Decay time 1 / (xi omega_n) of its free vibration, s (infinite for an undamped mode,
    /// written `"inf"`).
    #[serde(serialize_with = "crate::units::serialize_extended")]
    pub decay_time_s: f64,
}

/// Start-up duration of the check's experiments, s.
pub const STARTUP_S: f64 = 20.0;
/// Time the machine runs after a motor is switched off, s.
pub const AFTER_FAILURE_S: f64 = 20.0;

/// Initial angle offset of rotor i in the check's own experiments: i * this, rad. Starting all
/// rotors at the same angle with identical motors would put the machine on the invariant
/// manifold phi_1 = phi_2, which it never leaves even where that state is unstable.
pub const START_OFFSET_RAD: f64 = 1.0;
/// The second start-up's offset, rad: a machine whose final phase differs between the two
/// start-ups is not pulled into one state by the coupling.
pub const START_OFFSET_ALT_RAD: f64 = 2.5;
/// Largest difference of the final phase between the two start-ups for one state, deg.
pub const SAME_STATE_DEG: f64 = 1.0;

fn run(
    model: &Model,
    schedule: Vec<SwitchEvent>,
    duration: f64,
) -> Result<(Model, SimulationResult, Vec<WindowSummary>)> {
    run_with_offset(model, START_OFFSET_RAD, schedule, duration)
}

fn run_with_offset(
    model: &Model,
    offset: f64,
    schedule: Vec<SwitchEvent>,
    duration: f64,
) -> Result<(Model, SimulationResult, Vec<WindowSummary>)> {
    let what = format!(
        "design check: {} s, schedule {}, rotor k starting (k - 1) x {offset} rad ahead",
        duration,
        describe_schedule(model, &schedule)
    );
    let m = model.variant(&what, |s| {
        s.duration = duration;
        s.schedule = schedule
            .iter()
            .map(|e| SwitchSpec {
                t: e.t,
                motor: model.machine().motors()[e.motor].name.clone(),
                action: if e.on { "on" } else { "off" }.to_string(),
            })
            .collect();
        for (i, r) in s.rotors.iter_mut().enumerate() {
            r.initial_angle = Some(r.initial_angle.unwrap_or(0.0) + offset * i as f64);
        }
    })?;
    let r = simulate(&m)?;
    let w = analyze_windows(&m, &r.trajectory);
    Ok((m, r, w))
}

/// A schedule in words: `motor1 on at 0 s, motor2 off at 20 s`.
fn describe_schedule(model: &Model, schedule: &[SwitchEvent]) -> String {
    schedule
        .iter()
        .map(|e| {
            format!(
                "{} {} at {} s",
                model.machine().motors()[e.motor].name,
                if e.on { "on" } else { "off" },
                e.t
            )
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// Schedule with every motor on at t = 0.
pub fn all_on(model: &Model) -> Vec<SwitchEvent> {
    (0..model.machine().motors().len())
        .map(|k| SwitchEvent {
            t: 0.0,
            motor: k,
            on: true,
        })
        .collect()
}

/// Time after which phi_1 - phi_2 stays within `tol_deg` of its value at the end of the run.
pub fn lock_time(r: &SimulationResult, tol_deg: f64) -> Option<f64> {
    let tr = &r.trajectory;
    if tr.nr < 2 || tr.len() < 2 {
        return None;
    }
    let n = tr.len();
    let d = |s: usize| (tr.phi(s, 0) - tr.phi(s, 1)).to_degrees();
    let fin = d(n - 1);
    let mut last_out = None;
    for s in 0..n {
        if wrap_pm180(d(s) - fin).abs() > tol_deg {
            last_out = Some(s);
        }
    }
    match last_out {
        None => Some(tr.t[0]),
        Some(s) if s + 1 < n && tr.t[s + 1] < tr.t[n - 1] - 1.0 => Some(tr.t[s + 1]),
        _ => None,
    }
}

/// The runs behind a [`SimulatedCheck`], for pictures: (model with the schedule used, result).
pub struct CheckRuns {
    /// The scenario's own schedule.
    pub own: SimulationResult,
    /// The start-up run.
    pub startup: (Model, SimulationResult),
    /// One run per failing motor.
    pub failures: Vec<(Model, SimulationResult)>,
    /// The curves of the start-up's and the run-down's passages through the resonances
    /// ([`crate::resonance::start_stop`]), start-up first.
    pub passages: Vec<(crate::resonance::Passage, crate::resonance::PassageCurves)>,
}

/// Runs the time-domain part of the design check.
pub fn simulated_check(model: &Model) -> Result<(SimulatedCheck, CheckRuns)> {
    check_budget(model)?;
    let own = simulate(model)?;
    let scenario_windows = analyze_windows(model, &own.trajectory);
    let (m0, r0, w0) = run(model, all_on(model), STARTUP_S)?;
    let last = w0
        .last()
        .cloned()
        .ok_or_else(|| crate::Error::Integration {
            t: 0.0,
            reason: "no window".into(),
        })?;
    // Motion types (circle, cone) mean something for the paper's geometry only.
    let paper_geometry = crate::theory::TwoRotorMachine::from_model(model).is_ok();
    let motion_of = |w: &WindowSummary| {
        if paper_geometry && w.synchronized == Some(true) {
            w.phase_deg.first().map(|&p| Motion::of(p))
        } else {
            None
        }
    };
    let motion = motion_of(&last);
    // The same start-up from another initial phase: one state only if both end there.
    let (_, r_alt, w_alt) = run_with_offset(model, START_OFFSET_ALT_RAD, all_on(model), STARTUP_S)?;
    let alt = w_alt.last().cloned().unwrap_or_else(|| last.clone());
    // Start-dependent only when the runs actually end differently: both synchronized in
    // different states, or one synchronized and the other not. Neither synchronized: nothing
    // to compare (`None`).
    let start_independent = match (last.synchronized, alt.synchronized) {
        (Some(true), Some(true)) => Some((0..last.phase_deg.len()).all(|k| {
            crate::units::wrap_pm180(last.phase_deg[k] - alt.phase_deg[k]).abs() <= SAME_STATE_DEG
        })),
        (Some(false), Some(false)) | (None, _) | (_, None) => None,
        _ => Some(false),
    };
    let lock_tolerance_deg = 5.0;
    // Lock time only where the phase had to move to its final value.
    let moved = |r: &SimulationResult| {
        let tr = &r.trajectory;
        let n = tr.len();
        n > 1 && tr.nr > 1 && {
            let d = |s: usize| (tr.phi(s, 0) - tr.phi(s, 1)).to_degrees();
            crate::units::wrap_pm180(d(0) - d(n - 1)).abs() > lock_tolerance_deg
        }
    };
    let time_to_lock_s = if last.synchronized == Some(true) && start_independent == Some(true) {
        if moved(&r0) {
            lock_time(&r0, lock_tolerance_deg)
        } else if moved(&r_alt) {
            lock_time(&r_alt, lock_tolerance_deg)
        } else {
            None
        }
    } else {
        None
    };
    let startup = Experiment {
        label: format!(
            "all motors on at t = 0, rotor k starting (k - 1) x {START_OFFSET_RAD} rad ahead"
        ),
        schedule: all_on(model),
        duration: STARTUP_S,
        result: last.clone(),
        motion,
    };
    let mut motor_failure = Vec::new();
    let mut failures = Vec::new();
    for k in 0..model.machine().motors().len() {
        let mut s = all_on(model);
        s.push(SwitchEvent {
            t: STARTUP_S,
            motor: k,
            on: false,
        });
        let (mk, rk, w) = run(model, s.clone(), STARTUP_S + AFTER_FAILURE_S)?;
        if let Some(lw) = w.last() {
            motor_failure.push(Experiment {
                label: format!(
                    "{} switched off at {STARTUP_S} s",
                    model.machine().motors()[k].name
                ),
                schedule: s,
                duration: STARTUP_S + AFTER_FAILURE_S,
                result: lw.clone(),
                motion: motion_of(lw),
            });
        }
        failures.push((mk, rk));
    }
    let omega = last.speed_rpm.first().copied().unwrap_or(0.0) * 2.0 * std::f64::consts::PI / 60.0;
    let modes = model
        .machine()
        .modes()
        .iter()
        .map(|mode| {
            let wn = mode.frequency_hz * 2.0 * std::f64::consts::PI;
            let xi = mode.damping_ratio;
            ModeNote {
                shape: mode.describe(),
                natural_frequency_hz: mode.frequency_hz,
                damping_ratio: xi,
                frequency_ratio: if omega > 0.0 { wn / omega } else { f64::NAN },
                decay_time_s: 1.0 / (xi * wn),
            }
        })
        .collect();
    let defaults = model
        .resolved()
        .iter()
        .filter(|p| p.source != Source::Scenario)
        .map(|p| p.describe())
        .collect();
    let startup_alt = Experiment {
        label: format!(
            "all motors on at t = 0, rotor k starting (k - 1) x {START_OFFSET_ALT_RAD} rad ahead"
        ),
        schedule: all_on(model),
        duration: STARTUP_S,
        motion: motion_of(&alt),
        result: alt,
    };
    let (start_stop, passages) = crate::resonance::start_stop(&m0, &r0)?;
    let check = SimulatedCheck {
        start_stop,
        scenario_windows,
        startup,
        startup_alt,
        start_independent,
        time_to_lock_s,
        lock_tolerance_deg,
        motor_failure,
        modes,
        defaults,
    };
    Ok((
        check,
        CheckRuns {
            own,
            startup: (m0, r0),
            failures,
            passages,
        },
    ))
}

/// The check's own budget (docs/limits.md): its runs together, the scenario's, two start-ups
/// of [`STARTUP_S`], one failure run of [`STARTUP_S`] + [`AFTER_FAILURE_S`] per motor and the
/// run-down, estimated from the scenario's work per simulated second
/// ([`crate::simulate::estimate_model_work`]), and the memory of the runs it keeps for its pictures
/// (all but the second start-up and the run-down). With N motors the check simulates about
/// 40 N s, each step of cost ~N: its work grows as N^2, so that a large machine is refused
/// here rather than running for many minutes. Lifted like a run's budget.
pub fn check_budget(model: &Model) -> Result<()> {
    let w = crate::simulate::estimate_model_work(model);
    let lim = model.run().limits();
    if lim.allow_long || crate::simulate::allow_long() {
        return Ok(());
    }
    let d = model.run().duration();
    let nm = model.machine().motors().len() as f64;
    let each = STARTUP_S + AFTER_FAILURE_S;
    let simulated = d + 2.0 * STARTUP_S + nm * each + crate::resonance::RUNDOWN_S;
    let kept = d + STARTUP_S + nm * each;
    let seconds = w.seconds / d * simulated;
    let memory_mb = w.memory_mb / d * kept;
    let what = format!(
        "the design check simulates {simulated} s ({} motors: the scenario, two start-ups of \
         {STARTUP_S} s, one {each} s failure run per motor, the run-down), estimated {seconds:.3e} s \
         of computing ({:.3e} steps per simulated second, {} states) and {memory_mb:.1} MB of kept samples",
        nm,
        w.steps / d,
        w.states
    );
    if seconds > lim.max_seconds {
        return Err(crate::Error::Budget(format!(
            "{what}: over the time budget limits.max_seconds = {} s; check a smaller machine, \
             or run anyway with --allow-long (or limits.allow_long = true)",
            lim.max_seconds
        )));
    }
    if memory_mb > lim.max_memory_mb {
        return Err(crate::Error::Budget(format!(
            "{what}: over the memory budget limits.max_memory_mb = {} MB; lower sample_rate, \
             or run anyway with --allow-long (or limits.allow_long = true)",
            lim.max_memory_mb
        )));
    }
    Ok(())
}
