//! The `bench` command through the real binary: its JSON, its accuracy figure, the
//! work-precision table and picture, and bad arguments.

use std::path::PathBuf;

mod common;

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("bench_cli", name)
}

fn bench(args: &[&str]) -> std::process::Output {
    common::vibrosync()
        .arg("bench")
        .args(args)
        .output()
        .unwrap()
}

#[test]
fn bench_writes_the_documented_json_fields() {
    let dir = temp_dir("json");
    let json = dir.join("b.json");
    let out = bench(&[
        "paper-fig9",
        "--repeat",
        "3",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("wall time: median"), "{stdout}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    for f in [
        "wall_ms_median",
        "wall_ms_min",
        "rhs_evaluations",
        "steps",
        "rejected",
    ] {
        assert!(
            v[f].as_f64().unwrap() > 0.0 || f == "rejected",
            "{f}: {}",
            v[f]
        );
    }
    assert_eq!(v["repeat"], 3);
    assert_eq!(v["wall_ms"].as_array().unwrap().len(), 3);
    assert!(v["wall_ms_min"].as_f64().unwrap() <= v["wall_ms_median"].as_f64().unwrap());
    assert_eq!(v["states"], 20);
    assert_eq!(v["samples"], 40_001);
    let acc = &v["accuracy"];
    assert!(acc["speed_rpm"].as_f64().unwrap() <= 1e-3, "{acc}");
    assert!(acc["phase_deg"].as_f64().unwrap() <= 1e-3, "{acc}");
    assert_eq!(acc["reference_method"], "dop853");
    assert_eq!(v["windows"].as_array().unwrap().len(), 3);
}

#[test]
fn work_precision_writes_table_json_and_picture_for_every_method() {
    let dir = temp_dir("wp");
    let out = bench(&[
        "paper-fig10",
        "--work-precision",
        "--repeat",
        "1",
        "--out",
        dir.to_str().unwrap(),
    ]);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let csv = std::fs::read_to_string(dir.join("work-precision.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    for m in ["dp54", "dop853", "rk4", "ark436"] {
        assert!(
            rows.iter()
                .filter(|r| r.starts_with(&format!("{m},")))
                .count()
                >= 3,
            "{m} rows in\n{csv}"
        );
    }
    // Tighter tolerances are more accurate: the dp54 errors fall over its range.
    let err = |r: &str| -> f64 { r.split(',').nth(9).unwrap().parse().unwrap() };
    let dp: Vec<f64> = rows
        .iter()
        .filter(|r| r.starts_with("dp54,"))
        .map(|r| err(r))
        .collect();
    assert!(
        dp.first().unwrap() > &(100.0 * dp.last().unwrap()),
        "{dp:?}"
    );
    let png = std::fs::read(dir.join("work-precision.png")).unwrap();
    assert_eq!(&png[1..4], b"PNG");
    assert!(dir.join("work-precision.svg").exists());
    assert!(dir.join("work-precision.json").exists());
    // No temporary files are left behind.
    for e in std::fs::read_dir(&dir).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.starts_with('.'), "left over: {name}");
    }
}

#[test]
fn bad_arguments_name_the_option_the_value_and_the_rule() {
    for (args, needle) in [
        (
            vec!["--repeat", "0"],
            "--repeat: must lie within [1, 100000], got 0",
        ),
        (
            vec!["--repeat", "1000000000000"],
            "--repeat: must lie within [1, 100000], got 1000000000000",
        ),
        (
            // A negative number is a value, not an unknown option.
            vec!["--repeat", "-1"],
            "invalid value '-1' for '--repeat <REPEAT>': must lie within [1, 100000], got -1",
        ),
        (
            vec!["--rtol", "0.5"],
            "--rtol: must lie within [1e-14, 1e-2], got 0.5",
        ),
        (
            vec!["--max-step=-1"],
            "--max-step: must be >= 1e-5 s, got -1",
        ),
        (
            vec!["--method", "rk4"],
            "method: must be an adaptive method",
        ),
        (
            vec!["--work-precision", "--rtol", "1e-5"],
            "--rtol: cannot be combined with --work-precision",
        ),
        (
            vec!["--json", "."],
            "--json: cannot write .: it is a directory",
        ),
        (vec!["--method", "euler"], "--method: must be"),
        (vec!["no-such-scenario"], "no-such-scenario"),
    ] {
        let out = bench(&args);
        assert_eq!(out.status.code(), Some(2), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{args:?}: {err}");
    }
}
