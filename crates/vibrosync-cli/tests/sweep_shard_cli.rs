//! Sharded sweeps through the real binary: three shares merged give the unsharded table byte
//! for byte; a missing share is reported point by point and resumable; shares of another sweep
//! are refused.

use std::path::{Path, PathBuf};
use std::process::Output;

mod common;

const SMALL: &str = r#"
name = "small"
base = "paper-fig9"
compute = "both"
overrides = { duration = 6.0, schedule = [{ t = 0.0, motor = "motor1", action = "on" }, { t = 0.0, motor = "motor2", action = "on" }] }

[[axis]]
path = "r_psi"
values = [0.6, 1.1, 1.6]

[[axis]]
path = "eta"
values = [0.8, 1.0]
"#;

fn sweep(args: &[&str]) -> Output {
    common::vibrosync()
        .arg("sweep")
        .args(args)
        .output()
        .unwrap()
}

fn ok(o: &Output) -> String {
    assert!(
        o.status.success(),
        "{}{}",
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
    String::from_utf8_lossy(&o.stdout).to_string()
}

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

fn setup(tag: &str) -> (PathBuf, PathBuf) {
    let dir = common::fresh_dir("sweep_shard_cli", tag);
    let desc = dir.join("small.toml");
    std::fs::write(&desc, SMALL).unwrap();
    (dir, desc)
}

fn table(dir: &Path) -> String {
    std::fs::read_to_string(dir.join("points.csv")).unwrap()
}

#[test]
fn three_shares_merged_equal_the_unsharded_table_byte_for_byte() {
    let (dir, desc) = setup("three");
    let full = dir.join("full");
    ok(&sweep(&[s(&desc), "--out", s(&full), "--no-plots"]));
    let mut shares = Vec::new();
    let mut rows = 0;
    for k in 1..=3 {
        let d = dir.join(format!("share{k}"));
        let out = ok(&sweep(&[
            s(&desc),
            "--shard",
            &format!("{k}/3"),
            "--out",
            s(&d),
        ]));
        assert!(
            out.contains(&format!("share {k}/3 of its 6 points: 2 points")),
            "{out}"
        );
        // Each share holds its own points only: i mod 3 = k - 1.
        let t = table(&d);
        let idx: Vec<usize> = t
            .lines()
            .skip(1)
            .map(|l| l.split(',').next().unwrap().parse().unwrap())
            .collect();
        assert!(idx.iter().all(|i| i % 3 == k - 1), "{idx:?}");
        rows += idx.len();
        shares.push(d);
    }
    assert_eq!(rows, 6);
    let merged = dir.join("merged");
    let mut args: Vec<&str> = vec!["merge"];
    // Any order of the directories.
    args.extend(shares.iter().rev().map(|d| s(d)));
    args.extend(["--out", s(&merged)]);
    let out = ok(&sweep(&args));
    assert!(out.contains("6 of 6 points"), "{out}");
    assert_eq!(table(&merged), table(&full));
    // The merged directory is the whole sweep's: a run on it computes nothing.
    let out = ok(&sweep(&[s(&desc), "--out", s(&merged), "--no-plots"]));
    assert!(out.contains("(0 computed, 6 already done)"), "{out}");
    assert_eq!(table(&merged), table(&full));
}

#[test]
fn a_missing_share_is_reported_by_point_and_resumes() {
    let (dir, desc) = setup("missing");
    let full = dir.join("full");
    ok(&sweep(&[s(&desc), "--out", s(&full), "--no-plots"]));
    let (a, c) = (dir.join("a"), dir.join("c"));
    ok(&sweep(&[s(&desc), "--shard", "1/3", "--out", s(&a)]));
    ok(&sweep(&[s(&desc), "--shard", "3/3", "--out", s(&c)]));
    let merged = dir.join("merged");
    let o = sweep(&["merge", s(&a), s(&c), "--out", s(&merged)]);
    assert!(!o.status.success());
    let out = String::from_utf8_lossy(&o.stdout);
    let err = String::from_utf8_lossy(&o.stderr);
    // Share 2/3 holds points 1 and 4: (r_psi, eta) = (0.6, 1) and (1.6, 0.8).
    assert!(
        out.contains("missing point 1 (r_psi = 0.6, eta = 1) of share 2/3"),
        "{out}"
    );
    assert!(
        out.contains("missing point 4 (r_psi = 1.6, eta = 0.8) of share 2/3"),
        "{out}"
    );
    assert!(err.contains("2 of 6 points missing (shares 2/3)"), "{err}");
    assert!(!merged.join("points.csv").exists());
    // The merged journal resumes: only the two missing points are computed.
    let out = ok(&sweep(&[s(&desc), "--out", s(&merged), "--no-plots"]));
    assert!(out.contains("(2 computed, 4 already done)"), "{out}");
    assert_eq!(table(&merged), table(&full));
}

#[test]
fn shares_of_another_sweep_and_bad_shares_are_refused() {
    let (dir, desc) = setup("other");
    let other = dir.join("other.toml");
    std::fs::write(&other, SMALL.replace("0.8, 1.0", "0.8, 1.2")).unwrap();
    let (a, b) = (dir.join("a"), dir.join("b"));
    ok(&sweep(&[s(&desc), "--shard", "1/2", "--out", s(&a)]));
    ok(&sweep(&[s(&other), "--shard", "2/2", "--out", s(&b)]));
    let o = sweep(&["merge", s(&a), s(&b), "--out", s(&dir.join("m"))]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("holds another sweep") && err.contains("fingerprint"),
        "{err}"
    );
    // A share directory is not reused for another share.
    let o = sweep(&[s(&desc), "--shard", "2/2", "--out", s(&a)]);
    assert!(!o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("share 1/2"), "{err}");
    for bad in ["0/3", "4/3", "3", "a/b", "1/0"] {
        let o = sweep(&[s(&desc), "--shard", bad, "--out", s(&dir.join("x"))]);
        assert!(!o.status.success(), "{bad}");
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(err.contains("--shard") && err.contains(bad), "{bad}: {err}");
    }
}
