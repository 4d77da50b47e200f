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
fn sliding_extreme(v: &[f64], w: usize, sign: f64) -> Vec<f64> {
    let mut out = Vec::with_capacity(v.len());
    let mut dq: VecDeque<usize> = VecDeque::new();
    for (i, &x) in v.iter().enumerate() {
        while let Some(&b) = dq.back() {
            if sign * v[b] <= sign * x {
                dq.pop_back();
            } else {
                break;
            }
        }
        dq.push_back(i);
        while let Some(&f) = dq.front() {
            if f + w < i {
                dq.pop_front();
            } else {
                break;
            }
        }
        out.push(v[dq[0]]);
    }
    out
}

/// The amplitude envelope of a point over samples (eq. R1): at each sample, the largest over
/// x, y, z of half the peak-to-peak displacement over the last w + 1 samples (what a
/// peak-hold instrument over one period shows).
fn envelope(disp: &[[f64; 3]], w: usize) -> Vec<f64> {
    let mut env = vec![0.0f64; disp.len()];
    for c in 0..3 {
        let v: Vec<f64> = disp.iter().map(|u| u[c]).collect();
        let (hi, lo) = (sliding_extreme(&v, w, 1.0), sliding_extreme(&v, w, -1.0));
        for (e, (a, b)) in env.iter_mut().zip(hi.iter().zip(&lo)) {
            *e = e.max(0.5 * (a - b));
        }
    }
    env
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
    let freqs = mode_frequencies(model);
    let f_low = *freqs.first()?;
    if driving.is_empty() {
        return None;
    }
    let eps = 1e-9;
    let idx: Vec<usize> = (0..traj.len())
        .filter(|&s| traj.t[s] >= interval[0] - eps && traj.t[s] <= interval[1] + eps)
        .collect();
    if idx.len() < 3 {
        return None;
    }
    let dt = model.run().sample_interval();
    let window = 1.0 / f_low;
    let h = ((window / dt).round() as usize).max(1);
    let t: Vec<f64> = idx.iter().map(|&s| traj.t[s]).collect();
    // Eq. R2: the driving speed, mean |omega| of the driving rotors.
    let speed: Vec<f64> = idx
        .iter()
        .map(|&s| {
            rpm(driving.iter().map(|&i| traj.omega(s, i).abs()).sum::<f64>() / driving.len() as f64)
        })
        .collect();
    let mut names = vec!["G".to_string()];
    let mut positions = vec![[0.0; 3]];
    for p in model.machine().points() {
        names.push(p.name.clone());
        positions.push(p.position);
    }
    let env: Vec<Vec<f64>> = positions
        .iter()
        .map(|p| {
            let d: Vec<[f64; 3]> = idx
                .iter()
                .map(|&s| point_displacement(&traj.q[s], p))
                .collect();
            envelope(&d, h)
        })
        .collect();
    let n = t.len();
    let peak_in = |a: usize, b: usize| -> Vec<PointPeak> {
        names
            .iter()
            .zip(&env)
            .map(|(name, e)| {
                let j = (a..=b).fold(a, |j, k| if e[k] > e[j] { k } else { j });
                PointPeak {
                    name: name.clone(),
                    amplitude_m: e[j],
                    t_s: t[j],
                    speed_rpm: speed[j],
                }
            })
            .collect()
    };
    // The speeds the passage can reach: below the driving motors' lowest no-load speed
    // (start-up), below the speed at its start (run-down).
    let reach = match kind {
        PassageKind::StartUp => driving
            .iter()
            .map(|&i| {
                let k = model.machine().rotors()[i].motor;
                rpm(model.machine().motors()[k].params.no_load_speed()).abs()
            })
            .fold(f64::INFINITY, f64::min),
        PassageKind::RunDown => speed[0],
    };
    let modes: Vec<ModePassage> = freqs
        .iter()
        .map(|&f| {
            let res = 60.0 * f;
            let in_range = res < reach;
            let (lo, hi) = ((1.0 - BAND) * res, (1.0 + BAND) * res);
            let inside = |k: usize| speed[k] >= lo && speed[k] <= hi;
            let time_in_band_s = (0..n).filter(|&k| inside(k)).count() as f64 * dt;
            // Entering: the first sample at or beyond the near edge of the band.
            let enter = match kind {
                PassageKind::StartUp => (0..n).find(|&k| speed[k] >= lo),
                PassageKind::RunDown => (0..n).find(|&k| speed[k] <= hi),
            };
            let beyond = |k: usize| match kind {
                PassageKind::StartUp => speed[k] > hi,
                PassageKind::RunDown => speed[k] < lo,
            };
            let Some(a) = enter else {
                return ModePassage {
                    frequency_hz: f,
                    resonance_rpm: res,
                    band_rpm: [lo, hi],
                    in_range,
                    entered: false,
                    passed: false,
                    time_in_band_s,
                    peaks: vec![],
                };
            };
            let leave = (a..n).find(|&k| beyond(k));
            let lag = (LAG_PERIODS / (f * dt)).round() as usize;
            let b = leave.map_or(n - 1, |k| (k + lag).min(n - 1));
            // Passed: beyond the band from some sample on to the end.
            let passed = beyond(n - 1) && leave.is_some();
            ModePassage {
                frequency_hz: f,
                resonance_rpm: res,
                band_rpm: [lo, hi],
                in_range,
                entered: true,
                passed,
                time_in_band_s,
                peaks: peak_in(a, b),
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
    Some((
        Passage {
            kind,
            interval,
            driving_rotors: driving.iter().map(|i| i + 1).collect(),
            envelope_window_s: h as f64 * dt,
            speed_rpm: [speed[0], speed[n - 1]],
            modes,
            peaks,
            passes_all,
        },
        PassageCurves {
            names,
            t,
            speed_rpm: speed,
            envelope: env,
        },
    ))
}

/// Every passage of a run's schedule: each interval that begins with motors switched on whose
/// rotors turn below the lowest band (start-up, driven by those rotors), and each interval with
/// all motors off whose rotors turn above it at its start (run-down, driven by all rotors).
pub fn passages(model: &Model, traj: &Trajectory) -> Vec<(Passage, PassageCurves)> {
    let Some(&f_low) = mode_frequencies(model).first() else {
        return vec![];
    };
    let (lo, hi) = ((1.0 - BAND) * 60.0 * f_low, (1.0 + BAND) * 60.0 * f_low);
    let rotors = model.machine().rotors();
    let dt = model.run().sample_interval();
    let schedule = model.run().schedule();
    // The schedule is sorted by time: the events at each interval's start are found by one
    // pass (a scan per interval would cost events x intervals).
    let mut next = 0;
    let mut out = Vec::new();
    for ([t0, t1], on) in model.run().intervals() {
        let s0 = ((t0 / dt).round() as usize).min(traj.len().saturating_sub(1));
        if traj.is_empty() {
            break;
        }
        let speed = |i: usize| rpm(traj.omega(s0, i).abs());
        while schedule.get(next).is_some_and(|e| e.t < t0) {
            next += 1;
        }
        let switched_on: Vec<usize> = schedule[next..]
            .iter()
            .take_while(|e| e.t == t0)
            .filter(|e| e.on)
            .map(|e| e.motor)
            .collect();
        let starting: Vec<usize> = (0..rotors.len())
            .filter(|&i| switched_on.contains(&rotors[i].motor) && speed(i) < lo)
            .collect();
        if !starting.is_empty() {
            out.extend(passage(
                model,
                traj,
                PassageKind::StartUp,
                [t0, t1],
                &starting,
            ));
        } else if on.iter().all(|o| !o) {
            let all: Vec<usize> = (0..rotors.len()).collect();
            let mean = all.iter().map(|&i| speed(i)).sum::<f64>() / all.len().max(1) as f64;
            if mean > hi {
                out.extend(passage(model, traj, PassageKind::RunDown, [t0, t1], &all));
            }
        }
    }
    out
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
