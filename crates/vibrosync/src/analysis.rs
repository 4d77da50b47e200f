//! Analysis of a run: steady windows per schedule interval, speeds, phase differences,
//! synchronization verdicts, amplitudes, torques, currents; and the run summary.
//!
//! All functions are pure functions of the model and the trajectory.

use crate::dynamics::point_displacement;
use crate::model::{Model, Resolved};
use crate::motion::{self, BodyMotion, PointMotion};
use crate::simulate::{EnergyBalance, SimulationResult, Trajectory};
use crate::units::{deg, rpm, wrap_360, wrap_pm180};
use serde::Serialize;
use std::collections::BTreeMap;

/// Results of one steady window.
#[derive(Debug, Clone, Serialize)]
pub struct WindowSummary {
    /// The schedule interval [t0, t1], s.
    #[serde(rename = "interval_s")]
    pub interval: [f64; 2],
    /// The steady window [a, b] at its end, s.
    #[serde(rename = "window_s")]
    pub window: [f64; 2],
    /// Names of the motors that are on during the interval.
    pub motors_on: Vec<String>,
    /// The labels of the per-rotor arrays (`speed_rpm`, `running`, `driven`): `rotor[i]`, as
    /// the scenario's parameter paths ([`rotor_labels`]).
    pub rotors: Vec<String>,
    /// The labels of the per-motor arrays (`torque_nm`, `current_rms_a`): the motors' names.
    pub motors: Vec<String>,
    /// The labels of the per-pair arrays (`phase_deg`, `phase_deg_pm180`, `phase_drift_deg`,
    /// `phase_spread_deg`): `1-k` for phi_1 - phi_k, k = 2..N ([`pair_labels`]).
    pub pairs: Vec<String>,
    /// Mean speed of each rotor over the window, r/min.
    pub speed_rpm: Vec<f64>,
    /// Whether each rotor runs in the window: |mean speed| >= [`running_threshold_rpm`]. A
    /// rotor at rest or swinging about its lowest point is not running, and a window with a
    /// rotor that is not running is never synchronized.
    pub running: Vec<bool>,
    /// Whether each rotor's motor is on in the interval. A rotor that is not driven and does
    /// not run is idle ("not driven"), not "not synchronized"; one that is not driven but runs
    /// is carried by the vibration.
    pub driven: Vec<bool>,
    /// Mean phase difference phi_1 - phi_k (k = 2..N) in [0, 360), deg.
    pub phase_deg: Vec<f64>,
    /// The same in (-180, 180], deg.
    pub phase_deg_pm180: Vec<f64>,
    /// Drift of phi_1 - phi_k over the window (slope of a least-squares line times the window
    /// length), deg.
    pub phase_drift_deg: Vec<f64>,
    /// Peak-to-peak spread of phi_1 - phi_k over the window, deg.
    pub phase_spread_deg: Vec<f64>,
    /// Phase locked: every rotor running (`running`), no slip (spread below
    /// `max_spread_deg`) and bounded drift (below `max_drift_deg`) for every pair; `null` with
    /// a single rotor.
    pub synchronized: Option<bool>,
    /// Synchronized and settled: the phase difference of every pair stays within
    /// [`SETTLED_SPREAD_DEG`] peak to peak and drifts less than [`SETTLED_DRIFT_DEG`] over the
    /// window. `false` with `synchronized = true` means locked but still in its transient (a
    /// longer window or run tells where it settles); `null` with a single rotor.
    pub settled: Option<bool>,
    /// Amplitudes (half peak-to-peak) over the window: `x_m`, `y_m`, `psi_rad`, `theta_rad`
    /// and `<point>.x_m`, `<point>.y_m`, `<point>.z_m`.
    pub amplitudes: BTreeMap<String, f64>,
    /// The path of every named point over the window ([`crate::motion`]: circular, elliptic,
    /// straight-line with its direction, spatial), from the covariance of its displacement.
    pub motion: BTreeMap<String, PointMotion>,
    /// The body's motion as a whole: G's path and whether the body rocks about one of its
    /// rotation DOFs (`null` without samples).
    pub body_motion: Option<BodyMotion>,
    /// Mean electromagnetic torque per motor, N m.
    pub torque_nm: Vec<f64>,
    /// Mean current per motor (induction: stator RMS current; DC: |armature current|), A.
    pub current_rms_a: Vec<f64>,
    /// Vibration as it is measured ([`crate::measure`], docs/measured.md): amplitudes of
    /// displacement, velocity and acceleration at G and every point, support loads, motor
    /// powers; `null` where the trajectory lacks the rates (e.g. a benchmark's record).
    pub measured: Option<crate::measure::Measured>,
}

impl WindowSummary {
    /// The rotors that do not run in the window (`running` false), each with whether its
    /// motor is on (`driven`): (0-based rotor index, driven), in rotor order.
    pub fn stopped_rotors(&self) -> Vec<(usize, bool)> {
        self.running
            .iter()
            .enumerate()
            .filter(|(_, &r)| !r)
            .map(|(i, _)| (i, self.driven.get(i).copied().unwrap_or(true)))
            .collect()
    }

    /// The rotors that do not run, in words, the one wording of every front end: `not driven,
    /// its motor off (rotor 2 at 0.29 r/min)` for an idle rotor, `NOT running although driven
    /// (rotor 1 at 0.00 r/min)` for one whose motor cannot turn it, both joined by `; `; `None`
    /// when every rotor runs.
    pub fn stopped_words(&self) -> Option<String> {
        let stopped = self.stopped_rotors();
        let list = |driven: bool| -> Vec<String> {
            stopped
                .iter()
                .filter(|(_, d)| *d == driven)
                .map(|&(i, _)| format!("rotor {} at {:.2} r/min", i + 1, self.speed_rpm[i]))
                .collect()
        };
        let (stuck, idle) = (list(true), list(false));
        let mut parts = vec![];
        if !idle.is_empty() {
            parts.push(format!("not driven, its motor off ({})", idle.join(", ")));
        }
        if !stuck.is_empty() {
            parts.push(format!(
                "NOT running although driven ({})",
                stuck.join(", ")
            ));
        }
        (!parts.is_empty()).then(|| parts.join("; "))
    }
}

/// Integrator settings and statistics of a run.
#[derive(Debug, Clone, Serialize)]
pub struct SolverSummary {
    /// Method name.
    pub method: String,
    /// Relative tolerance.
    pub rtol: f64,
    /// Largest step, s.
    #[serde(rename = "max_step_s")]
    pub max_step: f64,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
    /// Wall time of the integration, s.
    pub wall_seconds: f64,
}

/// Everything `summary.json` holds.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Scenario name.
    pub scenario: String,
    /// Scenario description.
    pub description: String,
    /// Every parameter as resolved, with its source (scenario, default, derived, override).
    pub parameters: Vec<Resolved>,
    /// The variants of the scenario this run used, in order ([`Model::variants`]; absent for a
    /// scenario as written).
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub variants: Vec<String>,
    /// Derived quantities of the machine (natural frequencies, damping ratios, r_psi, ...).
    pub derived: BTreeMap<String, f64>,
    /// The natural modes of the supported body on its active DOFs, by increasing frequency
    /// (coupled: the supports' and the mass matrix's couplings included).
    pub modes: Vec<crate::model::Mode>,
    /// One entry per schedule interval.
    pub windows: Vec<WindowSummary>,
    /// Every start-up and run-down of the schedule through the body's modes
    /// ([`crate::resonance`], docs/measured.md §3).
    pub passages: Vec<crate::resonance::Passage>,
    /// Energy balance of the whole run.
    pub energy: EnergyBalance,
    /// Integrator statistics.
    pub solver: SolverSummary,
    /// What an engineer should know about this run before trusting its windows
    /// ([`run_remarks`]): a start on a symmetric invariant manifold, a window whose vibration is
    /// still growing or decaying. Empty when there is nothing to say.
    pub remarks: Vec<String>,
}

/// Growth of a window's vibration amplitude (last third over first third) above which the
/// window is "still growing" (and below whose inverse, "still decaying").
pub const GROWTH_RATIO: f64 = 1.1;

/// Remarks on a run ([`Summary::remarks`]):
///
/// - rotors whose phase difference stays constant to 1e-9 rad over the whole run, start-up
///   included, turn on an invariant manifold of the equations (identical rotors started
///   alike on a symmetric machine): the run can never leave it, even where that state is
///   unstable, so it says nothing about which state the machine chooses;
/// - a window in which the amplitude of a body DOF in its last third differs from its first
///   third by more than [`GROWTH_RATIO`] is still growing (a growing oscillation or a slow
///   transient) or still decaying: its means are not those of a steady state.
pub fn run_remarks(model: &Model, traj: &Trajectory, windows: &[WindowSummary]) -> Vec<String> {
    let mut m = PhaseManifold::new(traj.nr);
    for s in 0..traj.len() {
        m.push(&traj.phi[s * traj.nr..(s + 1) * traj.nr]);
    }
    let mut out = m.remarks(windows);
    out.extend(growth_remarks(model, traj, windows));
    out
}

/// The largest deviation of every rotor pair's phase difference from its value at the first
/// sample over a whole run, fed sample by sample (the invariant-manifold remark of
/// [`run_remarks`]).
#[derive(Debug, Clone)]
pub struct PhaseManifold {
    nr: usize,
    n: usize,
    /// Per pair (i < j): phi_i - phi_j at the first sample.
    d0: Vec<f64>,
    /// Per pair: the largest |phi_i - phi_j - d0| so far.
    dev: Vec<f64>,
}

impl PhaseManifold {
    /// For `nr` rotors.
    pub fn new(nr: usize) -> PhaseManifold {
        PhaseManifold {
            nr,
            n: 0,
            d0: vec![],
            dev: vec![],
        }
    }

    /// Feeds the rotor angles of the next sample.
    pub fn push(&mut self, phi: &[f64]) {
        let nr = self.nr;
        if self.n == 0 {
            for i in 0..nr {
                for j in i + 1..nr {
                    self.d0.push(phi[i] - phi[j]);
                    self.dev.push(0.0);
                }
            }
        }
        let mut p = 0;
        for i in 0..nr {
            for j in i + 1..nr {
                self.dev[p] = self.dev[p].max((phi[i] - phi[j] - self.d0[p]).abs());
                p += 1;
            }
        }
        self.n += 1;
    }

    /// The remarks on the pairs that stayed on an invariant manifold while both rotors run in
    /// the last window.
    pub fn remarks(&self, windows: &[WindowSummary]) -> Vec<String> {
        let mut out = Vec::new();
        if self.n <= 1 {
            return out;
        }
        let mut p = 0;
        for i in 0..self.nr {
            for j in i + 1..self.nr {
                let (d0, dev) = (self.d0[p], self.dev[p]);
                p += 1;
                let runs = windows.last().is_some_and(|w| {
                    w.running.get(i) == Some(&true) && w.running.get(j) == Some(&true)
                });
                if runs && dev < 1e-9 {
                    out.push(format!(
                        "rotors {} and {} keep phi_{} - phi_{} = {:.3} deg to within {:.1e} rad over the whole run: they start on an invariant manifold of the equations (identical rotors started alike on a symmetric machine), which the run can never leave even where that state is unstable; start them at different angles (rotor[k].initial_angle) to see which state the machine chooses",
                        i + 1,
                        j + 1,
                        i + 1,
                        j + 1,
                        crate::units::for_display_360(d0.to_degrees(), 3),
                        dev.max(f64::MIN_POSITIVE)
                    ));
                }
            }
        }
        out
    }
}

/// The "still growing / still decaying" remarks of [`run_remarks`]: they need only the samples
/// of the steady windows.
pub fn growth_remarks(model: &Model, traj: &Trajectory, windows: &[WindowSummary]) -> Vec<String> {
    let mut out = Vec::new();
    let n = traj.len();
    let dofs = &model.machine().body().dofs;
    for w in windows {
        let idx: Vec<usize> = (0..n)
            .filter(|&s| traj.t[s] >= w.window[0] && traj.t[s] <= w.window[1])
            .collect();
        if idx.len() < 30 {
            continue;
        }
        let third = idx.len() / 3;
        let body = model.machine().body();
        // Each DOF's amplitude as a displacement: a rotation times its radius of gyration.
        let scale = |d: crate::model::Dof| {
            if d.is_rotation() {
                let j = body.inertia[d.index() - 3];
                if j > 0.0 && body.mass > 0.0 {
                    (j / body.mass).sqrt()
                } else {
                    1.0
                }
            } else {
                1.0
            }
        };
        let amps: Vec<(crate::model::Dof, f64, f64)> = dofs
            .iter()
            .map(|&d| {
                let amp = |r: &[usize]| {
                    half_peak_to_peak(&r.iter().map(|&s| traj.q[s][d.index()]).collect::<Vec<_>>())
                };
                (d, amp(&idx[..third]), amp(&idx[idx.len() - third..]))
            })
            .collect();
        let biggest = amps
            .iter()
            .map(|(d, a, b)| a.max(*b) * scale(*d))
            .fold(0.0, f64::max);
        let mut worst: Option<(f64, crate::model::Dof, f64, f64)> = None;
        for &(d, a, b) in &amps {
            // DOFs below 2 % of the largest motion (and below 1e-7 m) are dust.
            if a.max(b) * scale(d) < 0.02 * biggest || a.max(b) * scale(d) < 1e-7 {
                continue;
            }
            let r = b / a.max(1e-300);
            let dev = r.max(1.0 / r);
            if dev > GROWTH_RATIO && worst.is_none_or(|x| dev > x.0.max(1.0 / x.0)) {
                worst = Some((r, d, a, b));
            }
        }
        if let Some((r, d, a, b)) = worst {
            out.push(format!(
                "window [{:.1}, {:.1}] s: the {} amplitude {} from {a:.4e} {u} to {b:.4e} {u} over the window (first third to last third): {}",
                w.window[0],
                w.window[1],
                d.name(),
                if r > 1.0 { "grows" } else { "decays" },
                if r > 1.0 {
                    "still growing, not settled (a growing oscillation or a slow transient); a longer interval or run tells where it goes"
                } else {
                    "still settling; its means are not yet those of the steady state"
                },
                u = d.unit()
            ));
        }
    }
    out
}

/// Half the peak-to-peak value of a sampled signal, with the extremes refined by a parabola
/// through the extreme sample and its neighbours.
pub fn half_peak_to_peak(v: &[f64]) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let refine = |i: usize, sign: f64| {
        if i == 0 || i + 1 >= v.len() {
            return v[i];
        }
        let (a, b, c) = (sign * v[i - 1], sign * v[i], sign * v[i + 1]);
        let den = a - 2.0 * b + c;
        if den >= 0.0 {
            return v[i];
        }
        sign * (b - (a - c) * (a - c) / (8.0 * den))
    };
    let (mut imax, mut imin) = (0, 0);
    for (i, &x) in v.iter().enumerate() {
        if x > v[imax] {
            imax = i;
        }
        if x < v[imin] {
            imin = i;
        }
    }
    0.5 * (refine(imax, 1.0) - refine(imin, -1.0))
}

/// The steady window [a, b] at the end of interval [t0, t1]: the given length (clamped to the
/// interval), or by default 4 s, or half the interval when it is shorter than 8 s.
pub fn steady_window(t0: f64, t1: f64, window: Option<f64>) -> [f64; 2] {
    let len = t1 - t0;
    let w = match window {
        Some(w) => w.min(len),
        None if len >= 8.0 => 4.0,
        None => 0.5 * len,
    };
    [t1 - w, t1]
}

/// The steady window of every schedule interval of `model`, in time order (the windows of
/// [`analyze_windows`]).
pub fn steady_windows(model: &Model) -> Vec<[f64; 2]> {
    model
        .run()
        .intervals()
        .into_iter()
        .map(|(iv, _)| steady_window(iv[0], iv[1], model.run().analysis().window))
        .collect()
}

/// Slope of the least-squares line through (x, y).
fn slope(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len() as f64;
    if x.len() < 2 {
        return 0.0;
    }
    let mx = x.iter().sum::<f64>() / n;
    let my = y.iter().sum::<f64>() / n;
    let mut sxy = 0.0;
    let mut sxx = 0.0;
    for (a, b) in x.iter().zip(y) {
        sxy += (a - mx) * (b - my);
        sxx += (a - mx) * (a - mx);
    }
    // Times that do not spread (a window shorter than the resolution of its own times, as
    // with a sample rate of 1e58 Hz): no measurable slope, rather than 0 / 0.
    let m = sxy / sxx;
    if sxx > 0.0 && m.is_finite() {
        m
    } else {
        0.0
    }
}

/// Largest peak-to-peak phase spread of a settled window, deg.
pub const SETTLED_SPREAD_DEG: f64 = 2.0;
/// Largest phase drift over a settled window, deg.
pub const SETTLED_DRIFT_DEG: f64 = 1.0;

/// Share of the fastest no-load speed below which a rotor is not running.
pub const RUNNING_SHARE: f64 = 0.01;
/// Speed below which a rotor is never running, r/min.
pub const RUNNING_MIN_RPM: f64 = 1.0;

/// The speed a rotor's mean speed must reach (in magnitude) to count as running, r/min:
/// [`RUNNING_SHARE`] (1 %) of the fastest finite no-load speed of the machine's motors, and
/// at least [`RUNNING_MIN_RPM`] (1 r/min, which also covers motors whose no-load speed is 0,
/// such as a DC motor at 0 V). A motor runs within some per cent of its no-load speed (its
/// slip), so a rotor below 1 % of it is at rest, swinging, or coasting to a stop; the phase
/// differences of such rotors say nothing about synchronization.
pub fn running_threshold_rpm(model: &Model) -> f64 {
    let fastest = model
        .machine()
        .motors()
        .iter()
        .map(|m| rpm(m.params.no_load_speed()).abs())
        .filter(|v| v.is_finite())
        .fold(0.0, f64::max);
    (RUNNING_SHARE * fastest).max(RUNNING_MIN_RPM)
}

/// The labels of per-rotor arrays in the JSON outputs: `rotor[0]`, `rotor[1]`, ... (the
/// scenario's parameter paths, 0-based).
pub fn rotor_labels(n: usize) -> Vec<String> {
    (0..n).map(|i| format!("rotor[{i}]")).collect()
}

/// The labels of per-pair arrays in the JSON outputs: `1-2`, `1-3`, ... for phi_1 - phi_k,
/// k = 2..N (1-based, as trajectory.csv's `phase_1_<k>` and analyze's `phases[].pair`).
pub fn pair_labels(n: usize) -> Vec<String> {
    (2..=n).map(|k| format!("1-{k}")).collect()
}

/// Analyses one window [a, b] of interval [t0, t1].
pub fn analyze_window(
    model: &Model,
    traj: &Trajectory,
    interval: [f64; 2],
    window: [f64; 2],
) -> WindowSummary {
    window_with(
        model,
        traj,
        interval,
        window,
        &model.run().motors_on_at(interval[0]),
    )
}

/// [`analyze_window`] with the motors `on` in the interval given.
fn window_with(
    model: &Model,
    traj: &Trajectory,
    interval: [f64; 2],
    window: [f64; 2],
    on: &[bool],
) -> WindowSummary {
    let eps = 1e-9;
    // The samples are in time order: the window's are one range, found by bisection (a scan
    // of every sample per window would cost samples x intervals).
    let first = traj.t.partition_point(|&t| t < window[0] - eps);
    let end = first + traj.t[first..].partition_point(|&t| t <= window[1] + eps);
    let idx: Vec<usize> = (first..end).collect();
    let nr = traj.nr;
    let nm = traj.nm;
    let motors_on = model
        .machine()
        .motors()
        .iter()
        .zip(on)
        .filter(|(_, &o)| o)
        .map(|(m, _)| m.name.clone())
        .collect();
    let driven = model
        .machine()
        .rotors()
        .iter()
        .map(|r| on.get(r.motor).copied().unwrap_or(false))
        .collect();
    let nrot = model.machine().rotors().len();
    let mut w = WindowSummary {
        interval,
        window,
        motors_on,
        rotors: rotor_labels(nrot),
        motors: model
            .machine()
            .motors()
            .iter()
            .map(|m| m.name.clone())
            .collect(),
        pairs: pair_labels(nrot),
        speed_rpm: vec![],
        running: vec![],
        driven,
        phase_deg: vec![],
        phase_deg_pm180: vec![],
        phase_drift_deg: vec![],
        phase_spread_deg: vec![],
        synchronized: None,
        settled: None,
        amplitudes: BTreeMap::new(),
        motion: BTreeMap::new(),
        body_motion: None,
        torque_nm: vec![],
        current_rms_a: vec![],
        measured: None,
    };
    if idx.len() < 2 {
        return w;
    }
    let ts: Vec<f64> = idx.iter().map(|&s| traj.t[s]).collect();
    // Mean speed: least-squares slope of phi(t) over the window (robust to a phase oscillation
    // that an end-point difference would alias into the mean).
    for i in 0..nr {
        let phi: Vec<f64> = idx.iter().map(|&s| traj.phi(s, i)).collect();
        w.speed_rpm.push(rpm(slope(&ts, &phi)));
    }
    let threshold = running_threshold_rpm(model);
    w.running = w.speed_rpm.iter().map(|v| v.abs() >= threshold).collect();
    let mut locked = w.running.iter().all(|&r| r);
    let mut settled = true;
    for k in 1..nr {
        let d: Vec<f64> = idx
            .iter()
            .map(|&s| deg(traj.phi(s, 0) - traj.phi(s, k)))
            .collect();
        let mean = d.iter().sum::<f64>() / d.len() as f64;
        let drift = slope(&ts, &d) * (window[1] - window[0]);
        let (lo, hi) = d
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(l, h), &x| {
                (l.min(x), h.max(x))
            });
        w.phase_deg.push(wrap_360(mean));
        w.phase_deg_pm180.push(wrap_pm180(mean));
        w.phase_drift_deg.push(drift);
        w.phase_spread_deg.push(hi - lo);
        if !(drift.abs() <= model.run().analysis().max_drift_deg
            && hi - lo <= model.run().analysis().max_spread_deg)
        {
            locked = false;
        }
        if !(drift.abs() <= SETTLED_DRIFT_DEG && hi - lo <= SETTLED_SPREAD_DEG) {
            settled = false;
        }
    }
    if nr > 1 {
        w.synchronized = Some(locked);
        w.settled = Some(locked && settled);
    }
    for d in &model.machine().body().dofs {
        let v: Vec<f64> = idx.iter().map(|&s| traj.q[s][d.index()]).collect();
        w.amplitudes
            .insert(format!("{}_{}", d.name(), d.unit()), half_peak_to_peak(&v));
    }
    for p in model.machine().points() {
        let disp: Vec<[f64; 3]> = idx
            .iter()
            .map(|&s| point_displacement(&traj.q[s], &p.position))
            .collect();
        for (c, axis) in ["x", "y", "z"].iter().enumerate() {
            let v: Vec<f64> = disp.iter().map(|u| u[c]).collect();
            w.amplitudes
                .insert(format!("{}.{}_m", p.name, axis), half_peak_to_peak(&v));
        }
        w.motion.insert(p.name.clone(), motion::from_samples(&disp));
    }
    let centre: Vec<[f64; 3]> = idx
        .iter()
        .map(|&s| [traj.q[s][0], traj.q[s][1], traj.q[s][2]])
        .collect();
    let body = model.machine().body();
    let rocking = body
        .dofs
        .iter()
        .filter(|d| d.is_rotation())
        .map(|d| {
            let v: Vec<f64> = idx.iter().map(|&s| traj.q[s][d.index()]).collect();
            let gyration = (body.diagonal_inertia(*d) / body.mass).sqrt();
            (d.name().to_string(), half_peak_to_peak(&v) * gyration)
        })
        .collect();
    w.body_motion = Some(motion::body_motion(motion::from_samples(&centre), rocking));
    let n = idx.len() as f64;
    for k in 0..nm {
        w.torque_nm
            .push(idx.iter().map(|&s| traj.torque(s, k)).sum::<f64>() / n);
        w.current_rms_a
            .push(idx.iter().map(|&s| traj.current(s, k)).sum::<f64>() / n);
    }
    w.measured = crate::measure::measure_window(model, traj, &idx, on);
    w
}

/// Analyses every schedule interval of a run.
pub fn analyze_windows(model: &Model, traj: &Trajectory) -> Vec<WindowSummary> {
    model
        .run()
        .intervals()
        .into_iter()
        .map(|(iv, on)| {
            let window = steady_window(iv[0], iv[1], model.run().analysis().window);
            window_with(model, traj, iv, window, &on)
        })
        .collect()
}

/// Derived quantities worth reporting for any machine.
pub fn derived_quantities(model: &Model) -> BTreeMap<String, f64> {
    let mut m = BTreeMap::new();
    for d in &model.machine().body().dofs {
        m.insert(
            format!("natural_frequency_{}_hz", d.name()),
            model.machine().body().natural_frequency(*d) / (2.0 * std::f64::consts::PI),
        );
        m.insert(
            format!("damping_ratio_{}", d.name()),
            model.machine().body().damping_ratio(*d),
        );
    }
    if model.machine().body().inertia[0] > 0.0 {
        m.insert("l_psi_m".into(), model.machine().l_psi());
        for (i, r) in model.machine().rotors().iter().enumerate() {
            m.insert(
                format!("rotor[{i}].r_psi"),
                r.position[2] / model.machine().l_psi(),
            );
        }
    }
    m.insert(
        "r_m".into(),
        model.machine().rotors().first().map_or(0.0, |r| r.mass) / model.machine().body().mass,
    );
    for (k, mo) in model.machine().motors().iter().enumerate() {
        m.insert(
            format!("motor[{k}].{}_rpm", mo.params.no_load_speed_key()),
            rpm(mo.params.no_load_speed()),
        );
    }
    m
}

/// Builds the summary of a run of `model` that took `wall_seconds`.
pub fn analyze_run(model: &Model, result: &SimulationResult, wall_seconds: f64) -> Summary {
    let windows = analyze_windows(model, &result.trajectory);
    let remarks = run_remarks(model, &result.trajectory, &windows);
    let passages = crate::resonance::passages(model, &result.trajectory)
        .into_iter()
        .map(|(p, _)| p)
        .collect();
    let mut s = summary_of(
        model,
        RunFacts {
            energy: result.energy,
            steps: result.stats.steps,
            rejected_steps: result.stats.rejected_steps,
            rhs_evaluations: result.stats.rhs_evaluations,
            method: result.method,
            wall_seconds,
        },
        windows,
        passages,
    );
    s.remarks = remarks;
    s
}

/// What a summary takes from a run besides its samples.
#[derive(Debug, Clone, Copy)]
pub struct RunFacts {
    /// Energy balance.
    pub energy: EnergyBalance,
    /// Accepted steps.
    pub steps: u64,
    /// Rejected steps.
    pub rejected_steps: u64,
    /// Right-hand-side evaluations.
    pub rhs_evaluations: u64,
    /// Integrator name.
    pub method: &'static str,
    /// Wall time of the run, s.
    pub wall_seconds: f64,
}

/// The summary of a run from its analysed parts (no remarks).
pub fn summary_of(
    model: &Model,
    run: RunFacts,
    windows: Vec<WindowSummary>,
    passages: Vec<crate::resonance::Passage>,
) -> Summary {
    Summary {
        scenario: model.name().to_string(),
        description: model.machine().description().to_string(),
        parameters: model.resolved().to_vec(),
        variants: model.variants().to_vec(),
        derived: derived_quantities(model),
        modes: model.machine().modes(),
        windows,
        remarks: vec![],
        passages,
        energy: run.energy,
        solver: SolverSummary {
            method: run.method.to_string(),
            rtol: model.run().solver().rtol,
            max_step: model.run().solver().max_step,
            steps: run.steps,
            rejected_steps: run.rejected_steps,
            rhs_evaluations: run.rhs_evaluations,
            wall_seconds: run.wall_seconds,
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn half_peak_to_peak_of_a_coarsely_sampled_sine() {
        let v: Vec<f64> = (0..400)
            .map(|i| 2.0 * (0.37 * i as f64 + 0.1).sin() + 0.5)
            .collect();
        let a = half_peak_to_peak(&v);
        assert!((a - 2.0).abs() < 2e-3, "{a}");
    }

    /// A synthetic run of paper-fig9's machine (40 s at 1 kHz): rotors at 900 and 900.5 r/min
    /// (apart), x vibrating at the rotation frequency with the amplitude `x_amp(t)`.
    fn synthetic(x_amp: impl Fn(f64) -> f64, same_phase: bool) -> (Model, Trajectory) {
        let model = crate::scenarios::builtin("paper-fig9")
            .unwrap()
            .validate()
            .unwrap();
        let n = 40_001;
        let w = 94.25;
        let mut tr = Trajectory {
            t: vec![],
            q: vec![],
            phi: vec![],
            omega: vec![],
            torque: vec![],
            current: vec![],
            nr: 2,
            nm: 2,
            ..Default::default()
        };
        for s in 0..n {
            let t = s as f64 * 1e-3;
            tr.t.push(t);
            let mut q = [0.0; crate::model::NDOF];
            q[0] = x_amp(t) * (w * t).sin();
            tr.q.push(q);
            let w2 = if same_phase { w } else { w * 1.0005 };
            tr.phi.extend([w * t, w2 * t]);
            tr.omega.extend([w, w2]);
            tr.torque.extend([0.1, 0.1]);
            tr.current.extend([1.0, 1.0]);
        }
        (model, tr)
    }

    #[test]
    fn a_growing_window_is_named_and_a_steady_one_is_not() {
        let (model, tr) = synthetic(|t| 1e-3 * (0.2 * t).exp(), false);
        let ws = analyze_windows(&model, &tr);
        let r = run_remarks(&model, &tr, &ws);
        // The last window [36, 40] s: e^(0.2 * 2.67) = 1.71 from its first to its last third.
        assert!(
            r.iter()
                .any(|m| m.starts_with("window [36.0, 40.0] s: the x amplitude grows")),
            "{r:?}"
        );
        let (model, tr) = synthetic(|_| 1e-3, false);
        let ws = analyze_windows(&model, &tr);
        assert!(run_remarks(&model, &tr, &ws).is_empty());
    }

    #[test]
    fn rotors_in_exact_step_over_the_whole_run_are_named() {
        let (model, tr) = synthetic(|_| 1e-3, true);
        let ws = analyze_windows(&model, &tr);
        let r = run_remarks(&model, &tr, &ws);
        assert!(
            r.iter()
                .any(|m| m.starts_with("rotors 1 and 2 keep phi_1 - phi_2 = 0.000 deg")),
            "{r:?}"
        );
    }

    #[test]
    fn default_window_rule() {
        assert_eq!(steady_window(3.0, 30.0, None), [26.0, 30.0]);
        assert_eq!(steady_window(27.0, 30.0, None), [28.5, 30.0]);
        assert_eq!(steady_window(0.0, 3.0, Some(10.0)), [0.0, 3.0]);
    }
}
