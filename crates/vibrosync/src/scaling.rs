//! How the cost grows with what grows: the engine of `vibrosync bench --scaling`
//! (docs/performance.md §11).
//!
//! Four curves, each point timed in one process and repeated:
//!
//! - **duration**: `paper-fig9`'s machine with both motors on from t = 0 for the whole run
//!   (rotor 2 starting at 0.3 rad, as in the `paper-regions` sweep), simulated for 10 s .. 1 h
//!   at the fast setting of `vibrosync bench` ([`crate::bench::FAST_METHOD`], rtol
//!   [`crate::bench::FAST_RTOL`], largest step [`crate::bench::FAST_MAX_STEP`]), the physical
//!   state only, every state sampled at the scenario's 1 kHz;
//! - **rotors**: 1 .. 16 rotors, each with its own dynamic motor, spread along the axis
//!   ([`rotors_spec`]), the same setting and output, 10 s;
//! - **sweep_theory**: the `paper-regions` sweep's (r_psi, eta) plane refined to n points, the
//!   averaged theory only, through [`crate::sweep::run`] in memory with its default thread
//!   count;
//! - **sweep_simulation**: the same grid with theory and simulation (`compute = "both"`), each
//!   point a short run ([`Grids::sweep_simulation_duration_s`]) at the sweep's own solver setting
//!   (the scenario's: `paper-fig9` sets none, so dop853 at rtol 1e-10, largest step 10 ms).
//!
//! A run of the first two curves is never held in memory as a whole: its samples are handed,
//! as the integrator produces them, to a sink of constant size (the sample count and the last
//! sample), the way `bench` records them but without keeping them. The wall time is measured
//! around the integration and that sink; the sweeps' around [`crate::sweep::run`].
//! "Linear" is a number: [`fit`] is the least-squares slope of log(cost) against log(size).

use crate::bench::{median, FAST_MAX_STEP, FAST_METHOD, FAST_RTOL};
use crate::dynamics::Dynamics;
use crate::error::{Error, FieldError, Result};
use crate::integrator::Stats;
use crate::model::{Method, Model};
use crate::simulate::{integrator_for, run_schedule};
use crate::spec::{LimitsSpec, MotorSpec, SolverSpec, Spec, SwitchSpec};
use crate::sweep::{self, Plan, RunOptions, Silent, SweepSpec};
use serde::Serialize;
use std::time::Instant;

/// Largest number of repetitions of one point.
pub const MAX_REPEAT: usize = 1000;
/// A sweep point whose first run took longer than this, s, is not repeated.
pub const SWEEP_REPEAT_LIMIT_S: f64 = 10.0;

/// The sizes measured on each curve.
#[derive(Debug, Clone, Serialize)]
pub struct Grids {
    /// Simulated durations of the duration curve, s.
    pub durations_s: Vec<f64>,
    /// Rotor counts of the rotors curve.
    pub rotors: Vec<usize>,
    /// Simulated duration of every run of the rotors curve, s.
    pub rotors_duration_s: f64,
    /// Point counts of the theory-only sweep curve.
    pub sweep_theory_points: Vec<usize>,
    /// Point counts of the sweep curve with simulation.
    pub sweep_simulation_points: Vec<usize>,
    /// Simulated duration of every point of the sweep with simulation, s.
    pub sweep_simulation_duration_s: f64,
}

impl Grids {
    /// The full measurement (docs/performance.md §11: about 5 minutes on a 2-core machine).
    pub fn full() -> Grids {
        Grids {
            durations_s: vec![10.0, 30.0, 100.0, 300.0, 1000.0, 3600.0],
            rotors: vec![1, 2, 4, 6, 8, 9, 12, 16],
            rotors_duration_s: 10.0,
            sweep_theory_points: vec![100, 300, 1000, 3000, 10_000, 100_000],
            sweep_simulation_points: vec![100, 300, 1000, 3000, 10_000],
            sweep_simulation_duration_s: 2.0,
        }
    }

    /// Every grid shrunk, for a test of the machinery (seconds, not minutes).
    pub fn quick() -> Grids {
        Grids {
            durations_s: vec![5.0, 10.0, 20.0, 40.0],
            rotors: vec![1, 2, 9],
            rotors_duration_s: 1.0,
            sweep_theory_points: vec![20, 40, 80],
            sweep_simulation_points: vec![4, 8],
            sweep_simulation_duration_s: 0.5,
        }
    }

    /// The grids in words, for the output.
    pub fn describe(&self) -> Vec<String> {
        let list = |v: Vec<String>| v.join(", ");
        vec![
            format!(
                "duration: paper-fig9's machine, both motors on from t = 0 for the whole run, \
                 {} s; {} at rtol {:e}, max step {} s; all states at 1 kHz into a constant-size \
                 sink",
                list(self.durations_s.iter().map(|d| d.to_string()).collect()),
                method_name(FAST_METHOD),
                FAST_RTOL,
                FAST_MAX_STEP
            ),
            format!(
                "rotors: {} rotors, each with its own dynamic motor, {} s each, same setting \
                 and sink",
                list(self.rotors.iter().map(|n| n.to_string()).collect()),
                self.rotors_duration_s
            ),
            format!(
                "sweep_theory: {} points of the paper-regions (r_psi, eta) plane, theory only",
                list(
                    self.sweep_theory_points
                        .iter()
                        .map(|n| n.to_string())
                        .collect()
                )
            ),
            format!(
                "sweep_simulation: {} points, theory and simulation of {} s each (the sweep's \
                 solver: {}); a smaller largest count than the theory curve's, to keep the \
                 measurement to minutes",
                list(
                    self.sweep_simulation_points
                        .iter()
                        .map(|n| n.to_string())
                        .collect()
                ),
                self.sweep_simulation_duration_s,
                sweep_solver(self.sweep_simulation_duration_s)
            ),
        ]
    }
}

/// The solver setting of the sweep's simulations in words: that of its first point's
/// scenario (the sweep sets none of its own).
fn sweep_solver(duration: f64) -> String {
    let plan = match sweep_plan(1, "both", duration) {
        Ok(p) => p,
        Err(e) => return format!("unknown: {e}"),
    };
    match plan.model(&plan.values(0)) {
        Ok(m) => {
            let s = m.run().solver();
            format!(
                "{}, rtol {:e}, max step {} s",
                method_name(s.method),
                s.rtol,
                s.max_step
            )
        }
        Err(e) => format!("unknown: {e}"),
    }
}

fn method_name(m: Method) -> &'static str {
    match m {
        Method::Dp54 => "dp54",
        Method::Dop853 => "dop853",
        Method::Rk4 => "rk4",
        Method::Ark436 => "ark436",
    }
}

/// The curves.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Curve {
    /// Wall time against simulated duration.
    Duration,
    /// Wall time against the number of rotors.
    Rotors,
    /// Sweep time against points, theory only.
    SweepTheory,
    /// Sweep time against points, theory and simulation.
    SweepSimulation,
}

impl Curve {
    /// Every curve, in the order measured.
    pub const ALL: [Curve; 4] = [
        Curve::Duration,
        Curve::Rotors,
        Curve::SweepTheory,
        Curve::SweepSimulation,
    ];

    /// The name in the table (`duration`, `rotors`, `sweep_theory`, `sweep_simulation`).
    pub fn name(self) -> &'static str {
        match self {
            Curve::Duration => "duration",
            Curve::Rotors => "rotors",
            Curve::SweepTheory => "sweep_theory",
            Curve::SweepSimulation => "sweep_simulation",
        }
    }

    /// What `x` is on this curve, with its unit.
    pub fn x_meaning(self) -> &'static str {
        match self {
            Curve::Duration => "simulated duration, s",
            Curve::Rotors => "rotors",
            Curve::SweepTheory | Curve::SweepSimulation => "sweep points",
        }
    }
}

/// One measured point of a curve. Numbers a curve does not have are `None` (empty in the CSV).
#[derive(Debug, Clone, Serialize)]
pub struct Row {
    /// The curve.
    pub curve: Curve,
    /// The size: simulated duration (s), rotors, or sweep points.
    pub x: f64,
    /// Timed runs of this point.
    pub runs: usize,
    /// Median wall time of one run, s.
    pub wall_s_median: f64,
    /// Shortest wall time, s.
    pub wall_s_min: f64,
    /// Every run's wall time, s.
    pub wall_s: Vec<f64>,
    /// Median CPU time of one run, s: the measuring thread's for the simulation curves, the
    /// whole process's for the sweeps (every worker); `None` where the system does not tell
    /// (Unix clocks only). A CPU time below the wall time
    /// (below threads x wall time for a sweep) is time spent waiting for a core.
    pub cpu_s_median: Option<f64>,
    /// Right-hand-side evaluations of one run (simulation curves).
    pub rhs_evaluations: Option<u64>,
    /// Accepted steps of one run.
    pub steps: Option<u64>,
    /// Rejected steps of one run.
    pub rejected: Option<u64>,
    /// States integrated.
    pub states: Option<usize>,
    /// Samples handed to the sink per run.
    pub samples: Option<u64>,
    /// Simulated time of one run (duration and rotors) or of one sweep point, s.
    pub simulated_s: f64,
    /// Evaluations per simulated second.
    pub evaluations_per_simulated_s: Option<f64>,
    /// Median wall time per simulated second, ms.
    pub wall_ms_per_simulated_s: Option<f64>,
    /// Median wall time per evaluation, all-in (integrator and sink included), ns.
    pub ns_per_evaluation: Option<f64>,
    /// Median CPU time per evaluation, ns (where the CPU time is known): the cost without the
    /// time spent waiting for a core on a loaded machine.
    pub cpu_ns_per_evaluation: Option<f64>,
    /// Points per second of wall time (sweeps), by the median.
    pub points_per_s: Option<f64>,
    /// Points whose status is not `ok` (sweeps).
    pub failed_points: Option<usize>,
    /// Threads of the sweep (sweeps).
    pub threads: Option<usize>,
}

/// CSV header of [`Row::csv`].
pub const CSV_HEADER: &str =
    "curve,x,runs,wall_s_median,wall_s_min,cpu_s_median,rhs_evaluations,steps,\
rejected,states,samples,simulated_s,evaluations_per_simulated_s,wall_ms_per_simulated_s,\
ns_per_evaluation,cpu_ns_per_evaluation,points_per_s,failed_points,threads";

impl Row {
    /// The row of the table, in the columns of [`CSV_HEADER`].
    pub fn csv(&self) -> String {
        fn o<T: ToString>(v: Option<T>) -> String {
            v.map(|v| v.to_string()).unwrap_or_default()
        }
        [
            self.curve.name().to_string(),
            self.x.to_string(),
            self.runs.to_string(),
            self.wall_s_median.to_string(),
            self.wall_s_min.to_string(),
            o(self.cpu_s_median),
            o(self.rhs_evaluations),
            o(self.steps),
            o(self.rejected),
            o(self.states),
            o(self.samples),
            self.simulated_s.to_string(),
            o(self.evaluations_per_simulated_s),
            o(self.wall_ms_per_simulated_s),
            o(self.ns_per_evaluation),
            o(self.cpu_ns_per_evaluation),
            o(self.points_per_s),
            o(self.failed_points),
            o(self.threads),
        ]
        .join(",")
    }
}

/// A fitted power law y = c x^slope over some points of a curve.
#[derive(Debug, Clone, Serialize)]
pub struct Fit {
    /// The curve.
    pub curve: Curve,
    /// The quantity fitted (`wall_s_median`, `cpu_s_median`, `rhs_evaluations`,
    /// `ns_per_evaluation`, `cpu_ns_per_evaluation`).
    pub quantity: &'static str,
    /// Which points: `all`, or `upper half` (the larger half of the sizes, where fixed costs
    /// no longer count).
    pub points: &'static str,
    /// Smallest and largest size fitted.
    pub x_range: [f64; 2],
    /// The least-squares slope of log10(y) against log10(x): 1 is linear.
    pub slope: f64,
}

/// The least-squares slope of log10(y) against log10(x) over the points where both are
/// positive and finite; NaN with fewer than two such points or a single x.
pub fn fit(x: &[f64], y: &[f64]) -> f64 {
    let pts: Vec<(f64, f64)> = x
        .iter()
        .zip(y)
        .filter(|(a, b)| a.is_finite() && b.is_finite() && **a > 0.0 && **b > 0.0)
        .map(|(a, b)| (a.log10(), b.log10()))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p.0).sum::<f64>() / n;
    let my = pts.iter().map(|p| p.1).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p.0 - mx).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p.0 - mx) * (p.1 - my)).sum();
    if sxx == 0.0 {
        return f64::NAN;
    }
    sxy / sxx
}

/// The cost of one evaluation against the number of rotors N fitted as a + b N + c N^2 (least
/// squares over the rotors curve): the linear part is the per-rotor work (motor equations,
/// couplings, the integrator's per-state work), the quadratic part the rotors' coupling through
/// the body (the N x N Schur complement of the mass matrix and its Cholesky factor, whose
/// N^3 / 6 term this fit folds into the others).
#[derive(Debug, Clone, Serialize)]
pub struct RotorCostFit {
    /// The cost fitted: `cpu_ns_per_evaluation` where the CPU time is known, else
    /// `ns_per_evaluation` (wall time).
    pub quantity: &'static str,
    /// a, ns.
    pub constant_ns: f64,
    /// b, ns per rotor.
    pub per_rotor_ns: f64,
    /// c, ns per rotor squared.
    pub per_rotor_pair_ns: f64,
    /// The largest N fitted.
    pub largest_rotors: f64,
    /// c N^2 / (a + b N + c N^2) at the largest N: the share of the quadratic term there.
    pub quadratic_share_at_largest: f64,
}

/// [`RotorCostFit`] of (N, ns per evaluation); `None` with fewer than three distinct N or a
/// singular system.
pub fn rotor_cost_fit(n: &[f64], ns: &[f64]) -> Option<RotorCostFit> {
    let pts: Vec<(f64, f64)> = n
        .iter()
        .zip(ns)
        .filter(|(a, b)| a.is_finite() && b.is_finite())
        .map(|(a, b)| (*a, *b))
        .collect();
    let mut distinct: Vec<f64> = pts.iter().map(|p| p.0).collect();
    distinct.sort_by(f64::total_cmp);
    distinct.dedup();
    if distinct.len() < 3 {
        return None;
    }
    // Normal equations of [1, N, N^2].
    let mut m = [[0.0f64; 4]; 3];
    for &(x, y) in &pts {
        let v = [1.0, x, x * x];
        for i in 0..3 {
            for j in 0..3 {
                m[i][j] += v[i] * v[j];
            }
            m[i][3] += v[i] * y;
        }
    }
    // Gaussian elimination with partial pivoting.
    for c in 0..3 {
        let p = (c..3).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))?;
        m.swap(c, p);
        if m[c][c].abs() < 1e-300 {
            return None;
        }
        let pivot = m[c];
        for (r, row) in m.iter_mut().enumerate() {
            if r != c {
                let f = row[c] / pivot[c];
                for (v, p) in row.iter_mut().zip(&pivot).skip(c) {
                    *v -= f * p;
                }
            }
        }
    }
    let (a, b, c) = (m[0][3] / m[0][0], m[1][3] / m[1][1], m[2][3] / m[2][2]);
    let big = distinct[distinct.len() - 1];
    let total = a + b * big + c * big * big;
    Some(RotorCostFit {
        quantity: "ns_per_evaluation",
        constant_ns: a,
        per_rotor_ns: b,
        per_rotor_pair_ns: c,
        largest_rotors: big,
        quadratic_share_at_largest: c * big * big / total,
    })
}

/// What `vibrosync bench --scaling` reports.
#[derive(Debug, Clone, Serialize)]
pub struct Report {
    /// Repetitions asked for (a sweep point over [`SWEEP_REPEAT_LIMIT_S`] runs once).
    pub repeat: usize,
    /// The grids.
    pub grids: Grids,
    /// The grids and settings in words.
    pub notes: Vec<String>,
    /// Every measured point, curve by curve.
    pub rows: Vec<Row>,
    /// The fitted slopes.
    pub fits: Vec<Fit>,
    /// The cost of one evaluation against the rotors as a + b N + c N^2.
    pub rotor_cost: Option<RotorCostFit>,
}

/// The fast setting of `bench` written into a scenario, with the work budget lifted (the
/// step budget `solver.max_steps` still applies): an hour's run is long by design, and its
/// samples are not kept.
fn fast_setting(spec: &mut Spec) {
    spec.solver = Some(SolverSpec {
        method: Some(method_name(FAST_METHOD).into()),
        rtol: Some(FAST_RTOL),
        max_step: Some(FAST_MAX_STEP),
        ..spec.solver.clone().unwrap_or_default()
    });
    spec.limits = Some(LimitsSpec {
        allow_long: Some(true),
        ..spec.limits.clone().unwrap_or_default()
    });
}

fn paper_fig9() -> Result<Spec> {
    crate::scenarios::builtin("paper-fig9")
}

/// The duration curve's scenario: `paper-fig9` with both motors on from t = 0 for `duration`
/// s, rotor 2 starting at 0.3 rad, at the fast setting.
pub fn duration_spec(duration: f64) -> Result<Spec> {
    let mut spec = paper_fig9()?;
    spec.name = Some(format!("paper-fig9-both-on-{duration}s"));
    spec.duration = duration;
    spec.rotors[1].initial_angle = Some(0.3);
    spec.schedule = spec
        .motors
        .iter()
        .map(|m| SwitchSpec {
            t: 0.0,
            motor: m.name.clone(),
            action: "on".into(),
        })
        .collect();
    fast_setting(&mut spec);
    Ok(spec)
}

/// The N-rotor machine (as in the kernel benchmarks): `paper-fig9`'s body with N identical
/// rotors of its rotor 1 (co-rotating), spread evenly along the axis with r_psi from -0.6 to
/// 0.6 (one rotor: r_psi = 0; N = 2 is the paper's geometry), rotor k starting at 0.3 k rad,
/// each driven by its own dynamic motor with motor1's parameters, all switched on at t = 0;
/// `duration` s at the fast setting. The body's mass and inertias are the paper's, so the
/// excitation grows with N.
pub fn rotors_spec(n: usize, duration: f64) -> Result<Spec> {
    let mut spec = paper_fig9()?;
    spec.name = Some(format!("paper-fig9-{n}-rotors"));
    spec.description = None;
    spec.duration = duration;
    let rotor = spec.rotors[0].clone();
    let motor = spec.motors[0].clone();
    let name = |k: usize| format!("motor{}", k + 1);
    spec.rotors = (0..n)
        .map(|k| {
            let mut r = rotor.clone();
            r.axial_r_psi = Some(if n == 1 {
                0.0
            } else {
                -0.6 + 1.2 * k as f64 / (n - 1) as f64
            });
            r.position = None;
            r.initial_angle = Some(0.3 * k as f64);
            r.initial_speed = None;
            r.motor = name(k);
            r
        })
        .collect();
    spec.motors = (0..n)
        .map(|k| MotorSpec {
            name: name(k),
            model: Some("dynamic".into()),
            ..motor.clone()
        })
        .collect();
    spec.schedule = (0..n)
        .map(|k| SwitchSpec {
            t: 0.0,
            motor: name(k),
            action: "on".into(),
        })
        .collect();
    fast_setting(&mut spec);
    Ok(spec)
}

/// The two largest factors a x b = n with b <= a as close as possible (a grid of exactly n
/// points, as square as n allows).
fn grid_shape(n: usize) -> (usize, usize) {
    let mut b = (n as f64).sqrt().floor() as usize;
    while b > 1 && !n.is_multiple_of(b) {
        b -= 1;
    }
    let b = b.max(1);
    (n / b, b)
}

/// The sweep of `n` points: the `paper-regions` sweep (r_psi 0.2 .. 2.1, eta 0.5 .. 1, both
/// motors on from t = 0) with its axes refined to a x b = n points (as square as n allows,
/// r_psi the longer axis), `compute` (`theory` or `both`) and `duration` s per point.
pub fn sweep_plan(n: usize, compute: &str, duration: f64) -> std::result::Result<Plan, String> {
    let text = sweep::builtin_text("paper-regions").ok_or("paper-regions is not built in")?;
    let mut spec = SweepSpec::from_toml(text).map_err(|e| e.to_string())?;
    let (a, b) = grid_shape(n);
    spec.name = Some(format!("scaling-{compute}-{n}"));
    spec.compute = Some(compute.into());
    spec.overrides
        .get_or_insert_with(Default::default)
        .insert("duration".into(), toml::Value::Float(duration));
    for axis in &mut spec.axes {
        axis.count = Some(if axis.path == "r_psi" { a } else { b } as u32);
    }
    Plan::new(&spec, None).map_err(|e| e.to_string())
}

/// A CPU clock of `clock_gettime`, s; `None` where the system does not tell.
#[cfg(unix)]
fn cpu_clock(id: libc::clockid_t) -> Option<f64> {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec for the duration of the call.
    let rc = unsafe { libc::clock_gettime(id, &mut ts) };
    (rc == 0).then_some(ts.tv_sec as f64 + ts.tv_nsec as f64 * 1e-9)
}

/// CPU time of the calling thread, s (`CLOCK_THREAD_CPUTIME_ID`, ns resolution); `None`
/// where the system does not tell.
pub fn thread_cpu_s() -> Option<f64> {
    #[cfg(unix)]
    {
        cpu_clock(libc::CLOCK_THREAD_CPUTIME_ID)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

/// CPU time of the whole process, every thread (ended ones included), s
/// (`CLOCK_PROCESS_CPUTIME_ID`); `None` where the system does not tell.
pub fn process_cpu_s() -> Option<f64> {
    #[cfg(unix)]
    {
        cpu_clock(libc::CLOCK_PROCESS_CPUTIME_ID)
    }
    #[cfg(not(unix))]
    {
        None
    }
}

fn elapsed(a: Option<f64>, b: Option<f64>) -> Option<f64> {
    Some(b? - a?)
}

/// One timed run of a curve's scenario: the counters, the samples handed to the sink, the
/// wall time and the thread's CPU time, s.
fn timed_run(dynamics: &Dynamics<'_>) -> Result<(Stats, u64, f64, Option<f64>)> {
    let mut integ = integrator_for(dynamics.model.run().solver());
    let mut samples = 0u64;
    let mut last = vec![0.0; dynamics.layout.len];
    let mut last_t = f64::NAN;
    // The CPU clock is read inside the wall clock's interval.
    let t0 = Instant::now();
    let c0 = thread_cpu_s();
    run_schedule(dynamics, integ.as_mut(), &mut |t, y, _| {
        samples += 1;
        last_t = t;
        last.copy_from_slice(y);
    })?;
    let cpu = elapsed(c0, thread_cpu_s());
    let wall = t0.elapsed().as_secs_f64();
    let expected = dynamics.model.run().n_samples() as u64;
    if samples != expected || !last.iter().all(|v| v.is_finite()) {
        return Err(Error::Integration {
            t: last_t,
            reason: format!(
                "the scaling run handed {samples} samples of {expected} to its sink, or a \
                 non-finite state"
            ),
        });
    }
    Ok((integ.stats(), samples, wall, cpu))
}

/// The points of a simulation curve, `(x, model)`: `repeat` rounds, each timing one run of
/// every point in size order, so that a change of the machine's load over the measurement
/// falls on every size alike (the ratios between sizes are measured side by side).
fn simulation_rows(curve: Curve, cases: &[(f64, Model)], repeat: usize) -> Result<Vec<Row>> {
    let dynamics: Vec<Dynamics<'_>> = cases
        .iter()
        .map(|(_, m)| Dynamics::with_energy(m, false))
        .collect();
    let mut walls = vec![Vec::with_capacity(repeat); cases.len()];
    let mut cpus = vec![Vec::with_capacity(repeat); cases.len()];
    let mut stats = vec![(Stats::default(), 0u64); cases.len()];
    for _ in 0..repeat {
        for (k, d) in dynamics.iter().enumerate() {
            let (s, n, w, c) = timed_run(d)?;
            stats[k] = (s, n);
            walls[k].push(w);
            cpus[k].extend(c);
        }
    }
    let mut rows = Vec::new();
    for (k, (x, model)) in cases.iter().enumerate() {
        let (st, samples) = stats[k];
        let med = median(&walls[k]);
        let d = model.run().duration();
        let ev = st.rhs_evaluations;
        rows.push(Row {
            curve,
            x: *x,
            runs: repeat,
            wall_s_median: med,
            wall_s_min: walls[k].iter().copied().fold(f64::INFINITY, f64::min),
            wall_s: walls[k].clone(),
            cpu_s_median: (cpus[k].len() == repeat).then(|| median(&cpus[k])),
            rhs_evaluations: Some(ev),
            steps: Some(st.steps),
            rejected: Some(st.rejected_steps),
            states: Some(dynamics[k].layout.len),
            samples: Some(samples),
            simulated_s: d,
            evaluations_per_simulated_s: Some(ev as f64 / d),
            wall_ms_per_simulated_s: Some(med * 1e3 / d),
            ns_per_evaluation: Some(med * 1e9 / ev.max(1) as f64),
            cpu_ns_per_evaluation: (cpus[k].len() == repeat)
                .then(|| median(&cpus[k]) * 1e9 / ev.max(1) as f64),
            points_per_s: None,
            failed_points: None,
            threads: None,
        });
    }
    Ok(rows)
}

/// A sweep point: timed runs of the sweep of `n` points (the first always; more, up to
/// `repeat`, while the first took at most [`SWEEP_REPEAT_LIMIT_S`]).
fn sweep_row(curve: Curve, n: usize, duration: f64, repeat: usize) -> Result<Row> {
    let compute = if curve == Curve::SweepTheory {
        "theory"
    } else {
        "both"
    };
    let bad = |e: String| {
        Error::InvalidSettings(vec![FieldError {
            path: format!("{} sweep of {n} points", curve.name()),
            value: compute.into(),
            rule: format!("must run: {e}"),
        }])
    };
    let plan = sweep_plan(n, compute, duration).map_err(bad)?;
    let mut walls = Vec::new();
    let mut cpus = Vec::new();
    let mut failed = 0;
    while walls.len() < repeat {
        let t0 = Instant::now();
        let c0 = process_cpu_s();
        let r =
            sweep::run(&plan, &RunOptions::default(), &Silent).map_err(|e| bad(e.to_string()))?;
        cpus.extend(elapsed(c0, process_cpu_s()));
        walls.push(t0.elapsed().as_secs_f64());
        let status = r.table.texts("status").unwrap_or_default();
        if status.len() != n {
            return Err(bad(format!("{} rows instead of {n}", status.len())));
        }
        failed = status.iter().filter(|s| *s != "ok").count();
        if walls[0] > SWEEP_REPEAT_LIMIT_S {
            break;
        }
    }
    let med = median(&walls);
    Ok(Row {
        curve,
        x: n as f64,
        runs: walls.len(),
        wall_s_median: med,
        wall_s_min: walls.iter().copied().fold(f64::INFINITY, f64::min),
        cpu_s_median: (cpus.len() == walls.len()).then(|| median(&cpus)),
        wall_s: walls,
        rhs_evaluations: None,
        steps: None,
        rejected: None,
        states: None,
        samples: None,
        simulated_s: if curve == Curve::SweepSimulation {
            duration
        } else {
            0.0
        },
        evaluations_per_simulated_s: None,
        wall_ms_per_simulated_s: None,
        ns_per_evaluation: None,
        cpu_ns_per_evaluation: None,
        points_per_s: Some(n as f64 / med),
        failed_points: Some(failed),
        threads: Some(rayon::current_num_threads()),
    })
}

/// Checks the grids and the repetitions: every violated rule with its setting and value.
pub fn validate(grids: &Grids, repeat: usize) -> Result<()> {
    let mut bad = Vec::new();
    if !(1..=MAX_REPEAT).contains(&repeat) {
        bad.push(FieldError {
            path: "repeat".into(),
            value: repeat.to_string(),
            rule: format!("must lie within [1, {MAX_REPEAT}]"),
        });
    }
    for (k, d) in grids.durations_s.iter().enumerate() {
        if !(d.is_finite() && (0.01..=86_400.0).contains(d)) {
            bad.push(FieldError {
                path: format!("durations_s[{k}]"),
                value: d.to_string(),
                rule: "must lie within [0.01, 86400] s".into(),
            });
        }
    }
    for (k, n) in grids.rotors.iter().enumerate() {
        if !(1..=64).contains(n) {
            bad.push(FieldError {
                path: format!("rotors[{k}]"),
                value: n.to_string(),
                rule: "must lie within [1, 64]".into(),
            });
        }
    }
    for (what, v) in [
        ("sweep_theory_points", &grids.sweep_theory_points),
        ("sweep_simulation_points", &grids.sweep_simulation_points),
    ] {
        for (k, n) in v.iter().enumerate() {
            if !(1..=sweep::description::MAX_POINTS).contains(n) {
                bad.push(FieldError {
                    path: format!("{what}[{k}]"),
                    value: n.to_string(),
                    rule: format!("must lie within [1, {}]", sweep::description::MAX_POINTS),
                });
            }
        }
    }
    for (what, d) in [
        ("rotors_duration_s", grids.rotors_duration_s),
        (
            "sweep_simulation_duration_s",
            grids.sweep_simulation_duration_s,
        ),
    ] {
        if !(d.is_finite() && (0.01..=3600.0).contains(&d)) {
            bad.push(FieldError {
                path: what.into(),
                value: d.to_string(),
                rule: "must lie within [0.01, 3600] s".into(),
            });
        }
    }
    if bad.is_empty() {
        Ok(())
    } else {
        Err(Error::InvalidSettings(bad))
    }
}

/// The fitted slopes of the rows: wall time of every curve over all its points and over the
/// larger half of its sizes; evaluations of the duration and rotors curves; the cost per
/// evaluation of the rotors curve.
pub fn fits(rows: &[Row]) -> Vec<Fit> {
    let mut out = Vec::new();
    for curve in Curve::ALL {
        let mut r: Vec<&Row> = rows.iter().filter(|r| r.curve == curve).collect();
        r.sort_by(|a, b| a.x.total_cmp(&b.x));
        if r.len() < 2 {
            continue;
        }
        let upper = &r[r.len() / 2..];
        let upper = if upper.len() < 2 {
            &r[r.len() - 2..]
        } else {
            upper
        };
        let mut push = |quantity: &'static str, points: &'static str, rs: &[&Row]| {
            let y: Vec<f64> = rs
                .iter()
                .map(|r| match quantity {
                    "wall_s_median" => r.wall_s_median,
                    "cpu_s_median" => r.cpu_s_median.unwrap_or(f64::NAN),
                    "rhs_evaluations" => r.rhs_evaluations.map_or(f64::NAN, |v| v as f64),
                    "cpu_ns_per_evaluation" => r.cpu_ns_per_evaluation.unwrap_or(f64::NAN),
                    _ => r.ns_per_evaluation.unwrap_or(f64::NAN),
                })
                .collect();
            let x: Vec<f64> = rs.iter().map(|r| r.x).collect();
            out.push(Fit {
                curve,
                quantity,
                points,
                x_range: [x[0], x[x.len() - 1]],
                slope: fit(&x, &y),
            });
        };
        push("wall_s_median", "all", &r);
        push("wall_s_median", "upper half", upper);
        push("cpu_s_median", "all", &r);
        if matches!(curve, Curve::Duration | Curve::Rotors) {
            push("rhs_evaluations", "all", &r);
        }
        if curve == Curve::Rotors {
            push("ns_per_evaluation", "all", &r);
            push("ns_per_evaluation", "upper half", upper);
            push("cpu_ns_per_evaluation", "all", &r);
            push("cpu_ns_per_evaluation", "upper half", upper);
        }
    }
    out
}

/// Measures every curve of `grids`, `repeat` timed runs per point (a sweep point over
/// [`SWEEP_REPEAT_LIMIT_S`] once); `progress` sees each row as it is finished.
pub fn measure(grids: &Grids, repeat: usize, progress: &mut dyn FnMut(&Row)) -> Result<Report> {
    validate(grids, repeat)?;
    let mut rows = Vec::new();
    let cases = grids
        .durations_s
        .iter()
        .map(|&d| Ok((d, duration_spec(d)?.validate()?)))
        .collect::<Result<Vec<_>>>()?;
    for r in simulation_rows(Curve::Duration, &cases, repeat)? {
        progress(&r);
        rows.push(r);
    }
    let cases = grids
        .rotors
        .iter()
        .map(|&n| {
            Ok((
                n as f64,
                rotors_spec(n, grids.rotors_duration_s)?.validate()?,
            ))
        })
        .collect::<Result<Vec<_>>>()?;
    for r in simulation_rows(Curve::Rotors, &cases, repeat)? {
        progress(&r);
        rows.push(r);
    }
    for &n in &grids.sweep_theory_points {
        let r = sweep_row(
            Curve::SweepTheory,
            n,
            grids.sweep_simulation_duration_s,
            repeat,
        )?;
        progress(&r);
        rows.push(r);
    }
    for &n in &grids.sweep_simulation_points {
        let r = sweep_row(
            Curve::SweepSimulation,
            n,
            grids.sweep_simulation_duration_s,
            repeat,
        )?;
        progress(&r);
        rows.push(r);
    }
    let fits = fits(&rows);
    // By the CPU time where every point has it (the machine's load left out), else the wall.
    let rotor_rows: Vec<&Row> = rows.iter().filter(|r| r.curve == Curve::Rotors).collect();
    let by_cpu = rotor_rows.iter().all(|r| r.cpu_ns_per_evaluation.is_some());
    let (n, ns): (Vec<f64>, Vec<f64>) = rotor_rows
        .iter()
        .map(|r| {
            let v = if by_cpu {
                r.cpu_ns_per_evaluation
            } else {
                r.ns_per_evaluation
            };
            (r.x, v.unwrap_or(f64::NAN))
        })
        .unzip();
    let rotor_cost = rotor_cost_fit(&n, &ns).map(|mut f| {
        f.quantity = if by_cpu {
            "cpu_ns_per_evaluation"
        } else {
            "ns_per_evaluation"
        };
        f
    });
    Ok(Report {
        repeat,
        grids: grids.clone(),
        notes: grids.describe(),
        rows,
        fits,
        rotor_cost,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_fit_is_the_exponent_of_a_power_law() {
        let x = [1.0, 10.0, 100.0, 1000.0];
        let lin: Vec<f64> = x.iter().map(|v| 3.0 * v).collect();
        let quad: Vec<f64> = x.iter().map(|v| 0.5 * v * v).collect();
        assert!((fit(&x, &lin) - 1.0).abs() < 1e-12);
        assert!((fit(&x, &quad) - 2.0).abs() < 1e-12);
        // A fixed cost flattens the small end: the slope falls below 1.
        let fixed: Vec<f64> = x.iter().map(|v| 100.0 + v).collect();
        assert!(fit(&x, &fixed) < 0.8);
        // Too few usable points: NaN, never a number that looks measured.
        assert!(fit(&[1.0], &[1.0]).is_nan());
        assert!(fit(&[1.0, 1.0], &[1.0, 2.0]).is_nan());
        assert!(fit(&[1.0, 2.0], &[0.0, f64::NAN]).is_nan());
    }

    #[test]
    fn the_rotor_cost_fit_recovers_a_quadratic_and_its_share() {
        let n = [1.0, 2.0, 4.0, 8.0, 16.0];
        let ns: Vec<f64> = n.iter().map(|x| 50.0 + 100.0 * x + 2.0 * x * x).collect();
        let f = rotor_cost_fit(&n, &ns).unwrap();
        assert!((f.constant_ns - 50.0).abs() < 1e-6, "{f:?}");
        assert!((f.per_rotor_ns - 100.0).abs() < 1e-6, "{f:?}");
        assert!((f.per_rotor_pair_ns - 2.0).abs() < 1e-8, "{f:?}");
        let share = 512.0 / (50.0 + 1600.0 + 512.0);
        assert!((f.quadratic_share_at_largest - share).abs() < 1e-9);
        assert!(rotor_cost_fit(&[1.0, 2.0, 2.0], &[1.0, 2.0, 2.0]).is_none());
    }

    #[test]
    fn the_sweep_grids_have_exactly_the_points_asked_for() {
        for n in [1, 7, 20, 100, 300, 1000, 3000, 10_000, 30_000, 100_000] {
            let (a, b) = grid_shape(n);
            assert_eq!(a * b, n, "{n}");
            assert!(a >= b, "{n}: {a} x {b}");
        }
        assert_eq!(grid_shape(100_000), (400, 250));
        let plan = sweep_plan(300, "theory", 2.0).unwrap();
        assert_eq!(plan.len(), 300);
        assert_eq!(plan.axes[0].values.len(), 20);
        assert_eq!(plan.compute, sweep::Compute::Theory);
    }

    #[test]
    fn the_rotor_machines_have_their_rotors_motors_and_setting() {
        for n in [1, 2, 9, 16] {
            let m = rotors_spec(n, 1.0).unwrap().validate().unwrap();
            assert_eq!(m.machine().rotors().len(), n);
            assert_eq!(m.machine().motors().len(), n);
            let s = m.run().solver();
            assert_eq!(
                (s.method, s.rtol, s.max_step),
                (FAST_METHOD, FAST_RTOL, FAST_MAX_STEP)
            );
        }
    }

    #[test]
    fn bad_grids_are_refused_with_the_setting_and_the_rule() {
        let mut g = Grids::quick();
        g.durations_s[1] = -1.0;
        g.rotors.push(0);
        let e = validate(&g, 0).unwrap_err().to_string();
        for needle in [
            "repeat: must lie within [1, 1000], got 0",
            "durations_s[1]: must lie within [0.01, 86400] s, got -1",
            "rotors[3]: must lie within [1, 64], got 0",
        ] {
            assert!(e.contains(needle), "{needle} in {e}");
        }
    }
}
