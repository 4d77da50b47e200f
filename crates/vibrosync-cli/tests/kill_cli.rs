//! Kill tests: `simulate` and `sweep` stopped at random moments (a seeded, deterministic
//! schedule) by SIGKILL, SIGINT or SIGTERM, many times, and the output folder checked after every
//! kill (docs/outputs.md): for `simulate`, the previous complete run or the new complete run,
//! nothing else; for `sweep`, a resumable folder whose resumed run gives the same table, byte for
//! byte, as an uninterrupted run. SIGINT and SIGTERM are caught: the process removes its own
//! temporaries, releases a sweep's lock, says so in one line and exits 130 / 143.
#![cfg(unix)]

mod common;

use std::collections::BTreeMap;
use std::os::unix::process::ExitStatusExt;
use std::path::{Path, PathBuf};
use std::process::{Child, ExitStatus, Stdio};
use std::time::{Duration, Instant};

/// SplitMix64: a small seeded generator, so that the schedule of kills is the same every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^ (z >> 31)
    }
    /// Uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        (self.next() >> 11) as f64 / (1u64 << 53) as f64
    }
}

const SIGNALS: [(libc::c_int, &str); 3] = [
    (libc::SIGKILL, "SIGKILL"),
    (libc::SIGINT, "SIGINT"),
    (libc::SIGTERM, "SIGTERM"),
];

/// 64-bit FNV-1a of a file, as the manifest writes it.
fn fnv(path: &Path) -> String {
    let bytes = std::fs::read(path).unwrap();
    let mut h = 0xcbf2_9ce4_8422_2325u64;
    for b in bytes {
        h = (h ^ u64::from(b)).wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// Every file under `dir`, relative, sorted.
fn files(dir: &Path) -> Vec<String> {
    let mut out = Vec::new();
    let mut stack = vec![PathBuf::new()];
    while let Some(rel) = stack.pop() {
        for e in std::fs::read_dir(dir.join(&rel)).unwrap() {
            let e = e.unwrap();
            let r = rel.join(e.file_name());
            if e.file_type().unwrap().is_dir() {
                stack.push(r);
            } else {
                out.push(r.to_string_lossy().to_string());
            }
        }
    }
    out.sort();
    out
}

/// How a signalled run ended.
struct Killed {
    /// It still ran when the signal was sent.
    running: bool,
    /// Its process id (the PID of its temporaries' names).
    pid: u32,
    status: ExitStatus,
    stderr: String,
}

/// Starts the binary with `args`, waits `delay`, sends `sig` (if it still runs) and reaps it.
fn kill_after(args: &[&std::ffi::OsStr], delay: Duration, sig: libc::c_int) -> Killed {
    let child: Child = common::vibrosync()
        .args(args)
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    signal_and_reap(child, delay, sig)
}

/// Waits `delay`, sends `sig` to `child` (if it still runs) and reaps it.
fn signal_and_reap(mut child: Child, delay: Duration, sig: libc::c_int) -> Killed {
    std::thread::sleep(delay);
    let pid = child.id();
    let running = child.try_wait().unwrap().is_none();
    if running {
        // SAFETY: signalling our own child, which has not been reaped yet.
        unsafe {
            libc::kill(pid as libc::pid_t, sig);
        }
    }
    let out = child.wait_with_output().unwrap();
    Killed {
        running,
        pid,
        status: out.status,
        stderr: String::from_utf8_lossy(&out.stderr).to_string(),
    }
}

/// What is wrong with the end of a run signalled by a caught signal `sig` (SIGINT, SIGTERM):
/// it exits 128 + the signal's number with the one line `interrupted (NAME): ...`, or it had
/// finished (status 0), or the signal came before its handler was installed (killed by it).
/// Returns whether the signal was caught.
fn caught(k: &Killed, sig: libc::c_int, sig_name: &str) -> Result<bool, String> {
    if k.status.code() == Some(128 + sig) {
        let line = format!("interrupted ({sig_name}): ");
        if k.stderr.lines().filter(|l| l.starts_with(&line)).count() != 1 {
            return Err(format!(
                "exit {} without one line `{line}...` on stderr: {:?}",
                128 + sig,
                k.stderr
            ));
        }
        if k.stderr.contains("error:") {
            return Err(format!(
                "an error printed beside the interruption: {:?}",
                k.stderr
            ));
        }
        return Ok(true);
    }
    if k.status.success() || k.status.signal() == Some(sig) {
        return Ok(false);
    }
    Err(format!("ended with {:?}: {:?}", k.status, k.stderr))
}

/// The hidden temporaries of process `pid` beside (or inside) `dir`: `.NAME.tmp-PID...` and
/// `.NAME.old-PID`.
fn temporaries_of(dir: &Path, pid: u32) -> Vec<String> {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return Vec::new();
    };
    entries
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| {
            n.starts_with('.')
                && [".tmp-", ".old-"].iter().any(|m| {
                    n.split_once(m).is_some_and(|(_, rest)| {
                        rest.split('.').next() == Some(pid.to_string().as_str())
                    })
                })
        })
        .collect()
}

/// A complete simulate folder: its manifest lists exactly its files, with their sizes and
/// hashes; its summary names the scenario whose trajectory it holds, with that trajectory's
/// rows. Returns (scenario name, trajectory hash), or why it is not complete.
fn complete_run(dir: &Path, rows: &BTreeMap<String, usize>) -> Result<(String, String), String> {
    let text = std::fs::read_to_string(dir.join("manifest.json"))
        .map_err(|e| format!("no manifest: {e}"))?;
    let m: serde_json::Value = serde_json::from_str(&text).map_err(|e| e.to_string())?;
    let listed: Vec<(String, u64, String)> = m["files"]
        .as_array()
        .ok_or("manifest without files")?
        .iter()
        .map(|f| {
            (
                f["name"].as_str().unwrap_or_default().to_string(),
                f["bytes"].as_u64().unwrap_or(u64::MAX),
                f["fnv1a64"].as_str().unwrap_or_default().to_string(),
            )
        })
        .collect();
    let mut names: Vec<String> = listed.iter().map(|f| f.0.clone()).collect();
    names.push("manifest.json".into());
    names.sort();
    if names != files(dir) {
        return Err(format!("files {:?}, manifest lists {names:?}", files(dir)));
    }
    for (n, bytes, h) in &listed {
        let p = dir.join(n);
        if std::fs::metadata(&p).map(|m| m.len()).ok() != Some(*bytes) || fnv(&p) != *h {
            return Err(format!("{n} differs from its manifest entry"));
        }
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap())
            .map_err(|e| format!("summary.json: {e}"))?;
    let name = summary["scenario"].as_str().unwrap_or_default().to_string();
    let traj = std::fs::read_to_string(dir.join("trajectory.csv")).unwrap();
    let n = traj.lines().count() - 1;
    if rows.get(&name) != Some(&n) {
        return Err(format!(
            "summary of {name} beside a trajectory of {n} rows (expected {:?})",
            rows.get(&name)
        ));
    }
    Ok((name, fnv(&dir.join("trajectory.csv"))))
}

/// A short scenario (the test machine of tests/data/good, `duration` s) named `name`.
fn scenario(dir: &Path, name: &str, duration: f64) -> PathBuf {
    let text = std::fs::read_to_string(common::data("good/small.toml"))
        .unwrap()
        .replace("name = \"small\"", &format!("name = \"{name}\""))
        .replace("duration = 0.5", &format!("duration = {duration}"));
    let p = dir.join(format!("{name}.toml"));
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn a_killed_simulate_leaves_the_previous_or_the_new_complete_run() {
    let dir = common::fresh_dir("kill_cli", "simulate");
    let variants = [scenario(&dir, "kill-a", 1.5), scenario(&dir, "kill-b", 2.5)];
    // The reference: each variant's uninterrupted run, its time and trajectory.
    let mut rows = BTreeMap::new();
    let mut reference = BTreeMap::new();
    let mut wall: f64 = 0.0;
    for (v, d) in variants.iter().zip([1.5, 2.5]) {
        rows.insert(
            v.file_stem().unwrap().to_string_lossy().to_string(),
            (d * 400.0_f64).round() as usize + 1,
        );
        let out = dir.join(format!("ref-{}", v.file_stem().unwrap().to_string_lossy()));
        let t = Instant::now();
        let st = common::vibrosync()
            .arg("simulate")
            .arg(v)
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        wall = wall.max(t.elapsed().as_secs_f64());
        let (name, h) = complete_run(&out, &rows).unwrap();
        reference.insert(name, h);
    }
    let target = dir.join("run");
    let mut rng = Rng(20_260_917);
    let (mut kills, mut checked, mut bad, mut finished) = (0, 0, Vec::new(), 0);
    let mut caught_kills = 0;
    let mut previous: Option<(String, String)> = None;
    let kills_wanted = 40;
    let mut i = 0;
    // At most 200 runs: with a fast machine more of them end before their signal.
    while kills < kills_wanted && i < 200 {
        let v = &variants[i % 2];
        i += 1;
        let (sig, sig_name) = SIGNALS[(rng.next() % 3) as usize];
        let delay = Duration::from_secs_f64(rng.unit() * 1.1 * wall);
        let args = [
            std::ffi::OsStr::new("simulate"),
            v.as_os_str(),
            std::ffi::OsStr::new("--out"),
            target.as_os_str(),
        ];
        let k = kill_after(&args, delay, sig);
        if k.running {
            kills += 1;
        } else {
            finished += 1;
        }
        checked += 1;
        if k.running && sig != libc::SIGKILL {
            // Caught: exit 130 / 143 with its line, and nothing of this process left beside
            // the folder (after SIGKILL the next run cleans up, checked below).
            match caught(&k, sig, sig_name) {
                Ok(c) => caught_kills += usize::from(c),
                Err(e) => bad.push(format!("{sig_name} after {delay:?}: {e}")),
            }
            let left = temporaries_of(&dir, k.pid);
            if !left.is_empty() {
                bad.push(format!("{sig_name} after {delay:?}: left {left:?}"));
            }
        }
        let new = v.file_stem().unwrap().to_string_lossy().to_string();
        let state = if target.exists() {
            complete_run(&target, &rows)
        } else {
            Err("no folder".into())
        };
        match (&state, &previous) {
            (Ok((name, h)), _) if reference.get(name) != Some(h) => bad.push(format!(
                "{sig_name} after {delay:?}: trajectory of {name} differs"
            )),
            (Ok((name, _)), Some((prev, _))) if *name != new && name != prev => {
                bad.push(format!("{sig_name} after {delay:?}: {name} is neither run"))
            }
            (Ok(_), _) => {}
            (Err(_), None) => {} // nothing before, nothing now: allowed
            (Err(e), Some(_)) => bad.push(format!("{sig_name} after {delay:?}: {e}")),
        }
        if let Ok(s) = state {
            previous = Some(s);
        }
    }
    // The next complete run removes what the killed ones left beside the folder.
    let st = common::vibrosync()
        .arg("simulate")
        .arg(&variants[0])
        .arg("--out")
        .arg(&target)
        .output()
        .unwrap();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let left: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().to_string())
        .filter(|n| n.starts_with(".run."))
        .collect();
    println!(
        "simulate: {kills} kills ({caught_kills} SIGINT / SIGTERM caught), {finished} runs finished before their signal, {checked} folders checked, {} inconsistencies, {} temporaries left after the next run",
        bad.len(),
        left.len()
    );
    assert!(bad.is_empty(), "{bad:#?}");
    assert!(left.is_empty(), "{left:?}");
    assert!(
        kills >= 10,
        "only {kills} runs were killed before their end"
    );
    assert!(
        caught_kills >= 5,
        "only {caught_kills} SIGINT / SIGTERM were caught by a running process"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

const SWEEP: &str = r#"
name = "kill"
base = "BASE"
compute = "both"

[overrides]
duration = 1.0

[[axis]]
path = "rotor[0].mass"
from = 7.0
to = 8.2
count = 8
"#;

/// Runs a sweep to its end (no signal), returning its stderr on failure.
fn sweep_to_end(desc: &Path, out: &Path) -> std::process::Output {
    common::vibrosync()
        .arg("sweep")
        .arg(desc)
        .args(["--threads", "2", "--out"])
        .arg(out)
        .output()
        .unwrap()
}

#[test]
fn a_killed_sweep_resumes_to_the_table_of_an_uninterrupted_one() {
    let dir = common::fresh_dir("kill_cli", "sweep");
    let desc = dir.join("kill.toml");
    std::fs::write(
        &desc,
        SWEEP.replace(
            "BASE",
            &common::data("good/small.toml").display().to_string(),
        ),
    )
    .unwrap();
    let whole = dir.join("whole");
    let t = Instant::now();
    let st = sweep_to_end(&desc, &whole);
    let wall = t.elapsed().as_secs_f64();
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let table = std::fs::read_to_string(whole.join("points.csv")).unwrap();
    assert_eq!(table.lines().count(), 9, "{table}");

    let mut rng = Rng(7);
    let (mut kills, mut checked, mut bad, mut resumed) = (0, 0, Vec::new(), 0);
    let mut caught_kills = 0;
    for round in 0..4 {
        let out = dir.join(format!("killed-{round}"));
        // Kill it up to 6 times, each at a random moment of what a whole run takes, then let it end.
        for _ in 0..6 {
            let (sig, sig_name) = SIGNALS[(rng.next() % 3) as usize];
            let delay = Duration::from_secs_f64(rng.unit() * wall);
            let args = [
                std::ffi::OsStr::new("sweep"),
                desc.as_os_str(),
                std::ffi::OsStr::new("--threads"),
                std::ffi::OsStr::new("2"),
                std::ffi::OsStr::new("--out"),
                out.as_os_str(),
            ];
            let k = kill_after(&args, delay, sig);
            if k.running {
                kills += 1;
            }
            checked += 1;
            if k.running && sig != libc::SIGKILL {
                match caught(&k, sig, sig_name) {
                    // Released cleanly: the next sweep starts at once and takes nothing over.
                    Ok(true) => {
                        caught_kills += 1;
                        if std::fs::read_to_string(out.join("sweep.lock")).unwrap_or_default() != ""
                        {
                            bad.push(format!(
                                "{sig_name} after {delay:?}: sweep.lock not released"
                            ));
                        }
                    }
                    Ok(false) => {}
                    Err(e) => bad.push(format!("{sig_name} after {delay:?}: {e}")),
                }
                let left = temporaries_of(&out, k.pid);
                if !left.is_empty() {
                    bad.push(format!("{sig_name} after {delay:?}: left {left:?}"));
                }
            }
            // A table, where there is one, is the whole sweep's: never a partial one.
            if let Ok(t) = std::fs::read_to_string(out.join("points.csv")) {
                if t != table {
                    bad.push(format!(
                        "{sig_name} after {delay:?}: points.csv of a partial sweep"
                    ));
                }
            }
        }
        let st = sweep_to_end(&desc, &out);
        resumed += 1;
        assert!(
            st.status.success(),
            "{}",
            String::from_utf8_lossy(&st.stderr)
        );
        let got = std::fs::read_to_string(out.join("points.csv")).unwrap();
        if got != table {
            bad.push(format!("round {round}: the resumed table differs"));
        }
        let hidden: Vec<String> = files(&out)
            .into_iter()
            .filter(|f| f.contains(".tmp-"))
            .collect();
        if !hidden.is_empty() {
            bad.push(format!("round {round}: left {hidden:?}"));
        }
        // Released cleanly at the end: the lock file is empty.
        if std::fs::read_to_string(out.join("sweep.lock")).unwrap() != "" {
            bad.push(format!("round {round}: sweep.lock not released"));
        }
    }
    println!(
        "sweep: {kills} kills ({caught_kills} SIGINT / SIGTERM caught), {checked} folders checked, {resumed} resumed to their end, {} inconsistencies",
        bad.len()
    );
    assert!(bad.is_empty(), "{bad:#?}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// A sweep of 120 points of 20 s each: long enough (about a second on two cores) to be stopped
/// in the middle.
const SLOW_SWEEP: &str = r#"
name = "slow"
base = "BASE"
compute = "both"

[overrides]
duration = 20.0

[[axis]]
path = "rotor[0].mass"
from = 7.0
to = 8.2
count = 120
"#;

/// Complete lines of a journal.
fn journal_lines(dir: &Path) -> usize {
    std::fs::read_to_string(dir.join("points.jsonl"))
        .map(|t| t.matches('\n').count())
        .unwrap_or(0)
}

#[test]
fn a_sweep_stopped_by_sigint_releases_its_lock_and_resumes_to_the_same_table() {
    let dir = common::fresh_dir("kill_cli", "sweep-sigint");
    let desc = dir.join("slow.toml");
    std::fs::write(
        &desc,
        SLOW_SWEEP.replace(
            "BASE",
            &common::data("good/small.toml").display().to_string(),
        ),
    )
    .unwrap();
    let whole = dir.join("whole");
    let st = sweep_to_end(&desc, &whole);
    assert!(
        st.status.success(),
        "{}",
        String::from_utf8_lossy(&st.stderr)
    );
    let table = std::fs::read_to_string(whole.join("points.csv")).unwrap();
    for (sig, sig_name) in [(libc::SIGINT, "SIGINT"), (libc::SIGTERM, "SIGTERM")] {
        let out = dir.join(format!("stopped-{sig_name}"));
        let child = common::vibrosync()
            .arg("sweep")
            .arg(&desc)
            .args(["--threads", "2", "--out"])
            .arg(&out)
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .unwrap();
        // Signalled once a few points are in the journal, far from its end.
        let t = Instant::now();
        while journal_lines(&out) < 3 && t.elapsed() < Duration::from_secs(60) {
            std::thread::sleep(Duration::from_millis(2));
        }
        let k = signal_and_reap(child, Duration::ZERO, sig);
        assert!(k.running, "{sig_name}: the sweep ended before its signal");
        assert_eq!(
            k.status.code(),
            Some(128 + sig),
            "{sig_name}: {:?}",
            k.stderr
        );
        let finished = journal_lines(&out);
        assert!(
            (3..120).contains(&finished),
            "{sig_name}: {finished} points in the journal"
        );
        let line = format!(
            "interrupted ({sig_name}): sweep stopped; {} keeps its {finished} finished point(s) in points.jsonl (the same command resumes it)",
            out.display()
        );
        assert_eq!(k.stderr.trim_end(), line);
        assert_eq!(
            std::fs::read_to_string(out.join("sweep.lock")).unwrap(),
            "",
            "{sig_name}: the lock is released"
        );
        assert!(
            !out.join("points.csv").exists(),
            "no table of a partial sweep"
        );
        assert!(temporaries_of(&out, k.pid).is_empty());
        // A second sweep starts at once, takes no lock over and computes only what is missing.
        let st = sweep_to_end(&desc, &out);
        let err = String::from_utf8_lossy(&st.stderr);
        assert!(st.status.success(), "{err}");
        assert!(!err.contains("took over"), "{err}");
        let said = String::from_utf8_lossy(&st.stdout);
        assert!(
            said.contains(&format!(
                "({} computed, {finished} already done)",
                120 - finished
            )),
            "{said}"
        );
        assert_eq!(
            std::fs::read_to_string(out.join("points.csv")).unwrap(),
            table
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}
