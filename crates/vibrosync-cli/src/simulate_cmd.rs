//! `vibrosync simulate`: run a scenario and write the trajectory, the summary and the pictures.

use crate::output::{with_temp_file, write_atomic, RunDir};
use anyhow::{Context, Result};
use std::path::Path;
use vibrosync::analysis::{analyze_run, Summary};
use vibrosync::simulate::{simulate, SimulationResult};
use vibrosync::trajectory_table::TrajectoryTable;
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
    /// Extra trajectory columns (none: the default table).
    pub columns: &'a [vibrosync::trajectory_table::ExtraColumns],
    /// Keep every N-th sample of the trajectory table.
    pub every: usize,
    /// The parameters not from the scenario as a table instead of a count line.
    pub verbose: bool,
}

/// Runs a model and builds its summary.
pub fn run_model(model: &Model, rtol: Option<f64>) -> Result<(SimulationResult, Summary)> {
    let model = match rtol {
        Some(r) => model.with_rtol(r, "set by --rtol")?,
        None => model.clone(),
    };
    let start = std::time::Instant::now();
    let result = simulate(&model)?;
    let wall = start.elapsed().as_secs_f64();
    let summary = analyze_run(&model, &result, wall);
    Ok((result, summary))
}

/// Why a window is not synchronized: the rotors that do not run (a rotor at rest is never
/// synchronized), else a drifting or slipping phase.
pub fn not_synchronized(w: &vibrosync::analysis::WindowSummary) -> String {
    w.stopped_words()
        .unwrap_or_else(|| "NOT synchronized (phase drifts or slips)".to_string())
}

/// Short human-readable summary; the parameters not from the scenario as one count line, or
/// with `verbose` as a table.
pub fn print_summary(model: &Model, s: &Summary, verbose: bool) {
    println!(
        "scenario {}: {} rotors, {} motors, {:.1} s",
        s.scenario,
        model.machine().rotors().len(),
        model.machine().motors().len(),
        model.run().duration()
    );
    let defaults = crate::terminal::not_from_scenario(&s.parameters);
    if verbose && !defaults.is_empty() {
        println!("not from the scenario (defaults/derived):");
        for row in crate::terminal::table(&defaults) {
            println!("  {row}");
        }
    } else if !defaults.is_empty() {
        println!(
            "{}",
            crate::terminal::count_line(defaults.len(), "summary.json `parameters`")
        );
    }
    let modes: Vec<String> = s
        .modes
        .iter()
        .map(|m| format!("{:.2} Hz ({})", m.frequency_hz, m.describe()))
        .collect();
    if !modes.is_empty() {
        println!("body modes: {}", modes.join("; "));
    }
    for w in &s.windows {
        let speeds: Vec<String> = w.speed_rpm.iter().map(|v| format!("{v:.2}")).collect();
        // A mean phase of a drifting pair means nothing: print it only when locked.
        let phases: Vec<String> = w
            .phase_deg
            .iter()
            .map(|v| match w.synchronized {
                Some(true) => format!("{:.2}", vibrosync::units::for_display_360(*v, 2)),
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
                (Some(false), _) => not_synchronized(w),
                (None, _) if w.speed_rpm.is_empty() => "too few samples in the window".to_string(),
                (None, _) => "single rotor".to_string(),
            }
        );
        if let Some(b) = &w.body_motion {
            let points: Vec<String> = w
                .motion
                .iter()
                .map(|(name, m)| format!("{name} {}", m.describe()))
                .collect();
            let points = if points.is_empty() {
                String::new()
            } else {
                format!("; points: {}", points.join(", "))
            };
            println!("      motion: body {}{points}", b.describe());
        }
        if let Some(m) = &w.measured {
            println!("      measured: {}", m.describe_points());
            println!("      {}; {}", m.describe_supports(), m.describe_motors());
        }
    }
    for p in &s.passages {
        println!("passage: {}", p.describe());
    }
    for r in &s.remarks {
        println!("note: {r}");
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
    // Every file into a temporary folder beside --out, put in place whole at the end.
    let dir = RunDir::begin(args.out, "simulate")?;
    let (result, summary) = run_model(&model, args.rtol)?;
    let json = serde_json::to_string_pretty(&summary)?;
    if !args.summary_only {
        let table = if args.columns.is_empty() && args.every == 1 {
            TrajectoryTable::from_run(&model, &result)
        } else {
            TrajectoryTable::with_extra(&model, &result.trajectory, args.columns, args.every)
        };
        with_temp_file(&dir.path().join("trajectory.csv"), |tmp| {
            let file = std::fs::File::create(tmp)?;
            table.write_csv(std::io::BufWriter::new(file))?;
            Ok(())
        })
        .with_context(|| format!("cannot write {}", args.out.join("trajectory.csv").display()))?;
        if !args.no_plots {
            crate::plot::simulation::simulation_panel(&model, &result, dir.path())?;
            crate::plot::simulation::resonance_figure(&model, &result, dir.path())?;
        }
    }
    write_atomic(&dir.path().join("summary.json"), json.as_bytes())?;
    dir.commit()?;
    if !crate::terminal::quiet() {
        print_summary(&model, &summary, args.verbose);
        println!("wrote {}", args.out.display());
    }
    Ok(())
}
