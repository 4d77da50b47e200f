//! `vibrosync sweep`: run a sweep (built-in or TOML file) in parallel with a progress bar, write
//! DIR/points.csv and the maps DIR/*.png + .svg; or one share of it (`--shard K/N`) into its own
//! directory, and `vibrosync sweep merge`, which joins the shares' directories.

use crate::plot::{self, Figure, HeatMap, Panel, Series, Style};
use crate::terminal::say;
use anyhow::{Context, Result};
use indicatif::{ProgressBar, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::time::Instant;
use vibrosync::sweep::{
    self, Cell, Observer, Plan, PointRecord, RunOptions, Shard, SweepEstimate, Table,
};

/// Options of the command.
pub struct SweepArgs<'a> {
    /// Built-in sweep name or TOML path.
    pub sweep: &'a str,
    /// Output directory (default `out/sweep-<name>`, `out/sweep-<name>-share-K-of-N` for a
    /// share).
    pub out: Option<&'a Path>,
    /// `K/N`: compute share K of N only.
    pub shard: Option<&'a str>,
    /// Worker threads, 1 to [`sweep::MAX_THREADS`] (default: one per core).
    pub threads: Option<usize>,
    /// Skip the maps.
    pub no_plots: bool,
}

/// Progress on stderr: points done, rate, time left. Hidden when stderr is not a terminal and
/// with `--quiet`. Also the start line on stdout: the points and the estimated computing time.
struct Progress {
    bar: ProgressBar,
    /// The sweep's name, for the start line.
    name: String,
    /// The estimate of the simulations' work, once made.
    estimate: std::sync::Mutex<Option<SweepEstimate>>,
    /// The simulations' solver in words (none where nothing is integrated).
    solver: Option<String>,
}

/// A computing time in words: seconds, minutes or hours.
fn duration_words(s: f64) -> String {
    if s < 1.0 {
        format!("{s:.2e} s")
    } else if s < 60.0 {
        format!("{s:.1} s")
    } else if s < 3600.0 {
        format!("{:.1} min", s / 60.0)
    } else {
        format!("{:.1} h", s / 3600.0)
    }
}

/// The start line: the points, those already done, and the estimated computing time of those
/// to compute (one thread) with the points it was estimated at.
fn start_line(name: &str, total: usize, done: usize, e: Option<&SweepEstimate>) -> String {
    let todo = total - done;
    let work = match e {
        Some(e) if e.estimated > 0 => format!(
            ", estimated {} of computing on one thread ({})",
            duration_words(e.seconds_for(todo)),
            if e.estimated == e.points {
                "the simulation of every point estimated".to_string()
            } else {
                format!(
                    "mean of {} of its {} points: {}",
                    e.estimated, e.points, e.sample
                )
            }
        ),
        _ => String::new(),
    };
    format!("sweep {name}: {total} points ({done} already done, {todo} to compute){work}")
}

impl Observer for Progress {
    fn estimated(&self, e: &SweepEstimate) {
        *self.estimate.lock().unwrap_or_else(|p| p.into_inner()) = Some(e.clone());
    }
    fn started(&self, total: usize, already_done: usize) {
        let e = self.estimate.lock().unwrap_or_else(|p| p.into_inner());
        let line = start_line(&self.name, total, already_done, e.as_ref());
        self.bar.suspend(|| say!("{line}"));
        if let Some(s) = &self.solver {
            self.bar.suspend(|| say!("simulations: {s}"));
        }
        self.bar.set_length(total as u64);
        self.bar.set_position(already_done as u64);
        self.bar.reset_eta();
    }
    fn point_finished(&self, _record: &PointRecord) {
        self.bar.inc(1);
    }
    fn lock_taken_over(&self, lock: &Path, pid: u32) {
        if crate::terminal::quiet() {
            return;
        }
        self.bar.suspend(|| {
            eprintln!(
                "note: took over {} from pid {pid}, which no longer runs (a sweep that was killed; its finished points are kept)",
                lock.display()
            )
        });
    }
}

fn progress_bar() -> ProgressBar {
    if crate::terminal::quiet() || !std::io::stderr().is_terminal() {
        return ProgressBar::hidden();
    }
    let pb = ProgressBar::new(0);
    if let Ok(style) = ProgressStyle::with_template(
        "{bar:40} {pos}/{len} points  {per_sec}  elapsed {elapsed}  ETA {eta}",
    ) {
        pb.set_style(style);
    }
    pb
}

/// Runs the command.
pub fn run(args: &SweepArgs) -> Result<()> {
    if let Some(n) = args.threads {
        if !(1..=sweep::MAX_THREADS).contains(&n) {
            anyhow::bail!(
                "--threads: must be between 1 and {}, got {n}",
                sweep::MAX_THREADS
            );
        }
    }
    let shard = match args.shard {
        Some(s) => Some(Shard::parse(s).map_err(|e| anyhow::anyhow!("{e}"))?),
        None => None,
    };
    let plan = Plan::load(args.sweep)?;
    let out: PathBuf = match (args.out, shard) {
        (Some(p), _) => p.to_path_buf(),
        // The name comes from inside the sweep file: kept to one plain path component.
        (None, None) => {
            PathBuf::from("out").join(format!("sweep-{}", crate::output::safe_name(&plan.name)))
        }
        (None, Some(s)) => PathBuf::from("out").join(format!(
            "sweep-{}-share-{}-of-{}",
            crate::output::safe_name(&plan.name),
            s.k,
            s.n
        )),
    };
    let progress = Progress {
        bar: progress_bar(),
        name: plan.name.clone(),
        estimate: std::sync::Mutex::new(None),
        solver: sweep::integrates(&plan).then(|| plan.solver.clone()),
    };
    let start = Instant::now();
    let report = sweep::run(
        &plan,
        &RunOptions {
            threads: args.threads,
            dir: Some(&out),
            shard,
        },
        &progress,
    )
    .with_context(|| format!("sweep {}", plan.name))?;
    progress.bar.finish_and_clear();
    let wall = start.elapsed().as_secs_f64();
    let t = &report.table;
    let failed = t.column("status").map_or(0, |s| {
        s.iter().filter(|s| s.as_text() != Some("ok")).count()
    });
    say!(
        "sweep {}{}: {} points ({} computed, {} already done), {} failed, {:.1} s, {:.2} points/s",
        plan.name,
        shard.map_or(String::new(), |s| format!(
            ", share {s} of its {} points",
            plan.len()
        )),
        t.rows.len(),
        report.computed,
        report.skipped,
        failed,
        wall,
        if wall > 0.0 {
            report.computed as f64 / wall
        } else {
            0.0
        }
    );
    print_agreement(&plan, t);
    print_exact_agreement(&plan, t);
    say!("wrote {}", out.join(sweep::TABLE).display());
    if let Some(s) = shard {
        say!(
            "share {s}: join the shares with `vibrosync sweep merge DIR... --out DIR` (maps are drawn for the whole sweep)"
        );
        return Ok(());
    }
    if !args.no_plots {
        let n = maps(&plan, t, &out)?;
        if n > 0 {
            say!("wrote {n} maps (png + svg) in {}", out.display());
        }
    }
    Ok(())
}

/// Options of `vibrosync sweep merge`.
pub struct MergeArgs<'a> {
    /// The directories to join.
    pub dirs: &'a [PathBuf],
    /// Output directory (required).
    pub out: Option<&'a Path>,
    /// Refused: a merge computes nothing.
    pub shard: Option<&'a str>,
    /// Refused: a merge computes nothing.
    pub threads: Option<usize>,
    /// Accepted for symmetry: a merge draws no maps.
    pub no_plots: bool,
}

/// How many missing points a merge lists by name.
const MISSING_LISTED: usize = 20;

/// `vibrosync sweep merge DIR... --out DIR`.
pub fn merge(args: &MergeArgs) -> Result<()> {
    if args.shard.is_some() || args.threads.is_some() {
        anyhow::bail!("sweep merge: --shard and --threads do not apply (a merge computes nothing)");
    }
    let _ = args.no_plots;
    let Some(out) = args.out else {
        anyhow::bail!("sweep merge: --out DIR is required (where the joined sweep is written)");
    };
    if args.dirs.is_empty() {
        anyhow::bail!("sweep merge: name the sweep directories to join: `vibrosync sweep merge DIR... --out DIR`");
    }
    let rep = sweep::merge(args.dirs, out).context("sweep merge")?;
    say!(
        "sweep {}: merged {} directories, {} of {} points",
        rep.header.name,
        args.dirs.len(),
        rep.found,
        rep.header.points
    );
    if rep.missing.is_empty() {
        say!("wrote {}", out.join(sweep::TABLE).display());
        return Ok(());
    }
    for m in rep.missing.iter().take(MISSING_LISTED) {
        say!("  missing {m}");
    }
    if rep.missing.len() > MISSING_LISTED {
        say!("  ... and {} more", rep.missing.len() - MISSING_LISTED);
    }
    let mut shares: Vec<Shard> = rep.missing.iter().filter_map(|m| m.shard).collect();
    shares.sort_by_key(|s| s.k);
    shares.dedup();
    let shares: Vec<String> = shares.iter().map(Shard::to_string).collect();
    anyhow::bail!(
        "sweep merge: {} of {} points missing{}; no {} written. Run the missing shares, or compute exactly the missing points with `vibrosync sweep SWEEP --out {}` (it resumes from the merged journal)",
        rep.missing.len(),
        rep.header.points,
        if shares.is_empty() {
            String::new()
        } else {
            format!(" (shares {})", shares.join(", "))
        },
        sweep::TABLE,
        out.display()
    )
}

fn windows(t: &Table) -> Vec<usize> {
    (1..)
        .take_while(|k| t.column(&format!("w{k}_motors_on")).is_some())
        .collect()
}

fn point_label(plan: &Plan, t: &Table, row: usize) -> String {
    plan.axes
        .iter()
        .map(|a| {
            let v = t.column(&a.path).map_or(String::new(), |c| short(c[row]));
            format!("{} = {v}", a.path)
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// A number with at most four decimals, trailing zeros dropped; other cells as written.
fn short(v: &Cell) -> String {
    match v {
        Cell::Number(x) => format!("{x:.4}"),
        other => other.to_string(),
    }
    .trim_end_matches('0')
    .trim_end_matches('.')
    .to_string()
}

/// Theory versus simulation, per schedule interval: counts and where they disagree.
fn print_agreement(plan: &Plan, t: &Table) {
    for k in windows(t) {
        let Some(agree) = t.bools(&format!("w{k}_agree")) else {
            continue;
        };
        let motors = t
            .column(&format!("w{k}_motors_on"))
            .and_then(|c| c.first().map(|s| s.to_string()))
            .unwrap_or_default();
        let th = t
            .bools(&format!("w{k}_theory_synchronized"))
            .unwrap_or_default();
        let sim = t.bools(&format!("w{k}_synchronized")).unwrap_or_default();
        let err = t
            .numbers(&format!("w{k}_phase_error_deg"))
            .unwrap_or_default();
        let compared = agree.iter().filter(|a| a.is_some()).count();
        let bad: Vec<usize> = (0..agree.len())
            .filter(|&i| agree[i] == Some(false))
            .collect();
        say!(
            "interval {k} ({}): theory and simulation compared at {compared} points, disagree at {} (tolerance {} deg)",
            if motors.is_empty() { "no motor on" } else { &motors },
            bad.len(),
            plan.tolerance_deg
        );
        for &i in bad.iter().take(40) {
            let why = match (th.get(i).copied().flatten(), sim.get(i).copied().flatten()) {
                (Some(true), Some(false)) => "theory synchronized, simulation not".to_string(),
                (Some(false), Some(true)) => "simulation synchronized, theory not".to_string(),
                _ => format!(
                    "2alpha differs by {:.1} deg",
                    err.get(i).copied().unwrap_or(f64::NAN)
                ),
            };
            say!("  {}: {why}", point_label(plan, t, i));
        }
        if bad.len() > 40 {
            say!("  ... and {} more (column w{k}_agree)", bad.len() - 40);
        }
    }
}

/// The averaged theory versus the full model's exact stability (`exact = true`), per schedule
/// interval: counts of each category and the points where they disagree.
fn print_exact_agreement(plan: &Plan, t: &Table) {
    for k in windows(t) {
        let Some(cat) = t.column(&format!("w{k}_exact_agreement")) else {
            continue;
        };
        let motors = t
            .column(&format!("w{k}_motors_on"))
            .and_then(|c| c.first().map(|s| s.to_string()))
            .unwrap_or_default();
        let text = |col: &str, i: usize| {
            t.column(&format!("w{k}_{col}"))
                .and_then(|c| c.get(i).map(|v| v.to_string()))
                .unwrap_or_default()
        };
        let count = |label: &str| cat.iter().filter(|c| c.as_text() == Some(label)).count();
        let bad: Vec<usize> = (0..cat.len())
            .filter(|&i| matches!(cat[i].as_text(), Some("averaged_only" | "exact_only")))
            .collect();
        say!(
            "interval {k} ({}): averaged theory and full model (Floquet) compared at {} points: both stable {}, neither stable {}, marginal {}; disagree at {}",
            if motors.is_empty() { "no motor on" } else { &motors },
            cat.iter().filter(|c| !c.is_missing()).count(),
            count("both_stable"),
            count("neither_stable"),
            count("marginal"),
            bad.len()
        );
        for &i in bad.iter().take(40) {
            let why = if cat[i].as_text() == Some("averaged_only") {
                let v = text("exact_verdict", i);
                let mode = text("exact_mode", i);
                if mode.is_empty() {
                    format!(
                        "averaged theory stable, full model: {}",
                        v.replace('_', " ")
                    )
                } else {
                    format!("averaged theory stable, full model {v} ({mode})")
                }
            } else {
                format!(
                    "full model stable, averaged theory: {}",
                    text("averaged_class", i).replace('_', " ")
                )
            };
            say!("  {}: {why}", point_label(plan, t, i));
        }
        if bad.len() > 40 {
            say!(
                "  ... and {} more (column w{k}_exact_agreement)",
                bad.len() - 40
            );
        }
    }
}

/// Sorted order of an axis and the sorted values (the maps need increasing cell centres).
fn sorted_axis(values: &[f64], log: bool) -> (Vec<usize>, Vec<f64>) {
    let mut order: Vec<usize> = (0..values.len()).collect();
    order.sort_by(|&a, &b| values[a].total_cmp(&values[b]));
    let v = order
        .iter()
        .map(|&k| if log { values[k].log10() } else { values[k] })
        .collect();
    (order, v)
}

fn axis_label(a: &vibrosync::sweep::Axis) -> String {
    if a.log {
        format!("log10({})", a.path)
    } else {
        a.path.clone()
    }
}

/// A grid of a column over two axes, as the heat map wants it.
struct Grid {
    x: Vec<f64>,
    y: Vec<f64>,
    xo: Vec<usize>,
    yo: Vec<usize>,
    ny_plan: usize,
}

impl Grid {
    fn new(plan: &Plan) -> Grid {
        let (xo, x) = sorted_axis(&plan.axes[0].values, plan.axes[0].log);
        let (yo, y) = sorted_axis(&plan.axes[1].values, plan.axes[1].log);
        Grid {
            ny_plan: plan.axes[1].values.len(),
            x,
            y,
            xo,
            yo,
        }
    }
    /// Values of a per-point vector laid out as `values[iy * nx + ix]`.
    fn layout(&self, v: &[f64]) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.x.len() * self.y.len());
        for &jy in &self.yo {
            for &jx in &self.xo {
                out.push(v.get(jx * self.ny_plan + jy).copied().unwrap_or(f64::NAN));
            }
        }
        out
    }
    fn edges(c: &[f64]) -> Vec<f64> {
        let n = c.len();
        if n == 1 {
            let h = if c[0] == 0.0 { 0.5 } else { 0.05 * c[0].abs() };
            return vec![c[0] - h, c[0] + h];
        }
        let mut e = vec![c[0] - 0.5 * (c[1] - c[0])];
        e.extend(c.windows(2).map(|w| 0.5 * (w[0] + w[1])));
        e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
        e
    }
    /// Cell edges between cells of different (finite) codes, as one polyline with NaN breaks.
    fn boundaries(&self, codes: &[f64], label: &str) -> Option<Series> {
        let (nx, ny) = (self.x.len(), self.y.len());
        let (ex, ey) = (Self::edges(&self.x), Self::edges(&self.y));
        let (mut xs, mut ys) = (Vec::new(), Vec::new());
        let c = |ix: usize, iy: usize| codes[iy * nx + ix];
        let differ = |a: f64, b: f64| a.is_finite() && b.is_finite() && a != b;
        for iy in 0..ny {
            for ix in 0..nx {
                if ix + 1 < nx && differ(c(ix, iy), c(ix + 1, iy)) {
                    xs.extend([ex[ix + 1], ex[ix + 1], f64::NAN]);
                    ys.extend([ey[iy], ey[iy + 1], f64::NAN]);
                }
                if iy + 1 < ny && differ(c(ix, iy), c(ix, iy + 1)) {
                    xs.extend([ex[ix], ex[ix + 1], f64::NAN]);
                    ys.extend([ey[iy + 1], ey[iy + 1], f64::NAN]);
                }
            }
        }
        (!xs.is_empty()).then(|| Series {
            label: label.to_string(),
            x: xs,
            y: ys,
            style: Style::Line,
        })
    }
}

/// 2alpha shown in [-90, 270) deg: Region I's states (-90, 90) and Region II's (90, 270) each
/// stay in one piece of the colour scale.
fn fold(a: f64) -> f64 {
    (a + 90.0).rem_euclid(360.0) - 90.0
}

const REGIONS: [(&str, f64); 4] = [("I", 1.0), ("II", 2.0), ("III", 3.0), ("unstable", 4.0)];

fn region_codes(t: &Table, k: usize) -> Option<Vec<f64>> {
    let c = t.column(&format!("w{k}_theory_region"))?;
    Some(
        c.iter()
            .map(|r| {
                REGIONS
                    .iter()
                    .find(|(n, _)| r.as_text() == Some(*n))
                    .map_or(f64::NAN, |(_, v)| *v)
            })
            .collect(),
    )
}

/// Agreement categories per point.
fn agreement_codes(t: &Table, k: usize) -> Option<Vec<f64>> {
    let agree = t.bools(&format!("w{k}_agree"))?;
    let th = t.bools(&format!("w{k}_theory_synchronized"))?;
    let sim = t.bools(&format!("w{k}_synchronized"))?;
    Some(
        (0..agree.len())
            .map(|i| match (agree[i], th[i], sim[i]) {
                (Some(true), Some(true), _) => 1.0,
                (Some(true), _, _) => 2.0,
                (Some(false), Some(true), Some(false)) => 3.0,
                (Some(false), Some(false), Some(true)) => 4.0,
                (Some(false), _, _) => 5.0,
                _ => f64::NAN,
            })
            .collect(),
    )
}

/// The categories of `w<k>_exact_agreement` and their codes on the maps.
const EXACT_AGREEMENT: [(&str, f64, &str); 5] = [
    ("both_stable", 1.0, "both stable"),
    ("neither_stable", 2.0, "neither stable"),
    ("averaged_only", 3.0, "averaged theory stable only"),
    ("exact_only", 4.0, "full model (Floquet) stable only"),
    ("marginal", 5.0, "full model marginal"),
];

fn exact_agreement_codes(t: &Table, k: usize) -> Option<Vec<f64>> {
    let c = t.column(&format!("w{k}_exact_agreement"))?;
    Some(
        c.iter()
            .map(|r| {
                EXACT_AGREEMENT
                    .iter()
                    .find(|(n, _, _)| r.as_text() == Some(*n))
                    .map_or(f64::NAN, |(_, v, _)| *v)
            })
            .collect(),
    )
}

/// Draws the maps; returns how many.
fn maps(plan: &Plan, t: &Table, out: &Path) -> Result<usize> {
    match plan.axes.len() {
        1 => line_plots(plan, t, out),
        2 => heat_maps(plan, t, out),
        _ => Ok(0),
    }
}

fn heat_maps(plan: &Plan, t: &Table, out: &Path) -> Result<usize> {
    let g = Grid::new(plan);
    let mut n = 0;
    let base = HeatMap {
        x_label: axis_label(&plan.axes[0]),
        y_label: axis_label(&plan.axes[1]),
        x: g.x.clone(),
        y: g.y.clone(),
        ..Default::default()
    };
    let ws = windows(t);
    for &k in &ws {
        let motors = t
            .column(&format!("w{k}_motors_on"))
            .and_then(|c| c.first().map(|s| s.to_string()))
            .unwrap_or_default();
        let when = format!("{} - interval {k} ({motors} on)", plan.name);
        let regions = region_codes(t, k).map(|c| g.layout(&c));
        let overlay: Vec<Series> = regions
            .as_ref()
            .and_then(|r| g.boundaries(r, "region boundary (theory)"))
            .into_iter()
            .collect();
        let mut draw = |stem: String, map: HeatMap| -> Result<()> {
            plot::draw_heatmap(&map, &out.join(stem))?;
            n += 1;
            Ok(())
        };
        if let Some(r) = &regions {
            draw(
                format!("w{k}_theory_region"),
                HeatMap {
                    title: format!("Regions of synchronized motion, theory (Fig. 3) - {when}"),
                    values: r.clone(),
                    color_label: "region".into(),
                    categories: Some(vec![
                        (1.0, "I: 2alpha in (-90, 90) deg".into()),
                        (2.0, "II: 2alpha in (90, 270) deg".into()),
                        (3.0, "III: no synchronized motion".into()),
                        (4.0, "no stable state".into()),
                    ]),
                    overlay: overlay.clone(),
                    ..base.clone()
                },
            )?;
        }
        let cont = |col: &str| t.numbers(&format!("w{k}_{col}")).map(|v| g.layout(&v));
        if let Some(v) = cont("theory_2alpha_deg") {
            draw(
                format!("w{k}_theory_2alpha"),
                HeatMap {
                    title: format!("Stable phase difference 2alpha, theory (eq. 21) - {when}"),
                    values: v.iter().map(|a| fold(*a)).collect(),
                    color_label: "2alpha (deg, in [-90, 270))".into(),
                    overlay: overlay.clone(),
                    ..base.clone()
                },
            )?;
        }
        if let Some(v) = cont("theory_margin") {
            draw(
                format!("w{k}_theory_margin"),
                HeatMap {
                    title: format!("Margin log10(|T_C| / |T_D|), theory (eq. 22) - {when}"),
                    values: v.iter().map(|m| m.log10().clamp(-3.0, 3.0)).collect(),
                    color_label: "log10 |T_C|/|T_D|".into(),
                    overlay: overlay.clone(),
                    ..base.clone()
                },
            )?;
        }
        if let (Some(s), Some(a)) = (cont("synchronized"), cont("2alpha_deg")) {
            draw(
                format!("w{k}_sim_synchronized"),
                HeatMap {
                    title: format!("Synchronized in the simulation - {when}"),
                    values: s.clone(),
                    color_label: "synchronized".into(),
                    categories: Some(vec![(0.0, "no".into()), (1.0, "yes".into())]),
                    overlay: overlay.clone(),
                    ..base.clone()
                },
            )?;
            draw(
                format!("w{k}_sim_2alpha"),
                HeatMap {
                    title: format!("Phase difference 2alpha, simulation (locked points) - {when}"),
                    values: a
                        .iter()
                        .zip(&s)
                        .map(|(a, s)| if *s == 1.0 { fold(*a) } else { f64::NAN })
                        .collect(),
                    color_label: "2alpha (deg, in [-90, 270))".into(),
                    overlay: overlay.clone(),
                    ..base.clone()
                },
            )?;
        }
        if let Some(v) = cont("phase_error_deg") {
            if v.iter().any(|x| x.is_finite()) {
                draw(
                    format!("w{k}_phase_error"),
                    HeatMap {
                        title: format!("2alpha theory minus simulation - {when}"),
                        values: v,
                        color_label: "error (deg)".into(),
                        overlay: overlay.clone(),
                        ..base.clone()
                    },
                )?;
            }
        }
        if let Some(v) = exact_agreement_codes(t, k) {
            draw(
                format!("w{k}_exact_agreement"),
                HeatMap {
                    title: format!("Averaged theory versus full model (Floquet) - {when}"),
                    values: g.layout(&v),
                    color_label: "stability".into(),
                    categories: Some(
                        EXACT_AGREEMENT
                            .iter()
                            .map(|(_, c, l)| (*c, l.to_string()))
                            .collect(),
                    ),
                    overlay: overlay.clone(),
                    ..base.clone()
                },
            )?;
        }
        if let Some(v) = cont("exact_rate_per_s") {
            if v.iter().any(|x| x.is_finite()) {
                draw(
                    format!("w{k}_exact_rate"),
                    HeatMap {
                        title: format!("Dominant Floquet exponent (> 0: unstable) - {when}"),
                        values: v,
                        color_label: "rate (1/s)".into(),
                        overlay: overlay.clone(),
                        ..base.clone()
                    },
                )?;
            }
        }
        if let Some(v) = agreement_codes(t, k) {
            draw(
                format!("w{k}_agreement"),
                HeatMap {
                    title: format!("Theory versus simulation - {when}"),
                    values: g.layout(&v),
                    color_label: "agreement".into(),
                    categories: Some(vec![
                        (1.0, "both synchronized, same 2alpha".into()),
                        (2.0, "both not synchronized".into()),
                        (3.0, "theory only".into()),
                        (4.0, "simulation only".into()),
                        (5.0, "2alpha differs".into()),
                    ]),
                    overlay: overlay.clone(),
                    ..base.clone()
                },
            )?;
        }
    }
    Ok(n)
}

fn line_plots(plan: &Plan, t: &Table, out: &Path) -> Result<usize> {
    let a = &plan.axes[0];
    let (order, x) = sorted_axis(&a.values, a.log);
    let col = |name: &str| {
        t.numbers(name)
            .map(|v| order.iter().map(|&i| v[i]).collect::<Vec<f64>>())
    };
    let mut n = 0;
    for k in windows(t) {
        let mut panels = Vec::new();
        let series = |label: &str, col_name: &str, style: Style| {
            col(&format!("w{k}_{col_name}")).map(|y| Series {
                label: label.into(),
                x: x.clone(),
                y,
                style,
            })
        };
        let mut phase = Panel {
            title: "Phase difference 2alpha".into(),
            x_label: axis_label(a),
            y_label: "2alpha (deg, in [-90, 270))".into(),
            y_range: Some((-90.0, 270.0)),
            ..Default::default()
        };
        phase.series.extend(
            series("theory (stable)", "theory_2alpha_deg", Style::Line).map(|mut s| {
                s.y = s.y.iter().map(|a| fold(*a)).collect();
                s
            }),
        );
        if let (Some(mut s), Some(sync)) = (
            series("simulation", "2alpha_deg", Style::Points),
            col(&format!("w{k}_synchronized")),
        ) {
            for (y, s) in s.y.iter_mut().zip(&sync) {
                *y = if *s == 1.0 { fold(*y) } else { f64::NAN };
            }
            phase.series.push(s);
        }
        if !phase.series.is_empty() {
            panels.push(phase);
        }
        let mut sync = Panel {
            title: "Synchronized (1) or not (0)".into(),
            x_label: axis_label(a),
            y_label: "synchronized".into(),
            y_range: Some((-0.1, 1.1)),
            ..Default::default()
        };
        sync.series
            .extend(series("theory", "theory_synchronized", Style::Line));
        sync.series
            .extend(series("simulation", "synchronized", Style::Points));
        if !sync.series.is_empty() {
            panels.push(sync);
        }
        if let Some(mut s) = series("|T_C| / |T_D|", "theory_margin", Style::Line) {
            s.y = s.y.iter().map(|m| m.log10().clamp(-3.0, 3.0)).collect();
            panels.push(Panel {
                title: "Margin log10(|T_C| / |T_D|) (eq. 22)".into(),
                x_label: axis_label(a),
                y_label: "log10 margin".into(),
                series: vec![s],
                ..Default::default()
            });
        }
        let mut exact = Panel {
            title: "Stability: growth rates (> 0: unstable)".into(),
            x_label: axis_label(a),
            y_label: "rate (1/s)".into(),
            ..Default::default()
        };
        exact.series.extend(series(
            "full model, dominant",
            "exact_rate_per_s",
            Style::Points,
        ));
        exact.series.extend(series(
            "full model, slowest rotor mode",
            "exact_rotor_rate_per_s",
            Style::Line,
        ));
        exact.series.extend(series(
            "averaged theory, slowest",
            "averaged_rate_per_s",
            Style::Line,
        ));
        if exact
            .series
            .iter()
            .any(|s| s.y.iter().any(|v| v.is_finite()))
        {
            panels.push(exact);
        }
        // Stable or not by each verdict, from the label columns.
        let is_stable = |col: &str| {
            t.column(&format!("w{k}_{col}")).map(|c| {
                order
                    .iter()
                    .map(|&i| match c[i].as_text() {
                        Some("stable") => 1.0,
                        Some(_) => 0.0,
                        None => f64::NAN,
                    })
                    .collect::<Vec<f64>>()
            })
        };
        if let (Some(e), Some(av)) = (is_stable("exact_verdict"), is_stable("averaged_class")) {
            panels.push(Panel {
                title: "Stable (1) or not (0): averaged theory and full model".into(),
                x_label: axis_label(a),
                y_label: "stable".into(),
                y_range: Some((-0.1, 1.1)),
                series: vec![
                    Series {
                        label: "averaged theory".into(),
                        x: x.clone(),
                        y: av,
                        style: Style::Line,
                    },
                    Series {
                        label: "full model (Floquet)".into(),
                        x: x.clone(),
                        y: e,
                        style: Style::Points,
                    },
                ],
                ..Default::default()
            });
        }
        if panels.is_empty() {
            continue;
        }
        let motors = t
            .column(&format!("w{k}_motors_on"))
            .and_then(|c| c.first().map(|s| s.to_string()))
            .unwrap_or_default();
        let cols = panels.len().min(3);
        plot::draw_figure(
            &Figure {
                title: format!("{} - interval {k} ({motors} on)", plan.name),
                panels,
                columns: cols,
                panel_size: (520, 380),
            },
            &out.join(format!("w{k}_lines")),
        )?;
        n += 1;
    }
    Ok(n)
}
