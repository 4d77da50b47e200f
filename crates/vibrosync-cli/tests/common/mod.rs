//! Helpers shared by the command-line tests: the binary, test data and temporary directories.
#![allow(dead_code)] // each test file uses some of them

use std::path::{Path, PathBuf};
use std::process::Command;

/// The `vibrosync` binary under test.
pub fn vibrosync() -> Command {
    Command::new(env!("CARGO_BIN_EXE_vibrosync"))
}

/// A file under `tests/data`.
pub fn data(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(rel)
}

/// A path for one test's output under the target's temporary directory, removed if a
/// previous run left it (not created: commands under test create it).
pub fn fresh_path(group: &str, tag: &str) -> PathBuf {
    let dir = Path::new(env!("CARGO_TARGET_TMPDIR")).join(group).join(tag);
    if dir.exists() {
        std::fs::remove_dir_all(&dir).expect("remove old test directory");
    }
    dir
}

/// A fresh, empty directory for one test.
pub fn fresh_dir(group: &str, tag: &str) -> PathBuf {
    let dir = fresh_path(group, tag);
    std::fs::create_dir_all(&dir).expect("create test directory");
    dir
}
