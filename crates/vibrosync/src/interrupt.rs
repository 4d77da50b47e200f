//! What an interrupted process leaves on disk: a process-wide registry of the temporary run
//! folders being written and the sweep locks being held, and the sections of file output that
//! an interruption must not cut in two (docs/outputs.md, "What an interruption leaves").
//!
//! The writers of files (the command line's output folders, the sweep's store) do every step
//! that creates, renames or removes a path inside [`critical`], and register what lives longer
//! than one such step: a run folder's temporary ([`Pending::RunFolder`]) and a held sweep lock
//! ([`Pending::Sweep`]). A front end that catches a signal calls [`interrupt`] from another
//! thread: it waits for the critical section in progress (an atomic exchange of folders
//! finishes), then removes the registered temporaries and releases the sweep locks (their
//! journals stay as they are), and from then on every [`critical`] section of every thread
//! blocks for good, so that nothing more is written; the front end then ends the process.
//!
//! Without a call of [`interrupt`] (a library user, the Python package), [`critical`] is a
//! short lock around the step and nothing else changes.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Mutex, MutexGuard};

/// Something being written that outlives one critical section.
#[derive(Debug, Clone, PartialEq)]
pub enum Pending {
    /// A run folder written into the hidden temporary `temp` beside `target`, to be swapped in
    /// whole: on interruption `temp` is removed and `target` keeps what it held. `previous`:
    /// `target` held a run (a non-empty folder) when the run began.
    RunFolder {
        /// The user's folder.
        target: PathBuf,
        /// The temporary folder beside it.
        temp: PathBuf,
        /// Whether `target` held a previous run.
        previous: bool,
    },
    /// A sweep directory whose lock file `lock` this process holds: on interruption the lock is
    /// released cleanly (the file emptied) and the journal is left as it is.
    Sweep {
        /// The sweep directory.
        dir: PathBuf,
        /// Its lock file.
        lock: PathBuf,
        /// Name of the journal file in `dir` (its complete lines are counted).
        journal: String,
    },
}

/// What an interruption left, for the front end's one line.
#[derive(Debug, Clone, PartialEq)]
pub enum Left {
    /// A run folder's temporary was removed: `target` keeps its previous run (`previous`) or
    /// is as it was before the run (absent or empty).
    RunFolder {
        /// The user's folder.
        target: PathBuf,
        /// Whether it holds a previous run.
        previous: bool,
    },
    /// A sweep's lock was released; `finished` complete lines are in its journal.
    Sweep {
        /// The sweep directory.
        dir: PathBuf,
        /// Finished points in its journal.
        finished: usize,
    },
    /// An output put in place, complete, before the interruption ([`written`]).
    Written {
        /// The file or folder.
        target: PathBuf,
    },
}

/// A registration: [`unregister`] it when the step it covers is over.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[must_use]
pub struct Token(u64);

#[derive(Default)]
struct State {
    next: u64,
    pending: Vec<(u64, Pending)>,
    written: Vec<PathBuf>,
}

/// Held by every critical section and, for good, by [`interrupt`].
static EXCLUDE: Mutex<()> = Mutex::new(());
static STATE: Mutex<State> = Mutex::new(State {
    next: 0,
    pending: Vec::new(),
    written: Vec::new(),
});
static INTERRUPTED: AtomicBool = AtomicBool::new(false);

thread_local! {
    /// Critical sections this thread is inside (they nest).
    static DEPTH: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

fn state() -> MutexGuard<'static, State> {
    STATE.lock().unwrap_or_else(|p| p.into_inner())
}

/// Runs `f` so that no interruption cleans up while it runs: [`interrupt`] waits for it. Once
/// the process is interrupted, a critical section never starts (the calling thread blocks
/// until the process ends). Sections nest within one thread.
pub fn critical<T>(f: impl FnOnce() -> T) -> T {
    if DEPTH.with(|d| d.get()) > 0 {
        return f();
    }
    let guard = EXCLUDE.lock().unwrap_or_else(|p| p.into_inner());
    struct Depth;
    impl Drop for Depth {
        fn drop(&mut self) {
            DEPTH.with(|d| d.set(d.get() - 1));
        }
    }
    DEPTH.with(|d| d.set(d.get() + 1));
    let depth = Depth;
    let r = f();
    drop(depth);
    drop(guard);
    r
}

/// Registers something being written ([`Pending`]); call it inside the [`critical`] section
/// that creates it.
pub fn register(p: Pending) -> Token {
    let mut s = state();
    s.next += 1;
    let id = s.next;
    s.pending.push((id, p));
    Token(id)
}

/// Ends a registration (the temporary is gone or in place, the lock released); call it inside
/// the [`critical`] section that ends it.
pub fn unregister(t: Token) {
    state().pending.retain(|(id, _)| *id != t.0);
}

/// Records an output put in place, complete (a run folder, a file beside the user's), for the
/// line an interruption prints. A path inside a registered temporary or sweep directory is
/// not recorded (it is part of that output).
pub fn written(target: &Path) {
    let mut s = state();
    let inside = s.pending.iter().any(|(_, p)| match p {
        Pending::RunFolder { temp, .. } => target.starts_with(temp),
        Pending::Sweep { dir, .. } => target.starts_with(dir),
    });
    if !inside && !s.written.iter().any(|w| w == target) {
        s.written.push(target.to_path_buf());
    }
}

/// Whether [`interrupt`] has been called in this process (from its start: the cleanup may
/// still be waiting for a critical section).
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::SeqCst)
}

/// Cleans up after an interruption: waits for the critical section in progress, removes every
/// registered temporary run folder, releases every registered sweep lock (its file emptied,
/// its journal untouched), and blocks every later [`critical`] section for good. Returns what
/// was left, the registered outputs first, then those already written. Call it once, from
/// the thread that caught the signal, and end the process afterwards; a second call returns
/// an empty list.
pub fn interrupt() -> Vec<Left> {
    if INTERRUPTED.swap(true, Ordering::SeqCst) {
        return Vec::new();
    }
    // Never released: no critical section starts any more.
    std::mem::forget(EXCLUDE.lock().unwrap_or_else(|p| p.into_inner()));
    let mut s = state();
    let mut left = Vec::new();
    for (_, p) in std::mem::take(&mut s.pending) {
        match p {
            Pending::RunFolder {
                target,
                temp,
                previous,
            } => {
                // A folder being removed by nobody else: retried once for a file system that
                // reports it busy.
                if std::fs::remove_dir_all(&temp).is_err() && temp.exists() {
                    let _ = std::fs::remove_dir_all(&temp);
                }
                left.push(Left::RunFolder { target, previous });
            }
            Pending::Sweep { dir, lock, journal } => {
                if let Ok(f) = std::fs::OpenOptions::new().write(true).open(&lock) {
                    let _ = f.set_len(0);
                }
                let finished = std::fs::read(dir.join(&journal))
                    .map(|b| b.iter().filter(|&&c| c == b'\n').count())
                    .unwrap_or(0);
                left.push(Left::Sweep { dir, finished });
            }
        }
    }
    left.extend(
        std::mem::take(&mut s.written)
            .into_iter()
            .map(|target| Left::Written { target }),
    );
    left
}
