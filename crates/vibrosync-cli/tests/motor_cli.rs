//! `motor` through the real binary: the example scenario's nameplate motors (fitted circuit,
//! V/f start, the given-versus-model table and its JSON), the paper's given circuits, the
//! simulate summary naming the fitted circuit as derived, and an inconsistent nameplate refused.

mod common;

use std::path::PathBuf;

fn example() -> PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../examples/nameplate-vf-start.toml")
}

#[test]
fn motor_shows_the_fitted_circuit_and_each_figure_against_the_model() {
    let dir = common::fresh_dir("motor_cli", "example");
    let json = dir.join("motors.json");
    let out = common::vibrosync()
        .arg("motor")
        .arg(example())
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert_eq!(
        text.matches("circuit fitted to its nameplate (X_ls = X_lr by least squares on starting_torque_ratio, starting_current_ratio, breakdown_torque_ratio)").count(),
        2,
        "{text}"
    );
    assert!(
        text.contains("start: V/f ramp from 1 Hz to 30 Hz over 4 s, boost 0.05 (U / U_n at 0 Hz)"),
        "{text}"
    );
    assert!(
        text.contains("rating: 750 W, 4.97359 N m, 1.73 A, 1440 r/min (400 V line, 50 Hz)"),
        "{text}"
    );
    for line in ["rated_speed_rpm r/min", "power_factor", "efficiency"] {
        let row = text
            .lines()
            .find(|l| l.trim_start().starts_with(line))
            .unwrap_or_else(|| panic!("no row {line} in {text}"));
        assert!(
            row.ends_with("+0.000 %") || row.ends_with("-0.000 %"),
            "{row}"
        );
    }
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let m = &v[0];
    assert_eq!(m["name"], "motor1");
    assert_eq!(m["nameplate"]["fitted"], true);
    assert_eq!(m["supply"]["start"]["type"], "v/f");
    assert_eq!(m["nameplate"]["rating"]["power_w"], 750.0);
    assert!((m["nameplate"]["rating"]["speed_rpm"].as_f64().unwrap() - 1440.0).abs() < 1e-9);
    assert_eq!(m["circuit"]["kind"], "induction");
    assert!(m["circuit"]["rs_ohm"].as_f64().unwrap() > 0.0);
    assert_eq!(m["supply"]["start"]["duration_s"], 4.0);
    let figs = m["nameplate"]["figures"].as_array().unwrap();
    for f in figs.iter().take(5) {
        let e = f["relative_error"].as_f64().unwrap();
        let tol = if f["name"] == "rated_current" {
            0.01
        } else {
            1e-6
        };
        assert!(e.abs() < tol, "{f}");
    }
    // The paper's motors: circuits given, no nameplate.
    let out = common::vibrosync()
        .args(["motor", "paper-fig9"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(out.status.success());
    assert_eq!(
        text.matches("circuit given, no nameplate").count(),
        2,
        "{text}"
    );
    assert!(text.contains("R_s = 22.89 ohm"), "{text}");
}

#[test]
fn simulate_lists_the_fitted_circuit_as_derived() {
    let dir = common::fresh_path("motor_cli", "simulate");
    let out = common::vibrosync()
        .arg("simulate")
        .arg(example())
        .arg("--summary-only")
        .arg("--verbose")
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for p in ["rs", "rr", "ls", "lr", "lm"] {
        let line = text
            .lines()
            .find(|l| l.trim_start().starts_with(&format!("motor[0].{p} ")))
            .unwrap_or_else(|| panic!("motor[0].{p} not listed in {text}"));
        let cells: Vec<&str> = line.split("  ").filter(|c| !c.is_empty()).collect();
        assert!(
            cells.iter().any(|c| c.trim() == "derived")
                && line.contains("fitted from the nameplate"),
            "{line}"
        );
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    let rs = summary["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "motor[1].rs")
        .unwrap();
    assert_eq!(rs["source"], "derived");
}

#[test]
fn an_inconsistent_nameplate_is_refused() {
    let dir = common::fresh_dir("motor_cli", "bad");
    let text = std::fs::read_to_string(example()).unwrap().replacen(
        "efficiency = 0.825",
        "efficiency = 1.2",
        1,
    );
    let path = dir.join("bad.toml");
    std::fs::write(&path, text).unwrap();
    let out = common::vibrosync()
        .arg("motor")
        .arg(&path)
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("motor[0].nameplate.efficiency: must be < 1 (a fraction: shaft output / electrical input), got 1.2"),
        "{err}"
    );
}
