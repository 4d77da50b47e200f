//! `stability` through the real binary: the report of paper-fig9's two configurations and its
//! JSON, and a scenario that is not there refused.

mod common;

#[test]
fn stability_reports_both_configurations_and_writes_json() {
    let dir = common::fresh_path("stability_cli", "ok");
    std::fs::create_dir_all(&dir).unwrap();
    let json = dir.join("stability.json");
    let st = common::vibrosync()
        .args(["stability", "paper-fig9", "--json"])
        .arg(&json)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&st.stdout);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert_eq!(text.matches("exact: stable").count(), 2, "{text}");
    assert_eq!(
        text.matches("comparison: agree: both stable").count(),
        2,
        "{text}"
    );
    assert!(text.contains("left out (held at zero"), "{text}");
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let c = v["configurations"].as_array().unwrap();
    assert_eq!(c.len(), 2);
    assert!(c
        .iter()
        .all(|c| c["verdict"]["class"] == "stable"
            && c["orbit"]["residual"].as_f64().unwrap() < 1e-9));
    // Labelled and with units: the orbit's state by name, mu as {re, im} with |mu| its modulus,
    // rate_per_s = ln|mu| / period_s.
    for c in c {
        let orbit = &c["orbit"];
        let names = orbit["state_names"].as_array().unwrap();
        assert_eq!(names.len(), orbit["state"].as_array().unwrap().len());
        assert_eq!(names[0], "x_m");
        assert!(names.iter().any(|n| n == "omega_2_rad_per_s"), "{names:?}");
        assert_eq!(c["motors"], serde_json::json!(["motor1", "motor2"]));
        let t = orbit["period_s"].as_f64().unwrap();
        assert!(
            (orbit["omega_rad_per_s"].as_f64().unwrap() * t - std::f64::consts::TAU).abs() < 1e-9
        );
        for m in c["multipliers"].as_array().unwrap() {
            let (re, im) = (
                m["mu"]["re"].as_f64().unwrap(),
                m["mu"]["im"].as_f64().unwrap(),
            );
            let modulus = m["modulus"].as_f64().unwrap();
            assert!(
                (re.hypot(im) - modulus).abs() < 1e-12 * modulus.max(1.0),
                "{m}"
            );
            let rate = m["rate_per_s"].as_f64().unwrap();
            assert!(
                (rate - modulus.ln() / t).abs() < 1e-9 * rate.abs().max(1.0),
                "{m}"
            );
        }
    }
    let bad = common::vibrosync()
        .args(["stability", "no-such-scenario"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no-such-scenario"));
}

#[test]
fn stability_vary_writes_the_continuation_and_analyze_exact_prints_the_verdict() {
    let dir = common::fresh_path("stability_cli", "vary");
    let st = common::vibrosync()
        .args([
            "stability",
            "paper-fig9",
            "--vary",
            "r_psi",
            "0.9",
            "1.1",
            "--steps",
            "3",
            "--out",
        ])
        .arg(&dir)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&st.stdout);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    // Both motors on: the anti-phase state loses stability near r_psi = 1.
    assert!(
        text.contains("change of the exact verdict: stable -> unstable between r_psi = 0.99"),
        "{text}"
    );
    let csv = std::fs::read_to_string(dir.join("continuation.csv")).unwrap();
    assert!(csv.starts_with("motors_on,value,bisection,orbit,speed_rpm"));
    assert!(csv.lines().count() > 7, "{csv}");
    assert!(dir.join("continuation.png").is_file() && dir.join("continuation.svg").is_file());
    // A path the scenario does not take is refused before any orbit.
    let bad = common::vibrosync()
        .args([
            "stability",
            "paper-fig9",
            "--vary",
            "rotor[7].mass",
            "1",
            "2",
        ])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(
        String::from_utf8_lossy(&bad.stderr).contains("rotor[7]"),
        "{}",
        String::from_utf8_lossy(&bad.stderr)
    );
    let a = common::vibrosync()
        .args(["analyze", "paper-fig9", "--exact"])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&a.stdout);
    assert!(a.status.success());
    assert_eq!(text.matches("exact: stable").count(), 2, "{text}");
}

#[test]
fn check_backs_robustness_and_each_failure_with_the_exact_verdict() {
    let out = common::fresh_path("stability_cli", "check");
    let st = common::vibrosync()
        .args(["check", "paper-fig9", "--compact", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("check.json")).unwrap()).unwrap();
    let exact = v["exact"].as_array().unwrap();
    // "How robust?" and one "What if ...?" per motor.
    assert_eq!(exact.len(), 3, "{exact:?}");
    assert_eq!(exact[0]["question"], "How robust?");
    assert!(exact[1]["question"]
        .as_str()
        .unwrap()
        .starts_with("What if motor1"));
    for e in exact {
        assert_eq!(e["class"], "stable", "{e}");
        assert!(
            e["run_note"].as_str().unwrap().contains("long enough"),
            "{e}"
        );
    }
}
