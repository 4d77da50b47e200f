//! Sweeps: many machines at once, in parallel, with the averaged theory and the time-domain
//! simulation side by side.
//!
//! A sweep description ([`SweepSpec`], TOML, documented in `docs/sweeps.md`) names a base
//! scenario, overrides, axes (parameter path + values) and what to compute. [`Plan`] resolves
//! it: the base scenario with the overrides must pass the scenario's own validation, the grid
//! is the product of the axes, and point `i` is a full scenario. [`run`] evaluates the points in parallel (rayon), appends each
//! finished point to a journal in the sweep directory, skips points already there, and returns
//! the final [`Table`], sorted by point index, identical for any number of threads.
//!
//! Progress is reported through [`Observer`]; the library prints nothing.
//!
//! A sweep that outgrows one machine runs as shares ([`Shard`], [`RunOptions::shard`]): each
//! share of the points into its own directory, anywhere, and [`merge`] joins their journals
//! into the same table as one run. Any other engine can drive the points itself: [`evaluate`]
//! one point, append it with [`store::Store`], and build the [`Table`] from the records.
//!
//! [`curves::curves_vs`] is the one-axis companion for the general theory alone: its curves
//! (synchronization torque, phase, stability, amplitudes) for any machine against one path.

pub mod curves;
pub mod description;
pub mod path;
pub(crate) mod point;
pub mod shard;
pub mod store;
pub(crate) mod theory_adapter;

pub use description::{Axis, Compute, SolverMode, SweepSpec};
pub use point::{evaluate, Cell, CellKind, PointRecord};
pub use shard::{merge, MergeReport, MissingPoint, Shard};
pub use store::{HEADER, JOURNAL, TABLE};

use crate::error::FieldError;
use crate::model::Model;
use crate::spec::Spec;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::path::Path;
use toml::Value;

/// Everything that can stop a whole sweep (a single point never does).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// The description is not valid TOML or does not match the format.
    #[error("sweep description could not be read: {0}")]
    Parse(String),
    /// The description breaks one or more rules.
    #[error("sweep description is invalid:\n{}", .0.iter().map(|e| format!("  - {e}")).collect::<Vec<_>>().join("\n"))]
    Invalid(Vec<FieldError>),
    /// The base scenario with the overrides applied (before any axis value) breaks the
    /// scenario's rules: the same field, value and rule as `simulate` reports.
    #[error("base scenario with the overrides applied is invalid:\n{}", .0.iter().map(|e| format!("  - {e}")).collect::<Vec<_>>().join("\n"))]
    InvalidBase(Vec<FieldError>),
    /// The base scenario cannot be loaded.
    #[error("base scenario: {0}")]
    Scenario(crate::Error),
    /// A file could not be read or written.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
    /// The directory holds the results of a different sweep.
    #[error("{dir} holds another sweep: found {found}, this sweep is {expected}; use another output directory or remove it")]
    Mismatch {
        /// The directory.
        dir: String,
        /// What it holds.
        found: String,
        /// What this sweep is.
        expected: String,
    },
    /// A directory given to [`merge`] holds another sweep than the first one.
    #[error("{dir} holds another sweep: found {found}, the sweep of {first} is {expected}; merge only the shares of one sweep")]
    OtherSweep {
        /// The directory.
        dir: String,
        /// What it holds.
        found: String,
        /// The first directory.
        first: String,
        /// What the first directory holds.
        expected: String,
    },
    /// The observer asked to stop ([`Observer::cancelled`]): the finished points are in the
    /// journal, and the same run on the directory continues.
    #[error("sweep stopped before its end ({done} of {total} points done, each in the journal)")]
    Cancelled {
        /// Points finished (this run and before).
        done: usize,
        /// Points of the run.
        total: usize,
    },
    /// A thread pool could not be built.
    #[error("threads: {0}")]
    Threads(String),
    /// A point's simulation would exceed the work budget (docs/limits.md): the sweep is refused
    /// before its first point, with `simulate`'s message for that point.
    #[error("point {index} ({values}): {message}")]
    Budget {
        /// The point's number.
        index: usize,
        /// Its axis values, `path = value, ...`.
        values: String,
        /// The refusal, as `simulate` words it.
        message: String,
    },
    /// Another process runs a sweep in the directory (it holds the directory's lock file).
    #[error("{dir} is in use by another sweep (pid {pid}, lock {lock}): wait for it to end, or use another output directory")]
    Locked {
        /// The directory.
        dir: String,
        /// The pid written in the lock by its holder (`unknown` if it has not written it yet).
        pid: String,
        /// The lock file.
        lock: String,
    },
}

/// Built-in sweeps: (name, TOML text).
/// The method of the sweep's answer setting ([`SolverMode::Answer`]): Dormand–Prince 5(4).
pub const ANSWER_METHOD: &str = "dp54";
/// The relative tolerance of the sweep's answer setting. The answers a sweep reports are the
/// windows' speeds and phase differences, wanted to 1e-3 r/min and deg: at 1e-5 dp54 keeps them
/// within 9.2e-4 of dop853 at rtol 1e-10 on all 400 points of `paper-regions` (the largest
/// where the phase still drifts, at r_psi = 1) and within 6.5e-5 of a reference on every
/// built-in machine (docs/sweeps.md, "The simulations' solver").
pub const ANSWER_RTOL: f64 = 1e-5;
/// The largest step of the sweep's answer setting, s (`bench`'s fast setting's).
pub const ANSWER_MAX_STEP: f64 = 0.05;

/// Whether a point of `plan` integrates the full model (a simulation, or the exact stability's
/// settling runs), so that its solver matters.
pub fn integrates(plan: &Plan) -> bool {
    plan.compute.simulation() || plan.exact
}

/// Fills the sweep's answer setting into `base` (the base scenario with the overrides applied)
/// when it sets no solver field (`method`, `rtol`, `max_step`, `step`; the step budget
/// `max_steps` does not count); returns the words for the output.
fn apply_solver(base: &mut Value, mode: SolverMode) -> String {
    let table = base.as_table_mut();
    let set = table
        .as_ref()
        .and_then(|t| t.get("solver"))
        .and_then(Value::as_table)
        .is_some_and(|s| {
            ["method", "rtol", "max_step", "step"]
                .iter()
                .any(|k| s.contains_key(*k))
        });
    match (mode, table) {
        (SolverMode::Answer, Some(t)) if !set => {
            let solver = t
                .entry("solver")
                .or_insert_with(|| Value::Table(Default::default()));
            if let Some(s) = solver.as_table_mut() {
                s.insert("method".into(), Value::String(ANSWER_METHOD.into()));
                s.insert("rtol".into(), Value::Float(ANSWER_RTOL));
                s.insert("max_step".into(), Value::Float(ANSWER_MAX_STEP));
            }
            format!(
                "{ANSWER_METHOD}, rtol {ANSWER_RTOL:e}, max step {ANSWER_MAX_STEP} s (the sweep's \
                 answer setting; solver = \"scenario\" for the scenario's own)"
            )
        }
        (SolverMode::Answer, _) => {
            "the scenario's [solver] (the base scenario or the overrides set it)".into()
        }
        (SolverMode::Scenario, _) => "the scenario's [solver] (solver = \"scenario\")".into(),
    }
}

pub const BUILTIN: &[(&str, &str)] = &[
    (
        "paper-regions",
        include_str!("../../../../sweeps/paper-regions.toml"),
    ),
    (
        "paper-transmission",
        include_str!("../../../../sweeps/paper-transmission.toml"),
    ),
    (
        "exact-damping",
        include_str!("../../../../sweeps/exact-damping.toml"),
    ),
];

/// Names of the built-in sweeps.
pub fn builtin_names() -> Vec<&'static str> {
    BUILTIN.iter().map(|(n, _)| *n).collect()
}

/// TOML text of a built-in sweep.
pub fn builtin_text(name: &str) -> Option<&'static str> {
    BUILTIN.iter().find(|(n, _)| *n == name).map(|(_, t)| *t)
}

/// A resolved sweep: base scenario value, expanded axes, what to compute, and its fingerprint.
#[derive(Debug, Clone)]
pub struct Plan {
    /// Name of the sweep.
    pub name: String,
    /// Description of the sweep.
    pub description: String,
    /// What is computed per point.
    pub compute: Compute,
    /// The axes; point `i` is row-major over them, the last axis fastest.
    pub axes: Vec<Axis>,
    /// The base scenario with the overrides applied.
    pub base: Value,
    /// Tolerance of the phase comparison, deg.
    pub tolerance_deg: f64,
    /// Hash of everything that determines the results (not of the thread count).
    pub fingerprint: String,
    /// Whether the measured vibration's columns are written (`measured = true`).
    pub measured: bool,
    /// Whether the exact stability's columns are written (`exact = true`).
    pub exact: bool,
    /// The solver of the simulations and of the exact stability's settling runs, in words
    /// (docs/sweeps.md, "The simulations' solver").
    pub solver: String,
}

impl Plan {
    /// Loads a built-in sweep by name or a sweep file by path.
    pub fn load(arg: &str) -> Result<Plan, SweepError> {
        if let Some(text) = builtin_text(arg) {
            let mut spec = SweepSpec::from_toml(text)?;
            spec.name.get_or_insert_with(|| arg.to_string());
            return Plan::new(&spec, None);
        }
        let p = Path::new(arg);
        if !p.exists() {
            return Err(SweepError::Invalid(vec![FieldError {
                path: "SWEEP".into(),
                value: format!("\"{arg}\""),
                rule: format!(
                    "must be a built-in sweep ({}) or an existing sweep file",
                    builtin_names().join(", ")
                ),
            }]));
        }
        if p.is_dir() {
            return Err(SweepError::Io {
                path: arg.to_string(),
                reason: format!(
                    "is a directory, not a sweep file (give a built-in sweep ({}) or a .toml file)",
                    builtin_names().join(", ")
                ),
            });
        }
        let bytes = std::fs::read(p).map_err(|e| SweepError::Io {
            path: arg.to_string(),
            reason: e.to_string(),
        })?;
        let text = String::from_utf8(bytes).map_err(|e| {
            let at = e.utf8_error().valid_up_to();
            let line = 1 + e.as_bytes()[..at].iter().filter(|&&b| b == b'\n').count();
            SweepError::Io {
                path: arg.to_string(),
                reason: format!(
                    "not UTF-8 text: invalid byte 0x{:02x} at byte offset {at} (line {line})",
                    e.as_bytes()[at]
                ),
            }
        })?;
        let mut spec = SweepSpec::from_toml(&text)?;
        if spec.name.is_none() {
            spec.name = p.file_stem().map(|s| s.to_string_lossy().to_string());
        }
        Plan::new(&spec, p.parent())
    }

    /// Resolves a description; `dir` is where a relative base scenario path is looked up.
    pub fn new(spec: &SweepSpec, dir: Option<&Path>) -> Result<Plan, SweepError> {
        let mut errors = Vec::new();
        if let Err(e) = spec.check_name() {
            errors.push(e);
        }
        let compute = spec.compute_mode().map_err(|e| errors.push(e)).ok();
        let solver_mode = spec.solver_mode().map_err(|e| errors.push(e)).ok();
        let axes = spec
            .expand_axes()
            .map_err(|mut e| errors.append(&mut e))
            .ok();
        let cmp = spec.compare.clone().unwrap_or_default();
        let tolerance_deg = cmp
            .tolerance_deg
            .unwrap_or(description::DEFAULT_TOLERANCE_DEG);
        if !(tolerance_deg.is_finite() && tolerance_deg > 0.0) {
            errors.push(FieldError {
                path: "compare.tolerance_deg".into(),
                value: tolerance_deg.to_string(),
                rule: "must be > 0".into(),
            });
        }
        let base = spec.base_value(dir);
        let base = match base {
            Ok(b) => Some(b),
            Err(SweepError::Invalid(mut e)) => {
                errors.append(&mut e);
                None
            }
            Err(e) => return Err(e),
        };
        let (Some(compute), Some(solver_mode), Some(axes), Some(mut base), true) =
            (compute, solver_mode, axes, base, errors.is_empty())
        else {
            return Err(SweepError::Invalid(errors));
        };
        // The solver matters to the simulations and to the exact stability's settling runs;
        // a sweep without either keeps its base (and fingerprint) as it is.
        let integrates = compute.simulation() || spec.exact.unwrap_or(false);
        let solver = if integrates {
            apply_solver(&mut base, solver_mode)
        } else {
            "none (no simulations)".into()
        };
        // The overrides must leave a readable scenario ...
        let base_spec = match deserialize(&base) {
            Ok(s) => s,
            Err(e) => {
                return Err(SweepError::Invalid(vec![FieldError {
                    path: "overrides".into(),
                    value: spec
                        .overrides
                        .as_ref()
                        .map(|o| o.keys().cloned().collect::<Vec<_>>().join(", "))
                        .unwrap_or_default(),
                    rule: format!("must leave a valid scenario ({e})"),
                }]))
            }
        };
        // ... that validates as it is, before any axis value (the rules of `simulate`).
        match base_spec.validate() {
            Ok(_) => {}
            Err(crate::Error::Invalid(rules)) => return Err(SweepError::InvalidBase(rules)),
            Err(e) => return Err(SweepError::Scenario(e)),
        }
        // Every axis path must be settable; checked once on the base with the first value.
        for (i, a) in axes.iter().enumerate() {
            // An integer parameter (pole pairs) takes whole numbers only: each fractional value
            // is refused at its own place, not blamed on the path.
            let mut probe = base.clone();
            let integer = path::set_number(&mut probe, &a.path, 0.5)
                .is_err_and(|e| e.starts_with("must be a whole number"));
            if integer {
                let bad: Vec<usize> = (0..a.values.len())
                    .filter(|&k| a.values[k].fract() != 0.0 || !a.values[k].is_finite())
                    .collect();
                for &k in bad.iter().take(3) {
                    errors.push(FieldError {
                        path: format!("axis[{i}].values[{k}]"),
                        value: crate::sweep::point::fmt_f64(a.values[k]),
                        rule: format!(
                            "must be a whole number ({} is an integer parameter)",
                            a.path
                        ),
                    });
                }
                if bad.len() > 3 {
                    errors.push(FieldError {
                        path: format!("axis[{i}].values"),
                        value: format!("{} more fractional values", bad.len() - 3),
                        rule: "must be whole numbers".into(),
                    });
                }
                if !bad.is_empty() {
                    continue;
                }
            }
            let mut v = base.clone();
            if let Err(rule) = path::set_number(&mut v, &a.path, a.values[0]) {
                errors.push(FieldError {
                    path: format!("axis[{i}].path"),
                    value: format!("\"{}\"", a.path),
                    rule,
                });
            } else if let Err(e) = deserialize(&v) {
                if e.contains("unknown field") {
                    errors.push(FieldError {
                        path: format!("axis[{i}].path"),
                        value: format!("\"{}\"", a.path),
                        rule: format!("is not a scenario parameter ({e})"),
                    });
                }
            }
        }
        if !errors.is_empty() {
            return Err(SweepError::Invalid(errors));
        }
        let name = spec.name.clone().unwrap_or_else(|| "sweep".into());
        let mut plan = Plan {
            name,
            description: spec.description.clone().unwrap_or_default(),
            compute,
            axes,
            base,
            tolerance_deg,
            fingerprint: String::new(),
            measured: spec.measured.unwrap_or(false),
            exact: spec.exact.unwrap_or(false),
            solver,
        };
        plan.fingerprint = plan.compute_fingerprint();
        Ok(plan)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.axes.iter().map(|a| a.values.len()).product()
    }

    /// True for an empty grid.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Axis indices of point `i` (last axis fastest).
    pub fn indices(&self, mut i: usize) -> Vec<usize> {
        let mut idx = vec![0; self.axes.len()];
        for (k, a) in self.axes.iter().enumerate().rev() {
            let n = a.values.len();
            idx[k] = i % n;
            i /= n;
        }
        idx
    }

    /// Axis values of point `i`.
    pub fn values(&self, i: usize) -> Vec<f64> {
        self.indices(i)
            .iter()
            .zip(&self.axes)
            .map(|(&k, a)| a.values[k])
            .collect()
    }

    /// The scenario of a point with the given axis values: plain paths first, then the derived
    /// ones (`eta` then scales the `rotor[0].mass` of the point).
    pub fn spec(&self, values: &[f64]) -> Result<Spec, String> {
        let mut v = self.base.clone();
        let mut order: Vec<usize> = (0..self.axes.len()).collect();
        order.sort_by_key(|&k| path::is_derived(&self.axes[k].path));
        for k in order {
            let a = &self.axes[k];
            path::set_number(&mut v, &a.path, values[k]).map_err(|e| format!("{}: {e}", a.path))?;
        }
        let mut spec = deserialize(&v)?;
        if spec.name.is_none() {
            spec.name = Some(self.name.clone());
        }
        Ok(spec)
    }

    /// The validated machine of a point.
    pub fn model(&self, values: &[f64]) -> Result<Model, String> {
        self.spec(values)?.validate().map_err(|e| e.to_string())
    }

    /// The fingerprint of everything that determines the results: the version, what is
    /// computed, the axes, the tolerance and the base scenario ([`Plan::fingerprint`] holds
    /// it; a plan rebuilt elsewhere, e.g. on a cluster's worker, checks itself against it).
    pub fn compute_fingerprint(&self) -> String {
        let mut s = String::new();
        s.push_str(concat!("vibrosync ", env!("CARGO_PKG_VERSION"), "\n"));
        s.push_str(self.compute.name());
        s.push('\n');
        for a in &self.axes {
            s.push_str(&a.path);
            for v in &a.values {
                s.push(' ');
                s.push_str(&point::fmt_f64(*v));
            }
            s.push('\n');
        }
        s.push_str(&point::fmt_f64(self.tolerance_deg));
        s.push('\n');
        // Only when asked, so that the fingerprints of sweeps without it stay what they were.
        if self.measured {
            s.push_str("measured\n");
        }
        if self.exact {
            s.push_str("exact\n");
        }
        s.push_str(&toml::to_string(&self.base).unwrap_or_default());
        format!("{:016x}", fnv1a(s.as_bytes()))
    }
}

fn deserialize(v: &Value) -> Result<Spec, String> {
    v.clone()
        .try_into::<Spec>()
        .map_err(|e| e.to_string().trim().replace('\n', " "))
}

/// FNV-1a, 64 bit: a hash that is the same on every platform and Rust version.
fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    h
}

/// Progress of a running sweep. Called from worker threads.
pub trait Observer: Sync {
    /// The sweep starts: `total` points, `already_done` of them found in the directory.
    fn started(&self, _total: usize, _already_done: usize) {}
    /// A point has finished (and is in the journal).
    fn point_finished(&self, _record: &PointRecord) {}
    /// Asked before each point: `true` stops the sweep (no new point starts; those running
    /// finish into the journal) with [`SweepError::Cancelled`].
    fn cancelled(&self) -> bool {
        false
    }
    /// The directory's lock `lock` was left by process `pid`, which ended without releasing it
    /// (killed): this run has taken it over.
    fn lock_taken_over(&self, _lock: &Path, _pid: u32) {}
    /// The work of the simulations was estimated and fits the budget ([`estimate`]); called
    /// before [`Observer::started`].
    fn estimated(&self, _estimate: &SweepEstimate) {}
}

/// An observer that does nothing.
pub struct Silent;
impl Observer for Silent {}

/// How to run a sweep.
#[derive(Debug, Clone, Default)]
pub struct RunOptions<'a> {
    /// Worker threads, 1 to [`MAX_THREADS`] (default: rayon's choice, one per core); never more
    /// than the points to compute.
    pub threads: Option<usize>,
    /// Sweep directory for the journal and the final table; `None` keeps everything in memory.
    pub dir: Option<&'a Path>,
    /// Compute only this share of the points (the directory then holds the share: its header
    /// names it, and its table has the share's rows); `None`: every point.
    pub shard: Option<Shard>,
}

/// The outcome of [`run`].
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The final table.
    pub table: Table,
    /// Points computed in this run.
    pub computed: usize,
    /// Points found finished in the directory and not computed again.
    pub skipped: usize,
}

/// Largest number of worker threads [`RunOptions::threads`] may ask for.
pub const MAX_THREADS: usize = 256;

/// Runs a sweep: evaluates every point not yet in the directory's journal, in parallel, and
/// writes the final table. A thread count outside 1..=[`MAX_THREADS`] is refused before the
/// directory is touched; the pool has no more threads than points to compute.
pub fn run(
    plan: &Plan,
    opts: &RunOptions,
    observer: &dyn Observer,
) -> Result<RunReport, SweepError> {
    if let Some(n) = opts.threads {
        if !(1..=MAX_THREADS).contains(&n) {
            return Err(SweepError::Threads(format!(
                "must be between 1 and {MAX_THREADS}, got {n}"
            )));
        }
    }
    // Refused on the work budget before anything is written: the points not yet in the
    // directory's journal (read only; the lock is taken after).
    let finished: std::collections::BTreeSet<usize> = match opts.dir {
        Some(d) => store::read_journal(&d.join(JOURNAL), |_| true)
            .map(|(done, _, _)| done.into_keys().collect())
            .unwrap_or_default(),
        None => Default::default(),
    };
    let estimate = estimate_points(plan, opts.shard, &|i| !finished.contains(&i))?;
    observer.estimated(&estimate);
    let (store, mut done) = match opts.dir {
        Some(d) => {
            let (s, done) = store::Store::open_header(d, &store::Header::of(plan, opts.shard))?;
            if let Some(pid) = s.lock_taken_over() {
                observer.lock_taken_over(&d.join(store::LOCK), pid);
            }
            (Some(s), done)
        }
        None => (None, BTreeMap::new()),
    };
    let in_share = |i: &usize| opts.shard.is_none_or(|s| s.contains(*i));
    let todo: Vec<usize> = (0..plan.len())
        .filter(in_share)
        .filter(|i| !done.contains_key(i))
        .collect();
    let skipped = done.len();
    observer.started(skipped + todo.len(), skipped);
    let mut builder = rayon::ThreadPoolBuilder::new();
    if let Some(n) = opts.threads {
        // No more workers than points to compute (at least one).
        builder = builder.num_threads(n.min(todo.len()).max(1));
    }
    let pool = builder
        .build()
        .map_err(|e| SweepError::Threads(e.to_string()))?;
    let finished = std::sync::atomic::AtomicUsize::new(skipped);
    let fresh: Vec<PointRecord> = pool
        .install(|| {
            todo.par_iter()
                .map(|&i| {
                    if observer.cancelled() {
                        return Err(SweepError::Cancelled {
                            done: finished.load(std::sync::atomic::Ordering::Relaxed),
                            total: skipped + todo.len(),
                        });
                    }
                    let r = point::evaluate(plan, i);
                    if let Some(s) = &store {
                        s.append(&r)?;
                    }
                    finished.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    observer.point_finished(&r);
                    Ok(r)
                })
                .collect::<Result<Vec<_>, SweepError>>()
        })
        .map_err(|e| match e {
            // The count once every running point has finished.
            SweepError::Cancelled { total, .. } => SweepError::Cancelled {
                done: finished.load(std::sync::atomic::Ordering::Relaxed),
                total,
            },
            e => e,
        })?;

    let computed = fresh.len();
    for r in fresh {
        done.insert(r.index, r);
    }
    let table = Table::from_records(done.into_values());
    if let Some(s) = &store {
        s.write_table(&table.to_csv())?;
    }
    Ok(RunReport {
        table,
        computed,
        skipped,
    })
}

/// Points whose work [`estimate`] estimates one by one: a grid (or share) of at most this many
/// points is estimated at every point, a larger one at a sample.
pub const ESTIMATE_ALL_UP_TO: usize = 1024;
/// Points of the evenly spaced part of the sample of a large grid.
const EVEN_SAMPLE: usize = 64;
/// At most this many corners of a large grid are estimated (all 2^k of k varied axes up to
/// k = 7; beyond, the two corners of every axis at its lowest and at its highest).
const MAX_CORNERS: usize = 128;

/// The estimated work of a sweep's simulations ([`estimate`]).
#[derive(Debug, Clone, PartialEq)]
pub struct SweepEstimate {
    /// Points of the sweep (or of its share).
    pub points: usize,
    /// Points whose work was estimated: all of them, or the sample of a large grid.
    pub estimated: usize,
    /// How the estimated points were chosen, in words.
    pub sample: String,
    /// Estimated computing time of one point's simulation, s: the mean over the estimated
    /// points (0 when the sweep simulates nothing or no estimated point is a valid machine).
    pub mean_seconds: f64,
    /// Estimated computing time of all the points' simulations, s (one thread): `points x
    /// mean_seconds`, or the sum over every point where every point was estimated.
    pub seconds: f64,
}

impl SweepEstimate {
    /// Estimated computing time of `n` of the points, s (one thread).
    pub fn seconds_for(&self, n: usize) -> f64 {
        if n == self.points {
            self.seconds
        } else {
            self.mean_seconds * n as f64
        }
    }
}

/// The points of `plan` (of its share) whose work [`estimate`] estimates, sorted, and how they
/// were chosen: every point of a grid of at most [`ESTIMATE_ALL_UP_TO`] points; else the
/// grid's corners (each axis at its lowest and its highest value), the ends of every axis with
/// the other axes at their middle value, and 64 evenly spaced points. For a share, a point of
/// another share is replaced by the nearest point of the share in numbering order (the last
/// axis's neighbouring value).
pub fn estimate_sample(plan: &Plan, shard: Option<Shard>) -> (Vec<usize>, String) {
    let n = plan.len();
    let in_share = |i: usize| shard.is_none_or(|s| s.contains(i));
    let share_len = (0..n).filter(|&i| in_share(i)).count();
    if share_len <= ESTIMATE_ALL_UP_TO {
        return (
            (0..n).filter(|&i| in_share(i)).collect(),
            "every point".into(),
        );
    }
    // Axis indices of each axis's lowest, middle and highest value.
    let ends: Vec<(usize, usize, usize)> = plan
        .axes
        .iter()
        .map(|a| {
            let mut order: Vec<usize> = (0..a.values.len()).collect();
            order.sort_by(|&x, &y| a.values[x].total_cmp(&a.values[y]));
            (order[0], order[order.len() / 2], order[order.len() - 1])
        })
        .collect();
    let index = |idx: &[usize]| {
        idx.iter()
            .zip(&plan.axes)
            .fold(0usize, |acc, (&k, a)| acc * a.values.len() + k)
    };
    let mut picks = std::collections::BTreeSet::new();
    let varied: Vec<usize> = (0..ends.len())
        .filter(|&k| ends[k].0 != ends[k].2)
        .collect();
    let lows: Vec<usize> = ends.iter().map(|e| e.0).collect();
    let highs: Vec<usize> = ends.iter().map(|e| e.2).collect();
    let corners = if varied.len() < usize::BITS as usize && (1usize << varied.len()) <= MAX_CORNERS
    {
        for mask in 0..(1usize << varied.len()) {
            let mut idx = lows.clone();
            for (b, &k) in varied.iter().enumerate() {
                if mask >> b & 1 == 1 {
                    idx[k] = highs[k];
                }
            }
            picks.insert(index(&idx));
        }
        "the grid's corners"
    } else {
        for &k in &varied {
            for base in [&lows, &highs] {
                let mut idx = base.clone();
                idx[k] = if base[k] == lows[k] {
                    highs[k]
                } else {
                    lows[k]
                };
                picks.insert(index(&idx));
            }
        }
        picks.insert(index(&lows));
        picks.insert(index(&highs));
        "the grid's lowest and highest corners and the corners next to them"
    };
    let middle: Vec<usize> = ends.iter().map(|e| e.1).collect();
    for &k in &varied {
        for end in [ends[k].0, ends[k].2] {
            let mut idx = middle.clone();
            idx[k] = end;
            picks.insert(index(&idx));
        }
    }
    for j in 0..EVEN_SAMPLE {
        picks.insert(j * n / EVEN_SAMPLE);
    }
    // Into the share.
    let sample: std::collections::BTreeSet<usize> = picks
        .into_iter()
        .filter_map(|i| match shard {
            None => Some(i),
            Some(s) => {
                let r = s.k - 1;
                let at = i % s.n;
                // The share's point at or just below i, and the one just above.
                let below = if at >= r {
                    Some(i - (at - r))
                } else {
                    (i + r).checked_sub(at + s.n)
                };
                let above = below.map_or(r, |b| b + s.n);
                [below, Some(above)]
                    .into_iter()
                    .flatten()
                    .filter(|&j| j < n)
                    .min_by_key(|&j| j.abs_diff(i))
            }
        })
        .collect();
    (
        sample.into_iter().collect(),
        format!(
            "{corners}, both ends of every axis with the others at their middle value, and {EVEN_SAMPLE} evenly spaced points"
        ),
    )
}

/// Estimates the work of the sweep's simulations before its first point, with the estimate of
/// `simulate` ([`crate::simulate::estimate_work`] of the equations a point integrates), at
/// the points of [`estimate_sample`], and refuses the sweep ([`SweepError::Budget`], naming
/// the first such point by its axis values) where a point's run exceeds its budget
/// ([`crate::simulate::check_budget`]: `solver.max_steps` always, the time and memory budgets
/// unless `--allow-long` or the scenario's `[limits]` lift them). A point that is not a valid
/// machine is left out: it fails as a point. A sweep that simulates nothing has nothing to
/// estimate.
pub fn estimate(plan: &Plan, shard: Option<Shard>) -> Result<SweepEstimate, SweepError> {
    estimate_points(plan, shard, &|_| true)
}

/// [`estimate`] of the points that `todo` accepts (those not yet in a resumed sweep's
/// journal): the sample of the sweep or share, less the points done; all of them where the
/// points to compute are at most [`ESTIMATE_ALL_UP_TO`].
fn estimate_points(
    plan: &Plan,
    shard: Option<Shard>,
    todo: &(dyn Fn(usize) -> bool + Sync),
) -> Result<SweepEstimate, SweepError> {
    let in_run = |i: usize| shard.is_none_or(|s| s.contains(i)) && todo(i);
    let points = (0..plan.len()).filter(|&i| in_run(i)).count();
    if !plan.compute.simulation() {
        return Ok(SweepEstimate {
            points,
            estimated: 0,
            sample: "nothing simulated".into(),
            mean_seconds: 0.0,
            seconds: 0.0,
        });
    }
    let (sample, how) = if points <= ESTIMATE_ALL_UP_TO {
        (
            (0..plan.len()).filter(|&i| in_run(i)).collect(),
            "every point".to_string(),
        )
    } else {
        let (s, how) = estimate_sample(plan, shard);
        (s.into_iter().filter(|&i| todo(i)).collect::<Vec<_>>(), how)
    };
    let results: Vec<(usize, Option<Result<f64, String>>)> = sample
        .par_iter()
        .map(|&i| {
            let r = plan.model(&plan.values(i)).ok().map(|model| {
                let dynamics = crate::dynamics::Dynamics::with_energy(&model, false);
                crate::simulate::check_budget(&dynamics)
                    .map(|w| w.seconds)
                    .map_err(|e| e.to_string())
            });
            (i, r)
        })
        .collect();
    let mut seconds = Vec::new();
    for (i, r) in results {
        match r {
            Some(Ok(s)) => seconds.push(s),
            Some(Err(message)) => {
                let values = plan
                    .axes
                    .iter()
                    .zip(plan.values(i))
                    .map(|(a, v)| format!("{} = {}", a.path, crate::units::fmt_num(v)))
                    .collect::<Vec<_>>()
                    .join(", ");
                return Err(SweepError::Budget {
                    index: i,
                    values,
                    message,
                });
            }
            None => {}
        }
    }
    let sum: f64 = seconds.iter().sum();
    let mean_seconds = if seconds.is_empty() {
        0.0
    } else {
        sum / seconds.len() as f64
    };
    let every = sample.len() == points;
    Ok(SweepEstimate {
        points,
        estimated: sample.len(),
        sample: how,
        mean_seconds,
        // Every point estimated: the sum (invalid points cost nothing).
        seconds: if every {
            sum
        } else {
            mean_seconds * points as f64
        },
    })
}

/// The final table: one row per point, sorted by index; columns in first appearance order over
/// the sorted rows, `status` last.
#[derive(Debug, Clone, PartialEq)]
pub struct Table {
    /// Column names.
    pub columns: Vec<String>,
    /// Rows of typed cells ([`Cell::Missing`] where a point has no value).
    pub rows: Vec<Vec<Cell>>,
}

impl Table {
    /// Builds the table from records sorted by index.
    pub fn from_records(records: impl IntoIterator<Item = PointRecord>) -> Table {
        let records: Vec<PointRecord> = records.into_iter().collect();
        let mut columns: Vec<String> = Vec::new();
        for r in &records {
            for (c, _) in &r.cells {
                if c != "status" && !columns.contains(c) {
                    columns.push(c.clone());
                }
            }
        }
        columns.push("status".into());
        let pos: BTreeMap<&str, usize> = columns
            .iter()
            .enumerate()
            .map(|(k, c)| (c.as_str(), k))
            .collect();
        let rows = records
            .iter()
            .map(|r| {
                let mut row = vec![Cell::Missing; columns.len()];
                for (c, v) in &r.cells {
                    if let Some(&k) = pos.get(c.as_str()) {
                        row[k] = v.clone();
                    }
                }
                row
            })
            .collect();
        Table { columns, rows }
    }

    /// The table as CSV (RFC 4180 quoting), every cell in its text form.
    pub fn to_csv(&self) -> String {
        let mut s = String::new();
        let line = |cells: &mut dyn Iterator<Item = String>, s: &mut String| {
            let q: Vec<String> = cells.map(|c| csv_field(&c)).collect();
            s.push_str(&q.join(","));
            s.push('\n');
        };
        line(&mut self.columns.iter().cloned(), &mut s);
        for r in &self.rows {
            line(&mut r.iter().map(Cell::to_string), &mut s);
        }
        s
    }

    /// The cells of a column, `None` if there is no such column.
    pub fn column(&self, name: &str) -> Option<Vec<&Cell>> {
        let k = self.columns.iter().position(|c| c == name)?;
        Some(self.rows.iter().map(|r| &r[k]).collect())
    }

    /// A column in its text form (as in the CSV).
    pub fn texts(&self, name: &str) -> Option<Vec<String>> {
        Some(self.column(name)?.iter().map(|c| c.to_string()).collect())
    }

    /// A column as numbers ([`Cell::as_f64`]: `true`/`false` as 1/0; NaN where missing or
    /// text).
    pub fn numbers(&self, name: &str) -> Option<Vec<f64>> {
        Some(
            self.column(name)?
                .iter()
                .map(|c| c.as_f64().unwrap_or(f64::NAN))
                .collect(),
        )
    }

    /// A column of yes/no results (`None` where missing or not a yes/no).
    pub fn bools(&self, name: &str) -> Option<Vec<Option<bool>>> {
        Some(self.column(name)?.iter().map(|c| c.as_bool()).collect())
    }
}

fn csv_field(c: &str) -> String {
    if c.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", c.replace('"', "\"\""))
    } else {
        c.to_string()
    }
}
