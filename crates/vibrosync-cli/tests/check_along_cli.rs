//! `check --along PATH` through the real binary: the nearest change of the stable state along a
//! named parameter in the answers, and a path the scenario does not give refused before any run.

mod common;

#[test]
fn check_along_reports_the_nearest_change_and_refuses_an_unknown_path() {
    let out = common::fresh_path("check_along_cli", "ok");
    let st = common::vibrosync()
        .args([
            "check",
            "paper-fig9",
            "--compact",
            "--along",
            "r_psi",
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
    let json = std::fs::read_to_string(out.join("check.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&json).unwrap();
    let b = v["theory"]["boundaries"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|b| b["parameter"] == "r_psi")
        .count();
    // The paper's own r_psi scan and the general one along --along r_psi.
    assert_eq!(b, 2, "{json}");
    let bad = common::fresh_path("check_along_cli", "bad");
    let st = common::vibrosync()
        .args([
            "check",
            "paper-fig9",
            "--along",
            "rotor[0].position[0]",
            "--out",
        ])
        .arg(&bad)
        .output()
        .unwrap();
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("--along rotor[0].position[0]: needs rotor[0].position[0], which the scenario does not give"),
        "{err}"
    );
    assert!(!bad.exists(), "nothing written for a refused check");
}
