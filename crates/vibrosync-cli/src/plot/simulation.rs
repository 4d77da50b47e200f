//! Pictures of a simulation run.

use super::line_charts::{draw_figure, draw_figure_with, Figure, FigureOptions, Panel};
use super::{Series, Style};
use anyhow::{Context, Result};
use std::path::Path;
use vibrosync::dynamics::point_displacement;
use vibrosync::simulate::{SimulationResult, Trajectory};
use vibrosync::units::rpm;
use vibrosync::Model;

/// How the phase difference is wrapped.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Wrap {
    /// To [0, 360): for states near 180 degrees.
    Positive,
    /// To (-180, 180]: for states near 0 degrees.
    Symmetric,
}

impl Wrap {
    fn apply(self, deg: f64) -> f64 {
        match self {
            Wrap::Positive => deg.rem_euclid(360.0),
            Wrap::Symmetric => {
                let w = deg.rem_euclid(360.0);
                if w > 180.0 {
                    w - 360.0
                } else {
                    w
                }
            }
        }
    }
    fn range(self) -> (f64, f64) {
        match self {
            Wrap::Positive => (0.0, 360.0),
            Wrap::Symmetric => (-180.0, 180.0),
        }
    }
    fn text(self) -> &'static str {
        match self {
            Wrap::Positive => "wrapped to [0°, 360°)",
            Wrap::Symmetric => "wrapped to (−180°, 180°]",
        }
    }
}

/// Phase difference phi_0 - phi_k in degrees, unwrapped, per sample.
fn phase_difference(tr: &Trajectory, k: usize) -> Vec<f64> {
    (0..tr.len())
        .map(|s| (tr.phi(s, 0) - tr.phi(s, k)).to_degrees())
        .collect()
}

/// The wrapping that keeps the final state away from the cut: [0, 360) when the run ends
/// nearer 180 degrees, (-180, 180] when it ends nearer 0.
fn choose_wrap(diff: &[f64]) -> Wrap {
    let tail = &diff[diff.len() - diff.len() / 5..];
    let (s, c) = tail
        .iter()
        .filter(|v| v.is_finite())
        .fold((0.0, 0.0), |(s, c), v| {
            (s + v.to_radians().sin(), c + v.to_radians().cos())
        });
    if s == 0.0 && c == 0.0 {
        return Wrap::Symmetric;
    }
    let mean = s.atan2(c).to_degrees();
    if mean.abs() > 90.0 {
        Wrap::Positive
    } else {
        Wrap::Symmetric
    }
}

/// Wraps a phase series and breaks the line (NaN) where it jumps across the cut.
fn wrapped_with_breaks(t: &[f64], diff: &[f64], wrap: Wrap) -> (Vec<f64>, Vec<f64>) {
    let mut x = Vec::with_capacity(t.len() + 16);
    let mut y = Vec::with_capacity(t.len() + 16);
    let mut prev: Option<f64> = None;
    for (&ts, &d) in t.iter().zip(diff) {
        let w = wrap.apply(d);
        if let Some(p) = prev {
            if (w - p).abs() > 180.0 {
                x.push(ts);
                y.push(f64::NAN);
            }
        }
        x.push(ts);
        y.push(w);
        prev = w.is_finite().then_some(w);
    }
    (x, y)
}

/// At most this many switching times are labelled in the pictures and listed in the title;
/// beyond it the markers stay unlabelled and the title counts the events (a label per event
/// of a schedule of thousands would only overprint, and stacking them cost events^2).
pub const MAX_LABELLED_EVENTS: usize = 12;

/// Vertical markers at the switching times; labelled ("M2 on") when `labelled` and the
/// schedule has at most [`MAX_LABELLED_EVENTS`] distinct times. One pass over the sorted
/// schedule.
fn event_markers(model: &Model, labelled: bool) -> Vec<(f64, f64, String)> {
    let times = model.run().event_times();
    let labelled = labelled && times.len() <= MAX_LABELLED_EVENTS;
    let schedule = model.run().schedule();
    let mut next = 0usize;
    times
        .into_iter()
        .map(|te| {
            while next < schedule.len() && schedule[next].t < te {
                next += 1;
            }
            let mut labels = Vec::new();
            while next < schedule.len() && schedule[next].t == te {
                if labelled {
                    labels.push(switch_label(model, &schedule[next]));
                }
                next += 1;
            }
            (te, te, labels.join(", "))
        })
        .collect()
}

/// The picture's title: the scenario and its schedule, the events listed when there are at
/// most [`MAX_LABELLED_EVENTS`] of them, else counted.
fn title_of(model: &Model) -> String {
    let schedule = model.run().schedule();
    if schedule.is_empty() {
        format!("{}: simulated run", model.name())
    } else if schedule.len() > MAX_LABELLED_EVENTS {
        format!(
            "{}: simulated run ({} switching events from {} s to {} s)",
            model.name(),
            schedule.len(),
            schedule[0].t,
            schedule[schedule.len() - 1].t
        )
    } else {
        let list: Vec<String> = schedule
            .iter()
            .map(|e| format!("{} at {} s", switch_label(model, e), e.t))
            .collect();
        format!("{}: simulated run ({})", model.name(), list.join(", "))
    }
}

fn panel_letter(i: usize) -> char {
    (b'a' + (i % 26) as u8) as char
}

/// The panel of the paper's Fig. 9: speeds, phase difference, responses at the named points,
/// stator current. Writes `simulation.png` and `simulation.svg`.
pub fn simulation_panel(model: &Model, result: &SimulationResult, out: &Path) -> Result<()> {
    let tr = &result.trajectory;
    let n = tr.len();
    let t = tr.t.clone();
    let x_range = Some((
        0.0,
        model.run().duration().max(t.last().copied().unwrap_or(0.0)),
    ));
    let time = "time t (s)".to_string();
    let mut panels = Vec::new();
    let motor_name = |k: usize| {
        model
            .machine()
            .motors()
            .get(k)
            .map(|m| m.name.clone())
            .unwrap_or_else(|| format!("motor {}", k + 1))
    };

    // Rotor speeds.
    let speeds = (0..tr.nr)
        .map(|i| Series {
            label: format!(
                "rotor {} ({})",
                i + 1,
                model
                    .machine()
                    .rotors()
                    .get(i)
                    .map(|r| motor_name(r.motor))
                    .unwrap_or_default()
            ),
            x: t.clone(),
            y: (0..n).map(|s| rpm(tr.omega(s, i))).collect(),
            style: Style::Line,
        })
        .collect();
    panels.push(Panel {
        title: "rotor speeds".into(),
        x_label: time.clone(),
        y_label: "speed n (r/min)".into(),
        series: speeds,
        x_range,
        shade_x: event_markers(model, true),
        ..Default::default()
    });

    // Phase differences.
    let diffs: Vec<Vec<f64>> = (1..tr.nr).map(|k| phase_difference(tr, k)).collect();
    let wrap = diffs
        .first()
        .filter(|d| !d.is_empty())
        .map(|d| choose_wrap(d))
        .unwrap_or(Wrap::Symmetric);
    let phase_series = diffs
        .iter()
        .enumerate()
        .map(|(j, d)| {
            let (x, y) = wrapped_with_breaks(&t, d, wrap);
            Series {
                label: if tr.nr > 2 {
                    format!("φ1 − φ{}", j + 2)
                } else {
                    String::new()
                },
                x,
                y,
                style: Style::Line,
            }
        })
        .collect();
    let phase_title = if tr.nr >= 2 {
        format!("phase difference 2α = φ1 − φ2, {}", wrap.text())
    } else {
        "phase difference (single rotor: none)".to_string()
    };
    panels.push(Panel {
        title: phase_title,
        x_label: time.clone(),
        y_label: "2α (°)".into(),
        series: phase_series,
        x_range,
        y_range: Some(wrap.range()),
        shade_x: event_markers(model, false),
    });

    // Responses at the named points, in mm.
    for p in model.machine().points() {
        let disp: Vec<[f64; 3]> =
            tr.q.iter()
                .map(|q| point_displacement(q, &p.position))
                .collect();
        for (axis, idx) in [("y", 1usize), ("x", 0usize)] {
            panels.push(Panel {
                title: format!("response in {axis} at point {}", p.name),
                x_label: time.clone(),
                y_label: format!("{axis} (mm)"),
                series: vec![Series {
                    label: String::new(),
                    x: t.clone(),
                    y: disp.iter().map(|d| d[idx] * 1e3).collect(),
                    style: Style::Line,
                }],
                x_range,
                shade_x: event_markers(model, false),
                ..Default::default()
            });
        }
    }

    // Stator currents and torques of the motors.
    let per_motor = |f: &dyn Fn(usize, usize) -> f64| -> Vec<Series> {
        (0..tr.nm)
            .map(|k| Series {
                label: motor_name(k),
                x: t.clone(),
                y: (0..n).map(|s| f(s, k)).collect(),
                style: Style::Line,
            })
            .collect()
    };
    // What the current is depends on the motor kinds (the trajectory's current column).
    let mut names: Vec<&str> = model
        .machine()
        .motors()
        .iter()
        .map(|m| m.params.current_name())
        .collect();
    names.sort_unstable();
    names.dedup();
    panels.push(Panel {
        title: names.join("; "),
        x_label: time.clone(),
        y_label: "current I (A)".into(),
        series: per_motor(&|s, k| tr.current(s, k)),
        x_range,
        shade_x: event_markers(model, false),
        ..Default::default()
    });
    panels.push(Panel {
        title: "motor torque".into(),
        x_label: time,
        y_label: "torque T (N m)".into(),
        series: per_motor(&|s, k| tr.torque(s, k)),
        x_range,
        shade_x: event_markers(model, false),
        ..Default::default()
    });
    for (i, p) in panels.iter_mut().enumerate() {
        p.title = format!("({}) {}", panel_letter(i), p.title);
    }
    let title = title_of(model);
    let fig = Figure {
        title,
        panels,
        columns: 2,
        panel_size: (640, 300),
    };
    crate::output::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    draw_figure(&fig, &out.join("simulation"))
}

/// Orbits (x_p, y_p) of the named points over one rotation period at the end of `window` (s),
/// in mm with equal axis scales, one panel per point; writes `<stem>.png` and `<stem>.svg`.
pub fn orbit_figure(
    model: &Model,
    result: &SimulationResult,
    window: [f64; 2],
    stem: &Path,
) -> Result<()> {
    let tr = &result.trajectory;
    let t_last = tr.t.last().copied().unwrap_or(0.0);
    let t_first = tr.t.first().copied().unwrap_or(0.0);
    let (w0, w1) = (window[0].min(window[1]), window[0].max(window[1]));
    let end = if w1.is_finite() {
        w1.clamp(t_first, t_last)
    } else {
        t_last
    };
    let start_window = if w0.is_finite() {
        w0.clamp(t_first, end)
    } else {
        t_first
    };
    // Mean speed of the first rotor over the last part of the window gives the period.
    let tail_start = end - (0.2 * (end - start_window)).max(0.5);
    let speeds: Vec<f64> = (0..tr.len())
        .filter(|&s| tr.t[s] >= tail_start && tr.t[s] <= end)
        .filter(|_| tr.nr > 0)
        .map(|s| tr.omega(s, 0).abs())
        .filter(|w| w.is_finite())
        .collect();
    let mean_speed = if speeds.is_empty() {
        0.0
    } else {
        speeds.iter().sum::<f64>() / speeds.len() as f64
    };
    let period = if mean_speed > 1e-3 {
        2.0 * std::f64::consts::PI / mean_speed
    } else {
        f64::INFINITY
    };
    // One sample more than a period, so that the orbit closes.
    let begin = (end - period - model.run().sample_interval()).max(start_window);
    let samples: Vec<usize> = (0..tr.len())
        .filter(|&s| tr.t[s] >= begin - 1e-12 && tr.t[s] <= end + 1e-12)
        .collect();
    let span = if period.is_finite() && begin > start_window {
        format!("one revolution, t = {begin:.2} to {end:.2} s")
    } else {
        format!("t = {begin:.2} to {end:.2} s")
    };
    let mut panels: Vec<Panel> = model
        .machine()
        .points()
        .iter()
        .map(|p| {
            let d: Vec<[f64; 3]> = samples
                .iter()
                .map(|&s| point_displacement(&tr.q[s], &p.position))
                .collect();
            let x: Vec<f64> = d.iter().map(|v| v[0] * 1e3).collect();
            let y: Vec<f64> = d.iter().map(|v| v[1] * 1e3).collect();
            let start = Series {
                label: "start".into(),
                x: x.first().copied().into_iter().collect(),
                y: y.first().copied().into_iter().collect(),
                style: Style::Points,
            };
            Panel {
                title: format!("orbit of point {}", p.name),
                x_label: "x (mm)".into(),
                y_label: "y (mm)".into(),
                series: vec![
                    Series {
                        label: "orbit".into(),
                        x,
                        y,
                        style: Style::Line,
                    },
                    start,
                ],
                ..Default::default()
            }
        })
        .collect();
    if panels.is_empty() {
        panels.push(Panel {
            title: "no named points".into(),
            x_label: "x (mm)".into(),
            y_label: "y (mm)".into(),
            ..Default::default()
        });
    }
    let columns = panels.len().min(3);
    let fig = Figure {
        title: format!("{}: orbits of the named points ({span})", model.name()),
        panels,
        columns,
        panel_size: (460, 440),
    };
    draw_figure_with(&fig, &FigureOptions { equal_aspect: true }, stem)
}

/// "motor2 on" / "motor2 off" for a switching event.
fn switch_label(model: &Model, e: &vibrosync::model::SwitchEvent) -> String {
    let name = model
        .machine()
        .motors()
        .get(e.motor)
        .map(|m| m.name.as_str())
        .unwrap_or("motor");
    format!("{name} {}", if e.on { "on" } else { "off" })
}

/// `resonance.png`/`.svg`: for every start-up and run-down of the run through the body's modes
/// ([`vibrosync::resonance::passages`]), the amplitude envelope of G and of every named point
/// against the driving speed, one panel per passage, each mode marked by a dashed line and its
/// band (±10 %) shaded. Nothing is written without a passage.
pub fn resonance_figure(model: &Model, result: &SimulationResult, out: &Path) -> Result<()> {
    let found = vibrosync::resonance::passages(model, &result.trajectory);
    passages_figure(model.name(), &found, out, "resonance")
}

/// One panel per passage through the body's resonances (amplitude envelope of each point
/// against the driving speed, the modes' bands shaded), in `out/STEM.png`; nothing without a
/// passage. The check's report draws its start-up and run-down this way.
pub fn passages_figure(
    name: &str,
    found: &[(
        vibrosync::resonance::Passage,
        vibrosync::resonance::PassageCurves,
    )],
    out: &Path,
    stem: &str,
) -> Result<()> {
    if found.is_empty() {
        return Ok(());
    }
    let panels = found
        .iter()
        .map(|(p, c)| {
            let mut shade_x = Vec::new();
            let mut drawn: Vec<f64> = Vec::new();
            for m in &p.modes {
                // Modes within 0.5 % of one already drawn share its marker.
                if drawn.iter().any(|f| (m.frequency_hz - f).abs() <= 5e-3 * f) {
                    continue;
                }
                drawn.push(m.frequency_hz);
                shade_x.push((m.band_rpm[0], m.band_rpm[1], String::new()));
                shade_x.push((
                    m.resonance_rpm,
                    m.resonance_rpm,
                    format!("{:.2} Hz", m.frequency_hz),
                ));
            }
            Panel {
                title: format!(
                    "{} [{:.1}, {:.1}] s, rotor{} {}",
                    p.kind.describe(),
                    p.interval[0],
                    p.interval[1],
                    if p.driving_rotors.len() > 1 { "s" } else { "" },
                    p.driving_rotors
                        .iter()
                        .map(|r| r.to_string())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                x_label: "driving speed (r/min)".into(),
                y_label: "amplitude envelope (mm)".into(),
                series: c
                    .names
                    .iter()
                    .zip(&c.envelope)
                    .map(|(name, e)| Series {
                        label: name.clone(),
                        x: c.speed_rpm.clone(),
                        y: e.iter().map(|v| v * 1e3).collect(),
                        style: Style::Line,
                    })
                    .collect(),
                shade_x,
                ..Default::default()
            }
        })
        .collect();
    let fig = Figure {
        title: format!(
            "{name}: passing the body's resonances (amplitude over the last period of the lowest mode)"
        ),
        panels,
        columns: 2,
        panel_size: (640, 340),
    };
    crate::output::create_dir_all(out)
        .with_context(|| format!("cannot create output directory {}", out.display()))?;
    draw_figure(&fig, &out.join(stem))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn simulation_and_orbit_pictures() {
        let (_, model) = crate::scenario_arg::load("paper-fig9").expect("built-in scenario");
        let model = model
            .variant("the first 8 s", |s| {
                s.duration = 8.0;
                s.schedule.retain(|e| e.t <= 8.0);
            })
            .expect("valid variant");
        let result = vibrosync::simulate::simulate(&model).expect("simulation");
        let dir = std::env::temp_dir().join(format!("vibrosync-plot-sim-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        simulation_panel(&model, &result, &dir).expect("simulation panel");
        orbit_figure(&model, &result, [6.0, 8.0], &dir.join("orbits")).expect("orbit figure");
        for name in [
            "simulation.png",
            "simulation.svg",
            "orbits.png",
            "orbits.svg",
        ] {
            let len = std::fs::metadata(dir.join(name))
                .expect("picture written")
                .len();
            assert!(len > 10_000 && len < 2_000_000, "{name}: {len} bytes");
        }
        let img = image::open(dir.join("orbits.png"))
            .expect("PNG decodes")
            .to_rgb8();
        assert_eq!(
            img.width(),
            460 * model.machine().points().len().clamp(1, 3) as u32
        );
        if std::env::var_os("VIBROSYNC_KEEP_TEST_PLOTS").is_none() {
            let _ = std::fs::remove_dir_all(&dir);
        }
    }

    /// paper-fig9's rig with `events` switching events of its two motors over 1 s.
    fn with_events(events: usize) -> Model {
        let mut spec = vibrosync::scenarios::builtin("paper-fig9").expect("built-in");
        spec.duration = 1.0;
        spec.schedule = (0..events)
            .map(|k| vibrosync::spec::SwitchSpec {
                t: k as f64 / events as f64,
                motor: if k % 2 == 0 { "motor1" } else { "motor2" }.into(),
                action: if (k / 2) % 2 == 0 { "on" } else { "off" }.into(),
            })
            .collect();
        spec.validate().expect("valid schedule")
    }

    #[test]
    fn a_schedule_of_many_events_gets_unlabelled_markers_and_a_short_title() {
        // Before: a label per event, stacked into one row per overlapping label, and every
        // event in the wrapped title: 14 s of drawing for 1,000 events, 49 s for 2,000.
        let few = with_events(4);
        let marks = event_markers(&few, true);
        assert_eq!(marks.len(), 3); // the events inside (0, duration)
        assert_eq!(marks[0].2, "motor2 on");
        assert!(title_of(&few).contains("motor1 on at 0 s, motor2 on at 0.25 s"));
        let many = with_events(10_000);
        let marks = event_markers(&many, true);
        assert_eq!(marks.len(), 9_999);
        assert!(marks.iter().all(|m| m.2.is_empty()));
        let title = title_of(&many);
        assert!(
            title.contains("10000 switching events from 0 s to 0.9999 s"),
            "{title}"
        );
        assert!(title.len() < 120, "{title}");
    }
}
