//! Measured cost and accuracy of a simulation run: the engine of `vibrosync bench`.
//!
//! One benchmark run integrates the scenario's whole schedule with the physical state only (no
//! energy accumulators), records every state at every sample time into memory (no files, no
//! derived quantities), and is repeated in one process; the wall time of each repetition is
//! measured around the integration and the recording. Accuracy is measured, not assumed: the
//! steady-window speeds and phase differences of the run are compared with those of the same
//! scenario integrated with a tolerance 1000 times tighter (dop853), computed in the same call.
//! See `docs/performance.md`.

use crate::analysis::analyze_windows;
use crate::dynamics::Dynamics;
use crate::error::{Error, FieldError, Result};
use crate::integrator::Stats;
use crate::model::{Method, Model, SolverOptions};
use crate::simulate::{integrator_for, simulate_states, StateRecord, Trajectory};
use crate::units::wrap_pm180;
use serde::Serialize;
use std::time::Instant;

/// The fast setting that `vibrosync bench` measures by default (docs/performance.md): method,
/// relative tolerance and largest step. `simulate` keeps the scenario's (tight) defaults.
pub const FAST_METHOD: Method = Method::Dp54;
/// Relative tolerance of the fast setting.
pub const FAST_RTOL: f64 = 1e-4;
/// Largest step of the fast setting, s.
pub const FAST_MAX_STEP: f64 = 0.05;

/// Largest number of repetitions of one benchmark.
pub const MAX_REPEAT: usize = 100_000;
/// Smallest largest-step of a benchmark, s (a smaller one only exhausts the step budget).
pub const MIN_MAX_STEP: f64 = 1e-5;

/// How to run a benchmark.
#[derive(Debug, Clone, Copy)]
pub struct BenchSettings {
    /// Integration method.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Largest step, s.
    pub max_step: f64,
    /// Repetitions of the timed run (>= 1).
    pub repeat: usize,
    /// Tolerance of the reference run = rtol / reference_factor (dop853).
    pub reference_factor: f64,
}

impl Default for BenchSettings {
    fn default() -> Self {
        BenchSettings {
            method: FAST_METHOD,
            rtol: FAST_RTOL,
            max_step: FAST_MAX_STEP,
            repeat: 20,
            reference_factor: 1000.0,
        }
    }
}

/// Steady-window results of one run.
#[derive(Debug, Clone, Serialize, PartialEq)]
pub struct BenchWindow {
    /// Schedule interval, s.
    #[serde(rename = "interval_s")]
    pub interval: [f64; 2],
    /// Steady window, s.
    #[serde(rename = "window_s")]
    pub window: [f64; 2],
    /// Mean speed per rotor, r/min.
    pub speed_rpm: Vec<f64>,
    /// Mean phase difference phi_1 - phi_k in [0, 360), deg.
    pub phase_deg: Vec<f64>,
    /// Whether the rotors are phase-locked in the window (the `simulate` verdict); the phase
    /// of a window that is not locked is not a steady quantity and is left out of the accuracy.
    pub synchronized: Option<bool>,
}

/// Largest deviations from the reference over all steady windows.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Accuracy {
    /// Largest |speed - reference speed|, r/min.
    pub speed_rpm: f64,
    /// Largest |phase - reference phase| (wrapped) over the synchronized windows, deg; NaN
    /// (`null` in JSON) when no window is synchronized.
    pub phase_deg: f64,
    /// Largest of the two (r/min and deg taken as commensurate, as the goal states them; the
    /// speed alone when no phase was measured).
    pub max: f64,
    /// Method of the reference run.
    pub reference_method: &'static str,
    /// Relative tolerance of the reference run.
    pub reference_rtol: f64,
}

/// What `vibrosync bench` reports.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    /// Scenario name.
    pub scenario: String,
    /// Method name.
    pub method: String,
    /// Relative tolerance.
    pub rtol: f64,
    /// Largest step, s.
    #[serde(rename = "max_step_s")]
    pub max_step: f64,
    /// Repetitions.
    pub repeat: usize,
    /// Median wall time of one run (integration and recording), ms.
    pub wall_ms_median: f64,
    /// Shortest wall time, ms.
    pub wall_ms_min: f64,
    /// Every repetition's wall time, ms.
    pub wall_ms: Vec<f64>,
    /// Right-hand-side evaluations of one run.
    pub rhs_evaluations: u64,
    /// Accepted steps of one run.
    pub steps: u64,
    /// Rejected steps of one run.
    pub rejected: u64,
    /// States recorded per sample.
    pub states: usize,
    /// Samples recorded per run.
    pub samples: usize,
    /// Sample rate of the recording (the scenario's `sample_rate`), Hz.
    pub sample_rate_hz: f64,
    /// Simulated time, s.
    pub duration_s: f64,
    /// Deviation of the steady windows from the reference run.
    pub accuracy: Accuracy,
    /// Steady windows of the timed run.
    pub windows: Vec<BenchWindow>,
    /// Steady windows of the reference run.
    pub reference_windows: Vec<BenchWindow>,
}

/// Median of a non-empty list.
pub fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

/// The solver options of a setting (step budget and rk4 step from the model).
fn options(model: &Model, method: Method, rtol: f64, max_step: f64) -> SolverOptions {
    SolverOptions {
        method,
        rtol,
        max_step,
        ..*model.run().solver()
    }
}

/// One run of the physical state with a setting: the record and the solver counters.
pub fn run_once(
    dynamics: &Dynamics<'_>,
    solver: &SolverOptions,
    record: &mut StateRecord,
) -> Result<Stats> {
    let mut integ = integrator_for(solver);
    simulate_states(dynamics, integ.as_mut(), record)?;
    Ok(integ.stats())
}

/// Steady-window speeds and phases of a recorded run (the same rule as `simulate`).
pub fn windows_of(dynamics: &Dynamics<'_>, record: &StateRecord) -> Vec<BenchWindow> {
    let model = dynamics.model;
    let l = &dynamics.layout;
    let (nr, nm) = (l.nr, model.machine().motors().len());
    let mut traj = Trajectory {
        nr,
        nm,
        ..Default::default()
    };
    for (s, &t) in record.t.iter().enumerate() {
        let y = &record.y[s * record.dim..(s + 1) * record.dim];
        traj.t.push(t);
        traj.q.push(dynamics.body_coordinates(y));
        for i in 0..nr {
            traj.phi.push(y[l.phi(i)]);
            traj.omega.push(y[l.omega(i)]);
        }
        traj.torque.extend(std::iter::repeat_n(0.0, nm));
        traj.current.extend(std::iter::repeat_n(0.0, nm));
    }
    analyze_windows(model, &traj)
        .into_iter()
        .map(|w| BenchWindow {
            interval: w.interval,
            window: w.window,
            speed_rpm: w.speed_rpm,
            phase_deg: w.phase_deg,
            synchronized: w.synchronized,
        })
        .collect()
}

/// Largest deviation of `run` from `reference`: (speed r/min, phase deg). Speeds count in
/// every window; phases only in windows where the reference is synchronized (the mean phase
/// of slipping rotors depends on where the window cuts the slip, not on the solver's accuracy).
/// The phase is NaN when no window is synchronized (nothing was measured), and both are NaN
/// when the two runs do not have the same windows.
pub fn deviation(run: &[BenchWindow], reference: &[BenchWindow]) -> (f64, f64) {
    if run.len() != reference.len()
        || run.iter().zip(reference).any(|(a, b)| {
            a.speed_rpm.len() != b.speed_rpm.len() || a.phase_deg.len() != b.phase_deg.len()
        })
    {
        return (f64::NAN, f64::NAN);
    }
    let (mut ds, mut dp) = (0.0f64, f64::NAN);
    for (a, b) in run.iter().zip(reference) {
        for (x, y) in a.speed_rpm.iter().zip(&b.speed_rpm) {
            ds = ds.max((x - y).abs());
        }
        if b.synchronized == Some(true) {
            for (x, y) in a.phase_deg.iter().zip(&b.phase_deg) {
                // f64::max ignores the NaN start value.
                dp = dp.max(wrap_pm180(x - y).abs());
            }
        }
    }
    (ds, dp)
}

/// Reference windows of a model: dop853 at `rtol` (computed once, reused by work-precision).
pub fn reference_windows(model: &Model, rtol: f64) -> Result<Vec<BenchWindow>> {
    let dynamics = Dynamics::with_energy(model, false);
    let mut rec = StateRecord::default();
    let solver = options(model, Method::Dop853, rtol, model.run().solver().max_step);
    run_once(&dynamics, &solver, &mut rec)?;
    Ok(windows_of(&dynamics, &rec))
}

/// Checks the settings: every violated rule with its setting and value.
pub fn validate(settings: &BenchSettings) -> Result<()> {
    let mut bad = Vec::new();
    if !(1..=MAX_REPEAT).contains(&settings.repeat) {
        bad.push(FieldError {
            path: "repeat".into(),
            value: settings.repeat.to_string(),
            rule: format!("must lie within [1, {MAX_REPEAT}]"),
        });
    }
    if !(settings.rtol.is_finite() && (1e-14..=1e-2).contains(&settings.rtol)) {
        bad.push(FieldError {
            path: "rtol".into(),
            value: settings.rtol.to_string(),
            rule: "must lie within [1e-14, 1e-2]".into(),
        });
    }
    if !(settings.max_step.is_finite() && settings.max_step >= MIN_MAX_STEP) {
        bad.push(FieldError {
            path: "max_step".into(),
            value: settings.max_step.to_string(),
            rule: format!("must be >= {MIN_MAX_STEP:e} s"),
        });
    }
    if !bad.is_empty() {
        return Err(Error::InvalidSettings(bad));
    }
    Ok(())
}

/// Timed repetitions of one setting against given reference windows.
pub fn measure(
    name: &str,
    model: &Model,
    settings: &BenchSettings,
    reference: &[BenchWindow],
    reference_rtol: f64,
) -> Result<BenchReport> {
    validate(settings)?;
    let dynamics = Dynamics::with_energy(model, false);
    let solver = options(model, settings.method, settings.rtol, settings.max_step);
    let mut rec = StateRecord::default();
    let mut walls = Vec::with_capacity(settings.repeat);
    let mut stats = Stats::default();
    for _ in 0..settings.repeat {
        let t0 = Instant::now();
        stats = run_once(&dynamics, &solver, &mut rec)?;
        walls.push(t0.elapsed().as_secs_f64() * 1e3);
    }
    let windows = windows_of(&dynamics, &rec);
    let (ds, dp) = deviation(&windows, reference);
    Ok(BenchReport {
        scenario: name.to_string(),
        method: integrator_for(&solver).name().to_string(),
        rtol: settings.rtol,
        max_step: settings.max_step,
        repeat: settings.repeat,
        wall_ms_median: median(&walls),
        wall_ms_min: walls.iter().copied().fold(f64::INFINITY, f64::min),
        wall_ms: walls,
        rhs_evaluations: stats.rhs_evaluations,
        steps: stats.steps,
        rejected: stats.rejected_steps,
        states: rec.dim,
        samples: rec.t.len(),
        sample_rate_hz: 1.0 / model.run().sample_interval(),
        duration_s: model.run().duration(),
        accuracy: Accuracy {
            speed_rpm: ds,
            phase_deg: dp,
            max: ds.max(dp),
            reference_method: "dop853",
            reference_rtol,
        },
        windows,
        reference_windows: reference.to_vec(),
    })
}

/// `vibrosync bench`: the setting's timed runs and its accuracy against a reference run at a
/// tolerance `reference_factor` times tighter.
pub fn bench(name: &str, model: &Model, settings: &BenchSettings) -> Result<BenchReport> {
    validate(settings)?;
    let mut bad = Vec::new();
    if settings.method == Method::Rk4 {
        bad.push(FieldError {
            path: "method".into(),
            value: "\"rk4\"".into(),
            rule: "must be an adaptive method (dp54, dop853, ark436): rk4 has a fixed step and no \
                   tolerance to tighten for the reference; --work-precision runs it at fixed steps"
                .into(),
        });
    }
    if !bad.is_empty() {
        return Err(Error::InvalidSettings(bad));
    }
    let ref_rtol = (settings.rtol / settings.reference_factor).max(1e-14);
    let reference = reference_windows(model, ref_rtol)?;
    measure(name, model, settings, &reference, ref_rtol)
}

/// Reference tolerance of the work-precision diagram (dop853), tighter than every setting.
pub const WP_REFERENCE_RTOL: f64 = 1e-13;

/// One point of the work-precision diagram: a method at one setting, its cost and its error
/// against the reference run.
#[derive(Debug, Clone, Serialize)]
pub struct WpPoint {
    /// Method name (`dp54`, `dop853`, `rk4`, `ark436`).
    pub method: &'static str,
    /// Relative tolerance (adaptive methods) or fixed step in s (rk4).
    pub setting: f64,
    /// Median wall time of one run, ms (NaN when the point failed).
    pub wall_ms_median: f64,
    /// Shortest wall time, ms (NaN when the point failed).
    pub wall_ms_min: f64,
    /// Right-hand-side evaluations of one run.
    pub rhs_evaluations: u64,
    /// Accepted steps of one run.
    pub steps: u64,
    /// Rejected steps of one run.
    pub rejected: u64,
    /// Largest speed deviation from the reference, r/min.
    pub speed_error_rpm: f64,
    /// Largest phase deviation from the reference (synchronized windows), deg.
    pub phase_error_deg: f64,
    /// Largest of the two ([`Accuracy::max`]).
    pub max_error: f64,
    /// Why the point has no result (e.g. the fixed step is unstable).
    pub error: Option<String>,
}

/// The settings of the work-precision diagram: every method over a range of tolerances
/// (rk4: fixed steps in s), as (method name, method, setting).
pub fn wp_settings() -> Vec<(&'static str, Method, f64)> {
    let mut v = Vec::new();
    for r in [1e-3, 1e-4, 1e-5, 1e-6, 1e-7, 1e-8, 1e-9] {
        v.push(("dp54", Method::Dp54, r));
    }
    for r in [1e-5, 1e-6, 1e-7, 1e-8, 1e-9, 1e-10, 1e-11] {
        v.push(("dop853", Method::Dop853, r));
    }
    for h in [6e-3, 4e-3, 2e-3, 1e-3] {
        v.push(("rk4", Method::Rk4, h));
    }
    for r in [1e-3, 3e-4, 1e-4, 1e-5, 1e-6, 1e-7] {
        v.push(("ark436", Method::Ark436, r));
    }
    v
}

/// One point of the work-precision diagram: `repeat` timed runs of `model` with `method` at
/// `setting` against the reference windows. A failed run (an unstable fixed step, an
/// exhausted step budget) is a point with its `error` and NaN numbers, not an error.
pub fn wp_point(
    name: &str,
    model: &Model,
    (label, method, setting): (&'static str, Method, f64),
    repeat: usize,
    reference: &[BenchWindow],
) -> WpPoint {
    let mut b = BenchSettings {
        method,
        repeat,
        ..BenchSettings::default()
    };
    // rk4's setting is its fixed step, a solver setting of the run: a variant of the model.
    let m = if method == Method::Rk4 {
        model.variant("work-precision rk4 step", |s| {
            s.solver.get_or_insert_with(Default::default).step = Some(setting);
        })
    } else {
        b.rtol = setting;
        Ok(model.clone())
    };
    match m.and_then(|m| measure(name, &m, &b, reference, WP_REFERENCE_RTOL)) {
        Ok(r) => WpPoint {
            method: label,
            setting,
            wall_ms_median: r.wall_ms_median,
            wall_ms_min: r.wall_ms_min,
            rhs_evaluations: r.rhs_evaluations,
            steps: r.steps,
            rejected: r.rejected,
            speed_error_rpm: r.accuracy.speed_rpm,
            phase_error_deg: r.accuracy.phase_deg,
            max_error: r.accuracy.max,
            error: None,
        },
        Err(e) => WpPoint {
            method: label,
            setting,
            wall_ms_median: f64::NAN,
            wall_ms_min: f64::NAN,
            rhs_evaluations: 0,
            steps: 0,
            rejected: 0,
            speed_error_rpm: f64::NAN,
            phase_error_deg: f64::NAN,
            max_error: f64::NAN,
            error: Some(e.to_string()),
        },
    }
}

/// The work-precision diagram of a model: the reference run (dop853 at
/// [`WP_REFERENCE_RTOL`]), then every setting of [`wp_settings`] with `repeat` timed runs,
/// in that order; `progress` sees each point as it is finished. Fails only when the reference
/// run fails.
pub fn work_precision(
    name: &str,
    model: &Model,
    repeat: usize,
    progress: &mut dyn FnMut(&WpPoint),
) -> Result<Vec<WpPoint>> {
    let reference = reference_windows(model, WP_REFERENCE_RTOL)?;
    let mut points = Vec::new();
    for setting in wp_settings() {
        let p = wp_point(name, model, setting, repeat, &reference);
        progress(&p);
        points.push(p);
    }
    Ok(points)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fig9() -> Model {
        crate::scenarios::builtin("paper-fig9")
            .unwrap()
            .validate()
            .unwrap()
    }

    #[test]
    fn the_diagram_covers_every_method_with_tolerances_or_steps() {
        let s = wp_settings();
        for name in ["dp54", "dop853", "rk4", "ark436"] {
            let n = s.iter().filter(|(l, _, _)| *l == name).count();
            assert!(n >= 4, "{name}: {n} settings");
        }
        for (label, method, setting) in &s {
            let named = match method {
                Method::Dp54 => "dp54",
                Method::Dop853 => "dop853",
                Method::Rk4 => "rk4",
                Method::Ark436 => "ark436",
            };
            assert_eq!(*label, named);
            // Every setting is looser than the reference.
            assert!(*setting > WP_REFERENCE_RTOL, "{label} {setting}");
        }
    }

    #[test]
    fn a_point_applies_its_setting_and_measures_its_error() {
        let model = fig9();
        let reference = reference_windows(&model, 1e-9).unwrap();
        let loose = wp_point("fig9", &model, ("dp54", Method::Dp54, 1e-3), 1, &reference);
        let tight = wp_point("fig9", &model, ("dp54", Method::Dp54, 1e-6), 1, &reference);
        for p in [&loose, &tight] {
            assert!(p.error.is_none(), "{:?}", p.error);
            assert_eq!(p.method, "dp54");
            assert!(p.wall_ms_median > 0.0 && p.wall_ms_min <= p.wall_ms_median);
            assert_eq!(p.max_error, p.speed_error_rpm.max(p.phase_error_deg));
        }
        // A tighter tolerance costs more evaluations and is closer to the reference.
        assert!(tight.rhs_evaluations > loose.rhs_evaluations);
        assert!(tight.max_error < loose.max_error, "{tight:?} {loose:?}");
        assert!(tight.max_error < 1e-2, "{tight:?}");
        // rk4's setting is its fixed step: half the step, twice the steps.
        let h4 = wp_point("fig9", &model, ("rk4", Method::Rk4, 4e-3), 1, &reference);
        let h2 = wp_point("fig9", &model, ("rk4", Method::Rk4, 2e-3), 1, &reference);
        let ratio = h2.steps as f64 / h4.steps as f64;
        assert!((ratio - 2.0).abs() < 0.01, "{} / {}", h2.steps, h4.steps);
        assert_eq!(h4.rejected, 0);
    }

    #[test]
    fn a_failing_setting_is_a_point_with_its_reason() {
        let model = fig9();
        let reference = reference_windows(&model, 1e-9).unwrap();
        // rk4 far beyond its stability limit on the motor's electrical time constants.
        let p = wp_point("fig9", &model, ("rk4", Method::Rk4, 0.05), 1, &reference);
        let why = p.error.as_deref().expect("the run must fail");
        assert!(why.contains("integration failed"), "{why}");
        assert!(p.wall_ms_median.is_nan() && p.max_error.is_nan());
        assert_eq!((p.rhs_evaluations, p.steps), (0, 0));
    }
}
