//! `vibrosync figures SCENARIO --vs PATH --from A --to B`: the paper's Figs. 2-7 kind of curves
//! for any machine against one parameter, from the general averaged theory. The data come from
//! `vibrosync::sweep::curves`; this module writes the CSV and hands the curves to the plotting
//! module.

use crate::plot::{self, Figure, Panel, Series, Style};
use crate::terminal::say;
use anyhow::Result;
use std::path::Path;
use vibrosync::error::{Error, FieldError};
use vibrosync::sweep::curves::{self, Curves};

/// Default number of values of a curve.
pub const DEFAULT_COUNT: usize = 101;

/// Arguments of `figures SCENARIO --vs PATH`.
pub struct VsArgs<'a> {
    /// Built-in scenario name or TOML path.
    pub scenario: &'a str,
    /// The parameter path.
    pub path: &'a str,
    /// First value.
    pub from: f64,
    /// Last value.
    pub to: f64,
    /// Number of values.
    pub count: usize,
    /// Output directory.
    pub out: &'a Path,
}

/// The option of the command line that sets a setting of [`curves::curves_vs`].
fn option_of(setting: &str) -> &str {
    match setting {
        "path" => "--vs",
        "from" => "--from",
        "to" => "--to",
        "count" => "--count",
        s => s,
    }
}

/// Runs the command.
pub fn run(args: &VsArgs) -> Result<()> {
    let (_, model) = crate::scenario_arg::load(args.scenario)?;
    let c =
        curves::curves_vs(&model, args.path, args.from, args.to, args.count).map_err(
            |e| match e {
                Error::InvalidSettings(v) => Error::InvalidSettings(
                    v.into_iter()
                        .map(|f| FieldError {
                            path: option_of(&f.path).to_string(),
                            rule: f
                                .rule
                                .replace("than from =", "than --from =")
                                .replace("[from, to]", "[--from, --to]"),
                            value: f.value,
                        })
                        .collect(),
                ),
                e => e,
            },
        )?;
    let dir = crate::output::RunDir::begin(args.out, "figures --vs")?;
    let stem = format!("vs-{}", sanitize(args.path));
    crate::output::write_atomic(
        &dir.path().join(format!("{stem}.csv")),
        c.to_csv().as_bytes(),
    )?;
    plot::draw_figure(&figure(&c), &dir.path().join(&stem))?;
    dir.commit()?;
    let stable = c.values.iter().filter(|p| p.stable.is_some()).count();
    say!(
        "scenario {}: general theory, all motors on ({}), {} = {} .. {} ({} values): {} with a stable state",
        c.scenario,
        c.motors_on.join(" + "),
        c.path,
        args.from,
        args.to,
        c.values.len(),
        stable
    );
    // The values without a stable state, neighbours with the same status as one range (the
    // invalid ones as one, with the rules broken at the first).
    let group = |k: usize| {
        let st = &c.values[k].status;
        if st.starts_with("invalid: ") {
            "invalid"
        } else {
            st.as_str()
        }
    };
    let mut k = 0;
    while k < c.values.len() {
        let p = &c.values[k];
        if p.stable.is_some() {
            k += 1;
            continue;
        }
        let mut end = k;
        while end + 1 < c.values.len() && group(end + 1) == group(k) {
            end += 1;
        }
        if end == k {
            say!("  {} = {}: {}", c.path, short(p.value), p.status);
        } else {
            let status = match p.status.strip_prefix("invalid: ") {
                Some(rules) => format!("invalid (at {}: {rules})", short(p.value)),
                None => p.status.clone(),
            };
            say!(
                "  {} = {} .. {} ({} values): {status}",
                c.path,
                short(p.value),
                short(c.values[end].value),
                end - k + 1
            );
        }
        k = end + 1;
    }
    say!(
        "wrote {stem}.csv, {stem}.png and {stem}.svg to {}",
        args.out.display()
    );
    Ok(())
}

/// A value for the terminal: at most 10 decimals, without trailing zeros.
fn short(v: f64) -> String {
    let s = format!("{v:.10}");
    let s = s.trim_end_matches('0').trim_end_matches('.');
    if s == "-0" {
        "0".into()
    } else {
        s.into()
    }
}

/// The path as a file name: runs of characters other than letters, digits, `_` and `-` become
/// one `-` (`rotor[1].position[0]` -> `rotor-1-position-0`).
pub fn sanitize(path: &str) -> String {
    let mut s = String::new();
    for ch in path.chars() {
        if ch.is_ascii_alphanumeric() || ch == '_' || ch == '-' {
            s.push(ch);
        } else if !s.ends_with('-') {
            s.push('-');
        }
    }
    s.trim_matches('-').to_string()
}

/// Phases along the curve without the jumps of the [0, 360) range: a value in (-90, 270], or,
/// where that is less than 90 deg from the previous finite value, the turn of it nearest that
/// one (a drift through 0 deg stays continuous; a switch between states stays a jump).
fn unwrap_deg(v: &[f64]) -> Vec<f64> {
    let mut prev: Option<f64> = None;
    v.iter()
        .map(|&a| {
            if !a.is_finite() {
                return a;
            }
            let canonical = {
                let b = a.rem_euclid(360.0);
                if b > 270.0 {
                    b - 360.0
                } else {
                    b
                }
            };
            let b = match prev {
                Some(p) => {
                    let near = a + 360.0 * ((p - a) / 360.0).round();
                    if (near - p).abs() < 90.0 {
                        near
                    } else {
                        canonical
                    }
                }
                None => canonical,
            };
            prev = Some(b);
            b
        })
        .collect()
}

/// Shaded spans of the values without a stable state: invalid scenarios and no stable state,
/// each run of neighbouring values one span reaching halfway to the next value.
fn gaps(c: &Curves) -> Vec<(f64, f64, String)> {
    let x = c.xs();
    let n = x.len();
    let kind = |k: usize| -> Option<&'static str> {
        let p = &c.values[k];
        if p.stable.is_some() {
            None
        } else if p.status.starts_with("invalid: ") {
            Some("invalid scenario")
        } else {
            Some("no stable state")
        }
    };
    let mut out = Vec::new();
    let mut k = 0;
    while k < n {
        let Some(label) = kind(k) else {
            k += 1;
            continue;
        };
        let start = k;
        while k + 1 < n && kind(k + 1) == Some(label) {
            k += 1;
        }
        let lo = if start == 0 {
            x[0]
        } else {
            0.5 * (x[start - 1] + x[start])
        };
        let hi = if k + 1 == n {
            x[n - 1]
        } else {
            0.5 * (x[k] + x[k + 1])
        };
        // A label about as wide as the span would overlap its neighbour's: only wide spans
        // are labelled (the figure's title says what shading means). About 7 px per character
        // on a plot about 560 px wide.
        let wide = (hi - lo) >= (x[n - 1] - x[0]) * (label.len() as f64 + 2.0) * 7.0 / 560.0;
        out.push((
            lo,
            hi,
            if wide {
                label.to_string()
            } else {
                String::new()
            },
        ));
        k += 1;
    }
    out
}

fn line(label: impl Into<String>, x: &[f64], y: Vec<f64>, style: Style) -> Series {
    Series {
        label: label.into(),
        x: x.to_vec(),
        y,
        style,
    }
}

/// The picture: (a) torques, (b) zeta (N = 2), (c) phases, (d) stability, (e) amplitudes.
pub fn figure(c: &Curves) -> Figure {
    let x = c.xs();
    let x_label = if c.unit.is_empty() {
        c.path.clone()
    } else {
        format!("{}, {}", c.path, c.unit)
    };
    let shade = gaps(c);
    let panel = |title: &str, y_label: &str, series: Vec<Series>| Panel {
        title: title.into(),
        x_label: x_label.clone(),
        y_label: y_label.into(),
        series,
        x_range: Some((x[0], x[x.len() - 1])),
        y_range: None,
        shade_x: shade.clone(),
    };
    let mut panels = Vec::new();
    if c.rotors == 2 {
        panels.push(panel(
            "(a) synchronization torque T_C and torque difference T_D (eq. 21)",
            "torque, N m",
            vec![
                line("T_C", &x, c.series(|s| s.T_C), Style::Line),
                line("T_D", &x, c.series(|s| s.T_D), Style::Dashed),
            ],
        ));
        panels.push(panel(
            "(b) ability coefficient zeta = |T_C / T_L| (eq. 23)",
            "zeta",
            vec![line("zeta", &x, c.series(|s| s.zeta), Style::Line)],
        ));
    } else {
        let mut series: Vec<Series> = (0..c.rotors)
            .map(|i| {
                line(
                    format!("rotor[{i}] sync torque amplitude"),
                    &x,
                    c.series(|s| s.sync_torque_amplitude.get(i).copied()),
                    Style::Line,
                )
            })
            .collect();
        series.extend((0..c.rotors).map(|i| {
            line(
                format!("rotor[{i}] vibration load"),
                &x,
                c.series(|s| s.vibration_load.get(i).copied()),
                Style::Dashed,
            )
        }));
        panels.push(panel(
            "(a) synchronization torque amplitude and vibration load per rotor",
            "torque, N m",
            series,
        ));
    }
    if c.rotors >= 2 {
        let series = (0..c.rotors - 1)
            .map(|k| {
                line(
                    format!("phi_1 - phi_{}", k + 2),
                    &x,
                    unwrap_deg(&c.series(|s| s.phases_deg.get(k).copied())),
                    Style::Line,
                )
            })
            .collect();
        panels.push(panel(
            "(c) stable phase difference",
            "phase difference, deg",
            series,
        ));
    }
    let least: Vec<f64> = c
        .values
        .iter()
        .map(|p| p.least_unstable_re_eigenvalue.unwrap_or(f64::NAN))
        .collect();
    let mut stability = vec![line(
        "stable state",
        &x,
        c.series(|s| Some(s.max_re_eigenvalue)),
        Style::Line,
    )];
    if least.iter().any(|v| v.is_finite()) {
        stability.push(line("least unstable state", &x, least, Style::Dashed));
    }
    panels.push(panel(
        "(d) stability: largest real part of the eigenvalues (< 0: stable)",
        "max Re(lambda), 1/s",
        stability,
    ));
    let amplitudes = c
        .points
        .iter()
        .enumerate()
        .map(|(k, name)| {
            line(
                name.clone(),
                &x,
                c.series(|s| s.semi_major_m.get(k).map(|a| a * 1e3)),
                if name.starts_with("rotor[") {
                    Style::Dashed
                } else {
                    Style::Line
                },
            )
        })
        .collect();
    panels.push(panel(
        "(e) amplitude: semi-major axis of each point's path",
        "semi-major axis, mm",
        amplitudes,
    ));
    Figure {
        title: format!(
            "{}: general averaged theory against {}, all motors on{}",
            c.scenario,
            c.path,
            if shade.is_empty() {
                ""
            } else {
                " (shaded: no stable state or invalid scenario)"
            }
        ),
        columns: 2,
        panels,
        panel_size: (640, 420),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn file_names_and_unwrapped_phases() {
        assert_eq!(sanitize("rotor[1].position[0]"), "rotor-1-position-0");
        assert_eq!(
            sanitize("motor.motor2.voltage_rms"),
            "motor-motor2-voltage_rms"
        );
        assert_eq!(sanitize("r_psi"), "r_psi");
        assert_eq!(short(0.8599999999999999), "0.86");
        assert_eq!(short(-2.0), "-2");
        // A drift through 0 deg stays continuous, over a gap too.
        let u = unwrap_deg(&[180.0, 250.0, 300.0, 359.0, f64::NAN, 2.0, 10.0]);
        assert_eq!(u[..4], [180.0, 250.0, 300.0, 359.0]);
        assert!(u[4].is_nan());
        assert_eq!(u[5..], [362.0, 370.0]);
        assert_eq!(unwrap_deg(&[359.0, 1.0]), [-1.0, 1.0]);
        // A switch of state (180 -> 0 deg) stays a jump to the value in (-90, 270].
        assert_eq!(unwrap_deg(&[180.0, 180.0, 0.0]), [180.0, 180.0, 0.0]);
    }
}
