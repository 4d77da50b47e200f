//! `vibrosync bench`: wall time, solver work and measured accuracy of a scenario's run, and
//! the work-precision diagram of every method (docs/performance.md).

use crate::plot::{self, Figure, Panel, Series, Style};
use anyhow::{ensure, Result};
use std::fmt::Write as _;
use std::path::Path;
use vibrosync::bench::{self, BenchReport, BenchSettings, WpPoint, WP_REFERENCE_RTOL};
use vibrosync::model::Method;

/// Arguments of `bench`.
pub struct BenchArgs<'a> {
    /// Built-in scenario name or TOML path (default: paper-fig9).
    pub scenario: Option<&'a str>,
    /// Repetitions (default: 20; 3 with `scaling`).
    pub repeat: Option<usize>,
    /// JSON output file.
    pub json: Option<&'a Path>,
    /// Method (default: the fast setting's).
    pub method: Option<&'a str>,
    /// Relative tolerance (default: the fast setting's).
    pub rtol: Option<f64>,
    /// Largest step (default: the fast setting's).
    pub max_step: Option<f64>,
    /// Work-precision diagram instead of one setting.
    pub work_precision: bool,
    /// How the cost grows with duration, rotors and sweep points (`crate::scaling_cmd`).
    pub scaling: bool,
    /// With `scaling`: every grid shrunk.
    pub quick: bool,
    /// Output directory of the work-precision or scaling table and picture.
    pub out: &'a Path,
}

fn parse_method(name: &str) -> Result<Method> {
    Ok(match name {
        "dp54" => Method::Dp54,
        "dop853" => Method::Dop853,
        "rk4" => Method::Rk4,
        "ark436" => Method::Ark436,
        o => anyhow::bail!(
            "--method: must be \"dp54\", \"dop853\", \"rk4\" or \"ark436\", got \"{o}\""
        ),
    })
}

/// Runs the command.
pub fn run(args: &BenchArgs) -> Result<()> {
    if args.scaling || args.quick {
        return crate::scaling_cmd::run(args);
    }
    let repeat = args.repeat.unwrap_or(20);
    ensure!(
        (1..=bench::MAX_REPEAT).contains(&repeat),
        "--repeat: must lie within [1, {}], got {}",
        bench::MAX_REPEAT,
        repeat
    );
    if let Some(r) = args.rtol {
        ensure!(
            r.is_finite() && (1e-14..=1e-2).contains(&r),
            "--rtol: must lie within [1e-14, 1e-2], got {r}"
        );
    }
    if let Some(h) = args.max_step {
        ensure!(
            h.is_finite() && h >= bench::MIN_MAX_STEP,
            "--max-step: must be >= {:e} s, got {h}",
            bench::MIN_MAX_STEP
        );
    }
    if args.work_precision {
        for (given, opt) in [
            (args.method.is_some(), "--method"),
            (args.rtol.is_some(), "--rtol"),
            (args.max_step.is_some(), "--max-step"),
            (args.json.is_some(), "--json"),
        ] {
            ensure!(
                !given,
                "{opt}: cannot be combined with --work-precision, which runs every method over \
                 its own range of tolerances and writes its JSON into --out"
            );
        }
    }
    if let Some(path) = args.json {
        // Refuse an impossible target before the timed runs, not after them.
        ensure!(
            !path.is_dir(),
            "--json: cannot write {}: it is a directory (give a file name)",
            path.display()
        );
    }
    let scenario = args.scenario.unwrap_or(vibrosync::scenarios::DEFAULT);
    let (spec, model) = crate::scenario_arg::load(scenario)?;
    let name = spec.name.clone().unwrap_or_else(|| scenario.to_string());
    if args.work_precision {
        return work_precision(&name, &model, repeat, args.out);
    }
    let mut settings = BenchSettings {
        repeat,
        ..BenchSettings::default()
    };
    if let Some(m) = args.method {
        settings.method = parse_method(m)?;
    }
    if let Some(r) = args.rtol {
        settings.rtol = r;
    }
    if let Some(h) = args.max_step {
        settings.max_step = h;
    }
    let report = bench::bench(&name, &model, &settings)?;
    print!("{}", text_report(&report));
    if let Some(path) = args.json {
        crate::output::write_atomic(path, serde_json::to_string_pretty(&report)?.as_bytes())?;
        println!("wrote {}", path.display());
    }
    Ok(())
}

fn text_report(r: &BenchReport) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "bench {}: {} at rtol {:.0e}, max step {} s, {} runs of {} s, {} states x {} samples ({} Hz) in memory",
        r.scenario,
        r.method,
        r.rtol,
        r.max_step,
        r.repeat,
        r.duration_s,
        r.states,
        r.samples,
        r.sample_rate_hz
    );
    let _ = writeln!(
        s,
        "  wall time: median {:.3} ms, min {:.3} ms",
        r.wall_ms_median, r.wall_ms_min
    );
    let _ = writeln!(
        s,
        "  solver: {} RHS evaluations, {} steps, {} rejected",
        r.rhs_evaluations, r.steps, r.rejected
    );
    let phases = if r.accuracy.phase_deg.is_nan() {
        "phases not measured (no synchronized window)".to_string()
    } else {
        format!(
            "phases {:.2e} deg (synchronized windows)",
            r.accuracy.phase_deg
        )
    };
    let _ = writeln!(
        s,
        "  accuracy vs {} at rtol {:.0e}: speeds {:.2e} r/min, {phases}",
        r.accuracy.reference_method, r.accuracy.reference_rtol, r.accuracy.speed_rpm,
    );
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.4}"))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    for (w, rw) in r.windows.iter().zip(&r.reference_windows) {
        let phase = if rw.synchronized == Some(true) {
            format!(
                ", 2alpha {} deg (reference {})",
                list(&w.phase_deg),
                list(&rw.phase_deg)
            )
        } else if rw.synchronized == Some(false) {
            ", not synchronized (phase not a steady quantity, not counted)".to_string()
        } else {
            String::new()
        };
        let _ = writeln!(
            s,
            "  window [{}, {}] s: {} r/min (reference {}){phase}",
            w.window[0],
            w.window[1],
            list(&w.speed_rpm),
            list(&rw.speed_rpm),
        );
    }
    s
}

fn work_precision(name: &str, model: &vibrosync::Model, repeat: usize, out: &Path) -> Result<()> {
    let points = bench::work_precision(name, model, repeat, &mut |p: &WpPoint| {
        eprintln!(
            "  {:<7} {:>8.0e}  {:>9.3} ms  {:>7} RHS  error {:.2e}{}",
            p.method,
            p.setting,
            p.wall_ms_median,
            p.rhs_evaluations,
            p.max_error,
            p.error
                .as_deref()
                .map(|e| format!("  ({e})"))
                .unwrap_or_default()
        );
    })?;
    let mut table = String::new();
    let _ = writeln!(
        table,
        "method,setting,wall_ms_median,wall_ms_min,rhs_evaluations,steps,rejected,speed_error_rpm,phase_error_deg,max_error,error"
    );
    for p in &points {
        let _ = writeln!(
            table,
            "{},{:e},{},{},{},{},{},{:e},{:e},{:e},{}",
            p.method,
            p.setting,
            p.wall_ms_median,
            p.wall_ms_min,
            p.rhs_evaluations,
            p.steps,
            p.rejected,
            p.speed_error_rpm,
            p.phase_error_deg,
            p.max_error,
            p.error.as_deref().unwrap_or("").replace(',', ";")
        );
    }
    let dir = crate::output::RunDir::begin(out, "bench --work-precision")?;
    let target = out;
    let out = dir.path();
    crate::output::write_atomic(&out.join("work-precision.csv"), table.as_bytes())?;
    let json = serde_json::json!({
        "scenario": name,
        "repeat": repeat,
        "reference": {"method": "dop853", "rtol": WP_REFERENCE_RTOL},
        "setting_meaning": "relative tolerance (dp54, dop853, ark436) or fixed step in s (rk4)",
        "error_meaning": "largest deviation from the reference of the steady-window speeds (r/min) and, in synchronized windows, phase differences (deg)",
        "points": points,
    });
    crate::output::write_atomic(
        &out.join("work-precision.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    let mut series = Vec::new();
    for label in ["dp54", "dop853", "rk4", "ark436"] {
        let pts: Vec<&WpPoint> = points
            .iter()
            .filter(|p| p.method == label && p.error.is_none() && p.max_error > 0.0)
            .collect();
        let x: Vec<f64> = pts.iter().map(|p| p.max_error.log10()).collect();
        let y: Vec<f64> = pts.iter().map(|p| p.wall_ms_median.log10()).collect();
        series.push(Series {
            label: label.to_string(),
            x,
            y,
            style: Style::Line,
        });
    }
    let fig = Figure {
        title: format!("Work-precision diagram: {name}, all states at the sample rate into memory"),
        panels: vec![Panel {
            title: format!(
                "median wall time of {} runs vs error against dop853 at rtol {:e}",
                repeat, WP_REFERENCE_RTOL
            ),
            x_label: "log10 error (r/min and deg)".into(),
            y_label: "log10 wall time (ms)".into(),
            series,
            shade_x: vec![(-3.0, -3.0, "goal: 1e-3".to_string())],
            ..Panel::default()
        }],
        columns: 1,
        panel_size: (900, 600),
    };
    plot::draw_figure(&fig, &out.join("work-precision"))?;
    dir.commit()?;
    println!(
        "wrote {} (csv, json, png, svg)",
        target.join("work-precision").display()
    );
    Ok(())
}
