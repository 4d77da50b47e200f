//! Passing through the body's resonances: during a start-up (motors switched on with their
//! rotors below the lowest natural frequency) and a run-down (all motors off, the rotors
//! coasting down from above it), the amplitude envelope of G and of every named point against
//! the driving speed, the peak near each natural mode with the speed at the peak, the time
//! spent near each mode, and whether the speed passes the mode at all (a machine captured
//! below a resonance does not: the Sommerfeld effect). Definitions: docs/measured.md §3
//! (eqs. R1–R4).

use crate::dynamics::point_displacement;
use crate::error::Result;
use crate::model::Model;
use crate::simulate::{simulate, SimulationResult, Trajectory};
use crate::units::rpm;
use serde::Serialize;
use std::collections::VecDeque;

/// Half-width of the band around a natural frequency, as a share of it: the driving speed is
/// "near resonance" while |f - f_n| <= BAND f_n (eq. R3).
pub const BAND: f64 = 0.10;
/// The peak near a mode is searched until this many periods of the mode after the speed left
/// its band (the response lags the excitation).
pub const LAG_PERIODS: f64 = 2.0;
/// Duration of the design check's run-down (coast-down from the start-up's speed), s.
pub const RUNDOWN_S: f64 = 15.0;

/// Start-up or run-down.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum PassageKind {
    /// Motors switched on, their rotors accelerating from below the lowest mode.
    StartUp,
    /// All motors off, the rotors coasting down from above the lowest mode.
    RunDown,
}

impl PassageKind {
    /// In words.
    pub fn describe(self) -> &'static str {
        match self {
            PassageKind::StartUp => "start-up",
            PassageKind::RunDown => "run-down",
        }
    }
}

/// The largest envelope amplitude of one point in a time range, where and at which speed.
#[derive(Debug, Clone, Serialize)]
pub struct PointPeak {
    /// `G` or the point's name.
    pub name: String,
    /// Peak of the amplitude envelope (eq. R1), m.
    pub amplitude_m: f64,
    /// Time of the peak, s.
    pub t_s: f64,
    /// Driving speed at the peak (eq. R2), r/min.
    pub speed_rpm: f64,
}

/// The passage through one natural mode.
#[derive(Debug, Clone, Serialize)]
pub struct ModePassage {
    /// Natural frequency of the mode, Hz.
    pub frequency_hz: f64,
    /// The same as a rotor speed, r/min.
    pub resonance_rpm: f64,
    /// The band of eq. R3, r/min.
    pub band_rpm: [f64; 2],
    /// Whether the mode lies within the speeds the passage can reach: for a start-up below the
    /// lowest no-load speed of the driving motors, for a run-down below the speed at its start.
    /// A start-up that does not pass a mode in range is captured below it.
    pub in_range: bool,
    /// Whether the driving speed entered the band.
    pub entered: bool,
    /// Whether it left the band on the far side and stayed there to the end of the interval
    /// (start-up: above, run-down: below; eq. R4).
    pub passed: bool,
    /// Time with the driving speed within the band, s.
    pub time_in_band_s: f64,
    /// Peak of each point (G first) from entering the band to [`LAG_PERIODS`] periods after
    /// leaving it; empty when the band was not entered.
    pub peaks: Vec<PointPeak>,
}

/// One start-up or run-down.
#[derive(Debug, Clone, Serialize)]
pub struct Passage {
    /// Start-up or run-down.
    pub kind: PassageKind,
    /// The schedule interval, s.
    #[serde(rename = "interval_s")]
    pub interval: [f64; 2],
    /// The rotors (1-based) whose mean |speed| is the driving speed.
    pub driving_rotors: Vec<usize>,
    /// Length of the trailing window of the envelope: one period of the lowest mode, s.
    pub envelope_window_s: f64,
    /// Driving speed at the start and at the end of the interval, r/min.
    pub speed_rpm: [f64; 2],
    /// Every mode with a positive frequency, by increasing frequency.
    pub modes: Vec<ModePassage>,
    /// The largest peak of each point over all modes (G first).
    pub peaks: Vec<PointPeak>,
    /// Every mode in range (`in_range`) was passed.
    pub passes_all: bool,
}

impl Passage {
    /// One line: `start-up [0, 3] s: G peak 1.23 mm at 260 r/min; 4.20 Hz passed (0.05 s near it)`.
    pub fn describe(&self) -> String {
        let g = self
            .peaks
            .iter()
            .max_by(|a, b| a.amplitude_m.total_cmp(&b.amplitude_m))
            .map(|p| {
                format!(
                    "{} peak {:.3} mm at {:.0} r/min (t = {:.2} s)",
                    p.name,
                    p.amplitude_m * 1e3,
                    p.speed_rpm,
                    p.t_s
                )
            })
            .unwrap_or_else(|| "no resonance entered".into());
        let list = |ms: Vec<&ModePassage>| {
            ms.iter()
                .map(|m| format!("{:.2}", m.frequency_hz))
                .collect::<Vec<_>>()
                .join("/")
        };
        let near = self
            .modes
            .iter()
            .map(|m| m.time_in_band_s)
            .fold(0.0, f64::max);
        let passed: Vec<&ModePassage> = self.modes.iter().filter(|m| m.passed).collect();
        let stuck: Vec<&ModePassage> = self
            .modes
            .iter()
            .filter(|m| m.entered && !m.passed)
            .collect();
        let unreached: Vec<&ModePassage> = self.modes.iter().filter(|m| !m.entered).collect();
        let mut parts = Vec::new();
        if !passed.is_empty() {
            parts.push(format!("passes {} Hz", list(passed)));
        }
        if !stuck.is_empty() {
            parts.push(match self.kind {
                PassageKind::StartUp => format!(
                    "does NOT pass {} Hz (captured below the resonance: Sommerfeld effect)",
                    list(stuck)
                ),
                PassageKind::RunDown => {
                    format!("still above or within {} Hz at the end", list(stuck))
                }
            });
        }
        if !unreached.is_empty() {
            parts.push(format!("{} Hz out of its speed range", list(unreached)));
        }
        let modes = format!(
            "{}, at most {near:.2} s within +-{:.0} % of a mode",
            parts.join(", "),
            BAND * 100.0
        );
        format!(
            "{} [{:.1}, {:.1}] s, {:.0} -> {:.0} r/min: {}; {}",
            self.kind.describe(),
            self.interval[0],
            self.interval[1],
            self.speed_rpm[0],
            self.speed_rpm[1],
            g,
            modes
        )
    }
}

/// The curves behind a passage (for pictures): per sample of the interval the time, the
/// driving speed (r/min) and the envelope of each point (m, G first).
#[derive(Debug, Clone)]
pub struct PassageCurves {
    /// Names of the points, G first.
    pub names: Vec<String>,
    /// Sample times, s.
    pub t: Vec<f64>,
    /// Driving speed, r/min.
    pub speed_rpm: Vec<f64>,
    /// Envelope per point (outer) and sample (inner), m.
    pub envelope: Vec<Vec<f64>>,
}

/// Trailing sliding maximum (sign = 1) or minimum (sign = -1) of `v` over the samples j with
/// i - w <= j <= i, for every i (monotonic deque, O(n)).
#[cfg(test)]
fn sliding_extreme(v: &[f64], w: usize, sign: f64) -> Vec<f64> {
    let mut e = SlidingExtreme::new(w, sign);
    v.iter().enumerate().map(|(i, &x)| e.push(i, x)).collect()
}

/// The positive natural frequencies of the supported body, Hz, ascending.
fn mode_frequencies(model: &Model) -> Vec<f64> {
    model
        .machine()
        .modes()
        .iter()
        .map(|m| m.frequency_hz)
        .filter(|f| f.is_finite() && *f > 0.0)
        .collect()
}

/// Trailing sliding maximum (sign = 1) or minimum (sign = -1) over the last w + 1 values, fed
/// one value at a time (monotonic deque, O(1) per value on average).
#[derive(Debug, Clone)]
struct SlidingExtreme {
    sign: f64,
    w: usize,
    dq: VecDeque<(usize, f64)>,
}

impl SlidingExtreme {
    fn new(w: usize, sign: f64) -> Self {
        SlidingExtreme {
            sign,
            w,
            dq: VecDeque::new(),
        }
    }
    /// Value `x` at index `i` (consecutive from 0); returns the extreme over [i - w, i].
    fn push(&mut self, i: usize, x: f64) -> f64 {
        while let Some(&(_, b)) = self.dq.back() {
            if self.sign * b <= self.sign * x {
                self.dq.pop_back();
            } else {
                break;
            }
        }
        self.dq.push_back((i, x));
        while let Some(&(f, _)) = self.dq.front() {
            // Saturating: a window of more samples than an index holds (a sample rate of
            // 1e58 Hz) keeps every sample instead of wrapping around and emptying the queue.
            if f.saturating_add(self.w) < i {
                self.dq.pop_front();
            } else {
                break;
            }
        }
        self.dq[0].1
    }
}

/// The state of one mode while a passage is fed ([`PassageBuilder`]).
#[derive(Debug, Clone)]
struct ModeState {
    f: f64,
    lo: f64,
    hi: f64,
    inside: usize,
    /// The sample that entered the band.
    enter: Option<usize>,
    /// The first sample beyond the band from `enter` on.
    leave: Option<usize>,
    /// Per point: (sample, envelope, t, speed) of the peak so far.
    peaks: Vec<(usize, f64, f64, f64)>,
}

/// A passage ([`passage`]) computed sample by sample, in time order, over the samples of its
/// interval: what a streamed run ([`crate::stream`]) needs, in memory that does not grow with the
/// interval's length (unless the curves are kept for a picture). [`passage`] is this builder fed
/// from a stored trajectory: both give the same numbers, bit for bit.
#[derive(Debug, Clone)]
pub struct PassageBuilder {
    kind: PassageKind,
    interval: [f64; 2],
    driving: Vec<usize>,
    freqs: Vec<f64>,
    dt: f64,
    h: usize,
    positions: Vec<[f64; 3]>,
    names: Vec<String>,
    /// Per point and axis: sliding maximum and minimum.
    extremes: Vec<[(SlidingExtreme, SlidingExtreme); 3]>,
    modes: Vec<ModeState>,
    n: usize,
    first_speed: f64,
    last_speed: f64,
    /// The no-load limit of a start-up's speed range, r/min.
    startup_reach: f64,
    curves: Option<PassageCurves>,
    env: Vec<f64>,
}

impl PassageBuilder {
    /// The builder of the passage of `kind` over `interval`, driven by the rotors `driving`
    /// (0-based); `None` without driving rotors or without a mode of positive frequency.
    /// `curves`: keep the curves for a picture ([`PassageCurves`]).
    pub fn new(
        model: &Model,
        kind: PassageKind,
        interval: [f64; 2],
        driving: &[usize],
        curves: bool,
    ) -> Option<PassageBuilder> {
        let freqs = mode_frequencies(model);
        let f_low = *freqs.first()?;
        if driving.is_empty() {
            return None;
        }
        let dt = model.run().sample_interval();
        let window = 1.0 / f_low;
        let h = ((window / dt).round() as usize).max(1);
        let mut names = vec!["G".to_string()];
        let mut positions = vec![[0.0; 3]];
        for p in model.machine().points() {
            names.push(p.name.clone());
            positions.push(p.position);
        }
        let pair = || (SlidingExtreme::new(h, 1.0), SlidingExtreme::new(h, -1.0));
        let extremes = positions.iter().map(|_| [pair(), pair(), pair()]).collect();
        let modes = freqs
            .iter()
            .map(|&f| {
                let res = 60.0 * f;
                ModeState {
                    f,
                    lo: (1.0 - BAND) * res,
                    hi: (1.0 + BAND) * res,
                    inside: 0,
                    enter: None,
                    leave: None,
                    peaks: vec![],
                }
            })
            .collect();
        let startup_reach = driving
            .iter()
            .map(|&i| {
                let k = model.machine().rotors()[i].motor;
                rpm(model.machine().motors()[k].params.no_load_speed()).abs()
            })
            .fold(f64::INFINITY, f64::min);
        let curves = curves.then(|| PassageCurves {
            names: names.clone(),
            t: vec![],
            speed_rpm: vec![],
            envelope: vec![vec![]; positions.len()],
        });
        Some(PassageBuilder {
            kind,
            interval,
            driving: driving.to_vec(),
            env: vec![0.0; positions.len()],
            freqs,
            dt,
            h,
            positions,
            names,
            extremes,
            modes,
            n: 0,
            first_speed: f64::NAN,
            last_speed: f64::NAN,
            startup_reach,
            curves,
        })
    }

    /// Whether a sample at `t` belongs to the passage's interval (its ends included).
    pub fn contains(&self, t: f64) -> bool {
        let eps = 1e-9;
        t >= self.interval[0] - eps && t <= self.interval[1] + eps
    }

    /// Feeds the next sample of the interval: time, rotor speeds (rad/s) and body coordinates.
    pub fn push(&mut self, t: f64, omega: &[f64], q: &[f64; crate::model::NDOF]) {
        let k = self.n;
        self.n += 1;
        // Eq. R2: the driving speed, mean |omega| of the driving rotors.
        let speed =
            rpm(self.driving.iter().map(|&i| omega[i].abs()).sum::<f64>()
                / self.driving.len() as f64);
        if k == 0 {
            self.first_speed = speed;
        }
        self.last_speed = speed;
        // Eq. R1: the envelope of each point, the largest over x, y, z of half the peak to peak
        // over the last h + 1 samples.
        for (j, p) in self.positions.iter().enumerate() {
            let u = point_displacement(q, p);
            let mut e = 0.0f64;
            for (c, (hi, lo)) in self.extremes[j].iter_mut().enumerate() {
                let (a, b) = (hi.push(k, u[c]), lo.push(k, u[c]));
                e = e.max(0.5 * (a - b));
            }
            self.env[j] = e;
        }
        let kind = self.kind;
        let lag_of = |f: f64, dt: f64| (LAG_PERIODS / (f * dt)).round() as usize;
        for m in &mut self.modes {
            if speed >= m.lo && speed <= m.hi {
                m.inside += 1;
            }
            // Entering: the first sample at or beyond the near edge of the band.
            if m.enter.is_none() {
                let entered = match kind {
                    PassageKind::StartUp => speed >= m.lo,
                    PassageKind::RunDown => speed <= m.hi,
                };
                if entered {
                    m.enter = Some(k);
                }
            }
            if m.enter.is_none() {
                continue;
            }
            // The peak from entering to LAG_PERIODS periods after leaving (the first maximum).
            let end = m.leave.map_or(usize::MAX, |l| l + lag_of(m.f, self.dt));
            if k <= end {
                if m.peaks.is_empty() {
                    m.peaks = self.env.iter().map(|&e| (k, e, t, speed)).collect();
                } else {
                    for (pk, &e) in m.peaks.iter_mut().zip(&self.env) {
                        if e > pk.1 {
                            *pk = (k, e, t, speed);
                        }
                    }
                }
            }
            let beyond = match kind {
                PassageKind::StartUp => speed > m.hi,
                PassageKind::RunDown => speed < m.lo,
            };
            if m.leave.is_none() && beyond {
                m.leave = Some(k);
            }
        }
        if let Some(c) = &mut self.curves {
            c.t.push(t);
            c.speed_rpm.push(speed);
            for (v, &e) in c.envelope.iter_mut().zip(&self.env) {
                v.push(e);
            }
        }
    }

    /// The passage of the samples fed; `None` with fewer than three.
    pub fn finish(self) -> Option<(Passage, PassageCurves)> {
        if self.n < 3 {
            return None;
        }
        let kind = self.kind;
        let (first, last) = (self.first_speed, self.last_speed);
        // The speeds the passage can reach: below the driving motors' lowest no-load speed
        // (start-up), below the speed at its start (run-down).
        let reach = match kind {
            PassageKind::StartUp => self.startup_reach,
            PassageKind::RunDown => first,
        };
        let names = &self.names;
        let modes: Vec<ModePassage> = self
            .modes
            .iter()
            .zip(&self.freqs)
            .map(|(m, &f)| {
                let res = 60.0 * f;
                let beyond_last = match kind {
                    PassageKind::StartUp => last > m.hi,
                    PassageKind::RunDown => last < m.lo,
                };
                ModePassage {
                    frequency_hz: f,
                    resonance_rpm: res,
                    band_rpm: [m.lo, m.hi],
                    in_range: res < reach,
                    entered: m.enter.is_some(),
                    // Passed: beyond the band from some sample on to the end.
                    passed: m.enter.is_some() && beyond_last && m.leave.is_some(),
                    time_in_band_s: m.inside as f64 * self.dt,
                    peaks: names
                        .iter()
                        .zip(&m.peaks)
                        .map(|(name, &(_, e, t, speed))| PointPeak {
                            name: name.clone(),
                            amplitude_m: e,
                            t_s: t,
                            speed_rpm: speed,
                        })
                        .collect(),
                }
            })
            .collect();
        let mut peaks: Vec<PointPeak> = Vec::new();
        for m in &modes {
            for (k, p) in m.peaks.iter().enumerate() {
                match peaks.get_mut(k) {
                    Some(q) if q.amplitude_m >= p.amplitude_m => {}
                    Some(q) => *q = p.clone(),
                    None => peaks.push(p.clone()),
                }
            }
        }
        let passes_all = modes.iter().all(|m| !m.in_range || m.passed);
        let curves = self.curves.unwrap_or(PassageCurves {
            names: self.names.clone(),
            t: vec![],
            speed_rpm: vec![],
            envelope: vec![],
        });
        Some((
            Passage {
                kind,
                interval: self.interval,
                driving_rotors: self.driving.iter().map(|i| i + 1).collect(),
                envelope_window_s: self.h as f64 * self.dt,
                speed_rpm: [first, last],
                modes,
                peaks,
                passes_all,
            },
            curves,
        ))
    }
}

/// The passage of `kind` over `interval` of a run, driven by the rotors `driving` (0-based):
/// envelopes, peaks near each mode, time in band, passed or not. `None` without samples in the
/// interval, without driving rotors or without a mode of positive frequency.
pub fn passage(
    model: &Model,
    traj: &Trajectory,
    kind: PassageKind,
    interval: [f64; 2],
    driving: &[usize],
) -> Option<(Passage, PassageCurves)> {
    let mut b = PassageBuilder::new(model, kind, interval, driving, true)?;
    let nr = traj.nr;
    for s in 0..traj.len() {
        if b.contains(traj.t[s]) {
            b.push(traj.t[s], &traj.omega[s * nr..(s + 1) * nr], &traj.q[s]);
        }
    }
    b.finish()
}

/// A schedule interval whose passage is decided at sample `s0` ([`PassagesBuilder`]).
#[derive(Debug, Clone)]
struct Planned {
    s0: usize,
    interval: [f64; 2],
    /// The motors on in the interval.
    on: Vec<bool>,
    /// The motors switched on at its start.
    switched_on: Vec<usize>,
}

/// The passages a run's schedule asks for, decided sample by sample: an interval's passage is
/// decided at its first sample (round(t0 / dt)) from the rotors' speeds there, as [`passages`]
/// does. Feed every sample of the run in time order ([`Self::push`]); [`passages`] is this fed
/// from a stored trajectory.
#[derive(Debug, Clone)]
pub struct PassagesBuilder {
    /// Per interval, in the order of the decision samples.
    plan: Vec<Planned>,
    next_plan: usize,
    active: Vec<PassageBuilder>,
    done: Vec<(Passage, PassageCurves)>,
    lo: f64,
    hi: f64,
    rotor_motor: Vec<usize>,
    curves: bool,
    n: usize,
}

impl PassagesBuilder {
    /// The builder for a run of `model` with `n_samples` samples; `curves`: keep the curves
    /// for pictures.
    pub fn new(model: &Model, n_samples: usize, curves: bool) -> PassagesBuilder {
        let f_low = mode_frequencies(model).first().copied();
        let dt = model.run().sample_interval();
        let schedule = model.run().schedule();
        // The schedule is sorted by time: the events at each interval's start are found by
        // one pass (a scan per interval would cost events x intervals).
        let mut next = 0;
        let mut plan = Vec::new();
        if f_low.is_some() && n_samples > 0 {
            for ([t0, t1], on) in model.run().intervals() {
                let s0 = ((t0 / dt).round() as usize).min(n_samples - 1);
                while schedule.get(next).is_some_and(|e| e.t < t0) {
                    next += 1;
                }
                let switched_on: Vec<usize> = schedule[next..]
                    .iter()
                    .take_while(|e| e.t == t0)
                    .filter(|e| e.on)
                    .map(|e| e.motor)
                    .collect();
                plan.push(Planned {
                    s0,
                    interval: [t0, t1],
                    on,
                    switched_on,
                });
            }
        }
        // The decisions in sample order (stable: intervals of one sample keep their order).
        plan.sort_by_key(|p| p.s0);
        let f_low = f_low.unwrap_or(f64::NAN);
        PassagesBuilder {
            plan,
            next_plan: 0,
            active: vec![],
            done: vec![],
            lo: (1.0 - BAND) * 60.0 * f_low,
            hi: (1.0 + BAND) * 60.0 * f_low,
            rotor_motor: model.machine().rotors().iter().map(|r| r.motor).collect(),
            curves,
            n: 0,
        }
    }

    /// Feeds the next sample of the run.
    pub fn push(&mut self, model: &Model, t: f64, omega: &[f64], q: &[f64; crate::model::NDOF]) {
        let s = self.n;
        self.n += 1;
        while let Some(p) = self.plan.get(self.next_plan) {
            if p.s0 != s {
                break;
            }
            let (iv, on, switched_on) = (&p.interval, &p.on, &p.switched_on);
            let speed = |i: usize| rpm(omega[i].abs());
            let nr = self.rotor_motor.len();
            let starting: Vec<usize> = (0..nr)
                .filter(|&i| switched_on.contains(&self.rotor_motor[i]) && speed(i) < self.lo)
                .collect();
            let b = if !starting.is_empty() {
                PassageBuilder::new(model, PassageKind::StartUp, *iv, &starting, self.curves)
            } else if on.iter().all(|o| !o) {
                let all: Vec<usize> = (0..nr).collect();
                let mean = all.iter().map(|&i| speed(i)).sum::<f64>() / all.len().max(1) as f64;
                if mean > self.hi {
                    PassageBuilder::new(model, PassageKind::RunDown, *iv, &all, self.curves)
                } else {
                    None
                }
            } else {
                None
            };
            // Keep the interval order of the results: the slot of this interval.
            self.active.extend(b);
            self.next_plan += 1;
        }
        let mut k = 0;
        while k < self.active.len() {
            let b = &mut self.active[k];
            if b.contains(t) {
                b.push(t, omega, q);
                k += 1;
            } else if t > b.interval[1] + 1e-9 {
                let b = self.active.remove(k);
                self.done.extend(b.finish());
            } else {
                k += 1;
            }
        }
    }

    /// The passages, in the order of the schedule's intervals.
    pub fn finish(mut self) -> Vec<(Passage, PassageCurves)> {
        for b in std::mem::take(&mut self.active) {
            self.done.extend(b.finish());
        }
        self.done
            .sort_by(|a, b| a.0.interval[0].total_cmp(&b.0.interval[0]));
        self.done
    }
}

/// Every passage of a run's schedule: each interval that begins with motors switched on whose
/// rotors turn below the lowest band (start-up, driven by those rotors), and each interval with
/// all motors off whose rotors turn above it at its start (run-down, driven by all rotors).
pub fn passages(model: &Model, traj: &Trajectory) -> Vec<(Passage, PassageCurves)> {
    let mut b = PassagesBuilder::new(model, traj.len(), true);
    let nr = traj.nr;
    for s in 0..traj.len() {
        b.push(
            model,
            traj.t[s],
            &traj.omega[s * nr..(s + 1) * nr],
            &traj.q[s],
        );
    }
    b.finish()
}

/// The start-up and run-down answer of the design check.
#[derive(Debug, Clone, Serialize)]
pub struct StartStop {
    /// The check's start-up (all motors on from rest) through the modes; `null` when the body
    /// has no mode of positive frequency.
    pub startup: Option<Passage>,
    /// The coast-down with all motors off, from the start-up's final speed (a run of
    /// [`RUNDOWN_S`] with the rotors starting at that speed and the body at rest).
    pub rundown: Option<Passage>,
}

/// The start-up and run-down answer from the check's start-up run (`startup_model` and its
/// result, all motors on from rest): the start-up passage of that run, and one extra
/// coast-down run of [`RUNDOWN_S`] with every rotor starting at its final speed there and all
/// motors off.
pub fn start_stop(
    startup_model: &Model,
    startup: &SimulationResult,
) -> Result<(StartStop, Vec<(Passage, PassageCurves)>)> {
    let tr = &startup.trajectory;
    let nr = startup_model.machine().rotors().len();
    let all: Vec<usize> = (0..nr).collect();
    let up = passage(
        startup_model,
        tr,
        PassageKind::StartUp,
        [0.0, startup_model.run().duration()],
        &all,
    );
    let mut curves = Vec::new();
    let mut down = None;
    if up.is_some() && !tr.is_empty() {
        let last = tr.len() - 1;
        let speeds: Vec<f64> = (0..nr).map(|i| tr.omega(last, i)).collect();
        let phis: Vec<f64> = (0..nr).map(|i| tr.phi(last, i)).collect();
        let m = startup_model.variant(
            &format!("design check: run-down, all motors off, {RUNDOWN_S} s from the start-up's final speeds"),
            |s| {
                s.duration = RUNDOWN_S;
                s.schedule.clear();
                for (i, r) in s.rotors.iter_mut().enumerate() {
                    r.initial_speed = Some(speeds[i]);
                    r.initial_angle = Some(phis[i]);
                }
            },
        )?;
        let r = simulate(&m)?;
        down = passage(
            &m,
            &r.trajectory,
            PassageKind::RunDown,
            [0.0, RUNDOWN_S],
            &all,
        );
    }
    let answer = StartStop {
        startup: up.as_ref().map(|u| u.0.clone()),
        rundown: down.as_ref().map(|d| d.0.clone()),
    };
    curves.extend(up);
    curves.extend(down);
    Ok((answer, curves))
}

impl StartStop {
    /// The answer in words, for the check's "Start-up and run-down?".
    pub fn describe(&self) -> String {
        let part = |p: &Option<Passage>, what: &str| match p {
            Some(p) => p.describe(),
            None => format!("{what}: no mode of positive frequency to pass"),
        };
        let verdict = match (&self.startup, &self.rundown) {
            (Some(u), _) if !u.passes_all => {
                "The motors do NOT pass resonance on start-up (captured below it)."
            }
            (Some(_), Some(d)) if !d.passes_all => {
                "The start-up passes every resonance; the run-down is still above one at its end."
            }
            (Some(_), _) => "The motors pass every resonance on start-up and run-down.",
            (None, _) => "No resonance to pass.",
        };
        format!(
            "{verdict} {}. {}.",
            part(&self.startup, "start-up"),
            part(&self.rundown, "run-down")
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sliding_extremes_match_the_brute_force() {
        let v: Vec<f64> = (0..200).map(|i| ((i * 37 % 101) as f64).sin()).collect();
        for h in [1, 3, 17] {
            let mx = sliding_extreme(&v, h, 1.0);
            let mn = sliding_extreme(&v, h, -1.0);
            for i in 0..v.len() {
                let (a, b) = (i.saturating_sub(h), i);
                let w = &v[a..=b];
                assert_eq!(mx[i], w.iter().cloned().fold(f64::MIN, f64::max));
                assert_eq!(mn[i], w.iter().cloned().fold(f64::MAX, f64::min));
            }
        }
    }
}
