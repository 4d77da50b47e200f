//! The sweep directory: a header with the sweep's fingerprint, a journal of finished points
//! (one JSON line per point, appended and flushed as each point finishes) and the final table.
//!
//! Files in DIR:
//! - `sweep.json`: fingerprint, name, number of points, axes; for one share of a sharded
//!   sweep (`RunOptions::shard`) also the share `K/N` and the axis values (so that
//!   [`super::merge`] can name a missing point by its parameters);
//! - `points.jsonl`: the journal, one `{"index": i, "cells": [[column, value], ...]}` per line,
//!   in finishing order, every value in its text form (as in the table; read back by
//!   [`PointRecord::from_text`]);
//! - `points.csv`: the final table, sorted by point index, written atomically;
//! - `sweep.lock`: held (an advisory file lock, released by the system when its process ends,
//!   however it ends) by the process that runs the sweep, with its pid; a second sweep into the
//!   directory is refused naming that pid. Released cleanly, the file is left empty; a pid in
//!   it without a holder is a run that was killed, and the next run takes the lock over. The
//!   lock is registered with [`crate::interrupt`], so that a front end that catches SIGINT or
//!   SIGTERM releases it cleanly; the journal's lines and the atomic writes are critical
//!   sections there, never cut by such an interruption.

use super::point::PointRecord;
use super::{Plan, Shard, SweepError};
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
/// Name of the lock file.
pub const LOCK: &str = "sweep.lock";

/// The lock of a sweep directory, held while a [`Store`] (or a merge) writes it. Dropped, it
/// empties the lock file and the system releases the lock.
pub struct DirLock {
    /// The locked file; `None` when this process already held the lock (a second store of
    /// one process on one directory), which the first holder releases.
    file: Option<File>,
    /// The pid found in the lock without a holder (a killed run), taken over.
    taken_over: Option<u32>,
    /// The lock's registration with [`crate::interrupt`] (which releases it on a signal).
    token: Option<crate::interrupt::Token>,
}

impl DirLock {
    /// Takes the lock of `dir` (an existing directory): refused with [`SweepError::Locked`]
    /// while another process holds it.
    pub fn take(dir: &Path) -> Result<DirLock, SweepError> {
        // Taken and registered in one step: an interruption releases a lock this process
        // holds, and finds none half taken.
        crate::interrupt::critical(|| DirLock::take_now(dir))
    }

    fn take_now(dir: &Path) -> Result<DirLock, SweepError> {
        use std::io::{Read, Seek};
        let lp = dir.join(LOCK);
        let mut file = OpenOptions::new()
            .read(true)
            .write(true)
            .create(true)
            .truncate(false)
            .open(&lp)
            .map_err(|e| io(&lp, e))?;
        let mut text = String::new();
        match file.try_lock() {
            Ok(()) => {}
            Err(std::fs::TryLockError::WouldBlock) => {
                let _ = file.read_to_string(&mut text);
                let pid = text.split_whitespace().next().unwrap_or("unknown");
                if pid == std::process::id().to_string() {
                    return Ok(DirLock {
                        file: None,
                        taken_over: None,
                        token: None,
                    });
                }
                return Err(SweepError::Locked {
                    dir: dir.display().to_string(),
                    pid: pid.to_string(),
                    lock: lp.display().to_string(),
                });
            }
            Err(std::fs::TryLockError::Error(e)) => return Err(io(&lp, e)),
        }
        let _ = file.read_to_string(&mut text);
        let taken_over = text.split_whitespace().next().and_then(|p| p.parse().ok());
        file.set_len(0).map_err(|e| io(&lp, e))?;
        file.rewind().map_err(|e| io(&lp, e))?;
        file.write_all(format!("{}\n", std::process::id()).as_bytes())
            .and_then(|()| file.flush())
            .map_err(|e| io(&lp, e))?;
        let token = crate::interrupt::register(crate::interrupt::Pending::Sweep {
            dir: dir.to_path_buf(),
            lock: lp,
            journal: JOURNAL.to_string(),
        });
        Ok(DirLock {
            file: Some(file),
            taken_over,
            token: Some(token),
        })
    }

    /// The pid of a killed run whose lock this one took over.
    pub fn taken_over(&self) -> Option<u32> {
        self.taken_over
    }
}

impl Drop for DirLock {
    fn drop(&mut self) {
        crate::interrupt::critical(|| {
            if let Some(f) = &self.file {
                // Emptied: released cleanly (closing the file releases the lock).
                let _ = f.set_len(0);
            }
            if let Some(t) = self.token.take() {
                crate::interrupt::unregister(t);
            }
        });
    }
}

/// The header `sweep.json`: what the directory holds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// [`Plan::fingerprint`] of the sweep.
    pub fingerprint: String,
    /// Name of the sweep.
    pub name: String,
    /// Number of points of the whole sweep.
    pub points: usize,
    /// Axis paths.
    pub axes: Vec<String>,
    /// The share `K/N` this directory holds (absent for the whole sweep).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub shard: Option<String>,
    /// The values of every axis (written by a share only).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub axis_values: Option<Vec<Vec<f64>>>,
    /// The simulations' solver, in words ([`Plan::solver`]; absent where nothing is integrated).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub solver: Option<String>,
}

impl Header {
    /// The header of `plan`, or of its share `shard`.
    pub fn of(plan: &Plan, shard: Option<Shard>) -> Header {
        Header {
            fingerprint: plan.fingerprint.clone(),
            name: plan.name.clone(),
            points: plan.len(),
            axes: plan.axes.iter().map(|a| a.path.clone()).collect(),
            shard: shard.map(|s| s.to_string()),
            axis_values: shard.map(|_| plan.axes.iter().map(|a| a.values.clone()).collect()),
            solver: super::integrates(plan).then(|| plan.solver.clone()),
        }
    }

    /// Reads the header of DIR.
    pub fn read(dir: &Path) -> Result<Header, SweepError> {
        let hp = dir.join(HEADER);
        let text = std::fs::read_to_string(&hp).map_err(|e| io(&hp, e))?;
        serde_json::from_str(&text).map_err(|e| SweepError::Io {
            path: hp.display().to_string(),
            reason: format!("not a sweep header: {e}"),
        })
    }

    /// How the header names the sweep in a message.
    fn describe(&self) -> String {
        let share = self
            .shard
            .as_ref()
            .map_or(String::new(), |s| format!(", share {s}"));
        format!(
            "'{}' ({} points, fingerprint {}{share})",
            self.name, self.points, self.fingerprint
        )
    }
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
    lock: DirLock,
}

impl Store {
    /// Opens (or creates) DIR for `plan`. Returns the store and the points already finished.
    /// Fails when DIR holds a different sweep (other fingerprint).
    pub fn open(
        dir: &Path,
        plan: &Plan,
    ) -> Result<(Store, BTreeMap<usize, PointRecord>), SweepError> {
        Store::open_header(dir, &Header::of(plan, None))
    }

    /// Opens (or creates) DIR for the sweep or share that `expected` describes. Returns the
    /// store and the points already finished (of the share only). Fails when DIR holds a
    /// different sweep (other fingerprint) or another share of it, and while another process
    /// runs a sweep in DIR ([`DirLock`]).
    pub fn open_header(
        dir: &Path,
        expected: &Header,
    ) -> Result<(Store, BTreeMap<usize, PointRecord>), SweepError> {
        if dir.exists() && !dir.is_dir() {
            return Err(SweepError::Io {
                path: dir.display().to_string(),
                reason: "is a file, not a directory (give a directory for the sweep)".into(),
            });
        }
        std::fs::create_dir_all(dir).map_err(|e| io(dir, e))?;
        let lock = DirLock::take(dir)?;
        // Under the lock, a hidden temporary file (`.NAME.tmp-PID...`, of the table, the journal,
        // a map) is what a killed run left: removed.
        if let Ok(entries) = std::fs::read_dir(dir) {
            for e in entries.flatten() {
                let n = e.file_name().to_string_lossy().to_string();
                if n.starts_with('.') && n.contains(".tmp-") && e.path().is_file() {
                    let _ = std::fs::remove_file(e.path());
                }
            }
        }
        let hp = dir.join(HEADER);
        let jp = dir.join(JOURNAL);
        if hp.exists() {
            let h = Header::read(dir)?;
            if h.fingerprint != expected.fingerprint || h.shard != expected.shard {
                return Err(SweepError::Mismatch {
                    dir: dir.display().to_string(),
                    found: h.describe(),
                    expected: expected.describe(),
                });
            }
        } else {
            if jp.exists() {
                return Err(SweepError::Mismatch {
                    dir: dir.display().to_string(),
                    found: format!("a {JOURNAL} without {HEADER}"),
                    expected: format!("'{}' (fingerprint {})", expected.name, expected.fingerprint),
                });
            }
            let text = serde_json::to_string_pretty(expected).unwrap_or_default();
            write_atomic(&hp, format!("{text}\n").as_bytes())?;
        }
        let shard = match &expected.shard {
            Some(s) => Some(Shard::parse(s).map_err(|e| SweepError::Io {
                path: hp.display().to_string(),
                reason: e.to_string(),
            })?),
            None => None,
        };
        let in_share = |i: usize| i < expected.points && shard.is_none_or(|s| s.contains(i));
        // Read the finished points; a line cut short by an interruption is dropped (and its
        // point computed again), and the journal is rewritten without it.
        let (done, clean, dropped) = read_journal(&jp, in_share)?;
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
                lock,
            },
            done,
        ))
    }

    /// The pid of a killed run whose lock this store took over.
    pub fn lock_taken_over(&self) -> Option<u32> {
        self.lock.taken_over()
    }

    /// Appends one finished point to the journal and flushes it.
    pub fn append(&self, r: &PointRecord) -> Result<(), SweepError> {
        let text = journal_line(r);
        let jp = self.dir.join(JOURNAL);
        let mut f = self.journal.lock().unwrap_or_else(|p| p.into_inner());
        // Whole lines only: an interruption waits for the line being written.
        crate::interrupt::critical(|| {
            f.write_all(text.as_bytes()).map_err(|e| io(&jp, e))?;
            f.flush().map_err(|e| io(&jp, e))
        })
    }

    /// Writes the final table atomically.
    pub fn write_table(&self, csv: &str) -> Result<(), SweepError> {
        write_atomic(&self.dir.join(TABLE), csv.as_bytes())
    }
}

/// Reads the journal `jp` (absent: empty): the points whose index `keep` accepts (the first
/// line of an index wins), the text of the complete lines kept, and whether any line was dropped
/// (cut short, unreadable, or of a point `keep` refuses).
pub fn read_journal(
    jp: &Path,
    keep: impl Fn(usize) -> bool,
) -> Result<(BTreeMap<usize, PointRecord>, String, bool), SweepError> {
    let mut done = BTreeMap::new();
    let mut clean = String::new();
    let mut dropped = false;
    if jp.exists() {
        let text = std::fs::read_to_string(jp).map_err(|e| io(jp, e))?;
        for raw in text.split_inclusive('\n') {
            let ok = raw.ends_with('\n')
                && serde_json::from_str::<Line>(raw.trim_end())
                    .ok()
                    .filter(|l| keep(l.index))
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
    Ok((done, clean, dropped))
}

/// One journal line of a record (with its newline).
pub fn journal_line(r: &PointRecord) -> String {
    let line = Line {
        index: r.index,
        cells: r.text_cells(),
    };
    let mut text = serde_json::to_string(&line).unwrap_or_default();
    text.push('\n');
    text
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
    // Written and renamed in one step: an interruption finds no temporary to remove.
    crate::interrupt::critical(|| {
        std::fs::write(&tmp, bytes).map_err(|e| io(&tmp, e))?;
        std::fs::rename(&tmp, path).map_err(|e| io(path, e))
    })
}
