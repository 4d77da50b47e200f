//! `figures SCENARIO --vs PATH` through the real binary: the CSV and pictures of a curve, and
//! the refusal of bad options with the option, the value and the rule.

use std::path::Path;

mod common;

fn figures(args: &[&str], out: &Path) -> std::process::Output {
    common::vibrosync()
        .arg("figures")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn curves_against_r_psi_write_csv_and_pictures() {
    let out = common::fresh_path("figures_vs_cli", "r_psi");
    let st = figures(
        &[
            "paper-fig9",
            "--vs",
            "r_psi",
            "--from",
            "0.6",
            "--to",
            "1.2",
            "--count",
            "7",
        ],
        &out,
    );
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let stdout = String::from_utf8_lossy(&st.stdout);
    assert!(
        stdout.contains("7 values): 7 with a stable state"),
        "{stdout}"
    );
    for ext in ["csv", "png", "svg"] {
        let f = out.join(format!("vs-r_psi.{ext}"));
        assert!(
            std::fs::metadata(&f).unwrap().len() > 100,
            "{}",
            f.display()
        );
    }
    let csv = std::fs::read_to_string(out.join("vs-r_psi.csv")).unwrap();
    let mut lines = csv.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(
        header[..4],
        ["r_psi", "states", "speed_rpm", "phi_1_minus_phi_2_deg"]
    );
    for col in [
        "max_re_eigenvalue_per_s",
        "T_C_Nm",
        "T_D_Nm",
        "zeta",
        "p5_semi_major_m",
    ] {
        assert!(header.contains(&col), "{col} missing in {header:?}");
    }
    assert_eq!(header.last(), Some(&"status"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 7);
    // The paper's switch: cone motion (180 deg) at r_psi = 0.6, circle motion (0 deg) at 1.2.
    let phase = |r: &Vec<&str>| r[3].parse::<f64>().unwrap();
    assert!((phase(&rows[0]) - 180.0).abs() < 1.0, "{csv}");
    let p = phase(&rows[6]);
    assert!(p.min(360.0 - p) < 1.0, "{csv}");
    assert!(rows.iter().all(|r| *r.last().unwrap() == "\"ok\""));
}

#[test]
fn invalid_values_are_listed_as_gaps() {
    let out = common::fresh_path("figures_vs_cli", "gaps");
    let st = figures(
        &[
            "paper-fig9",
            "--vs",
            "rotor[1].mass",
            "--from",
            "-1",
            "--to",
            "3",
            "--count",
            "5",
        ],
        &out,
    );
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let stdout = String::from_utf8_lossy(&st.stdout);
    assert!(
        stdout.contains(
            "rotor[1].mass = -1 .. 0 (2 values): invalid (at -1: rotor[1].mass: must be > 0, got -1)"
        ),
        "{stdout}"
    );
    let csv = std::fs::read_to_string(out.join("vs-rotor-1-mass.csv")).unwrap();
    assert!(csv.starts_with("rotor[1].mass_kg,"), "{csv}");
    let row = csv.lines().nth(1).unwrap();
    assert!(
        row.starts_with("-1,0,NaN,NaN,") && row.contains("invalid: "),
        "{row}"
    );
}

#[test]
fn bad_options_are_refused_with_the_rule() {
    let cases: &[(&[&str], &str)] = &[
        (
            &["paper-fig9", "--vs", "rotor[7].mass", "--from", "0.1", "--to", "1"],
            "--vs: index [7] is out of range (the list has 2 entries), got \"rotor[7].mass\"",
        ),
        (
            &["paper-fig9", "--vs", "body.stifness.x", "--from", "0.1", "--to", "1"],
            "--vs: is not a scenario parameter",
        ),
        (
            &["paper-fig9", "--vs", "r_psi", "--from", "1", "--to", "0.5"],
            "--to: must be greater than --from = 1, got 0.5",
        ),
        (
            &["paper-fig9", "--vs", "r_psi", "--from", "0.5", "--to", "1", "--count", "1"],
            "--count: must lie within [2, 2000], got 1",
        ),
        (
            &["paper-fig9", "--vs", "r_psi", "--from", "0.5", "--to", "1", "--count", "2001"],
            "--count: must lie within [2, 2000], got 2001",
        ),
        (
            &["paper-fig9", "--vs", "rotor[1].mass", "--from", "-3", "--to", "-1"],
            "--vs: no value in [--from, --to] = [-3, -1] gives a valid scenario (at -3: rotor[1].mass: must be > 0, got -3)",
        ),
        (
            &["paper-fig9", "--vs", "r_psi", "--to", "1"],
            "--from: the first value of r_psi is needed with --vs",
        ),
        (&["paper-fig9", "--from", "0", "--to", "1"], "--vs: needed with SCENARIO"),
        (&["--vs", "r_psi", "--from", "0", "--to", "1"], "SCENARIO: needed with --vs r_psi"),
        (&["--count", "5"], "--count: needs SCENARIO and --vs PATH"),
    ];
    for (k, (args, message)) in cases.iter().enumerate() {
        let out = common::fresh_path("figures_vs_cli", &format!("bad{k}"));
        let st = figures(args, &out);
        let stderr = String::from_utf8_lossy(&st.stderr);
        assert_eq!(st.status.code(), Some(2), "{args:?}: {stderr}");
        assert!(stderr.contains(message), "{args:?}: {stderr}");
        assert!(!stderr.contains("panicked"), "{stderr}");
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
    }
}
