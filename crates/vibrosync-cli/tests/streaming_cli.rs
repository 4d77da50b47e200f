//! `vibrosync simulate` streams its run (docs/outputs.md, "Streamed runs"): the files are those
//! of the in-memory run (CSV byte for byte, the summary number for number), the Arrow file reads
//! back with the CSV's column names and the run's values, a run too long for pictures says so,
//! and an interrupted run leaves no half-written file.

mod common;

use std::path::{Path, PathBuf};
use vibrosync::analysis::analyze_run;
use vibrosync::simulate::simulate;
use vibrosync::trajectory_table::TrajectoryTable;

fn numbers(mut v: serde_json::Value) -> serde_json::Value {
    v["solver"]["wall_seconds"] = serde_json::Value::Null;
    v
}

/// A scenario file: a built-in one with its `duration` and `sample_rate` lines replaced.
fn scenario(dir: &Path, name: &str, duration: f64, sample_rate: f64) -> PathBuf {
    let text = vibrosync::scenarios::builtin_text(name).unwrap();
    let text: String = text
        .lines()
        .map(|l| {
            if l.starts_with("duration =") {
                format!("duration = {duration:?}")
            } else if l.starts_with("sample_rate =") {
                format!("sample_rate = {sample_rate:?}")
            } else {
                l.to_string()
            }
        })
        .collect::<Vec<_>>()
        .join("\n");
    std::fs::create_dir_all(dir).unwrap();
    let p = dir.join(format!("{name}-{duration}s.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn the_streamed_files_are_those_of_the_in_memory_run() {
    let out = common::fresh_path("streaming_cli", "both");
    let st = common::vibrosync()
        .args([
            "simulate",
            "paper-fig9",
            "--format",
            "csv,arrow",
            "--no-plots",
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
    let model = vibrosync::scenarios::builtin("paper-fig9")
        .unwrap()
        .validate()
        .unwrap();
    let r = simulate(&model).unwrap();
    let table = TrajectoryTable::from_run(&model, &r);
    let mut want = Vec::new();
    table.write_csv(&mut want).unwrap();
    let csv = std::fs::read(out.join("trajectory.csv")).unwrap();
    assert!(
        csv == want,
        "trajectory.csv differs from the in-memory table"
    );
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    // Both through text, as the file is (serde_json's parser may round a number's last bit).
    let want = serde_json::to_string_pretty(&analyze_run(&model, &r, 0.0)).unwrap();
    let want: serde_json::Value = serde_json::from_str(&want).unwrap();
    assert_eq!(numbers(summary), numbers(want));

    // The Arrow file: the CSV's columns (unit in the name, quantity and unit in the metadata),
    // float64, the table's values exactly (the CSV rounds them, the Arrow file does not).
    let file = std::fs::File::open(out.join("trajectory.arrow")).unwrap();
    let reader = arrow_ipc::reader::FileReader::try_new(file, None).unwrap();
    let schema = reader.schema();
    let header = String::from_utf8(csv).unwrap();
    let header: Vec<&str> = header.lines().next().unwrap().split(',').collect();
    let names: Vec<&str> = schema.fields().iter().map(|f| f.name().as_str()).collect();
    assert_eq!(names, header);
    let speed = schema.field_with_name("speed1_rpm").unwrap();
    assert_eq!(speed.data_type(), &arrow_schema::DataType::Float64);
    assert_eq!(
        speed.metadata().get("unit").map(String::as_str),
        Some("rpm")
    );
    assert_eq!(
        speed.metadata().get("quantity").map(String::as_str),
        Some("speed1")
    );
    let mut rows = 0;
    let mut values: Vec<Vec<f64>> = vec![vec![]; names.len()];
    for batch in reader {
        let batch = batch.unwrap();
        rows += batch.num_rows();
        for (k, v) in values.iter_mut().enumerate() {
            let col = batch
                .column(k)
                .as_any()
                .downcast_ref::<arrow_array::Float64Array>()
                .unwrap();
            v.extend(col.values().iter());
        }
    }
    assert_eq!(rows, 40_001);
    for (c, v) in table.columns.iter().zip(&values) {
        assert!(c.values == *v, "column {}", c.header());
    }
    // Nothing but the outputs and the manifest: no temporary left in the folder.
    let mut listed: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().to_string())
        .collect();
    listed.sort();
    assert_eq!(
        listed,
        [
            "manifest.json",
            "summary.json",
            "trajectory.arrow",
            "trajectory.csv"
        ]
    );
}

#[test]
fn a_run_too_long_for_pictures_is_streamed_without_them_and_says_so() {
    let dir = common::fresh_dir("streaming_cli", "long-input");
    // 40 s at 25.002 kHz: 1 000 081 samples, more than the pictures hold.
    let file = scenario(&dir, "paper-fig9", 40.0, 25_002.0);
    let (_, model) = vibrosync::scenarios::load(file.to_str().unwrap()).unwrap();
    let n = model.run().n_samples();
    assert!(n > 1_000_000, "{n}");
    let out = common::fresh_path("streaming_cli", "long");
    let st = common::vibrosync()
        .args(["simulate"])
        .arg(&file)
        .args(["--every", "1000", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&st.stderr);
    assert!(st.status.success(), "{stderr}");
    assert!(
        stderr.contains(&format!(
            "note: no pictures: the run has {n} samples, more than the 1000000"
        )),
        "{stderr}"
    );
    assert!(!out.join("simulation.png").exists());
    let csv = std::fs::read_to_string(out.join("trajectory.csv")).unwrap();
    // Every 1000th sample, the first included, and the header.
    assert_eq!(csv.lines().count(), 1 + (n - 1) / 1000 + 1);
}

#[test]
fn a_bad_format_is_refused_naming_the_option_and_the_value() {
    let out = common::fresh_path("streaming_cli", "bad-format");
    let st = common::vibrosync()
        .args(["simulate", "paper-fig9", "--format", "xlsx", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(!st.status.success());
    let stderr = String::from_utf8_lossy(&st.stderr);
    assert!(
        stderr.contains("--format: \"xlsx\" is not a trajectory format (csv, arrow)"),
        "{stderr}"
    );
    assert!(!out.exists());
}

/// A long streamed run stopped by SIGTERM while its trajectory is being written: nothing under
/// the final name, no temporary left, the exit status of the signal.
#[cfg(unix)]
#[test]
fn an_interrupted_streamed_run_leaves_no_half_written_file() {
    let dir = common::fresh_dir("streaming_cli", "killed-input");
    let file = scenario(&dir, "paper-fig9", 600.0, 1000.0);
    let parent = common::fresh_dir("streaming_cli", "killed");
    let out = parent.join("run");
    let mut child = common::vibrosync()
        .args(["simulate"])
        .arg(&file)
        .args(["--no-plots", "--quiet", "--out"])
        .arg(&out)
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let pid = child.id();
    let tmp = parent
        .join(format!(".run.tmp-{pid}"))
        .join(format!(".trajectory.csv.tmp-{pid}.csv"));
    let start = std::time::Instant::now();
    // Wait until a first chunk of rows is on disk.
    while std::fs::metadata(&tmp).map_or(true, |m| m.len() < 100_000) {
        assert!(
            start.elapsed().as_secs() < 120,
            "no trajectory written after 120 s"
        );
        assert!(child.try_wait().unwrap().is_none(), "the run ended early");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    // SAFETY: sends a signal to the child started above.
    unsafe { libc::kill(pid as libc::pid_t, libc::SIGTERM) };
    let done = child.wait_with_output().unwrap();
    assert_eq!(done.status.code(), Some(143), "{done:?}");
    assert!(!out.exists(), "a run folder after the interruption");
    let left: Vec<_> = std::fs::read_dir(&parent).unwrap().collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

#[test]
fn a_run_shorter_than_its_own_time_resolution_streams_and_its_window_has_no_drift() {
    // A fuzz finding: duration 1.6e-58 s at a sample rate of 1.2e58 Hz. The streamed run's
    // resonance envelope had a window of more samples than an index holds (its queue emptied,
    // an out-of-bounds panic), and the window's drift was 0 / 0.
    let dir = common::fresh_dir("streaming_cli", "tiny");
    let built = std::fs::read_to_string(scenario(
        &dir,
        "paper-fig10",
        1.6363636363636364e-58,
        1.2222e58,
    ))
    .unwrap();
    // Its schedule cut to the one event within the run (motor2 on at 0).
    let cut = built.find("[[schedule]]").unwrap();
    let rest = &built[cut..];
    let points = rest.find("[[point]]").map_or("", |i| &rest[i..]);
    let text = format!(
        "{}[[schedule]]\nt = 0.0\nmotor = \"motor2\"\naction = \"on\"\n\n{points}",
        &built[..cut]
    );
    let file = dir.join("tiny.toml");
    std::fs::write(&file, text).unwrap();
    let out = common::fresh_path("streaming_cli", "tiny-out");
    let st = common::vibrosync()
        .args(["simulate"])
        .arg(&file)
        .args(["--summary-only", "-q", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(s["windows"][0]["phase_drift_deg"][0], 0.0, "{s}");
}
