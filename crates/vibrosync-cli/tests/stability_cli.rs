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
    let bad = common::vibrosync()
        .args(["stability", "no-such-scenario"])
        .output()
        .unwrap();
    assert!(!bad.status.success());
    assert!(String::from_utf8_lossy(&bad.stderr).contains("no-such-scenario"));
}
