//! The fuzz targets' checks (`fuzz/src/harness.rs`) on every input that ever failed them
//! (`fuzz/regressions/scenario/`, `fuzz/regressions/sweep/`: each file a finding, kept after
//! its fix) and on the seeds the fuzzing starts from (the built-in scenarios and sweeps, the
//! examples, the TOML of the docs, the invalid scenarios of the command-line tests). A
//! regression that comes back fails here, in the ordinary test run, without a fuzzer.
//! docs/fuzzing.md tells how a finding becomes a file here.

#[path = "../../../fuzz/src/harness.rs"]
#[allow(dead_code)]
mod harness;

use std::path::{Path, PathBuf};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../..")
}

/// The files of the given folders (relative to the repository), sorted, non-recursive.
fn inputs(dirs: &[&str]) -> Vec<PathBuf> {
    let mut files = vec![];
    for d in dirs {
        let dir = repo().join(d);
        let entries = std::fs::read_dir(&dir).unwrap_or_else(|e| panic!("{}: {e}", dir.display()));
        for e in entries {
            let p = e.expect("a directory entry").path();
            if p.is_file() && p.file_name().is_some_and(|n| n != ".gitkeep") {
                files.push(p);
            }
        }
    }
    files.sort();
    files
}

/// Runs `check` on every file; a panic names the file.
fn replay(files: &[PathBuf], check: fn(&[u8])) {
    for f in files {
        let data = std::fs::read(f).unwrap_or_else(|e| panic!("{}: {e}", f.display()));
        if std::panic::catch_unwind(|| check(&data)).is_err() {
            let shown = f.strip_prefix(repo()).unwrap_or(f);
            panic!("fuzz input {} fails the fuzz checks again", shown.display());
        }
    }
}

#[test]
fn scenario_findings_stay_fixed_and_the_seeds_pass() {
    let findings = inputs(&["fuzz/regressions/scenario"]);
    assert!(!findings.is_empty(), "no scenario findings to replay");
    let seeds = inputs(&[
        "scenarios",
        "examples",
        "fuzz/seeds/scenario",
        "crates/vibrosync-cli/tests/data/bad",
    ]);
    assert!(seeds.len() >= 10, "only {} seeds", seeds.len());
    replay(&findings, harness::scenario);
    replay(&seeds, harness::scenario);
}

#[test]
fn sweep_findings_stay_fixed_and_the_seeds_pass() {
    let mut files = inputs(&["fuzz/regressions/sweep"]);
    let seeds = inputs(&["sweeps", "fuzz/seeds/sweep"]);
    assert!(seeds.len() >= 4, "only {} seeds", seeds.len());
    files.extend(seeds);
    replay(&files, harness::sweep);
}
