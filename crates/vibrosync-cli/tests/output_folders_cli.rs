//! Output folders through the real binary (docs/outputs.md): a run replaces the folder of an
//! earlier one whole, a folder of the user's files is refused and kept, a second sweep into a
//! folder is refused naming the running one's pid, the lock of a killed sweep is taken over,
//! names from inside files stay inside the output folder, and the messages about files name the
//! user's path, the rule and the byte offset.

mod common;

use std::path::Path;
use std::process::{Output, Stdio};
use std::time::{Duration, Instant};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).to_string()
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .collect();
    v.sort();
    v
}

fn simulate(scenario: &Path, out: &Path, extra: &[&str]) -> Output {
    common::vibrosync()
        .arg("simulate")
        .arg(scenario)
        .args(extra)
        .arg("--out")
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn a_summary_only_run_replaces_the_trajectory_and_pictures_of_an_earlier_run() {
    let dir = common::fresh_dir("output_folders_cli", "summary-only");
    let small = common::data("good/small.toml");
    let out = dir.join("run");
    let st = simulate(&small, &out, &[]);
    assert!(st.status.success(), "{}", stderr(&st));
    assert_eq!(
        names(&out),
        [
            "manifest.json",
            "resonance.png",
            "resonance.svg",
            "simulation.png",
            "simulation.svg",
            "summary.json",
            "trajectory.csv"
        ]
    );
    let st = simulate(&small, &out, &["--no-plots"]);
    assert!(st.status.success(), "{}", stderr(&st));
    assert_eq!(
        names(&out),
        ["manifest.json", "summary.json", "trajectory.csv"]
    );
    let st = simulate(&small, &out, &["--summary-only"]);
    assert!(st.status.success(), "{}", stderr(&st));
    assert_eq!(names(&out), ["manifest.json", "summary.json"]);
    let m: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("manifest.json")).unwrap()).unwrap();
    assert_eq!(m["command"], "simulate");
    assert_eq!(m["files"].as_array().unwrap().len(), 1);
    assert_eq!(
        m["files"][0]["bytes"].as_u64().unwrap(),
        std::fs::metadata(out.join("summary.json")).unwrap().len()
    );
    // Nothing beside the folder.
    assert_eq!(names(&dir), ["run"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_folder_of_the_users_files_is_refused_and_left_as_it_is() {
    let dir = common::fresh_dir("output_folders_cli", "refused");
    let home = dir.join("home");
    std::fs::create_dir_all(home.join("thesis")).unwrap();
    std::fs::write(home.join("thesis/main.tex"), "precious").unwrap();
    for cmd in [
        vec!["simulate", "paper-fig9", "--summary-only"],
        vec!["check", "paper-fig9", "--compact"],
        vec!["figures"],
    ] {
        let st = common::vibrosync()
            .args(&cmd)
            .arg("--out")
            .arg(&home)
            .output()
            .unwrap();
        assert!(!st.status.success(), "{cmd:?} replaced a user's folder");
        let e = stderr(&st);
        assert!(
            e.contains(&format!("--out {}: not replaced", home.display()))
                && e.contains("manifest.json"),
            "{cmd:?}: {e}"
        );
        assert_eq!(
            std::fs::read_to_string(home.join("thesis/main.tex")).unwrap(),
            "precious"
        );
        assert_eq!(names(&dir), ["home"], "{cmd:?} left a temporary folder");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_second_sweep_is_refused_with_the_pid_and_a_killed_ones_lock_is_taken_over() {
    let dir = common::fresh_dir("output_folders_cli", "lock");
    let desc = dir.join("long.toml");
    std::fs::write(
        &desc,
        format!(
            "name = \"long\"\nbase = \"{}\"\ncompute = \"both\"\n[overrides]\nduration = 1.0\n[[axis]]\npath = \"rotor[0].mass\"\nfrom = 7.0\nto = 8.2\ncount = 40\n",
            common::data("good/small.toml").display()
        ),
    )
    .unwrap();
    let out = dir.join("out");
    let sweep = || {
        let mut c = common::vibrosync();
        c.arg("sweep")
            .arg(&desc)
            .args(["--threads", "1", "--no-plots", "--out"])
            .arg(&out);
        c
    };
    let mut first = sweep()
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let pid = first.id();
    let start = Instant::now();
    while std::fs::read_to_string(out.join("sweep.lock")).unwrap_or_default() != format!("{pid}\n")
    {
        assert!(start.elapsed() < Duration::from_secs(20), "no lock taken");
        std::thread::sleep(Duration::from_millis(5));
    }
    let second = sweep().output().unwrap();
    let running = first.try_wait().unwrap().is_none();
    first.kill().unwrap(); // SIGKILL: the lock is not released by the process
    first.wait().unwrap();
    assert!(running, "the first sweep ended before the second started");
    assert!(!second.status.success());
    let e = stderr(&second);
    assert!(
        e.contains(&format!("is in use by another sweep (pid {pid}, lock ")),
        "{e}"
    );
    // The killed sweep's pid is still in the lock; the next sweep takes it over and says so.
    let third = sweep().output().unwrap();
    assert!(third.status.success(), "{}", stderr(&third));
    assert!(
        stderr(&third).contains(&format!("sweep.lock from pid {pid}, which no longer runs")),
        "{}",
        stderr(&third)
    );
    assert_eq!(std::fs::read_to_string(out.join("sweep.lock")).unwrap(), "");
    let table = std::fs::read_to_string(out.join("points.csv")).unwrap();
    assert_eq!(table.lines().count(), 41);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_name_from_inside_a_scenario_does_not_lead_the_default_folder_out_of_out() {
    let dir = common::fresh_dir("output_folders_cli", "escape");
    let text = std::fs::read_to_string(common::data("good/small.toml"))
        .unwrap()
        .replace("name = \"small\"", "name = \"x/../../../../escaped\"");
    std::fs::write(dir.join("esc.toml"), text).unwrap();
    let st = common::vibrosync()
        .current_dir(&dir)
        .args([
            "stability",
            "esc.toml",
            "--vary",
            "r_psi",
            "0.5",
            "0.6",
            "--steps",
            "2",
        ])
        .output()
        .unwrap();
    assert!(st.status.success(), "{}", stderr(&st));
    assert_eq!(names(&dir), ["esc.toml", "out"]);
    assert_eq!(names(&dir.join("out")), ["stability-x-..-..-..-..-escaped"]);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_sweep_file_that_is_a_directory_or_not_utf8_is_named_with_the_reason() {
    let dir = common::fresh_dir("output_folders_cli", "sweep-file");
    let st = common::vibrosync().arg("sweep").arg(&dir).output().unwrap();
    let e = stderr(&st);
    assert!(
        e.contains(&format!(
            "{}: is a directory, not a sweep file",
            dir.display()
        )),
        "{e}"
    );
    let f = dir.join("latin1.toml");
    std::fs::write(&f, b"name = \"p\xe9\"\nbase = \"paper-fig9\"\n").unwrap();
    let st = common::vibrosync().arg("sweep").arg(&f).output().unwrap();
    let e = stderr(&st);
    assert!(
        e.contains("not UTF-8 text: invalid byte 0xe9 at byte offset 9 (line 1)"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_300_digit_value_is_quoted_by_its_ends() {
    let dir = common::fresh_dir("output_folders_cli", "digits");
    let text = std::fs::read_to_string(common::data("good/small.toml"))
        .unwrap()
        .replace("mass = 230.0", &format!("mass = -{}.0", "9".repeat(300)));
    let f = dir.join("digits.toml");
    std::fs::write(&f, text).unwrap();
    let st = simulate(&f, &dir.join("out"), &[]);
    assert!(!st.status.success());
    let e = stderr(&st);
    let line = e.lines().find(|l| l.contains("body.mass")).unwrap_or("");
    assert!(
        line.contains("body.mass: must be > 0, got -1000") && line.ends_with(" characters)"),
        "{e}"
    );
    assert!(line.len() < 160, "{line}");
    let _ = std::fs::remove_dir_all(&dir);
}
