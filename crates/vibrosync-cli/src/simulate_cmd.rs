//! `vibrosync simulate`: run a scenario and write the trajectory, the summary and the pictures.

use crate::output::write_atomic;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;
use vibrosync::analysis::{analyze_run, Summary};
use vibrosync::dynamics::point_displacement;
use vibrosync::simulate::{simulate_with, SimulationResult};
use vibrosync::Model;

/// Options of the command.
pub struct SimulateArgs<'a> {
    /// Built-in name or TOML path.
    pub scenario: &'a str,
    /// Output directory.
    pub out: &'a Path,
    /// Write only summary.json.
    pub summary_only: bool,
    /// Override of the relative tolerance.
    pub rtol: Option<f64>,
    /// Skip the pictures.
    pub no_plots: bool,
}

/// Runs a model and builds its summary.
pub fn run_model(model: &Model, rtol: Option<f64>) -> Result<(SimulationResult, Summary)> {
    let mut model = model.clone();
    if let Some(r) = rtol {
        model.solver.rtol = r;
        if let Some(p) = model.resolved.iter_mut().find(|p| p.name == "solver.rtol") {
            p.value = r;
            p.source = vibrosync::model::Source::Scenario;
            p.note = "set by --rtol".into();
        }
    }
    let model = &model;
    let rtol = model.solver.rtol;
    let start = std::time::Instant::now();
    let result = simulate_with(model, rtol)?;
    let wall = start.elapsed().as_secs_f64();
    let summary = analyze_run(model, &result, rtol, wall);
    Ok((result, summary))
}

/// The trajectory as CSV with named columns and units.
pub fn trajectory_csv(model: &Model, r: &SimulationResult) -> String {
    let tr = &r.trajectory;
    let mut s = String::with_capacity(tr.len() * 300);
    let mut head = vec!["t_s".to_string()];
    for i in 0..tr.nr {
        head.push(format!("phi{}_rad", i + 1));
        head.push(format!("speed{}_rpm", i + 1));
    }
    for k in 1..tr.nr {
        head.push(format!("phase_1_{}_deg", k + 1));
    }
    for d in &model.body.dofs {
        head.push(format!("{}_{}", d.name(), d.unit()));
    }
    for p in &model.points {
        for a in ["x", "y", "z"] {
            head.push(format!("{}_{}_m", p.name, a));
        }
    }
    for m in &model.motors {
        head.push(format!("torque_{}_nm", m.name));
        head.push(format!("current_{}_a", m.name));
    }
    s.push_str(&head.join(","));
    s.push('\n');
    for n in 0..tr.len() {
        let _ = write!(s, "{:.6}", tr.t[n]);
        for i in 0..tr.nr {
            let _ = write!(
                s,
                ",{:.9e},{:.6}",
                tr.phi(n, i),
                vibrosync::analysis::rpm(tr.omega(n, i))
            );
        }
        for k in 1..tr.nr {
            let _ = write!(s, ",{:.6}", (tr.phi(n, 0) - tr.phi(n, k)).to_degrees());
        }
        for d in &model.body.dofs {
            let _ = write!(s, ",{:.9e}", tr.q[n][d.index()]);
        }
        for p in &model.points {
            let u = point_displacement(&tr.q[n], &p.position);
            let _ = write!(s, ",{:.9e},{:.9e},{:.9e}", u[0], u[1], u[2]);
        }
        for k in 0..tr.nm {
            let _ = write!(s, ",{:.6},{:.6}", tr.torque(n, k), tr.current(n, k));
        }
        s.push('\n');
    }
    s
}

/// Short human-readable summary.
pub fn print_summary(model: &Model, s: &Summary) {
    println!(
        "scenario {}: {} rotors, {} motors, {:.1} s",
        s.scenario,
        model.rotors.len(),
        model.motors.len(),
        model.duration
    );
    let defaults: Vec<String> = s
        .parameters
        .iter()
        .filter(|p| p.source != vibrosync::model::Source::Scenario)
        .map(|p| p.describe())
        .collect();
    if !defaults.is_empty() {
        println!("not from the scenario: {}", defaults.join("; "));
    }
    for w in &s.windows {
        let speeds: Vec<String> = w.speed_rpm.iter().map(|v| format!("{v:.2}")).collect();
        // A mean phase of a drifting pair means nothing: print it only when locked.
        let phases: Vec<String> = w
            .phase_deg
            .iter()
            .map(|v| match w.synchronized {
                Some(true) => format!("{:.2}", vibrosync::analysis::for_display_360(*v, 2)),
                _ => "-".into(),
            })
            .collect();
        println!(
            "  [{:5.1}, {:5.1}] s, window [{:.1}, {:.1}], on: {:<16} speed {} r/min, 2alpha {} deg, {}",
            w.interval[0],
            w.interval[1],
            w.window[0],
            w.window[1],
            w.motors_on.join("+"),
            speeds.join(" / "),
            phases.join(" / "),
            match (w.synchronized, w.settled) {
                (Some(true), Some(true)) => "synchronized".to_string(),
                (Some(true), _) => format!(
                    "synchronized, still settling (phase spread {:.1} deg in the window)",
                    w.phase_spread_deg.iter().fold(0.0, |a: f64, &b| a.max(b))
                ),
                (Some(false), _) => "NOT synchronized (phase drifts or slips)".to_string(),
                (None, _) if w.speed_rpm.is_empty() => "too few samples in the window".to_string(),
                (None, _) => "single rotor".to_string(),
            }
        );
    }
    println!(
        "energy: input {:.1} J, closure error {:.3e} J ({:.2e} of input)",
        s.energy.electrical_input_j, s.energy.closure_error_j, s.energy.relative_closure_error
    );
    println!(
        "solver: {}, rtol {:e}: {} steps, {} rejected, {} rhs evaluations, {:.2} s",
        s.solver.method,
        s.solver.rtol,
        s.solver.steps,
        s.solver.rejected_steps,
        s.solver.rhs_evaluations,
        s.solver.wall_seconds
    );
}

/// The command.
pub fn run(args: &SimulateArgs) -> Result<()> {
    let (_spec, model) = crate::scenario_arg::load(args.scenario)?;
    let (result, summary) = run_model(&model, args.rtol)?;
    let json = serde_json::to_string_pretty(&summary)?;
    if !args.summary_only {
        write_atomic(
            &args.out.join("trajectory.csv"),
            trajectory_csv(&model, &result).as_bytes(),
        )?;
        if !args.no_plots {
            crate::plot::simulation::simulation_panel(&model, &result, args.out)?;
        }
    }
    write_atomic(&args.out.join("summary.json"), json.as_bytes())?;
    print_summary(&model, &summary);
    println!("wrote {}", args.out.display());
    Ok(())
}
