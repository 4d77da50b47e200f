//! `vibrosync bench --scaling --quick` through the real binary: the files it writes, the
//! columns and rows of its table, the physics of its counters (evaluations linear in the
//! simulated duration, states linear in the rotors), and the options it refuses.

use std::collections::BTreeSet;
use std::path::Path;

mod common;

const COLUMNS: &str =
    "curve,x,runs,wall_s_median,wall_s_min,cpu_s_median,rhs_evaluations,steps,rejected,\
states,samples,simulated_s,evaluations_per_simulated_s,wall_ms_per_simulated_s,\
ns_per_evaluation,cpu_ns_per_evaluation,points_per_s,failed_points,threads";

fn bench(args: &[&str]) -> std::process::Output {
    common::vibrosync()
        .arg("bench")
        .args(args)
        .output()
        .unwrap()
}

/// The table as (header, rows of cells).
fn table(dir: &Path) -> (String, Vec<Vec<String>>) {
    let csv = std::fs::read_to_string(dir.join("scaling.csv")).unwrap();
    let mut lines = csv.lines();
    let header = lines.next().unwrap().to_string();
    let rows = lines
        .map(|l| l.split(',').map(str::to_string).collect())
        .collect();
    (header, rows)
}

fn col(header: &str, name: &str) -> usize {
    header
        .split(',')
        .position(|c| c == name)
        .unwrap_or_else(|| panic!("no column {name} in {header}"))
}

fn num(cell: &str) -> f64 {
    cell.parse()
        .unwrap_or_else(|_| panic!("not a number: '{cell}'"))
}

#[test]
fn quick_scaling_writes_its_table_json_and_picture_with_linear_evaluations() {
    let dir = common::fresh_path("scaling_cli", "quick");
    let out = bench(&[
        "--scaling",
        "--quick",
        "--repeat",
        "2",
        "--out",
        dir.to_str().unwrap(),
    ]);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // What was measured is said: the grids, the sink, the sweep's solver, the slopes.
    for needle in [
        "constant-size sink",
        "both motors on from t = 0",
        "(the sweep's solver: ",
        "slopes of log10(y) against log10(x), 1 = linear",
    ] {
        assert!(stdout.contains(needle), "{needle} in\n{stdout}");
    }

    // Exactly the promised files; nothing half-written left beside them.
    let names: BTreeSet<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    let want: BTreeSet<String> = [
        "scaling.csv",
        "scaling.json",
        "scaling.png",
        "scaling.svg",
        "manifest.json",
    ]
    .iter()
    .map(|s| s.to_string())
    .collect();
    assert_eq!(names, want);
    let parent = dir.parent().unwrap();
    for e in std::fs::read_dir(parent).unwrap() {
        let n = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!n.starts_with(".quick"), "left over: {n}");
    }
    let png = std::fs::read(dir.join("scaling.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    let svg = std::fs::read_to_string(dir.join("scaling.svg")).unwrap();
    assert!(svg.contains("slope"), "the slopes are in the picture");

    // The table: the columns promised, one row per grid point, curve by curve.
    let (header, rows) = table(&dir);
    assert_eq!(header, COLUMNS);
    let curves: Vec<&str> = rows.iter().map(|r| r[0].as_str()).collect();
    let mut expect = vec!["duration"; 4];
    expect.extend(["rotors"; 3]);
    expect.extend(["sweep_theory"; 3]);
    expect.extend(["sweep_simulation"; 2]);
    assert_eq!(curves, expect);
    for r in &rows {
        assert_eq!(r.len(), header.split(',').count(), "{r:?}");
        assert_eq!(r[col(&header, "runs")], "2");
        let (med, min) = (
            num(&r[col(&header, "wall_s_median")]),
            num(&r[col(&header, "wall_s_min")]),
        );
        assert!(min > 0.0 && min <= med, "{r:?}");
        // The CPU time (Unix): a thread cannot use more than the wall time, a sweep not
        // more than its threads times it.
        if cfg!(unix) {
            let cpu = num(&r[col(&header, "cpu_s_median")]);
            let threads = r[col(&header, "threads")].parse::<f64>().unwrap_or(1.0);
            let slack = if threads > 1.0 || r[0].starts_with("sweep") {
                0.02
            } else {
                1e-4
            };
            assert!(cpu >= 0.0 && cpu <= threads * med * 1.05 + slack, "{r:?}");
        }
    }
    let of = |curve: &str| -> Vec<&Vec<String>> { rows.iter().filter(|r| r[0] == curve).collect() };

    // Duration: every 1 kHz sample reached the sink; the evaluations grow like the duration.
    let d = of("duration");
    let xs: Vec<f64> = d.iter().map(|r| num(&r[1])).collect();
    assert_eq!(xs, [5.0, 10.0, 20.0, 40.0]);
    let ev: Vec<f64> = d
        .iter()
        .map(|r| num(&r[col(&header, "rhs_evaluations")]))
        .collect();
    for (r, x) in d.iter().zip(&xs) {
        assert_eq!(num(&r[col(&header, "samples")]), x * 1000.0 + 1.0, "{r:?}");
        assert_eq!(r[col(&header, "states")], "20");
    }
    for k in 1..ev.len() {
        let ratio = ev[k] / ev[k - 1];
        assert!((1.8..=2.2).contains(&ratio), "evaluations {ev:?}");
    }
    let per_s: Vec<f64> = d
        .iter()
        .map(|r| num(&r[col(&header, "evaluations_per_simulated_s")]))
        .collect();
    for p in &per_s {
        assert!(
            (p / per_s[3] - 1.0).abs() < 0.1,
            "per simulated s {per_s:?}"
        );
    }

    // Rotors: 4 body DOFs (8 states), an angle, a speed and 4 fluxes per rotor and motor.
    for r in of("rotors") {
        let n = num(&r[1]);
        assert_eq!(num(&r[col(&header, "states")]), 8.0 + 6.0 * n, "{r:?}");
        assert!(num(&r[col(&header, "ns_per_evaluation")]) > 0.0);
    }

    // Sweeps: every point computed and ok, the points per second from the median.
    for curve in ["sweep_theory", "sweep_simulation"] {
        for r in of(curve) {
            assert_eq!(r[col(&header, "failed_points")], "0", "{r:?}");
            let pps = num(&r[col(&header, "points_per_s")]);
            let med = num(&r[col(&header, "wall_s_median")]);
            assert!((pps * med / num(&r[1]) - 1.0).abs() < 1e-9, "{r:?}");
            assert!(r[col(&header, "rhs_evaluations")].is_empty());
        }
    }
    let xs: Vec<f64> = of("sweep_theory").iter().map(|r| num(&r[1])).collect();
    assert_eq!(xs, [20.0, 40.0, 80.0]);

    // The JSON: the same rows and the slopes, the evaluations' one linear.
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("scaling.json")).unwrap()).unwrap();
    assert_eq!(v["command"], "bench --scaling --quick");
    assert_eq!(v["rows"].as_array().unwrap().len(), rows.len());
    let fits = v["fits"].as_array().unwrap();
    let slope = |curve: &str, q: &str| -> f64 {
        fits.iter()
            .find(|f| f["curve"] == curve && f["quantity"] == q && f["points"] == "all")
            .unwrap_or_else(|| panic!("no fit of {q} on {curve}"))["slope"]
            .as_f64()
            .unwrap()
    };
    let s = slope("duration", "rhs_evaluations");
    assert!((s - 1.0).abs() < 0.05, "evaluation slope {s}");
    // Every curve has its slopes.
    for (curve, q) in [
        ("duration", "wall_s_median"),
        ("rotors", "wall_s_median"),
        ("rotors", "ns_per_evaluation"),
        ("sweep_theory", "wall_s_median"),
        ("sweep_simulation", "wall_s_median"),
    ] {
        assert!(slope(curve, q).is_finite(), "{curve} {q}");
    }

    // A second run replaces the first as a whole.
    let again = bench(&[
        "--scaling",
        "--quick",
        "--repeat",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(again.status.success());
    let (_, rows) = table(&dir);
    assert!(rows.iter().all(|r| r[2] == "1"));
}

#[test]
fn options_that_do_not_fit_scaling_are_refused_by_name_before_anything_runs() {
    let dir = common::fresh_path("scaling_cli", "refused");
    let file = common::fresh_dir("scaling_cli", "a-file").join("f");
    std::fs::write(&file, "x").unwrap();
    let d = dir.to_str().unwrap();
    for (args, needle) in [
        (
            vec!["--scaling", "--method", "dp54", "--out", d],
            "--method: cannot be combined with --scaling",
        ),
        (
            vec!["--scaling", "--rtol", "1e-6", "--out", d],
            "--rtol: cannot be combined with --scaling",
        ),
        (
            vec!["paper-fig10", "--scaling", "--out", d],
            "SCENARIO: cannot be combined with --scaling",
        ),
        (
            vec!["--scaling", "--work-precision", "--out", d],
            "--work-precision: cannot be combined with --scaling",
        ),
        (
            vec!["--scaling", "--json", "x.json", "--out", d],
            "--json: cannot be combined with --scaling",
        ),
        (vec!["--quick", "--out", d], "--quick: only with --scaling"),
        (
            vec!["--scaling", "--quick", "--repeat", "5000", "--out", d],
            "--repeat: must lie within [1, 1000] with --scaling, got 5000",
        ),
        (
            vec!["--scaling", "--quick", "--out", file.to_str().unwrap()],
            "is a file, not a folder",
        ),
    ] {
        let out = bench(&args);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} was accepted");
        assert!(err.contains(needle), "{args:?}: {needle} in\n{err}");
        assert!(!err.contains("panicked"), "{err}");
        assert!(!dir.exists(), "{args:?} wrote {}", dir.display());
        assert!(out.stdout.is_empty(), "{args:?} measured before refusing");
    }
    assert_eq!(std::fs::read_to_string(&file).unwrap(), "x");
}
