//! The `simulate` and `scenarios` commands through the real binary.

use std::path::PathBuf;
use std::process::Command;

mod common;

fn bin() -> Command {
    common::vibrosync()
}

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_path("simulate_cli", name)
}

fn numbers_without_wall_time(path: &std::path::Path) -> serde_json::Value {
    let mut v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap();
    v["solver"]["wall_seconds"] = serde_json::Value::Null;
    v
}

#[test]
fn simulate_writes_trajectory_summary_and_pictures() {
    let out = temp_dir("full");
    let st = bin()
        .args(["simulate", "paper-fig9", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let stdout = String::from_utf8_lossy(&st.stdout);
    assert!(stdout.contains("synchronized"), "{stdout}");
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    let header = csv.lines().next().unwrap();
    for col in [
        "t_s",
        "speed1_rpm",
        "speed2_rpm",
        "phase_1_2_unwrapped_deg",
        "phase_1_2_wrapped_deg",
        "x_m",
        "psi_rad",
        "p5_x_m",
        "torque_motor1_nm",
        "current_motor2_a",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "missing column {col} in {header}"
        );
    }
    // 40 s at 1 kHz: 40001 samples plus the header, each row as wide as the header.
    assert_eq!(csv.lines().count(), 40_002);
    let width = header.split(',').count();
    assert!(csv.lines().all(|l| l.split(',').count() == width));
    let s = numbers_without_wall_time(&out.join("summary.json"));
    for key in ["scenario", "parameters", "windows", "energy", "solver"] {
        assert!(s.get(key).is_some(), "summary lacks {key}");
    }
    let w = &s["windows"][1];
    for key in [
        "interval_s",
        "window_s",
        "motors_on",
        "speed_rpm",
        "phase_deg",
        "phase_deg_pm180",
        "synchronized",
        "amplitudes",
        "torque_nm",
        "current_rms_a",
    ] {
        assert!(w.get(key).is_some(), "window lacks {key}");
    }
    // The per-rotor, per-motor and per-pair arrays are labelled, in their order.
    assert_eq!(w["rotors"], serde_json::json!(["rotor[0]", "rotor[1]"]));
    assert_eq!(w["motors"], serde_json::json!(["motor1", "motor2"]));
    assert_eq!(w["pairs"], serde_json::json!(["1-2"]));
    for (labels, arrays) in [
        ("rotors", &["speed_rpm", "running", "driven"][..]),
        ("motors", &["torque_nm", "current_rms_a"][..]),
        (
            "pairs",
            &[
                "phase_deg",
                "phase_deg_pm180",
                "phase_drift_deg",
                "phase_spread_deg",
            ][..],
        ),
    ] {
        for a in arrays {
            assert_eq!(
                w[labels].as_array().unwrap().len(),
                w[*a].as_array().unwrap().len(),
                "{a} against its labels {labels}"
            );
        }
    }
    assert!(s["solver"]["rhs_evaluations"].as_u64().unwrap() > 1000);
    // Defaults are marked as such.
    let params = s["parameters"].as_array().unwrap();
    assert!(params
        .iter()
        .any(|p| p["name"] == "solver.rtol" && p["source"] == "default"));
    assert!(params
        .iter()
        .any(|p| p["name"] == "rotor[0].position[2]" && p["source"] == "derived"));
    assert!(out.join("simulation.png").exists() && out.join("simulation.svg").exists());
    // No temporary files are left behind.
    for e in std::fs::read_dir(&out).unwrap() {
        let name = e.unwrap().file_name().to_string_lossy().to_string();
        assert!(!name.contains(".tmp-"), "left over {name}");
    }
    let _ = std::fs::remove_dir_all(&out);
}

#[test]
fn summary_only_writes_the_summary_and_its_manifest_and_is_deterministic() {
    let a = temp_dir("a");
    let b = temp_dir("b");
    for d in [&a, &b] {
        let st = bin()
            .args(["simulate", "paper-fig10", "--summary-only", "--out"])
            .arg(d)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let mut files: Vec<_> = std::fs::read_dir(d)
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        files.sort();
        // The summary and the run's manifest (docs/outputs.md).
        assert_eq!(
            files,
            vec![
                std::ffi::OsString::from("manifest.json"),
                std::ffi::OsString::from("summary.json")
            ]
        );
    }
    assert_eq!(
        numbers_without_wall_time(&a.join("summary.json")),
        numbers_without_wall_time(&b.join("summary.json"))
    );
    let _ = std::fs::remove_dir_all(&a);
    let _ = std::fs::remove_dir_all(&b);
}

#[test]
fn scenarios_lists_and_prints_the_builtins() {
    let st = bin().arg("scenarios").output().unwrap();
    let s = String::from_utf8_lossy(&st.stdout);
    assert!(s.contains("paper-fig9") && s.contains("paper-fig10"));
    let st = bin().args(["scenarios", "paper-fig10"]).output().unwrap();
    let text = String::from_utf8_lossy(&st.stdout);
    assert!(text.contains("axial_r_psi = 1.1"));
    let st = bin().args(["scenarios", "nope"]).output().unwrap();
    assert!(!st.status.success());
    assert!(String::from_utf8_lossy(&st.stderr).contains("unknown built-in scenario 'nope'"));
}

#[test]
fn a_directory_given_as_an_output_file_is_refused_and_nothing_is_left_behind() {
    let base = temp_dir("dir-as-file");
    let sub = base.join("sub");
    std::fs::create_dir_all(&sub).unwrap();
    let st = bin()
        .args(["analyze", "paper-fig9", "--json"])
        .arg(&sub)
        .output()
        .unwrap();
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("is a directory"), "{err}");
    let left: Vec<_> = std::fs::read_dir(&base)
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(left, vec![std::ffi::OsString::from("sub")]);
    let _ = std::fs::remove_dir_all(&base);
}

#[test]
fn an_rtol_override_is_recorded_in_the_summary() {
    let out = temp_dir("rtol");
    let st = bin()
        .args([
            "simulate",
            "paper-fig9",
            "--summary-only",
            "--rtol",
            "1e-9",
            "--out",
        ])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let rtol = v["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "solver.rtol")
        .expect("solver.rtol listed")
        .clone();
    assert_eq!(rtol["value"], 1e-9);
    assert_eq!(rtol["source"], "override");
    assert_eq!(rtol["note"], "set by --rtol");
    assert_eq!(v["solver"]["rtol"], 1e-9);
    assert_eq!(v["variants"], serde_json::json!(["set by --rtol"]));
    // The method is unchanged, and keeps its record.
    let method = v["parameters"]
        .as_array()
        .unwrap()
        .iter()
        .find(|p| p["name"] == "solver.method")
        .unwrap()
        .clone();
    assert_eq!(method["source"], "default");
}
