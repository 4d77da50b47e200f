//! An output file that cannot be written is named as the user gave it (never the temporary file
//! it is written through).

mod common;

#[test]
fn an_unwritable_json_names_the_users_file() {
    // /proc takes no new files: the temporary file beside the target cannot be created.
    if !std::path::Path::new("/proc/self").exists() {
        return; // not Linux: nothing to test this way
    }
    let st = common::vibrosync()
        .args([
            "analyze",
            "paper-fig9",
            "--json",
            "/proc/vibrosync-test.json",
        ])
        .output()
        .unwrap();
    assert!(!st.status.success());
    let err = String::from_utf8_lossy(&st.stderr);
    assert!(
        err.contains("error: cannot write /proc/vibrosync-test.json: "),
        "{err}"
    );
    assert!(
        !err.contains(".tmp-"),
        "the temporary file is not the user's: {err}"
    );
}

#[test]
fn rotors_that_do_not_run_are_named_in_the_summary() {
    // Both motors at 0 V: nothing turns, and the summary says so instead of "the phase drifts".
    let dir = common::fresh_dir("output_errors_cli", "zero-volts");
    let text = vibrosync::scenarios::builtin_text("paper-fig9")
        .unwrap()
        .replace("voltage_rms = 198.0", "voltage_rms = 0.0")
        .replace("duration = 40.0", "duration = 4.0")
        .replace("t = 30.0", "t = 3.5");
    let path = dir.join("zero.toml");
    std::fs::write(&path, text).unwrap();
    let st = common::vibrosync()
        .args([
            "simulate",
            path.to_str().unwrap(),
            "--summary-only",
            "--out",
        ])
        .arg(dir.join("out"))
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let out = String::from_utf8_lossy(&st.stdout);
    assert!(
        out.contains("NOT running although driven (rotor 1 at 0.00 r/min, rotor 2 at 0.00 r/min)"),
        "{out}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}
