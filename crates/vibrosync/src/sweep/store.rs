//! The sweep directory: a header with the sweep's fingerprint, a journal of finished points
//! (one JSON line per point, appended and flushed as each point finishes) and the final table.
//!
//! Files in DIR:
//! - `sweep.json`: fingerprint, name, number of points, axes;
//! - `points.jsonl`: the journal, one `{"index": i, "cells": [[column, value], ...]}` per line,
//!   in finishing order, every value in its text form (as in the table; read back by
//!   [`PointRecord::from_text`]);
//! - `points.csv`: the final table, sorted by point index, written atomically.

use super::point::PointRecord;
use super::{Plan, SweepError};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::fs::{File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// Name of the header file.
pub const HEADER: &str = "sweep.json";
/// Name of the journal file.
pub const JOURNAL: &str = "points.jsonl";
/// Name of the final table.
pub const TABLE: &str = "points.csv";

#[derive(Serialize, Deserialize)]
struct Header {
    fingerprint: String,
    name: String,
    points: usize,
    axes: Vec<String>,
}

/// One journal line: the cells in their text form.
#[derive(Serialize, Deserialize)]
struct Line {
    index: usize,
    cells: Vec<(String, String)>,
}

fn io(path: &Path, e: std::io::Error) -> SweepError {
    SweepError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    }
}

/// An open sweep directory.
pub struct Store {
    dir: PathBuf,
    journal: Mutex<File>,
}

impl Store {
    /// Opens (or creates) DIR for `plan`. Returns the store and the points already finished.
    /// Fails when DIR holds a different sweep (other fingerprint).
    pub fn open(
        dir: &Path,
        plan: &Plan,
    ) -> Result<(Store, BTreeMap<usize, PointRecord>), SweepError> {
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let hp = dir.join(HEADER);
        let jp = dir.join(JOURNAL);
        if hp.exists() {
            let text = std::fs::read_to_string(&hp).map_err(|e| io(&hp, e))?;
            let h: Header = serde_json::from_str(&text).map_err(|e| SweepError::Io {
                path: hp.display().to_string(),
                reason: format!("not a sweep header: {e}"),
            })?;
            if h.fingerprint != plan.fingerprint {
                return Err(SweepError::Mismatch {
                    dir: dir.display().to_string(),
                    found: format!(
                        "'{}' ({} points, fingerprint {})",
                        h.name, h.points, h.fingerprint
                    ),
                    expected: format!(
                        "'{}' ({} points, fingerprint {})",
                        plan.name,
                        plan.len(),
                        plan.fingerprint
                    ),
                });
            }
        } else {
            if jp.exists() {
                return Err(SweepError::Mismatch {
                    dir: dir.display().to_string(),
                    found: format!("a {JOURNAL} without {HEADER}"),
                    expected: format!("'{}' (fingerprint {})", plan.name, plan.fingerprint),
                });
            }
            let h = Header {
                fingerprint: plan.fingerprint.clone(),
                name: plan.name.clone(),
                points: plan.len(),
                axes: plan.axes.iter().map(|a| a.path.clone()).collect(),
            };
            let text = serde_json::to_string_pretty(&h).unwrap_or_default();
            write_atomic(&hp, format!("{text}\n").as_bytes())?;
        }
        // Read the finished points; a line cut short by an interruption is dropped (and its
        // point computed again), and the journal is rewritten without it.
        let mut done = BTreeMap::new();
        let mut clean = String::new();
        let mut dropped = false;
        if jp.exists() {
            let text = std::fs::read_to_string(&jp).map_err(|e| io(&jp, e))?;
            for raw in text.split_inclusive('\n') {
                let ok = raw.ends_with('\n')
                    && serde_json::from_str::<Line>(raw.trim_end())
                        .ok()
                        .filter(|l| l.index < plan.len())
                        .map(|l| {
                            done.entry(l.index)
                                .or_insert_with(|| PointRecord::from_text(l.index, l.cells));
                        })
                        .is_some();
                if ok {
                    clean.push_str(raw);
                } else {
                    dropped = true;
                }
            }
        }
        if dropped {
            write_atomic(&jp, clean.as_bytes())?;
        }
        let journal = OpenOptions::new()
            .create(true)
            .append(true)
            .open(&jp)
            .map_err(|e| io(&jp, e))?;
        Ok((
            Store {
                dir: dir.to_path_buf(),
                journal: Mutex::new(journal),
            },
            done,
        ))
    }

    /// Appends one finished point to the journal and flushes it.
    pub fn append(&self, r: &PointRecord) -> Result<(), SweepError> {
        let line = Line {
            index: r.index,
            cells: r.text_cells(),
        };
        let mut text = serde_json::to_string(&line).map_err(|e| SweepError::Io {
            path: self.dir.join(JOURNAL).display().to_string(),
            reason: e.to_string(),
        })?;
        text.push('\n');
        let jp = self.dir.join(JOURNAL);
        let mut f = self.journal.lock().unwrap_or_else(|p| p.into_inner());
        f.write_all(text.as_bytes()).map_err(|e| io(&jp, e))?;
        f.flush().map_err(|e| io(&jp, e))?;
        Ok(())
    }

    /// Writes the final table atomically.
    pub fn write_table(&self, csv: &str) -> Result<(), SweepError> {
        write_atomic(&self.dir.join(TABLE), csv.as_bytes())
    }
}

/// Writes a file through a temporary name in the same directory and a rename.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<(), SweepError> {
    let dir = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let tmp = dir.join(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(|e| io(&tmp, e))?;
    std::fs::rename(&tmp, path).map_err(|e| io(path, e))
}
