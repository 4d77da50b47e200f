//! `vibrosync bench --scaling`: how the cost grows with the simulated duration, the number of
//! rotors and the points of a sweep, with fitted log-log slopes, as a table, JSON and one
//! picture (docs/performance.md §11).

use crate::bench_cmd::BenchArgs;
use crate::plot::{self, Figure, Panel, Series, Style};
use anyhow::{ensure, Result};
use std::fmt::Write as _;
use vibrosync::scaling::{self, Curve, Fit, Grids, Report, Row};

/// What a slope is, as `scaling.json` says it.
const SLOPE_MEANING: &str =
    "least-squares slope of log10(quantity) against log10(x): 1 is linear in x";

/// Repetitions of every point when `--repeat` is not given.
pub const DEFAULT_REPEAT: usize = 3;

/// Runs `bench --scaling` (or refuses `--quick` without it).
pub fn run(args: &BenchArgs) -> Result<()> {
    ensure!(
        args.scaling,
        "--quick: only with --scaling (it shrinks the scaling measurement's grids)"
    );
    for (given, opt) in [
        (args.scenario.is_some(), "SCENARIO"),
        (args.method.is_some(), "--method"),
        (args.rtol.is_some(), "--rtol"),
        (args.max_step.is_some(), "--max-step"),
        (args.json.is_some(), "--json"),
        (args.work_precision, "--work-precision"),
    ] {
        ensure!(
            !given,
            "{opt}: cannot be combined with --scaling, which measures its own machines at its \
             own settings (docs/performance.md §11) and writes its JSON into --out"
        );
    }
    let repeat = args.repeat.unwrap_or(DEFAULT_REPEAT);
    ensure!(
        (1..=scaling::MAX_REPEAT).contains(&repeat),
        "--repeat: must lie within [1, {}] with --scaling, got {repeat}",
        scaling::MAX_REPEAT
    );
    let grids = if args.quick {
        Grids::quick()
    } else {
        Grids::full()
    };
    // The output folder is checked (and begun) before minutes of measuring, not after them.
    let dir = crate::output::RunDir::begin(args.out, "bench --scaling")?;
    println!(
        "bench --scaling{}: {repeat} timed runs per point (a sweep over {} s: one), in one \
         process",
        if args.quick { " --quick" } else { "" },
        scaling::SWEEP_REPEAT_LIMIT_S
    );
    for n in grids.describe() {
        println!("  {n}");
    }
    let report = scaling::measure(&grids, repeat, &mut |r: &Row| println!("{}", row_line(r)))?;
    print!("{}", slopes_text(&report.fits));
    if let Some(c) = &report.rotor_cost {
        println!(
            "one RHS evaluation against N rotors ({}), fitted: {:.1} + {:.1} N + {:.2} N^2 ns; \
             the N^2 term is {:.0} % of it at N = {}",
            c.quantity,
            c.constant_ns,
            c.per_rotor_ns,
            c.per_rotor_pair_ns,
            100.0 * c.quadratic_share_at_largest,
            c.largest_rotors
        );
    }

    let out = dir.path();
    let mut csv = String::new();
    let _ = writeln!(csv, "{}", scaling::CSV_HEADER);
    for r in &report.rows {
        let _ = writeln!(csv, "{}", r.csv());
    }
    crate::output::write_atomic(&out.join("scaling.csv"), csv.as_bytes())?;
    let x_meaning: std::collections::BTreeMap<_, _> = Curve::ALL
        .iter()
        .map(|c| (c.name(), c.x_meaning()))
        .collect();
    let json = serde_json::json!({
        "command": if args.quick { "bench --scaling --quick" } else { "bench --scaling" },
        "repeat": report.repeat,
        "sweep_repeat_limit_s": scaling::SWEEP_REPEAT_LIMIT_S,
        "grids": report.grids,
        "notes": report.notes,
        "x_meaning": x_meaning,
        "slope_meaning": SLOPE_MEANING,
        "rows": report.rows,
        "fits": report.fits,
        "rotor_cost_fit": report.rotor_cost,
    });
    crate::output::write_atomic(
        &out.join("scaling.json"),
        serde_json::to_string_pretty(&json)?.as_bytes(),
    )?;
    plot::draw_figure(&figure(&report, args.quick), &out.join("scaling"))?;
    dir.commit()?;
    println!(
        "wrote {} (csv, json, png, svg)",
        args.out.join("scaling").display()
    );
    Ok(())
}

/// One measured point in words.
fn row_line(r: &Row) -> String {
    let wall = |s: f64| {
        if s < 1.0 {
            format!("{:.3} ms", s * 1e3)
        } else {
            format!("{s:.2} s")
        }
    };
    let cpu = r
        .cpu_s_median
        .map(|c| format!(", CPU {} ({:.2} of wall)", wall(c), c / r.wall_s_median))
        .unwrap_or_default();
    let head = format!(
        "  {:<16} {:>8} {:<7} {:>11} median, min {:>11} ({} runs{cpu})",
        r.curve.name(),
        r.x,
        match r.curve {
            Curve::Duration => "s",
            Curve::Rotors => "rotors",
            _ => "points",
        },
        wall(r.wall_s_median),
        wall(r.wall_s_min),
        r.runs
    );
    match (r.rhs_evaluations, r.points_per_s) {
        (Some(ev), _) => format!(
            "{head}: {ev} RHS, {:.1} RHS per simulated s, {:.4} ms per simulated s, {:.0} ns \
             per RHS ({:.0} ns CPU)",
            r.evaluations_per_simulated_s.unwrap_or(f64::NAN),
            r.wall_ms_per_simulated_s.unwrap_or(f64::NAN),
            r.ns_per_evaluation.unwrap_or(f64::NAN),
            r.cpu_ns_per_evaluation.unwrap_or(f64::NAN)
        ),
        (None, Some(pps)) => format!(
            "{head}: {pps:.1} points/s, {} threads, {} points not ok",
            r.threads.unwrap_or(0),
            r.failed_points.unwrap_or(0)
        ),
        _ => head,
    }
}

/// The fitted slopes in words.
fn slopes_text(fits: &[Fit]) -> String {
    let mut s = String::from("slopes of log10(y) against log10(x), 1 = linear:\n");
    for f in fits {
        let _ = writeln!(
            s,
            "  {:<16} {:<21} {:<10} x {} .. {}: {:.3}",
            f.curve.name(),
            f.quantity,
            f.points,
            f.x_range[0],
            f.x_range[1],
            f.slope
        );
    }
    s
}

fn slope_of(fits: &[Fit], curve: Curve, quantity: &str, points: &str) -> f64 {
    fits.iter()
        .find(|f| f.curve == curve && f.quantity == quantity && f.points == points)
        .map_or(f64::NAN, |f| f.slope)
}

/// The rows of a curve in size order: (log10 x, log10 y).
fn log_series(rows: &[Row], curve: Curve, y: impl Fn(&Row) -> Option<f64>) -> (Vec<f64>, Vec<f64>) {
    let mut r: Vec<&Row> = rows.iter().filter(|r| r.curve == curve).collect();
    r.sort_by(|a, b| a.x.total_cmp(&b.x));
    let lg = |v: f64| if v > 0.0 { v.log10() } else { f64::NAN };
    (
        r.iter().map(|r| lg(r.x)).collect(),
        r.iter().map(|r| y(r).map_or(f64::NAN, lg)).collect(),
    )
}

/// A dashed line of slope 1 through the series' first point: what linear would be.
fn linear_guide(x: &[f64], y: &[f64]) -> Series {
    let (x0, y0) = (x.first().copied(), y.first().copied());
    let (xs, ys) = match (x0, y0, x.last()) {
        (Some(x0), Some(y0), Some(&x1)) => (vec![x0, x1], vec![y0, y0 + (x1 - x0)]),
        _ => (vec![], vec![]),
    };
    Series {
        label: "slope 1 (linear)".into(),
        x: xs,
        y: ys,
        style: Style::Dashed,
    }
}

fn figure(report: &Report, quick: bool) -> Figure {
    let rows = &report.rows;
    let fits = &report.fits;
    let s = |c, q| slope_of(fits, c, q, "all");
    let (dx, dy) = log_series(rows, Curve::Duration, |r| Some(r.wall_s_median * 1e3));
    let (_, dc) = log_series(rows, Curve::Duration, |r| r.cpu_s_median.map(|c| c * 1e3));
    let (_, de) = log_series(rows, Curve::Duration, |r| {
        r.rhs_evaluations.map(|v| v as f64 / 1e3)
    });
    let duration = Panel {
        title: "wall time against simulated duration (paper-fig9, both motors on)".into(),
        x_label: "log10 simulated duration (s)".into(),
        y_label: "log10 wall / CPU time (ms), log10 RHS / 1000".into(),
        series: vec![
            Series {
                label: format!(
                    "wall time, slope {:.3}",
                    s(Curve::Duration, "wall_s_median")
                ),
                x: dx.clone(),
                y: dy.clone(),
                style: Style::Line,
            },
            Series {
                label: format!("CPU time, slope {:.3}", s(Curve::Duration, "cpu_s_median")),
                x: dx.clone(),
                y: dc,
                style: Style::Points,
            },
            Series {
                label: format!(
                    "RHS evaluations / 1000, slope {:.3}",
                    s(Curve::Duration, "rhs_evaluations")
                ),
                x: dx.clone(),
                y: de,
                style: Style::Points,
            },
            linear_guide(&dx, &dy),
        ],
        ..Panel::default()
    };
    let (rx, ry) = log_series(rows, Curve::Rotors, |r| Some(r.wall_s_median * 1e3));
    let (_, rn) = log_series(rows, Curve::Rotors, |r| r.ns_per_evaluation);
    let (_, rc) = log_series(rows, Curve::Rotors, |r| r.cpu_ns_per_evaluation);
    let (_, re) = log_series(rows, Curve::Rotors, |r| {
        r.rhs_evaluations.map(|v| v as f64 / 1e3)
    });
    let rotors = Panel {
        title: format!(
            "wall time against the number of rotors ({} s each)",
            report.grids.rotors_duration_s
        ),
        x_label: "log10 rotors".into(),
        y_label: "log10 wall time (ms), log10 RHS / 1000".into(),
        series: vec![
            Series {
                label: format!("wall time, slope {:.3}", s(Curve::Rotors, "wall_s_median")),
                x: rx.clone(),
                y: ry.clone(),
                style: Style::Line,
            },
            Series {
                label: format!(
                    "RHS evaluations / 1000, slope {:.3}",
                    s(Curve::Rotors, "rhs_evaluations")
                ),
                x: rx.clone(),
                y: re,
                style: Style::Points,
            },
            linear_guide(&rx, &ry),
        ],
        ..Panel::default()
    };
    let per_evaluation = Panel {
        title: "cost of one RHS evaluation against the number of rotors".into(),
        x_label: "log10 rotors".into(),
        y_label: "log10 time per RHS evaluation (ns)".into(),
        series: vec![
            Series {
                label: format!(
                    "wall time, all-in, slope {:.3}",
                    s(Curve::Rotors, "ns_per_evaluation")
                ),
                x: rx.clone(),
                y: rn.clone(),
                style: Style::Line,
            },
            Series {
                label: format!(
                    "CPU time, slope {:.3}",
                    s(Curve::Rotors, "cpu_ns_per_evaluation")
                ),
                x: rx.clone(),
                y: rc.clone(),
                style: Style::Points,
            },
            linear_guide(&rx, &rn),
        ],
        ..Panel::default()
    };
    let (tx, ty) = log_series(rows, Curve::SweepTheory, |r| Some(r.wall_s_median));
    let (sx, sy) = log_series(rows, Curve::SweepSimulation, |r| Some(r.wall_s_median));
    let (_, tc) = log_series(rows, Curve::SweepTheory, |r| r.cpu_s_median);
    let (_, sc) = log_series(rows, Curve::SweepSimulation, |r| r.cpu_s_median);
    let sweeps = Panel {
        title: format!(
            "sweep time against points (paper-regions plane; simulations of {} s)",
            report.grids.sweep_simulation_duration_s
        ),
        x_label: "log10 sweep points".into(),
        y_label: "log10 wall / CPU time (s)".into(),
        series: vec![
            Series {
                label: format!(
                    "theory only, slope {:.3}",
                    s(Curve::SweepTheory, "wall_s_median")
                ),
                x: tx.clone(),
                y: ty.clone(),
                style: Style::Line,
            },
            Series {
                label: format!(
                    "theory and simulation, slope {:.3}",
                    s(Curve::SweepSimulation, "wall_s_median")
                ),
                x: sx.clone(),
                y: sy,
                style: Style::Line,
            },
            Series {
                label: format!(
                    "theory only, CPU time of all threads, slope {:.3}",
                    s(Curve::SweepTheory, "cpu_s_median")
                ),
                x: tx.clone(),
                y: tc,
                style: Style::Points,
            },
            Series {
                label: format!(
                    "with simulation, CPU time, slope {:.3}",
                    s(Curve::SweepSimulation, "cpu_s_median")
                ),
                x: sx,
                y: sc,
                style: Style::Points,
            },
            linear_guide(&tx, &ty),
        ],
        ..Panel::default()
    };
    Figure {
        title: format!(
            "Scaling{}: median of {} runs per point, log-log",
            if quick { " (--quick grids)" } else { "" },
            report.repeat
        ),
        panels: vec![duration, rotors, per_evaluation, sweeps],
        columns: 2,
        panel_size: (760, 520),
    }
}
