//! Runs streamed to disk as they go: the samples of [`simulate_streamed`] go to a table sink
//! (CSV here, any [`TableSink`] of a front end) in chunks of rows, and the summary is built on
//! the fly ([`SummaryStream`]), so that the memory of a run does not grow with its length
//! (docs/outputs.md, "Streamed runs").
//!
//! What the summary keeps: the samples of the steady windows (by default 4 s per schedule
//! interval; the windows' analysis is [`crate::analysis::analyze_windows`] on them), the largest
//! phase deviation of each rotor pair over the run (the invariant-manifold remark) and one
//! [`crate::resonance::PassageBuilder`] per start-up or run-down being passed. The summary is
//! the one [`crate::analysis::analyze_run`] computes from the whole trajectory, bit for bit
//! (tests/streaming.rs), but for the wall time.

use crate::analysis::{
    analyze_windows, growth_remarks, steady_windows, summary_of, PhaseManifold, RunFacts, Summary,
};
use crate::model::Model;
use crate::resonance::PassagesBuilder;
use crate::simulate::{simulate_streamed, Sample, StreamedRun, Trajectory};
use crate::trajectory_table::{ExtraColumns, TrajectoryTable};
use std::io::{self, Write};

/// Rows per chunk of a streamed table: 4096 samples of the default table of two rotors are
/// about 0.7 MB in memory.
pub const CHUNK_ROWS: usize = 4096;

/// The summary of a run built sample by sample ([`Self::push`], in time order, every sample of
/// the run).
#[derive(Debug, Clone)]
pub struct SummaryStream<'m> {
    model: &'m Model,
    /// The steady window of every schedule interval, in time order.
    windows: Vec<[f64; 2]>,
    next_window: usize,
    /// The samples inside a steady window.
    kept: Trajectory,
    manifold: PhaseManifold,
    passages: PassagesBuilder,
}

/// Slack of the windows' ends, s (as [`crate::analysis::analyze_window`]).
const EPS: f64 = 1e-9;

impl<'m> SummaryStream<'m> {
    /// The summary of a run of `model`.
    pub fn new(model: &'m Model) -> SummaryStream<'m> {
        let nr = model.machine().rotors().len();
        let nm = model.machine().motors().len();
        SummaryStream {
            model,
            windows: steady_windows(model),
            next_window: 0,
            kept: Trajectory::empty(nr, nm),
            manifold: PhaseManifold::new(nr),
            passages: PassagesBuilder::new(model, model.run().n_samples(), false),
        }
    }

    /// The number of samples the summary of a run of `model` keeps: those of its steady
    /// windows (an upper bound).
    pub fn held_samples(model: &Model) -> usize {
        let dt = model.run().sample_interval();
        steady_windows(model)
            .iter()
            .map(|w| ((w[1] - w[0]) / dt).ceil() as usize + 2)
            .sum()
    }

    /// Feeds the next sample of the run.
    pub fn push(&mut self, s: &Sample<'_>) {
        self.manifold.push(s.phi);
        self.passages.push(self.model, s.t, s.omega, &s.q);
        while self
            .windows
            .get(self.next_window)
            .is_some_and(|w| s.t > w[1] + EPS)
        {
            self.next_window += 1;
        }
        if self
            .windows
            .get(self.next_window)
            .is_some_and(|w| s.t >= w[0] - EPS)
        {
            self.kept.push(s);
        }
    }

    /// The summary, with the run's energy, counters and wall time.
    pub fn finish(self, run: RunFacts) -> Summary {
        let windows = analyze_windows(self.model, &self.kept);
        let mut remarks = self.manifold.remarks(&windows);
        remarks.extend(growth_remarks(self.model, &self.kept, &windows));
        let passages = self.passages.finish().into_iter().map(|(p, _)| p).collect();
        let mut s = summary_of(self.model, run, windows, passages);
        s.remarks = remarks;
        s
    }
}

/// The trajectory table of a run cut into chunks of rows as the samples come: each chunk is the
/// [`TrajectoryTable::with_extra`] of its samples, so that the chunks one after the other are
/// the table of the whole run, row for row.
#[derive(Debug, Clone)]
pub struct TableStream<'m> {
    model: &'m Model,
    extra: Vec<ExtraColumns>,
    every: usize,
    rows: usize,
    index: usize,
    chunks: usize,
    chunk: Trajectory,
}

impl<'m> TableStream<'m> {
    /// The table of a run of `model` with the extra columns `extra`, every `every`-th sample
    /// (1: all; the first always), in chunks of `rows` rows.
    pub fn new(
        model: &'m Model,
        extra: &[ExtraColumns],
        every: usize,
        rows: usize,
    ) -> TableStream<'m> {
        let nr = model.machine().rotors().len();
        let nm = model.machine().motors().len();
        TableStream {
            model,
            extra: extra.to_vec(),
            every: every.max(1),
            rows: rows.max(1),
            index: 0,
            chunks: 0,
            chunk: Trajectory::empty(nr, nm),
        }
    }

    /// Feeds the next sample; returns a chunk when one is full.
    pub fn push(&mut self, s: &Sample<'_>) -> Option<TrajectoryTable> {
        let keep = self.index.is_multiple_of(self.every);
        self.index += 1;
        if !keep {
            return None;
        }
        self.chunk.push(s);
        (self.chunk.len() >= self.rows).then(|| self.take())
    }

    /// The last chunk: the rows not yet returned, or the table without rows when no chunk was
    /// returned at all (so that a sink always sees the columns); `None` otherwise.
    pub fn finish(&mut self) -> Option<TrajectoryTable> {
        (!self.chunk.is_empty() || self.chunks == 0).then(|| self.take())
    }

    fn take(&mut self) -> TrajectoryTable {
        let t = TrajectoryTable::with_extra(self.model, &self.chunk, &self.extra, 1);
        self.chunk.clear();
        self.chunks += 1;
        t
    }
}

/// Where the chunks of a streamed table go.
pub trait TableSink {
    /// Writes the rows of the next chunk (every chunk has the same columns).
    fn write(&mut self, chunk: &TrajectoryTable) -> io::Result<()>;
    /// Completes the file (footers, flush) after the last chunk.
    fn finish(&mut self) -> io::Result<()>;
}

/// A streamed table as CSV, byte for byte [`TrajectoryTable::write_csv`] of the whole table.
#[derive(Debug)]
pub struct CsvSink<W: Write> {
    w: W,
    header: bool,
}

impl<W: Write> CsvSink<W> {
    /// The CSV into `w` (buffer it).
    pub fn new(w: W) -> CsvSink<W> {
        CsvSink { w, header: false }
    }
    /// The writer back.
    pub fn into_inner(self) -> W {
        self.w
    }
}

impl<W: Write> TableSink for CsvSink<W> {
    fn write(&mut self, chunk: &TrajectoryTable) -> io::Result<()> {
        if !self.header {
            chunk.write_csv_header(&mut self.w)?;
            self.header = true;
        }
        chunk.write_csv_rows(&mut self.w)
    }
    fn finish(&mut self) -> io::Result<()> {
        self.w.flush()
    }
}

/// The failure of a streamed run: the run itself, or writing its table.
#[derive(Debug)]
pub enum StreamError {
    /// The run failed or was refused.
    Run(crate::Error),
    /// A sink failed; the run stopped writing at its first error.
    Write(io::Error),
}

impl std::fmt::Display for StreamError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            StreamError::Run(e) => write!(f, "{e}"),
            StreamError::Write(e) => write!(f, "cannot write the trajectory: {e}"),
        }
    }
}

impl std::error::Error for StreamError {}

/// The table options of [`run_streamed`].
#[derive(Debug, Clone, Copy)]
pub struct TableOptions<'a> {
    /// Extra column groups ([`TrajectoryTable::with_extra`]).
    pub extra: &'a [ExtraColumns],
    /// Every `every`-th sample (1: all).
    pub every: usize,
}

/// Runs `model` streamed: every sample to `observe`, the table in chunks of [`CHUNK_ROWS`] to
/// every sink of `sinks` (none: no table), the summary on the fly; the summary's wall time is
/// the run's without the writing of the table. Memory: the steady windows' samples and one chunk.
/// Returns the summary and the run's totals. A failing sink stops the writing (not the run) and
/// its error is returned after the run.
pub fn run_streamed(
    model: &Model,
    table: TableOptions<'_>,
    sinks: &mut [&mut dyn TableSink],
    observe: &mut dyn FnMut(&Sample<'_>),
) -> Result<(Summary, StreamedRun), StreamError> {
    let mut summary = SummaryStream::new(model);
    let mut chunks = TableStream::new(model, table.extra, table.every, CHUNK_ROWS);
    let mut failed: Option<io::Error> = None;
    let has_sinks = !sinks.is_empty();
    let mut write = |chunk: &TrajectoryTable, failed: &mut Option<io::Error>| {
        if failed.is_some() {
            return;
        }
        for s in sinks.iter_mut() {
            if let Err(e) = s.write(chunk) {
                *failed = Some(e);
                return;
            }
        }
    };
    let held = SummaryStream::held_samples(model) + CHUNK_ROWS;
    // The wall time of the run without the table's writing (the integration's, as in an
    // in-memory run; the summary's bookkeeping per sample is in it).
    let mut writing = std::time::Duration::ZERO;
    let start = std::time::Instant::now();
    let run = simulate_streamed(model, held, &mut |s| {
        summary.push(s);
        if has_sinks {
            let w0 = std::time::Instant::now();
            if let Some(chunk) = chunks.push(s) {
                write(&chunk, &mut failed);
                writing += w0.elapsed();
            }
        }
        observe(s);
    })
    .map_err(StreamError::Run)?;
    let wall = start.elapsed().saturating_sub(writing).as_secs_f64();
    if let Some(chunk) = chunks.finish() {
        write(&chunk, &mut failed);
    }
    if let Some(e) = failed {
        return Err(StreamError::Write(e));
    }
    for s in sinks.iter_mut() {
        s.finish().map_err(StreamError::Write)?;
    }
    let summary = summary.finish(RunFacts {
        energy: run.energy,
        steps: run.stats.steps,
        rejected_steps: run.stats.rejected_steps,
        rhs_evaluations: run.stats.rhs_evaluations,
        method: run.method,
        wall_seconds: wall,
    });
    Ok((summary, run))
}
