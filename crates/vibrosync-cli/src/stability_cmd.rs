//! `vibrosync stability`: the exact stability of the synchronous motion (docs/stability.md)
//! for each motor configuration that a scenario's schedule visits.

use crate::terminal::say;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;
use vibrosync::stability::{self, ModeKind, StabilityAnalysis, StabilityOptions};

/// Runs the command.
pub fn run(scenario: &str, json: Option<&Path>) -> Result<()> {
    let (_spec, model) = crate::scenario_arg::load(scenario)?;
    let a = stability::analyze_stability(&model, &StabilityOptions::default())?;
    let text = report(&a);
    crate::terminal::print_text(&text);
    if let Some(path) = json {
        crate::output::write_atomic(path, serde_json::to_string_pretty(&a)?.as_bytes())?;
        say!("wrote {}", path.display());
    }
    Ok(())
}

/// The report: per configuration the orbit, the multipliers with their modes, the verdict and
/// the averaged theory's beside it.
pub fn report(a: &StabilityAnalysis) -> String {
    let o = &a.options;
    let mut s = format!(
        "Exact stability of {} (docs/stability.md): periodic orbit of the full model by Newton shooting, Floquet multipliers of its monodromy matrix (central differences, step {:e} of each state's scale); orbit converged below a scaled residual of {:e}; |mu| within {:e} of 1 counts as marginal.\n",
        a.scenario, o.fd_step, o.tolerance, o.marginal
    );
    for c in &a.configurations {
        let on = if c.motors_on_names.is_empty() {
            "no motor".to_string()
        } else {
            c.motors_on_names.join(", ")
        };
        let _ = writeln!(
            s,
            "\n== {on} on (from the end of [{:.1}, {:.1}] s, held at least {:.0} s) ==",
            c.interval[0], c.interval[1], o.settle
        );
        let Some(orbit) = &c.orbit else {
            let _ = writeln!(
                s,
                "{}\naveraged theory: {}",
                c.no_orbit.as_deref().unwrap_or("no orbit"),
                c.averaged_verdict
            );
            continue;
        };
        let phases: Vec<String> = orbit
            .phases_deg
            .iter()
            .enumerate()
            .map(|(k, p)| format!("phi_1 - phi_{} = {p:.4} deg", k + 2))
            .collect();
        let _ = writeln!(
            s,
            "orbit: {:.4} r/min (T = {:.6} s){}{}; residual {:.1e} after {} Newton iterations, {} RK4 steps per period",
            orbit.speed_rpm,
            orbit.period,
            if phases.is_empty() { "" } else { ", " },
            phases.join(", "),
            orbit.residual,
            orbit.iterations,
            orbit.steps_per_period
        );
        if !orbit.left_out.is_empty() {
            let _ = writeln!(
                s,
                "left out (held at zero: switched-off motors' decayed, decoupled states): {}",
                orbit.left_out.join(", ")
            );
        }
        let _ = writeln!(
            s,
            "{:>12} {:>12} {:>10} {:>10}  {:<38} averaged theory",
            "|mu|", "arg mu", "rate 1/s", "freq rad/s", "mode"
        );
        for mu in &c.multipliers {
            let avg = match mu.averaged {
                Some(e) => format!("{:.4} {:+.4}i", e[0], e[1]),
                None if mu.kind == ModeKind::AlongOrbit => "-".into(),
                None => String::new(),
            };
            let _ = writeln!(
                s,
                "{:>12.8} {:>12.6} {:>10.4} {:>10.4}  {:<38} {avg}",
                mu.modulus,
                mu.mu[1].atan2(mu.mu[0]),
                mu.rate,
                mu.frequency,
                mu.mode
            );
        }
        let _ = writeln!(
            s,
            "trivial multiplier: within {:.1e} of 1, its eigenvector along f(x0) to {:.1e} rad (left out of the verdict)",
            c.trivial_error, c.trivial_angle
        );
        if let Some(v) = &c.verdict {
            let _ = writeln!(s, "exact: {}", v.text);
        }
        let eig: Vec<String> = c
            .averaged_eigenvalues
            .iter()
            .map(|e| format!("{:.4} {:+.4}i", e[0], e[1]))
            .collect();
        let _ = writeln!(
            s,
            "averaged theory: {}{}",
            c.averaged_verdict,
            if eig.is_empty() {
                String::new()
            } else {
                format!("; eigenvalues {}", eig.join(", "))
            }
        );
        let _ = writeln!(s, "comparison: {}", c.comparison);
    }
    s
}

/// Arguments of `stability --vary`.
pub struct VaryArgs<'a> {
    /// Built-in scenario name or TOML path.
    pub scenario: &'a str,
    /// The parameter path.
    pub path: &'a str,
    /// First value, as given.
    pub from: &'a str,
    /// Last value, as given.
    pub to: &'a str,
    /// Number of values.
    pub steps: usize,
    /// Output directory.
    pub out: Option<&'a Path>,
    /// JSON output file.
    pub json: Option<&'a Path>,
}

/// `stability --vary PATH FROM TO`: the continuation of every configuration's orbit.
pub fn vary(args: &VaryArgs) -> Result<()> {
    let (spec, model) = crate::scenario_arg::load(args.scenario)?;
    let num = |name: &str, text: &str| -> Result<f64> {
        text.parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .ok_or_else(|| anyhow::anyhow!("--vary {name}: '{text}' is not a finite number"))
    };
    let (from, to) = (num("FROM", args.from)?, num("TO", args.to)?);
    if from >= to {
        anyhow::bail!("--vary: FROM = {from} must be below TO = {to}");
    }
    if args.steps < 2 || args.steps > 1000 {
        anyhow::bail!("--steps: {} is outside 2..=1000", args.steps);
    }
    let base = toml::Value::try_from(&spec)?;
    let path = args.path.to_string();
    let make = |v: f64| -> vibrosync::Result<vibrosync::Model> {
        let mut val = base.clone();
        vibrosync::sweep::path::set_number(&mut val, &path, v).map_err(|rule| {
            vibrosync::Error::TheoryNotApplicable(format!("--vary {path} = {v}: {rule}"))
        })?;
        let s: vibrosync::Spec = val
            .try_into()
            .map_err(|e: toml::de::Error| vibrosync::Error::Parse(e.to_string()))?;
        s.validate()
    };
    // Refuse a path or a range the scenario does not take before any orbit.
    make(from)?;
    make(to)?;
    let values: Vec<f64> = (0..args.steps)
        .map(|k| from + (to - from) * k as f64 / (args.steps - 1) as f64)
        .collect();
    let tolerance = 1e-4 * (to - from);
    let opts = StabilityOptions::default();
    // Each configuration at its latest interval (where the machine has run longest).
    let visits: Vec<(Vec<bool>, [f64; 2])> = model
        .run()
        .configurations()
        .into_iter()
        .filter_map(|(on, ivs)| ivs.last().map(|&iv| (on, iv)))
        .collect();
    let mut all = vec![];
    for (on, iv) in &visits {
        all.push(stability::continuation(
            &make, on, *iv, &values, tolerance, &opts,
        )?);
    }
    let names = |on: &[bool]| -> String {
        let n: Vec<&str> = model
            .machine()
            .motors()
            .iter()
            .zip(on)
            .filter(|(_, &o)| o)
            .map(|(m, _)| m.name.as_str())
            .collect();
        if n.is_empty() {
            "no motor".into()
        } else {
            n.join(" + ")
        }
    };
    // The table.
    let mut csv = String::from(
        "motors_on,value,bisection,orbit,speed_rpm,phase_1_2_deg,exact,dominant_rate_per_s,dominant_mode,slowest_rotor_rate_per_s,averaged_slowest_rate_per_s,comparison\n",
    );
    let mut text = format!(
        "Continuation of {} along {} from {from} to {to} ({} values; changes bracketed to {tolerance:e}):\n",
        model.name(),
        args.path,
        args.steps
    );
    for c in &all {
        let _ = writeln!(text, "\n== {} on ==", names(&c.motors_on));
        for p in &c.points {
            let st = &p.stability;
            let rotor = st.multipliers.iter().find(|m| m.kind == ModeKind::Rotors);
            let avg = st
                .averaged_eigenvalues
                .iter()
                .map(|e| e[0])
                .fold(f64::NEG_INFINITY, f64::max);
            let (speed, phase) = match &st.orbit {
                Some(o) => (
                    o.speed_rpm,
                    o.phases_deg.first().copied().unwrap_or(f64::NAN),
                ),
                None => (f64::NAN, f64::NAN),
            };
            let (class, rate, mode) = match &st.verdict {
                Some(v) => (v.class.clone(), v.dominant_rate, v.dominant_mode.clone()),
                None => ("no orbit".into(), f64::NAN, String::new()),
            };
            let num = |v: f64| {
                if v.is_finite() {
                    format!("{v}")
                } else {
                    String::new()
                }
            };
            let _ = writeln!(
                csv,
                "{},{},{},{},{},{},{},{},\"{}\",{},{},\"{}\"",
                names(&c.motors_on),
                p.value,
                p.bisection,
                st.orbit.is_some(),
                num(speed),
                num(phase),
                class,
                num(rate),
                mode,
                num(rotor.map(|m| m.rate).unwrap_or(f64::NAN)),
                num(avg),
                st.comparison.replace('"', "'")
            );
            if !p.bisection {
                let _ = writeln!(
                    text,
                    "  {} = {:<12} {:>10} r/min  exact {:<9} slowest rotor mode {:>9.4}/s  averaged {:>9}/s  {}",
                    args.path,
                    format!("{:.6}", p.value),
                    if speed.is_finite() { format!("{speed:.3}") } else { "-".into() },
                    class,
                    rotor.map(|m| m.rate).unwrap_or(f64::NAN),
                    if avg.is_finite() { format!("{avg:.4}") } else { "-".into() },
                    if st.orbit.is_none() { st.no_orbit.clone().unwrap_or_default() } else { st.comparison.clone() }
                );
            }
        }
        for ch in &c.changes {
            let _ = writeln!(
                text,
                "  change of the {} verdict: {} -> {} between {} = {:.6} and {:.6}",
                ch.which, ch.from, ch.to, args.path, ch.bracket[0], ch.bracket[1]
            );
        }
        if c.changes.is_empty() {
            let _ = writeln!(text, "  no change of stability in the range");
        }
    }
    let out = args.out.map(Path::to_path_buf).unwrap_or_else(|| {
        Path::new("out").join(format!(
            "stability-{}",
            crate::output::safe_name(model.name())
        ))
    });
    let dir = crate::output::RunDir::begin(&out, "stability --vary")?;
    crate::output::write_atomic(&dir.path().join("continuation.csv"), csv.as_bytes())?;
    crate::plot::draw_figure(
        &figure(&all, args.path, &names),
        &dir.path().join("continuation"),
    )?;
    dir.commit()?;
    if let Some(path) = args.json {
        crate::output::write_atomic(path, serde_json::to_string_pretty(&all)?.as_bytes())?;
    }
    crate::terminal::print_text(&text);
    say!(
        "wrote {} and continuation.png, .svg",
        out.join("continuation.csv").display()
    );
    Ok(())
}

/// One panel per configuration: the slowest rotor mode's Floquet rate and the dominant
/// exponent against the parameter, the averaged theory's slowest eigenvalue beside them.
fn figure(
    all: &[stability::Continuation],
    path: &str,
    names: &dyn Fn(&[bool]) -> String,
) -> crate::plot::Figure {
    use crate::plot::{Figure, Panel, Series, Style};
    let panels = all
        .iter()
        .map(|c| {
            let x: Vec<f64> = c.points.iter().map(|p| p.value).collect();
            let pick = |f: &dyn Fn(&stability::ConfigurationStability) -> Option<f64>| -> Vec<f64> {
                c.points
                    .iter()
                    .map(|p| f(&p.stability).unwrap_or(f64::NAN))
                    .collect()
            };
            let series = vec![
                Series {
                    label: "exact: dominant exponent (any mode)".into(),
                    x: x.clone(),
                    y: pick(&|s| s.verdict.as_ref().map(|v| v.dominant_rate)),
                    style: Style::Line,
                },
                Series {
                    label: "exact: slowest rotor mode".into(),
                    x: x.clone(),
                    y: pick(&|s| {
                        s.multipliers
                            .iter()
                            .find(|m| m.kind == ModeKind::Rotors)
                            .map(|m| m.rate)
                    }),
                    style: Style::Dashed,
                },
                Series {
                    label: "averaged theory: slowest eigenvalue".into(),
                    x: x.clone(),
                    y: pick(&|s| s.averaged_eigenvalues.iter().map(|e| e[0]).reduce(f64::max)),
                    style: Style::Points,
                },
            ];
            let shade_x = c
                .changes
                .iter()
                .map(|ch| {
                    let v = 0.5 * (ch.bracket[0] + ch.bracket[1]);
                    (v, v, format!("{} {} -> {}", ch.which, ch.from, ch.to))
                })
                .collect();
            Panel {
                title: format!("{} on: growth rates (> 0 unstable)", names(&c.motors_on)),
                x_label: path.to_string(),
                y_label: "rate, 1/s".into(),
                series,
                x_range: x.first().zip(x.last()).map(|(a, b)| (*a, *b)),
                y_range: None,
                shade_x,
            }
        })
        .collect();
    Figure {
        title: format!("Exact stability along {path}"),
        panels,
        columns: 1,
        panel_size: (900, 380),
    }
}
