//! The run: how long, which motors are switched when, how it is integrated and how the steady
//! windows are judged. Validated against its machine ([`crate::Spec::validate`]) and immutable
//! afterwards; a changed run is a new model ([`crate::model::Model::variant`]).

use serde::Serialize;

/// Default output sample rate, Hz.
pub const DEFAULT_SAMPLE_RATE: f64 = 1000.0;
/// Default relative tolerance of `dp54`.
pub const DEFAULT_RTOL_DP54: f64 = 1e-9;
/// Default relative tolerance of `dop853` (the default method): at 1e-10 it is at least as
/// accurate over a whole paper-fig9 run as dp54 at 1e-9, with 1.8x fewer evaluations
/// (docs/model.md §3).
pub const DEFAULT_RTOL_DOP853: f64 = 1e-10;
/// Default relative tolerance of `ark436`, chosen by measurement: it keeps the steady-window
/// speeds and phases of both built-in scenarios within 1e-3 r/min and deg of a tight dop853
/// reference with a margin of 2 (at most 7e-5 on `paper-fig9`, 5e-4 on `paper-fig10`; the
/// `paper-fig10` phase after the switch-off is the harder one).
pub const DEFAULT_RTOL_ARK436: f64 = 2e-5;
/// Default fixed step of `rk4`, s.
pub const DEFAULT_RK4_STEP: f64 = 1e-4;
/// Default largest step of the adaptive methods, s.
pub const DEFAULT_MAX_STEP: f64 = 0.01;
/// Default step budget of a whole run.
pub const DEFAULT_MAX_STEPS: u64 = 50_000_000;
/// Default largest phase drift over a steady window for `synchronized`, deg.
pub const DEFAULT_MAX_DRIFT_DEG: f64 = 5.0;
/// Default largest peak-to-peak phase spread over a steady window for `synchronized`, deg.
pub const DEFAULT_MAX_SPREAD_DEG: f64 = 90.0;

/// A switching event.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SwitchEvent {
    /// Time, s.
    #[serde(rename = "t_s")]
    pub t: f64,
    /// Motor index.
    pub motor: usize,
    /// Supply on (true) or inverter output disabled (false).
    pub on: bool,
}

/// Integration method.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Method {
    /// Dormand–Prince 5(4) with step control and dense output.
    Dp54,
    /// Dormand–Prince 8(5,3) with step control and 7th-order dense output.
    Dop853,
    /// Classical fixed-step Runge–Kutta 4 (test oracle).
    Rk4,
    /// Kennedy & Carpenter's IMEX pair `ARK4(3)6L[2]SA` with the motors' electrical states (induction fluxes, DC armature currents) implicit, step
    /// control and order-3 dense output.
    Ark436,
}

/// Integrator settings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct SolverOptions {
    /// Method.
    pub method: Method,
    /// Relative tolerance.
    pub rtol: f64,
    /// Fixed step of rk4, s.
    pub step: f64,
    /// Largest adaptive step, s.
    pub max_step: f64,
    /// Step budget.
    pub max_steps: u64,
}

/// Steady-window analysis settings.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct AnalysisOptions {
    /// Window length, s; `None` means the default rule (4 s, or half a shorter interval).
    pub window: Option<f64>,
    /// Largest phase drift over the window for `synchronized`, deg.
    pub max_drift_deg: f64,
    /// Largest peak-to-peak phase spread over the window for `synchronized`, deg.
    pub max_spread_deg: f64,
}

/// The validated run settings.
#[derive(Debug, Clone, Serialize)]
pub struct Run {
    /// The work budget.
    pub(super) limits: Limits,
    pub(super) duration: f64,
    pub(super) sample_interval: f64,
    pub(super) schedule: Vec<SwitchEvent>,
    pub(super) solver: SolverOptions,
    pub(super) analysis: AnalysisOptions,
    /// Number of motors of the machine (for [`Run::motors_on_at`]).
    pub(super) n_motors: usize,
}

impl Run {
    /// The work budget (`[limits]`).
    pub fn limits(&self) -> &Limits {
        &self.limits
    }
    /// Simulated time, s.
    pub fn duration(&self) -> f64 {
        self.duration
    }
    /// Output sample interval, s.
    pub fn sample_interval(&self) -> f64 {
        self.sample_interval
    }
    /// Number of output samples of a whole run (both ends included).
    pub fn n_samples(&self) -> usize {
        (self.duration / self.sample_interval + 1e-9).floor() as usize + 1
    }
    /// Switching events sorted by time (stable for equal times).
    pub fn schedule(&self) -> &[SwitchEvent] {
        &self.schedule
    }
    /// Integrator settings.
    pub fn solver(&self) -> &SolverOptions {
        &self.solver
    }
    /// Steady-window analysis settings.
    pub fn analysis(&self) -> &AnalysisOptions {
        &self.analysis
    }
    /// The schedule's distinct event times in (0, duration), sorted: interval boundaries.
    pub fn event_times(&self) -> Vec<f64> {
        let mut ts: Vec<f64> = self
            .schedule
            .iter()
            .map(|e| e.t)
            .filter(|&t| t > 0.0 && t < self.duration)
            .collect();
        ts.dedup();
        ts
    }
    /// The schedule's intervals [t0, t1] from 0 to the duration (bounded by
    /// [`Self::event_times`]), each with the motors on during it (events at t0 applied, as
    /// [`Self::motors_on_at`]), in one pass over the schedule (no search per interval, which
    /// would cost events x intervals).
    pub fn intervals(&self) -> Vec<([f64; 2], Vec<bool>)> {
        let mut bounds = vec![0.0];
        bounds.extend(self.event_times());
        bounds.push(self.duration);
        // Applied in time order, events of one time in the schedule's order.
        let mut order: Vec<usize> = (0..self.schedule.len()).collect();
        order.sort_by(|&a, &b| self.schedule[a].t.total_cmp(&self.schedule[b].t));
        let mut on = vec![false; self.n_motors];
        let mut next = 0;
        bounds
            .windows(2)
            .map(|iv| {
                while let Some(e) = order.get(next).map(|&k| &self.schedule[k]) {
                    if e.t > iv[0] {
                        break;
                    }
                    on[e.motor] = e.on;
                    next += 1;
                }
                ([iv[0], iv[1]], on.clone())
            })
            .collect()
    }

    /// Each distinct motor configuration of the schedule with every interval that holds it,
    /// in order of first appearance ([`Self::intervals`]; a hash of the configurations, so that
    /// many configurations cost no search among them).
    pub fn configurations(&self) -> Vec<(Vec<bool>, Vec<[f64; 2]>)> {
        let mut index: std::collections::HashMap<Vec<bool>, usize> = Default::default();
        let mut out: Vec<(Vec<bool>, Vec<[f64; 2]>)> = vec![];
        for (iv, on) in self.intervals() {
            match index.get(&on) {
                Some(&k) => out[k].1.push(iv),
                None => {
                    index.insert(on.clone(), out.len());
                    out.push((on, vec![iv]));
                }
            }
        }
        out
    }

    /// Which motors are on during the interval that starts at `t` (events at `t` applied).
    pub fn motors_on_at(&self, t: f64) -> Vec<bool> {
        let mut on = vec![false; self.n_motors];
        for e in &self.schedule {
            if e.t <= t {
                on[e.motor] = e.on;
            }
        }
        on
    }
}

/// Default budget of a run's estimated computing time, s (docs/limits.md).
pub const DEFAULT_MAX_SECONDS: f64 = 300.0;
/// Default budget of a run's estimated sample memory, MB (docs/limits.md).
pub const DEFAULT_MAX_MEMORY_MB: f64 = 4096.0;
/// Largest gravity accepted without `limits.any_gravity`, m/s^2 (twice Earth's).
pub const MAX_GRAVITY: f64 = 2.0 * 9.81;

/// The work budget of a run (`[limits]`, docs/limits.md).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Limits {
    /// Run even when the estimate exceeds the budget.
    pub allow_long: bool,
    /// Budget of the estimated computing time, s.
    pub max_seconds: f64,
    /// Budget of the estimated sample memory, MB.
    pub max_memory_mb: f64,
    /// Gravity beyond [`MAX_GRAVITY`] accepted.
    pub any_gravity: bool,
}
