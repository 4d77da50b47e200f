//! `vibrosync stability`: the exact stability of the synchronous motion (docs/stability.md)
//! for each motor configuration that a scenario's schedule visits.

use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;
use vibrosync::stability::{self, ModeKind, StabilityAnalysis, StabilityOptions};

/// Runs the command.
pub fn run(scenario: &str, json: Option<&Path>) -> Result<()> {
    let (_spec, model) = crate::scenario_arg::load(scenario)?;
    let a = stability::analyze_stability(&model, &StabilityOptions::default())?;
    let text = report(&a);
    {
        use std::io::Write as _;
        let _ = std::io::stdout().lock().write_all(text.as_bytes());
    }
    if let Some(path) = json {
        crate::output::write_atomic(path, serde_json::to_string_pretty(&a)?.as_bytes())?;
        println!("wrote {}", path.display());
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
