//! The `sweep` command through the real binary: a small sweep, its table, its resume.

use std::path::PathBuf;

mod common;

fn temp_dir(name: &str) -> PathBuf {
    common::fresh_dir("sweep_cli", name)
}

fn run(args: &[&str], out: &std::path::Path) -> std::process::Output {
    common::vibrosync()
        .arg("sweep")
        .args(args)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn a_small_sweep_writes_its_table_and_resumes_without_recomputing() {
    let dir = temp_dir("small");
    let desc = dir.join("small.toml");
    std::fs::write(
        &desc,
        r#"
name = "small"
base = "paper-fig9"
compute = "theory"

[[axis]]
path = "r_psi"
values = [0.6, 1.1]

[[axis]]
path = "eta"
values = [0.8, 1.0]
"#,
    )
    .unwrap();
    let out = dir.join("out");
    let st = run(&[desc.to_str().unwrap(), "--no-plots"], &out);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let table = std::fs::read_to_string(out.join("points.csv")).unwrap();
    let mut lines = table.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert!(header.contains(&"r_psi") && header.contains(&"eta") && header.contains(&"status"));
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 4);
    let status = header.iter().position(|h| *h == "status").unwrap();
    assert!(rows.iter().all(|r| r[status] == "ok"), "{table}");
    // Rerunning on the same directory computes nothing and leaves the same table.
    let st = run(&[desc.to_str().unwrap(), "--no-plots"], &out);
    assert!(st.status.success());
    assert_eq!(
        std::fs::read_to_string(out.join("points.csv")).unwrap(),
        table
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_bad_sweep_path_is_a_clear_error_and_writes_nothing() {
    let dir = temp_dir("bad");
    let desc = dir.join("bad.toml");
    std::fs::write(
        &desc,
        "base = \"paper-fig9\"\n[[axis]]\npath = \"rotor[1].mas\"\nvalues = [1.0]\n",
    )
    .unwrap();
    let out = dir.join("out");
    let st = run(&[desc.to_str().unwrap()], &out);
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("rotor[1].mas"), "{err}");
    assert!(!out.join("points.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

const ONE_POINT: &str =
    "base = \"paper-fig9\"\ncompute = \"theory\"\n[[axis]]\npath = \"eta\"\nvalues = [1.0]\n";

#[test]
fn a_thread_count_over_the_cap_is_refused_and_writes_nothing() {
    let dir = temp_dir("threads");
    let desc = dir.join("one.toml");
    std::fs::write(&desc, ONE_POINT).unwrap();
    let out = dir.join("out");
    for n in ["10000", "0"] {
        let st = run(
            &[desc.to_str().unwrap(), "--threads", n, "--no-plots"],
            &out,
        );
        assert!(!st.status.success(), "--threads {n} ran");
        let err = String::from_utf8_lossy(&st.stderr);
        assert!(
            err.contains(&format!("--threads: must be between 1 and 256, got {n}")),
            "{err}"
        );
        assert!(!out.exists());
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_name_that_would_leave_the_output_folder_is_refused() {
    let dir = temp_dir("name-escape");
    let cwd = dir.join("work");
    std::fs::create_dir_all(&cwd).unwrap();
    std::fs::write(
        cwd.join("esc.toml"),
        format!("name = \"../../../../x\"\n{ONE_POINT}"),
    )
    .unwrap();
    // No --out: the default out/sweep-NAME would be dir/x.
    let st = common::vibrosync()
        .current_dir(&cwd)
        .args(["sweep", "esc.toml", "--no-plots"])
        .output()
        .unwrap();
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("name: must be a plain file name") && err.contains("\"../../../../x\""),
        "{err}"
    );
    assert!(!dir.join("x").exists());
    assert!(!cwd.join("out").exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_invalid_override_is_refused_before_any_point() {
    let dir = temp_dir("bad-override");
    let desc = dir.join("o.toml");
    std::fs::write(&desc, format!("{ONE_POINT}[overrides]\nduration = -3.0\n")).unwrap();
    let out = dir.join("out");
    let st = run(&[desc.to_str().unwrap(), "--no-plots"], &out);
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(err.contains("duration") && err.contains("-3"), "{err}");
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `exact = true` on a grid: the sweep prints where the averaged theory and the full model
/// disagree (the lightly damped body's growing x mode) and draws the agreement and the
/// dominant-exponent maps.
#[test]
fn an_exact_sweep_prints_the_disagreements_and_draws_their_map() {
    let dir = temp_dir("exact");
    let desc = dir.join("exact.toml");
    std::fs::write(
        &desc,
        r#"
name = "exact"
base = "paper-fig9"
compute = "theory"
exact = true
[overrides]
duration = 25.0
"rotor[1].initial_angle" = 0.3
schedule = [
    { t = 0.0, motor = "motor1", action = "on" },
    { t = 0.0, motor = "motor2", action = "on" },
]
[[axis]]
path = "r_psi"
values = [0.6, 1.2]
[[axis]]
path = "body.damping.x"
values = [5.0, 270.0]
"#,
    )
    .unwrap();
    let out = dir.join("out");
    let st = run(&[desc.to_str().unwrap()], &out);
    let stdout = String::from_utf8_lossy(&st.stdout);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(
        stdout.contains(
            "compared at 4 points: both stable 2, neither stable 0, marginal 0; disagree at 2"
        ),
        "{stdout}"
    );
    assert!(
        stdout.contains("r_psi = 0.6, body.damping.x = 5: averaged theory stable, full model unstable (body (x))"),
        "{stdout}"
    );
    for f in [
        "w1_exact_agreement.png",
        "w1_exact_rate.png",
        "w1_exact_agreement.svg",
    ] {
        assert!(out.join(f).is_file(), "{f} missing");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep description on the small test machine (tests/data/good) with `body` appended.
fn small_sweep(dir: &std::path::Path, name: &str, body: &str) -> PathBuf {
    let desc = dir.join(format!("{name}.toml"));
    std::fs::write(
        &desc,
        format!(
            "name = \"{name}\"\nbase = \"{}\"\ncompute = \"both\"\n{body}",
            common::data("good/small.toml").display()
        ),
    )
    .unwrap();
    desc
}

#[test]
fn a_sweep_whose_corner_exceeds_the_budget_is_refused_before_any_point() {
    let dir = temp_dir("budget");
    // Point 1 (max_step 2e-8 over 0.5 s): 2.5e7 steps, about 636 s, over the time budget.
    let desc = small_sweep(
        &dir,
        "budget",
        "[[axis]]\npath = \"solver.max_step\"\nvalues = [1e-3, 2e-8]\n",
    );
    let out = dir.join("out");
    std::fs::create_dir_all(&out).unwrap();
    let st = run(&[desc.to_str().unwrap()], &out);
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.starts_with(
            "error: sweep budget: point 1 (solver.max_step = 2e-8): run refused before it starts: estimated 2.500e7 steps over 0.5 s, set by solver.max_step = 2e-8 s"
        ),
        "{err}"
    );
    assert!(
        err.contains("over the time budget limits.max_seconds = 300 s")
            && err.contains("--allow-long"),
        "{err}"
    );
    assert!(String::from_utf8_lossy(&st.stdout).is_empty());
    // Nothing in the folder: no header, no journal, no lock.
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);

    // The step budget holds even with --allow-long: 1e8 steps, more than solver.max_steps.
    let desc = small_sweep(
        &dir,
        "steps",
        "[[axis]]\npath = \"solver.max_step\"\nvalues = [1e-3, 5e-9]\n",
    );
    let st = run(&[desc.to_str().unwrap(), "--allow-long"], &out);
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("point 1 (solver.max_step = 5e-9)")
            && err.contains("more than the step budget solver.max_steps = 50000000"),
        "{err}"
    );
    assert_eq!(std::fs::read_dir(&out).unwrap().count(), 0);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn allow_long_or_the_scenarios_limits_lift_a_sweeps_budget() {
    let dir = temp_dir("budget-lift");
    // A memory budget of 0.1 MB: the run of 2 s (801 samples, 0.2 MB) exceeds it, that of
    // 0.3 s (0.03 MB) does not.
    let axes = "[[axis]]\npath = \"duration\"\nvalues = [0.3, 2.0]\n";
    let desc = small_sweep(
        &dir,
        "lift",
        &format!("[overrides]\n\"limits.max_memory_mb\" = 0.1\n{axes}"),
    );
    let out = dir.join("out");
    let st = run(&[desc.to_str().unwrap(), "--no-plots"], &out);
    assert_eq!(st.status.code(), Some(2));
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("point 1 (duration = 2): run refused before it starts")
            && err.contains("over the memory budget limits.max_memory_mb = 0.1 MB"),
        "{err}"
    );
    assert!(!out.exists(), "nothing written");
    // --allow-long lifts it: the sweep runs, and its start line gives the estimate.
    let st = run(
        &[desc.to_str().unwrap(), "--no-plots", "--allow-long"],
        &out,
    );
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let said = String::from_utf8_lossy(&st.stdout);
    let first = said.lines().next().unwrap_or_default();
    assert!(
        first.starts_with("sweep lift: 2 points (0 already done, 2 to compute), estimated ")
            && first
                .ends_with(" of computing on one thread (the simulation of every point estimated)"),
        "{said}"
    );
    let table = std::fs::read_to_string(out.join("points.csv")).unwrap();
    assert_eq!(table.lines().count(), 3, "{table}");
    assert!(table.lines().skip(1).all(|l| l.ends_with(",ok")), "{table}");
    // So does `limits.allow_long = true` in the scenario.
    let desc = small_sweep(
        &dir,
        "lift-limits",
        &format!(
            "[overrides]\n\"limits.max_memory_mb\" = 0.1\n\"limits.allow_long\" = true\n{axes}"
        ),
    );
    let out2 = dir.join("out2");
    let st = run(&[desc.to_str().unwrap(), "--no-plots", "-q"], &out2);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    assert!(out2.join("points.csv").exists());
    let _ = std::fs::remove_dir_all(&dir);
}
