//! Plotting helpers shared by all commands: line-chart figures and heat maps, written as PNG
//! and SVG with an embedded font (no system fonts needed).
//!
//! Every picture is written twice, as `<stem>.png` and `<stem>.svg`, each through a temporary
//! file and a rename, so a reader never sees a half-written file. Odd data never panics:
//! non-finite values break lines, empty or constant data get a sensible range, and data outside
//! a fixed range is clipped.

#![allow(dead_code)]

use crate::output::with_temp_file;
use anyhow::{anyhow, bail, Result};
use plotters::chart::SeriesAnno;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::element::{Circle, EmptyElement, PathElement, Rectangle, Text};
use plotters::prelude::{
    ChartBuilder, Color, DashedLineSeries, DrawingArea, DrawingBackend, IntoDrawingArea,
    LineSeries, RGBColor, SVGBackend, SeriesLabelPosition, ShapeStyle, TextStyle, BLACK, WHITE,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle, IntoFont};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The embedded font (DejaVu Sans, see `assets/LICENSE-DejaVu.txt`).
const FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The family name under which the embedded font is registered (and which the SVG files name).
pub const FONT_FAMILY: &str = "sans-serif";

const FIGURE_TITLE_SIZE: f64 = 22.0;
const PANEL_TITLE_SIZE: f64 = 17.0;
const DESC_SIZE: f64 = 15.0;
const TICK_SIZE: f64 = 13.0;
const LEGEND_SIZE: f64 = 13.0;
const NOTE_SIZE: f64 = 12.0;

/// Margins around each panel's chart, in pixels.
const MARGIN_TOP: u32 = 6;
const MARGIN_BOTTOM: u32 = 6;
const MARGIN_LEFT: u32 = 8;
const MARGIN_RIGHT: u32 = 18;

/// Largest picture accepted, in pixels (width times height).
const MAX_PIXELS: u64 = 60_000_000;

/// Default size of a heat map picture in pixels.
pub const HEATMAP_SIZE: (u32, u32) = (900, 640);

/// Line colours, one per series of a panel (cycled).
pub const PALETTE: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
    RGBColor(188, 189, 34),
    RGBColor(23, 190, 207),
];

/// Fill colours of the shaded x spans (cycled).
const SHADES: [RGBColor; 3] = [
    RGBColor(150, 150, 150),
    RGBColor(255, 170, 90),
    RGBColor(120, 170, 230),
];

/// Colours of the lines drawn over a heat map (cycled).
const OVERLAY_COLORS: [RGBColor; 4] = [BLACK, WHITE, RGBColor(214, 39, 40), RGBColor(255, 127, 14)];

/// Colour of heat-map cells without a value.
const NO_VALUE: RGBColor = RGBColor(205, 205, 205);

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// Solid line.
    Line,
    /// Dashed line.
    Dashed,
    /// Markers only.
    Points,
}

/// One data series of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend label (empty: no legend entry).
    pub label: String,
    /// x values.
    pub x: Vec<f64>,
    /// y values (NaN breaks the line).
    pub y: Vec<f64>,
    /// Drawing style.
    pub style: Style,
}

/// One chart of a figure.
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Title above the chart.
    pub title: String,
    /// x axis label with unit.
    pub x_label: String,
    /// y axis label with unit.
    pub y_label: String,
    /// The series.
    pub series: Vec<Series>,
    /// Fixed x range (default: data range).
    pub x_range: Option<(f64, f64)>,
    /// Fixed y range (default: data range with a margin).
    pub y_range: Option<(f64, f64)>,
    /// Shaded x spans with a label, e.g. `(4.1, 7.0, "not buildable")`. A span with equal ends
    /// is drawn as a dashed vertical marker line (e.g. a switching time) with its label.
    pub shade_x: Vec<(f64, f64, String)>,
}

/// A figure: panels on a grid.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Title of the whole figure.
    pub title: String,
    /// The panels, row by row.
    pub panels: Vec<Panel>,
    /// Panels per row.
    pub columns: usize,
    /// Size of one panel in pixels.
    pub panel_size: (u32, u32),
}

/// A heat map over a regular grid, optionally categorical, with overlaid lines.
#[derive(Debug, Clone, Default)]
pub struct HeatMap {
    /// Title.
    pub title: String,
    /// x axis label.
    pub x_label: String,
    /// y axis label.
    pub y_label: String,
    /// Grid x values (cell centres, increasing).
    pub x: Vec<f64>,
    /// Grid y values (cell centres, increasing).
    pub y: Vec<f64>,
    /// Values, row-major with y as the row: `values[iy * x.len() + ix]`; NaN = no value (grey).
    pub values: Vec<f64>,
    /// Label of the colour scale.
    pub color_label: String,
    /// Categorical legend: values are category codes, each with a label.
    pub categories: Option<Vec<(f64, String)>>,
    /// Lines drawn on top (e.g. region boundaries).
    pub overlay: Vec<Series>,
}

/// Registers the embedded font with the text renderer (once per process).
pub fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        bail!("the embedded font could not be loaded")
    }
}

/// Options of [`draw_figure_with`]; the default is what [`draw_figure`] does.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FigureOptions {
    /// Equal scales on both axes of every panel (one unit is as long in x as in y): the ranges
    /// are widened around their centres as needed, e.g. for orbits.
    pub equal_aspect: bool,
}

/// Draws a figure into `<stem>.png` and `<stem>.svg` (atomic writes).
pub fn draw_figure(fig: &Figure, stem: &Path) -> Result<()> {
    draw_figure_with(fig, &FigureOptions::default(), stem)
}

/// Draws a figure with options into `<stem>.png` and `<stem>.svg` (atomic writes).
pub fn draw_figure_with(fig: &Figure, options: &FigureOptions, stem: &Path) -> Result<()> {
    ensure_font()?;
    let cols = fig.columns.max(1);
    let rows = fig.panels.len().max(1).div_ceil(cols);
    let pw = fig.panel_size.0.clamp(160, 4000);
    let ph = fig.panel_size.1.clamp(120, 4000);
    let w = pw.saturating_mul(cols as u32);
    let title_lines = wrap_text(
        &fig.title,
        FIGURE_TITLE_SIZE,
        w.saturating_sub(40) as f64,
        3,
    );
    let title_h = if title_lines.is_empty() {
        0
    } else {
        16 + 28 * title_lines.len() as u32
    };
    let h = ph.saturating_mul(rows as u32).saturating_add(title_h);
    check_size(w, h)?;
    let layout = FigureLayout {
        cols,
        rows,
        title_h,
        title_lines,
        options: *options,
    };
    with_temp_file(&with_extension(stem, "png"), |tmp| {
        let root = Raster::new(tmp, (w, h))?.into_drawing_area();
        render_figure(&root, fig, &layout)?;
        root.present().map_err(draw_error)
    })?;
    with_temp_file(&with_extension(stem, "svg"), |tmp| {
        let root = SVGBackend::new(tmp, (w, h)).into_drawing_area();
        render_figure(&root, fig, &layout)?;
        root.present().map_err(draw_error)
    })
}

/// Draws a heat map into `<stem>.png` and `<stem>.svg` (atomic writes).
pub fn draw_heatmap(map: &HeatMap, stem: &Path) -> Result<()> {
    draw_heatmap_sized(map, HEATMAP_SIZE, stem)
}

/// Draws a heat map of the given picture size in pixels into `<stem>.png` and `<stem>.svg`.
pub fn draw_heatmap_sized(map: &HeatMap, size: (u32, u32), stem: &Path) -> Result<()> {
    ensure_font()?;
    let (w, h) = (size.0.clamp(300, 8000), size.1.clamp(240, 8000));
    check_size(w, h)?;
    let grid = HeatGrid::new(map)?;
    with_temp_file(&with_extension(stem, "png"), |tmp| {
        let root = Raster::new(tmp, (w, h))?.into_drawing_area();
        render_heatmap(&root, map, &grid)?;
        root.present().map_err(draw_error)
    })?;
    with_temp_file(&with_extension(stem, "svg"), |tmp| {
        let root = SVGBackend::new(tmp, (w, h)).into_drawing_area();
        render_heatmap(&root, map, &grid)?;
        root.present().map_err(draw_error)
    })
}

/// Reduces a polyline with non-decreasing x to at most four points per pixel column (the first,
/// the lowest, the highest and the last of each column, in their order), so that a dense,
/// oscillating signal keeps its envelope. Lines with decreasing x, or short ones, come back
/// unchanged.
pub fn decimate_minmax(
    points: &[(f64, f64)],
    x_range: (f64, f64),
    columns: usize,
) -> Vec<(f64, f64)> {
    let (x0, x1) = x_range;
    let span = x1 - x0;
    let monotone = points.windows(2).all(|w| w[1].0 >= w[0].0);
    if columns == 0 || points.len() <= 4 * columns || !monotone || !span.is_finite() || span <= 0.0
    {
        return points.to_vec();
    }
    let column = |x: f64| -> i64 {
        ((x - x0) / span * columns as f64)
            .floor()
            .clamp(-1.0, columns as f64) as i64
    };
    let mut out = Vec::with_capacity(4 * columns + 8);
    let mut start = 0;
    while start < points.len() {
        let c = column(points[start].0);
        let mut end = start + 1;
        let (mut lo, mut hi) = (start, start);
        while end < points.len() && column(points[end].0) == c {
            if points[end].1 < points[lo].1 {
                lo = end;
            }
            if points[end].1 > points[hi].1 {
                hi = end;
            }
            end += 1;
        }
        let mut idx = [start, lo, hi, end - 1];
        idx.sort_unstable();
        let mut last = usize::MAX;
        for i in idx {
            if i != last {
                out.push(points[i]);
                last = i;
            }
        }
        start = end;
    }
    out
}

/// Splits a series into runs of consecutive finite points (non-finite x or y break the line).
pub fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur = Vec::new();
    for (&a, &b) in x.iter().zip(y) {
        if a.is_finite() && b.is_finite() {
            cur.push((a, b));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

// ---------------------------------------------------------------------------------------------
// Internals
// ---------------------------------------------------------------------------------------------

struct FigureLayout {
    cols: usize,
    rows: usize,
    title_h: u32,
    title_lines: Vec<String>,
    options: FigureOptions,
}

/// Breaks a text into at most `max_lines` lines no wider than `max_width` pixels (at word
/// boundaries; an overlong rest is cut with an ellipsis).
fn wrap_text(text: &str, size: f64, max_width: f64, max_lines: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    let words: Vec<&str> = text.split_whitespace().collect();
    for (i, word) in words.iter().enumerate() {
        let candidate = if cur.is_empty() {
            word.to_string()
        } else {
            format!("{cur} {word}")
        };
        if cur.is_empty() || raster::text_advance(&candidate, size) <= max_width {
            cur = candidate;
            continue;
        }
        if lines.len() + 1 == max_lines {
            // Last line: keep what fits, then an ellipsis.
            let mut rest = format!("{cur} {}", words[i..].join(" "));
            while !rest.is_empty() && raster::text_advance(&format!("{rest} …"), size) > max_width
            {
                rest.pop();
            }
            lines.push(format!("{} …", rest.trim_end()));
            return lines;
        }
        lines.push(std::mem::replace(&mut cur, word.to_string()));
    }
    if !cur.is_empty() {
        lines.push(cur);
    }
    lines
}

fn draw_error<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

fn check_size(w: u32, h: u32) -> Result<()> {
    if (w as u64) * (h as u64) > MAX_PIXELS {
        bail!("picture of {w} x {h} pixels is too large");
    }
    Ok(())
}

fn with_extension(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

fn font(size: f64) -> TextStyle<'static> {
    (FONT_FAMILY, size).into_font().color(&BLACK)
}

fn font_color(size: f64, color: RGBColor) -> TextStyle<'static> {
    (FONT_FAMILY, size).into_font().color(&color)
}

/// A usable range: finite, increasing.
fn valid_range(r: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match r {
        Some((a, b)) if a.is_finite() && b.is_finite() && a != b => Some((a.min(b), a.max(b))),
        _ => None,
    }
}

/// Finite min and max of the values, if any.
fn data_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((a, b)) => Some((a.min(v), b.max(v))),
        })
}

/// Widens a data range by `margin` of its span on each side; a constant or missing range gets
/// a sensible width around its value.
fn pad_range(r: Option<(f64, f64)>, margin: f64) -> (f64, f64) {
    match r {
        None => (0.0, 1.0),
        Some((a, b)) => {
            let span = b - a;
            let scale = a.abs().max(b.abs());
            if span <= scale * 1e-12 || span <= f64::MIN_POSITIVE {
                let d = if scale > 0.0 { scale * 0.05 } else { 0.5 };
                (a - d, b + d)
            } else {
                (a - margin * span, b + margin * span)
            }
        }
    }
}

/// Tick positions of an axis: labelled (bold grid) and minor (light grid) values.
struct Ticks {
    bold: Vec<f64>,
    light: Vec<f64>,
    step: f64,
}

/// A linear axis with its own tick positions.
struct TickAxis {
    inner: RangedCoordf64,
    ticks: Ticks,
}

impl TickAxis {
    fn new(range: (f64, f64), ticks: Ticks) -> TickAxis {
        TickAxis {
            inner: (range.0..range.1).into(),
            ticks,
        }
    }
}

impl Ranged for TickAxis {
    type ValueType = f64;
    type FormatOption = DefaultFormatting;
    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(value, limit)
    }
    fn key_points<Hint: KeyPointHint>(&self, hint: Hint) -> Vec<f64> {
        if hint.weight().allow_light_points() {
            self.ticks.light.clone()
        } else {
            self.ticks.bold.clone()
        }
    }
}

/// Whether an axis label speaks of degrees (ticks at multiples of 15, 30, 45, 90 degrees).
fn is_degrees(label: &str) -> bool {
    label.contains('°') || label.contains("deg")
}

/// A 1-2-5 step not below `raw`, with its number of minor subdivisions.
fn nice_step(raw: f64) -> (f64, usize) {
    let mag = 10f64.powf(raw.log10().floor());
    let m = raw / mag;
    let (f, sub) = if m <= 1.0 + 1e-9 {
        (1.0, 5)
    } else if m <= 2.0 + 1e-9 {
        (2.0, 4)
    } else if m <= 5.0 + 1e-9 {
        (5.0, 5)
    } else {
        (10.0, 5)
    };
    (f * mag, sub)
}

/// About `n` ticks over `range`.
fn ticks(range: (f64, f64), n: usize, degrees: bool) -> Ticks {
    let (lo, hi) = range;
    let span = hi - lo;
    if !(span > 0.0 && span.is_finite()) {
        return Ticks {
            bold: vec![lo],
            light: Vec::new(),
            step: 1.0,
        };
    }
    let raw = span / n.max(1) as f64;
    let (step, sub) = if degrees && (10.0..=360.0).contains(&raw) {
        [
            (15.0, 3),
            (30.0, 3),
            (45.0, 3),
            (90.0, 3),
            (180.0, 2),
            (360.0, 4),
        ]
        .into_iter()
        .find(|(st, _)| *st >= raw)
        .unwrap_or((360.0, 4))
    } else {
        nice_step(raw)
    };
    let tol = step * 1e-9;
    let multiples = |st: f64| {
        let first = ((lo - tol) / st).ceil() as i64;
        let last = ((hi + tol) / st).floor() as i64;
        (first, last)
    };
    let (first, last) = multiples(step);
    if last - first > 200 {
        return Ticks {
            bold: vec![lo, hi],
            light: Vec::new(),
            step: span,
        };
    }
    let clean = |v: f64| if v.abs() < tol { 0.0 } else { v };
    let bold = (first..=last).map(|k| clean(k as f64 * step)).collect();
    let ls = step / sub as f64;
    let (f2, l2) = multiples(ls);
    let light = (f2..=l2)
        .filter(|k| k.rem_euclid(sub as i64) != 0)
        .map(|k| clean(k as f64 * ls))
        .collect();
    Ticks { bold, light, step }
}

/// Number formatting for tick labels spanning `range` with about `n` labels.
fn tick_formatter(range: (f64, f64), n: usize) -> impl Fn(&f64) -> String {
    step_formatter(range, ticks(range, n, false).step)
}

/// Number formatting for tick labels at multiples of `step` over `range`.
fn step_formatter(range: (f64, f64), step: f64) -> impl Fn(&f64) -> String {
    let mag = range.0.abs().max(range.1.abs());
    let scientific = mag >= 1e6 || (mag > 0.0 && mag < 1e-3);
    let decimals = if step > 0.0 && step.is_finite() {
        (-step.log10() - 1e-9).ceil().clamp(0.0, 12.0) as usize
    } else {
        2
    };
    move |v: &f64| {
        let v = *v;
        if scientific {
            let s = format!("{v:.2e}");
            return s.replace("e0", "").replace(".00", "");
        }
        if v.abs() < step * 1e-6 {
            return "0".to_string();
        }
        let s = format!("{v:.decimals$}");
        if s.trim_start_matches('-')
            .chars()
            .all(|c| c == '0' || c == '.')
        {
            "0".to_string()
        } else {
            s
        }
    }
}

/// Liang-Barsky clipping of one segment to the rectangle.
fn clip_segment(
    p: (f64, f64),
    q: (f64, f64),
    xr: (f64, f64),
    yr: (f64, f64),
) -> Option<((f64, f64), (f64, f64))> {
    let (dx, dy) = (q.0 - p.0, q.1 - p.1);
    let mut t0 = 0.0_f64;
    let mut t1 = 1.0_f64;
    for (pk, qk) in [
        (-dx, p.0 - xr.0),
        (dx, xr.1 - p.0),
        (-dy, p.1 - yr.0),
        (dy, yr.1 - p.1),
    ] {
        if pk == 0.0 {
            if qk < 0.0 {
                return None;
            }
        } else {
            let r = qk / pk;
            if pk < 0.0 {
                t0 = t0.max(r);
            } else {
                t1 = t1.min(r);
            }
        }
    }
    if t0 > t1 {
        return None;
    }
    let a = if t0 == 0.0 {
        p
    } else {
        (p.0 + t0 * dx, p.1 + t0 * dy)
    };
    let b = if t1 == 1.0 {
        q
    } else {
        (p.0 + t1 * dx, p.1 + t1 * dy)
    };
    Some((a, b))
}

/// Clips a polyline to the rectangle; the parts inside come back as separate polylines.
fn clip_polyline(run: &[(f64, f64)], xr: (f64, f64), yr: (f64, f64)) -> Vec<Vec<(f64, f64)>> {
    let inside = |p: &(f64, f64)| p.0 >= xr.0 && p.0 <= xr.1 && p.1 >= yr.0 && p.1 <= yr.1;
    let mut out = Vec::new();
    if run.len() == 1 {
        if inside(&run[0]) {
            out.push(run.to_vec());
        }
        return out;
    }
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for w in run.windows(2) {
        match clip_segment(w[0], w[1], xr, yr) {
            Some((a, b)) => {
                if cur.last() != Some(&a) {
                    if !cur.is_empty() {
                        out.push(std::mem::take(&mut cur));
                    }
                    cur.push(a);
                }
                cur.push(b);
            }
            None => {
                if !cur.is_empty() {
                    out.push(std::mem::take(&mut cur));
                }
            }
        }
    }
    if !cur.is_empty() {
        out.push(cur);
    }
    out
}

/// Pixel width of a text in the embedded font.
fn text_width<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, text: &str, size: f64) -> u32 {
    area.estimate_text_size(text, &font(size))
        .map(|(w, _)| w)
        .unwrap_or((text.chars().count() as f64 * size * 0.6) as u32)
}

/// Pixel size of a text in the embedded font, as signed offsets.
fn text_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
) -> (i32, i32) {
    let (w, h) = area.estimate_text_size(text, &font(size)).unwrap_or((
        (text.chars().count() as f64 * size * 0.6) as u32,
        size as u32,
    ));
    (w.min(10_000) as i32, h.min(10_000) as i32)
}

/// Label-area sizes (bottom, left) for a chart with these ranges and axis labels.
fn label_areas<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    yr: (f64, f64),
    n_y: usize,
    x_desc: &str,
    y_desc: &str,
) -> (u32, u32) {
    let yt = ticks(yr, n_y, is_degrees(y_desc));
    let fy = step_formatter(yr, yt.step);
    let widest = yt
        .bold
        .iter()
        .map(|v| text_width(area, &fy(v), TICK_SIZE))
        .max()
        .unwrap_or(20);
    let desc_h = (DESC_SIZE * 1.3) as u32;
    let left = widest
        + 14
        + if y_desc.trim().is_empty() {
            0
        } else {
            desc_h + 4
        };
    let bottom = (TICK_SIZE * 1.3) as u32
        + 12
        + if x_desc.trim().is_empty() {
            0
        } else {
            desc_h + 4
        };
    (bottom, left)
}

fn render_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    layout: &FigureLayout,
) -> Result<()> {
    root.fill(&WHITE).map_err(draw_error)?;
    let area = if layout.title_h > 0 {
        let (w, _) = root.dim_in_pixel();
        let style = font(FIGURE_TITLE_SIZE).pos(Pos::new(HPos::Center, VPos::Top));
        for (i, line) in layout.title_lines.iter().enumerate() {
            root.draw_text(line, &style, ((w / 2) as i32, 10 + 28 * i as i32))
                .map_err(draw_error)?;
        }
        root.split_vertically(layout.title_h).1
    } else {
        root.clone()
    };
    let cells = area.split_evenly((layout.rows, layout.cols));
    for (panel, cell) in fig.panels.iter().zip(cells.iter()) {
        draw_panel(cell, panel, &layout.options)?;
    }
    Ok(())
}

/// Picks the corner of the plot least covered by the points (normalised coordinates).
fn legend_corner(points: &[(f64, f64)], n_entries: usize) -> SeriesLabelPosition {
    let h = (0.12 * n_entries as f64 + 0.08).min(0.6);
    let w = 0.4;
    let corners = [
        (
            SeriesLabelPosition::UpperRight,
            (1.0 - w, 1.0),
            (1.0 - h, 1.0),
        ),
        (SeriesLabelPosition::UpperLeft, (0.0, w), (1.0 - h, 1.0)),
        (SeriesLabelPosition::LowerRight, (1.0 - w, 1.0), (0.0, h)),
        (SeriesLabelPosition::LowerLeft, (0.0, w), (0.0, h)),
    ];
    let mut best = (usize::MAX, SeriesLabelPosition::UpperRight);
    for (pos, (x0, x1), (y0, y1)) in corners {
        let count = points
            .iter()
            .filter(|p| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1)
            .count();
        if count < best.0 {
            best = (count, pos);
        }
    }
    best.1
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    options: &FigureOptions,
) -> Result<()> {
    let runs: Vec<Vec<Vec<(f64, f64)>>> =
        p.series.iter().map(|s| finite_runs(&s.x, &s.y)).collect();
    let all = || runs.iter().flatten().flatten();
    // Markers at the edge of a tight range would be cut in half: give them some room.
    let x_margin = if p.series.iter().any(|s| s.style == Style::Points) {
        0.03
    } else {
        0.0
    };
    let xr = valid_range(p.x_range)
        .unwrap_or_else(|| pad_range(data_range(all().map(|q| q.0)), x_margin));
    let mut yr = valid_range(p.y_range).unwrap_or_else(|| {
        pad_range(
            data_range(all().filter(|q| q.0 >= xr.0 && q.0 <= xr.1).map(|q| q.1)),
            0.06,
        )
    });
    let (w, h) = area.dim_in_pixel();
    let n_y = ((h as usize).saturating_sub(90) / 30).clamp(2, 10);
    let (mut bottom, mut left) = label_areas(area, yr, n_y, &p.x_label, &p.y_label);
    let mut xr = xr;
    if options.equal_aspect {
        let caption_h = if p.title.trim().is_empty() {
            0
        } else {
            let th = area
                .estimate_text_size(&p.title, &font(PANEL_TITLE_SIZE))
                .map(|(_, th)| th)
                .unwrap_or(PANEL_TITLE_SIZE as u32);
            th + 2 * (th / 2).min(5)
        };
        for _ in 0..2 {
            let pw = w.saturating_sub(MARGIN_LEFT + MARGIN_RIGHT + left).max(10) as f64;
            let ph = h
                .saturating_sub(MARGIN_TOP + MARGIN_BOTTOM + bottom + caption_h)
                .max(10) as f64;
            let scale = ((xr.1 - xr.0) / pw).max((yr.1 - yr.0) / ph);
            let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
            xr = (cx - 0.5 * scale * pw, cx + 0.5 * scale * pw);
            yr = (cy - 0.5 * scale * ph, cy + 0.5 * scale * ph);
            (bottom, left) = label_areas(area, yr, n_y, &p.x_label, &p.y_label);
        }
    }

    let mut builder = ChartBuilder::on(area);
    builder
        .margin_top(MARGIN_TOP)
        .margin_bottom(MARGIN_BOTTOM)
        .margin_left(MARGIN_LEFT)
        .margin_right(MARGIN_RIGHT)
        .x_label_area_size(bottom)
        .y_label_area_size(left);
    if !p.title.trim().is_empty() {
        builder.caption(&p.title, font(PANEL_TITLE_SIZE));
    }
    let n_x = (w.saturating_sub(left + MARGIN_LEFT + MARGIN_RIGHT) as usize / 85).clamp(2, 12);
    let xt = ticks(xr, n_x, is_degrees(&p.x_label));
    let yt = ticks(yr, n_y, is_degrees(&p.y_label));
    let fx = step_formatter(xr, xt.step);
    let fy = step_formatter(yr, yt.step);
    let mut chart = builder
        .build_cartesian_2d(TickAxis::new(xr, xt), TickAxis::new(yr, yt))
        .map_err(draw_error)?;
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(font(TICK_SIZE))
            .axis_desc_style(font(DESC_SIZE))
            .bold_line_style(RGBColor(215, 215, 215))
            .light_line_style(RGBColor(238, 238, 238))
            .axis_style(RGBColor(70, 70, 70));
        if !p.x_label.trim().is_empty() {
            mesh.x_desc(&p.x_label);
        }
        if !p.y_label.trim().is_empty() {
            mesh.y_desc(&p.y_label);
        }
        mesh.draw().map_err(draw_error)?;
    }
    let _ = w;

    // Normalised positions of what is drawn, for the placement of the legend.
    let mut occupied: Vec<(f64, f64)> = Vec::new();
    let norm = |q: &(f64, f64)| ((q.0 - xr.0) / (xr.1 - xr.0), (q.1 - yr.0) / (yr.1 - yr.0));

    // Right ends (data x) of the marker labels in each row, to stagger overlapping ones.
    let mut label_rows: Vec<f64> = Vec::new();
    let per_px = (xr.1 - xr.0) / pw.max(1) as f64;
    // Shaded spans and markers.
    for (k, (a, b, label)) in p.shade_x.iter().enumerate() {
        if !a.is_finite() || !b.is_finite() {
            continue;
        }
        let (lo, hi) = (a.min(*b), a.max(*b));
        if hi < xr.0 || lo > xr.1 {
            continue;
        }
        let note = font_color(NOTE_SIZE, RGBColor(60, 60, 60));
        if hi - lo <= (xr.1 - xr.0) * 1e-9 {
            let marker = RGBColor(90, 90, 90).stroke_width(1);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(lo, yr.0), (lo, yr.1)],
                    6,
                    4,
                    marker,
                ))
                .map_err(draw_error)?;
            if !label.is_empty() {
                let (tw, th) = text_size(area, label, NOTE_SIZE);
                let style = note.pos(Pos::new(HPos::Left, VPos::Top));
                let at = (lo, yr.1);
                let end = lo + (tw + 8) as f64 * per_px;
                let row = match label_rows.iter().position(|&e| e < lo) {
                    Some(r) => r,
                    None => {
                        label_rows.push(f64::NEG_INFINITY);
                        label_rows.len() - 1
                    }
                };
                label_rows[row] = end;
                let dy = row as i32 * (th + 4);
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(at)
                            + Rectangle::new(
                                [(2, 2 + dy), (tw + 6, th + 5 + dy)],
                                WHITE.mix(0.85).filled(),
                            )
                            + Text::new(label.clone(), (4, 4 + dy), style),
                    ))
                    .map_err(draw_error)?;
                for i in 0..6 {
                    occupied.push(norm(&(
                        lo + (xr.1 - xr.0) * 0.02 * i as f64,
                        yr.1 - (yr.1 - yr.0) * 0.05,
                    )));
                }
            }
        } else {
            let (lo, hi) = (lo.max(xr.0), hi.min(xr.1));
            let fill = SHADES[k % SHADES.len()].mix(0.28).filled();
            chart
                .draw_series(std::iter::once(Rectangle::new(
                    [(lo, yr.0), (hi, yr.1)],
                    fill,
                )))
                .map_err(draw_error)?;
            if !label.is_empty() {
                let (tw, th) = text_size(area, label, NOTE_SIZE);
                let style = note.pos(Pos::new(HPos::Center, VPos::Top));
                let at = (0.5 * (lo + hi), yr.1);
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(at)
                            + Rectangle::new(
                                [(-tw / 2 - 2, 2), (tw / 2 + 2, th + 5)],
                                WHITE.mix(0.6).filled(),
                            )
                            + Text::new(label.clone(), (0, 4), style),
                    ))
                    .map_err(draw_error)?;
                for i in 0..5 {
                    occupied.push(norm(&(
                        lo + (hi - lo) * 0.25 * i as f64,
                        yr.1 - (yr.1 - yr.0) * 0.05,
                    )));
                }
            }
        }
    }

    // Series.
    let mut labelled = 0;
    let mut anything = false;
    for (i, (s, series_runs)) in p.series.iter().zip(&runs).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        for run in series_runs {
            let run = decimate_minmax(run, xr, 2 * pw as usize);
            match s.style {
                Style::Points => {
                    let inside: Vec<_> = run
                        .into_iter()
                        .filter(|q| q.0 >= xr.0 && q.0 <= xr.1 && q.1 >= yr.0 && q.1 <= yr.1)
                        .collect();
                    if !inside.is_empty() {
                        pieces.push(inside);
                    }
                }
                _ => pieces.extend(clip_polyline(&run, xr, yr)),
            }
        }
        // Dense oscillating lines are drawn thin so that their envelope reads as a band.
        let travel: f64 = pieces
            .iter()
            .flat_map(|piece| {
                piece
                    .windows(2)
                    .map(|w| ((w[1].1 - w[0].1) / (yr.1 - yr.0)).abs())
            })
            .sum::<f64>()
            * ph as f64;
        let width = if travel > 6.0 * pw as f64 { 1 } else { 2 };
        let style: ShapeStyle = color.stroke_width(width);
        for piece in &pieces {
            occupied.extend(piece.iter().step_by((piece.len() / 400).max(1)).map(&norm));
        }
        anything |= !pieces.is_empty();
        let mut first = true;
        let empty = vec![Vec::new()];
        let to_draw = if pieces.is_empty() { &empty } else { &pieces };
        for piece in to_draw {
            let anno = match s.style {
                Style::Points => chart
                    .draw_series(piece.iter().map(|&q| Circle::new(q, 3, color.filled())))
                    .map_err(draw_error)?,
                Style::Dashed => chart
                    .draw_series(DashedLineSeries::new(piece.clone(), 9, 5, style))
                    .map_err(draw_error)?,
                Style::Line if piece.len() == 1 => chart
                    .draw_series(piece.iter().map(|&q| Circle::new(q, 1, color.filled())))
                    .map_err(draw_error)?,
                Style::Line => chart
                    .draw_series(LineSeries::new(piece.clone(), style))
                    .map_err(draw_error)?,
            };
            if first && !s.label.is_empty() {
                labelled += 1;
                attach_legend(anno, s, color);
            }
            first = false;
        }
    }
    if !anything {
        let style = font_color(DESC_SIZE, RGBColor(120, 120, 120))
            .pos(Pos::new(HPos::Center, VPos::Center));
        chart
            .plotting_area()
            .draw(&Text::new(
                "no data",
                (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1)),
                style,
            ))
            .map_err(draw_error)?;
    }
    if labelled > 0 {
        chart
            .configure_series_labels()
            .position(legend_corner(&occupied, labelled))
            .background_style(WHITE.mix(0.88))
            .border_style(RGBColor(170, 170, 170))
            .label_font(font(LEGEND_SIZE))
            .legend_area_size(26)
            .margin(6)
            .draw()
            .map_err(draw_error)?;
    }
    Ok(())
}

// ---------------------------------------------------------------------------------------------
// Raster backend with careful text placement
// ---------------------------------------------------------------------------------------------

mod raster {
    //! The raster backend.

    use super::FONT_BYTES;
    use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont};
    use anyhow::{anyhow, Result};
    use plotters::prelude::{BitMapBackend, DrawingBackend};
    use plotters::style::text_anchor::{HPos, VPos};
    use plotters_backend::{
        BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
    };
    use std::path::Path;

    /// The bitmap backend with its own glyph placement: every glyph sits at its side bearing on a
    /// common baseline, with kerning, antialiased. (The generic text path of the drawing library
    /// drops the side bearings, which makes words look unevenly spaced.)
    pub(super) struct Raster<'a> {
        inner: BitMapBackend<'a>,
        font: FontRef<'static>,
    }

    impl<'a> Raster<'a> {
        pub(super) fn new(path: &'a Path, size: (u32, u32)) -> Result<Raster<'a>> {
            let font = FontRef::try_from_slice(FONT_BYTES)
                .map_err(|_| anyhow!("the embedded font could not be loaded"))?;
            Ok(Raster {
                inner: BitMapBackend::new(path, size),
                font,
            })
        }

        /// Glyph positions (caret x) along the baseline, the advance width and the line height.
        fn layout(&self, text: &str, size: f64) -> (Vec<(f32, GlyphId)>, f32, f32) {
            let scaled = self.font.as_scaled(PxScale::from(size as f32));
            let mut caret = 0.0f32;
            let mut prev: Option<GlyphId> = None;
            let mut glyphs = Vec::with_capacity(text.len());
            for c in text.chars() {
                let id = scaled.glyph_id(c);
                if let Some(p) = prev {
                    caret += scaled.kern(p, id);
                }
                glyphs.push((caret, id));
                caret += scaled.h_advance(id);
                prev = Some(id);
            }
            (glyphs, caret, scaled.ascent() - scaled.descent())
        }
    }

    /// Advance width of a text in the embedded font at `size`, in pixels.
    pub(super) fn text_advance(text: &str, size: f64) -> f64 {
        let Ok(font) = FontRef::try_from_slice(FONT_BYTES) else {
            return text.chars().count() as f64 * size * 0.6;
        };
        let scaled = font.as_scaled(PxScale::from(size as f32));
        let mut caret = 0.0f32;
        let mut prev: Option<GlyphId> = None;
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            if let Some(p) = prev {
                caret += scaled.kern(p, id);
            }
            caret += scaled.h_advance(id);
            prev = Some(id);
        }
        caret as f64
    }

    type RasterError = <BitMapBackend<'static> as DrawingBackend>::ErrorType;

    impl DrawingBackend for Raster<'_> {
        type ErrorType = RasterError;

        fn get_size(&self) -> (u32, u32) {
            self.inner.get_size()
        }
        fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<RasterError>> {
            self.inner.ensure_prepared()
        }
        fn present(&mut self) -> Result<(), DrawingErrorKind<RasterError>> {
            self.inner.present()
        }
        fn draw_pixel(
            &mut self,
            point: BackendCoord,
            color: BackendColor,
        ) -> Result<(), DrawingErrorKind<RasterError>> {
            self.inner.draw_pixel(point, color)
        }
        fn draw_line<S: BackendStyle>(
            &mut self,
            from: BackendCoord,
            to: BackendCoord,
            style: &S,
        ) -> Result<(), DrawingErrorKind<RasterError>> {
            self.inner.draw_line(from, to, style)
        }
        fn draw_rect<S: BackendStyle>(
            &mut self,
            upper_left: BackendCoord,
            bottom_right: BackendCoord,
            style: &S,
            fill: bool,
        ) -> Result<(), DrawingErrorKind<RasterError>> {
            self.inner.draw_rect(upper_left, bottom_right, style, fill)
        }
        fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            path: I,
            style: &S,
        ) -> Result<(), DrawingErrorKind<RasterError>> {
            // Thick lines as one quad per segment plus round joins: the generic polygon
            // outline of the drawing library puts long miter spikes on sharp turns.
            let width = style.stroke_width();
            if width <= 1 {
                return self.inner.draw_path(path, style);
            }
            let color = style.color();
            let pts: Vec<BackendCoord> = path.into_iter().collect();
            let half = width as f64 / 2.0;
            for seg in pts.windows(2) {
                let (x0, y0) = (seg[0].0 as f64, seg[0].1 as f64);
                let (x1, y1) = (seg[1].0 as f64, seg[1].1 as f64);
                let len = (x1 - x0).hypot(y1 - y0);
                if len == 0.0 {
                    continue;
                }
                let (nx, ny) = (-(y1 - y0) / len * half, (x1 - x0) / len * half);
                let quad = [
                    ((x0 + nx).round() as i32, (y0 + ny).round() as i32),
                    ((x1 + nx).round() as i32, (y1 + ny).round() as i32),
                    ((x1 - nx).round() as i32, (y1 - ny).round() as i32),
                    ((x0 - nx).round() as i32, (y0 - ny).round() as i32),
                ];
                self.inner.fill_polygon(quad, &color)?;
            }
            if width >= 3 || pts.len() == 1 {
                for &p in &pts {
                    self.inner.draw_circle(p, width / 2, &color, true)?;
                }
            }
            Ok(())
        }
        fn draw_circle<S: BackendStyle>(
            &mut self,
            center: BackendCoord,
            radius: u32,
            style: &S,
            fill: bool,
        ) -> Result<(), DrawingErrorKind<RasterError>> {
            self.inner.draw_circle(center, radius, style, fill)
        }
        fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
            &mut self,
            vert: I,
            style: &S,
        ) -> Result<(), DrawingErrorKind<RasterError>> {
            self.inner.fill_polygon(vert, style)
        }
        fn blit_bitmap(
            &mut self,
            pos: BackendCoord,
            size: (u32, u32),
            src: &[u8],
        ) -> Result<(), DrawingErrorKind<RasterError>> {
            self.inner.blit_bitmap(pos, size, src)
        }

        fn estimate_text_size<TStyle: BackendTextStyle>(
            &self,
            text: &str,
            style: &TStyle,
        ) -> Result<(u32, u32), DrawingErrorKind<RasterError>> {
            let (_, w, h) = self.layout(text, style.size());
            Ok((w.ceil().max(0.0) as u32, h.ceil().max(0.0) as u32))
        }

        fn draw_text<TStyle: BackendTextStyle>(
            &mut self,
            text: &str,
            style: &TStyle,
            pos: BackendCoord,
        ) -> Result<(), DrawingErrorKind<RasterError>> {
            let color = style.color();
            if color.alpha == 0.0 {
                return Ok(());
            }
            let size = style.size();
            let (glyphs, width, height) = self.layout(text, size);
            let scale = PxScale::from(size as f32);
            let scaled = self.font.as_scaled(scale);
            let ascent = scaled.ascent();
            let dx = match style.anchor().h_pos {
                HPos::Left => 0.0,
                HPos::Right => -width,
                HPos::Center => -width / 2.0,
            };
            let dy = match style.anchor().v_pos {
                VPos::Top => 0.0,
                VPos::Center => -height / 2.0,
                VPos::Bottom => -height,
            };
            let trans = style.transform();
            let mut pixels: Vec<(i32, i32, f32)> = Vec::new();
            for (x, id) in glyphs {
                let glyph = id.with_scale_and_position(scale, ab_glyph::point(x + dx, ascent + dy));
                if let Some(outline) = scaled.outline_glyph(glyph) {
                    let b = outline.px_bounds();
                    outline.draw(|gx, gy, c| {
                        if c > 0.0 {
                            pixels.push((
                                b.min.x as i32 + gx as i32,
                                b.min.y as i32 + gy as i32,
                                c,
                            ));
                        }
                    });
                }
            }
            let (w, h) = self.get_size();
            for (x, y, c) in pixels {
                let (x, y) = trans.transform(x, y);
                let (x, y) = (pos.0 + x, pos.1 + y);
                if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                    self.inner
                        .draw_pixel((x, y), color.mix(c.min(1.0) as f64))?;
                }
            }
            Ok(())
        }
    }
}

use raster::Raster;

// ---------------------------------------------------------------------------------------------
// Heat maps
// ---------------------------------------------------------------------------------------------

/// Cell edges and value range of a heat map, checked.
struct HeatGrid {
    xe: Vec<f64>,
    ye: Vec<f64>,
    vrange: (f64, f64),
}

/// Edges of cells around increasing centres.
fn cell_edges(c: &[f64]) -> Vec<f64> {
    match c.len() {
        0 => Vec::new(),
        1 => {
            let d = if c[0] != 0.0 { c[0].abs() * 0.05 } else { 0.5 };
            vec![c[0] - d, c[0] + d]
        }
        n => {
            let mut e = Vec::with_capacity(n + 1);
            e.push(c[0] - 0.5 * (c[1] - c[0]));
            for w in c.windows(2) {
                e.push(0.5 * (w[0] + w[1]));
            }
            e.push(c[n - 1] + 0.5 * (c[n - 1] - c[n - 2]));
            e
        }
    }
}

impl HeatGrid {
    fn new(map: &HeatMap) -> Result<HeatGrid> {
        let (nx, ny) = (map.x.len(), map.y.len());
        if map.values.len() != nx * ny {
            bail!(
                "heat map \"{}\": {} values for a grid of {} x {} cells",
                map.title,
                map.values.len(),
                nx,
                ny
            );
        }
        for (name, c) in [("x", &map.x), ("y", &map.y)] {
            if c.iter().any(|v| !v.is_finite()) || c.windows(2).any(|w| w[1] <= w[0]) {
                bail!(
                    "heat map \"{}\": the {name} grid values must be finite and increasing",
                    map.title
                );
            }
        }
        let vrange = pad_range(data_range(map.values.iter().copied()), 0.0);
        Ok(HeatGrid {
            xe: cell_edges(&map.x),
            ye: cell_edges(&map.y),
            vrange,
        })
    }
}

/// The viridis colour map at `t` in [0, 1].
pub fn viridis(t: f64) -> RGBColor {
    const STOPS: [(u8, u8, u8); 9] = [
        (68, 1, 84),
        (71, 44, 122),
        (59, 81, 139),
        (44, 113, 142),
        (33, 144, 141),
        (39, 173, 129),
        (92, 200, 99),
        (170, 220, 50),
        (253, 231, 37),
    ];
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    let s = t * (STOPS.len() - 1) as f64;
    let i = (s.floor() as usize).min(STOPS.len() - 2);
    let f = s - i as f64;
    let mix = |a: u8, b: u8| (a as f64 + (b as f64 - a as f64) * f).round() as u8;
    let (a, b) = (STOPS[i], STOPS[i + 1]);
    RGBColor(mix(a.0, b.0), mix(a.1, b.1), mix(a.2, b.2))
}

/// Colour of a heat-map value.
fn cell_color(v: f64, map: &HeatMap, vrange: (f64, f64)) -> RGBColor {
    if !v.is_finite() {
        return NO_VALUE;
    }
    match &map.categories {
        Some(cats) => cats
            .iter()
            .position(|(c, _)| (v - c).abs() <= 1e-9 * c.abs().max(1.0))
            .map(|k| PALETTE[k % PALETTE.len()])
            .unwrap_or(NO_VALUE),
        None => {
            // 256 levels: indistinguishable from a continuous map, and equal neighbours merge.
            let t = (v - vrange.0) / (vrange.1 - vrange.0);
            viridis((t * 255.0).round() / 255.0)
        }
    }
}

fn render_heatmap<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    map: &HeatMap,
    grid: &HeatGrid,
) -> Result<()> {
    root.fill(&WHITE).map_err(draw_error)?;
    let (w, _) = root.dim_in_pixel();
    let area = if map.title.trim().is_empty() {
        root.clone()
    } else {
        let style = font(FIGURE_TITLE_SIZE - 2.0).pos(Pos::new(HPos::Center, VPos::Center));
        root.draw_text(&map.title, &style, ((w / 2) as i32, 20))
            .map_err(draw_error)?;
        root.split_vertically(40).1
    };
    let side_w = match &map.categories {
        None => 130,
        Some(cats) => {
            let widest = cats
                .iter()
                .map(|(_, l)| text_width(root, l, LEGEND_SIZE))
                .max()
                .unwrap_or(40);
            let head = text_width(root, &map.color_label, LEGEND_SIZE);
            (widest.max(head) + 60).clamp(120, w / 2)
        }
    };
    let (main, side) = area.split_horizontally(w.saturating_sub(side_w));

    let overlay_runs: Vec<Vec<Vec<(f64, f64)>>> = map
        .overlay
        .iter()
        .map(|s| finite_runs(&s.x, &s.y))
        .collect();
    let ov = || overlay_runs.iter().flatten().flatten();
    let xr = match (grid.xe.first(), grid.xe.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => pad_range(data_range(ov().map(|q| q.0)), 0.0),
    };
    let yr = match (grid.ye.first(), grid.ye.last()) {
        (Some(&a), Some(&b)) => (a, b),
        _ => pad_range(data_range(ov().map(|q| q.1)), 0.05),
    };
    let (_, h) = main.dim_in_pixel();
    let n_y = ((h as usize).saturating_sub(90) / 45).clamp(2, 10);
    let (bottom, left) = label_areas(&main, yr, n_y, &map.x_label, &map.y_label);
    let margin: u32 = 10;
    let (mw, _) = main.dim_in_pixel();
    let n_x = (mw.saturating_sub(left + 2 * margin) as usize / 90).clamp(2, 12);
    let xt = ticks(xr, n_x, is_degrees(&map.x_label));
    let yt = ticks(yr, n_y, is_degrees(&map.y_label));
    let fx = step_formatter(xr, xt.step);
    let fy = step_formatter(yr, yt.step);
    let mut chart = ChartBuilder::on(&main)
        .margin(margin)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(TickAxis::new(xr, xt), TickAxis::new(yr, yt))
        .map_err(draw_error)?;
    {
        let mut mesh = chart.configure_mesh();
        mesh.disable_mesh()
            .x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(font(TICK_SIZE))
            .axis_desc_style(font(DESC_SIZE))
            .axis_style(RGBColor(70, 70, 70));
        if !map.x_label.trim().is_empty() {
            mesh.x_desc(&map.x_label);
        }
        if !map.y_label.trim().is_empty() {
            mesh.y_desc(&map.y_label);
        }
        mesh.draw().map_err(draw_error)?;
    }

    // Cells, with equal-coloured neighbours in a row merged into one rectangle.
    let nx = map.x.len();
    let mut any_missing = false;
    let mut rects = Vec::new();
    for iy in 0..map.y.len() {
        let mut ix = 0;
        while ix < nx {
            let c = cell_color(map.values[iy * nx + ix], map, grid.vrange);
            any_missing |= !map.values[iy * nx + ix].is_finite();
            let mut end = ix + 1;
            while end < nx && cell_color(map.values[iy * nx + end], map, grid.vrange) == c {
                any_missing |= !map.values[iy * nx + end].is_finite();
                end += 1;
            }
            rects.push(Rectangle::new(
                [(grid.xe[ix], grid.ye[iy]), (grid.xe[end], grid.ye[iy + 1])],
                c.filled(),
            ));
            ix = end;
        }
    }
    chart.draw_series(rects).map_err(draw_error)?;
    if map.x.is_empty() || map.y.is_empty() {
        let style = font_color(DESC_SIZE, RGBColor(120, 120, 120))
            .pos(Pos::new(HPos::Center, VPos::Center));
        chart
            .plotting_area()
            .draw(&Text::new(
                "no data",
                (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1)),
                style,
            ))
            .map_err(draw_error)?;
    }

    // Overlays.
    let mut labelled = 0;
    for (i, (s, runs)) in map.overlay.iter().zip(&overlay_runs).enumerate() {
        let color = OVERLAY_COLORS[i % OVERLAY_COLORS.len()];
        let style: ShapeStyle = color.stroke_width(2);
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        for run in runs {
            match s.style {
                Style::Points => pieces.push(
                    run.iter()
                        .copied()
                        .filter(|q| q.0 >= xr.0 && q.0 <= xr.1 && q.1 >= yr.0 && q.1 <= yr.1)
                        .collect(),
                ),
                _ => pieces.extend(clip_polyline(run, xr, yr)),
            }
        }
        if pieces.is_empty() {
            pieces.push(Vec::new());
        }
        for (j, piece) in pieces.iter().enumerate() {
            let anno = match s.style {
                Style::Points => chart
                    .draw_series(piece.iter().map(|&q| Circle::new(q, 3, color.filled())))
                    .map_err(draw_error)?,
                Style::Dashed => chart
                    .draw_series(DashedLineSeries::new(piece.clone(), 9, 5, style))
                    .map_err(draw_error)?,
                Style::Line => chart
                    .draw_series(LineSeries::new(piece.clone(), style))
                    .map_err(draw_error)?,
            };
            if j == 0 && !s.label.is_empty() {
                labelled += 1;
                attach_legend(anno, s, color);
            }
        }
    }
    if labelled > 0 {
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(RGBColor(255, 255, 255).mix(0.85))
            .border_style(RGBColor(120, 120, 120))
            .label_font(font(LEGEND_SIZE))
            .legend_area_size(26)
            .margin(6)
            .draw()
            .map_err(draw_error)?;
    }

    // Colour bar or categorical legend.
    match &map.categories {
        None => {
            let (_, sh) = side.dim_in_pixel();
            let _ = sh;
            let mut bar = ChartBuilder::on(&side)
                .margin_top(margin)
                .margin_bottom(margin)
                .margin_left(14)
                .margin_right(4)
                .x_label_area_size(bottom)
                .right_y_label_area_size(side_w.saturating_sub(14 + 4 + 24))
                .build_cartesian_2d(
                    0.0..1.0,
                    TickAxis::new(
                        grid.vrange,
                        ticks(grid.vrange, n_y, is_degrees(&map.color_label)),
                    ),
                )
                .map_err(draw_error)?;
            let fv = step_formatter(
                grid.vrange,
                ticks(grid.vrange, n_y, is_degrees(&map.color_label)).step,
            );
            {
                let mut mesh = bar.configure_mesh();
                mesh.disable_mesh()
                    .disable_x_axis()
                    .y_label_formatter(&fv)
                    .label_style(font(TICK_SIZE))
                    .axis_desc_style(font(DESC_SIZE))
                    .axis_style(RGBColor(70, 70, 70));
                if !map.color_label.trim().is_empty() {
                    mesh.y_desc(&map.color_label);
                }
                mesh.draw().map_err(draw_error)?;
            }
            let levels = 128;
            let (v0, v1) = grid.vrange;
            bar.draw_series((0..levels).map(|k| {
                let a = v0 + (v1 - v0) * k as f64 / levels as f64;
                let b = v0 + (v1 - v0) * (k + 1) as f64 / levels as f64;
                Rectangle::new(
                    [(0.0, a), (1.0, b)],
                    viridis((k as f64 + 0.5) / levels as f64).filled(),
                )
            }))
            .map_err(draw_error)?;
            bar.draw_series(std::iter::once(Rectangle::new(
                [(0.0, v0), (1.0, v1)],
                RGBColor(70, 70, 70).stroke_width(1),
            )))
            .map_err(draw_error)?;
            if any_missing {
                let (_, sh) = side.dim_in_pixel();
                let y = sh as i32 - margin as i32 - bottom as i32 + 16;
                draw_swatch(&side, (14, y), NO_VALUE, "no value")?;
            }
        }
        Some(cats) => {
            let mut y = margin as i32 + 6;
            if !map.color_label.trim().is_empty() {
                let style = font(LEGEND_SIZE + 1.0).pos(Pos::new(HPos::Left, VPos::Top));
                side.draw_text(&map.color_label, &style, (14, y))
                    .map_err(draw_error)?;
                y += 28;
            }
            for (k, (_, label)) in cats.iter().enumerate() {
                draw_swatch(&side, (14, y), PALETTE[k % PALETTE.len()], label)?;
                y += 26;
            }
            if any_missing {
                draw_swatch(&side, (14, y), NO_VALUE, "no value")?;
            }
        }
    }
    Ok(())
}

/// Gives a drawn series its legend entry: a line, dashes or a marker in its colour.
fn attach_legend<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    s: &Series,
    color: RGBColor,
) {
    let line: ShapeStyle = color.stroke_width(2);
    let anno = anno.label(s.label.clone());
    match s.style {
        Style::Points => {
            anno.legend(move |(x, y)| Circle::new((x + 10, y), 3, color.filled()));
        }
        Style::Dashed => {
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(0, 0), (7, 0)], line)
                    + PathElement::new(vec![(12, 0), (19, 0)], line)
            });
        }
        Style::Line => {
            anno.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], line));
        }
    }
}

/// A filled square with a label to its right, top-left corner at `at`.
fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    color: RGBColor,
    label: &str,
) -> Result<()> {
    let (x, y) = at;
    area.draw(&Rectangle::new([(x, y), (x + 18, y + 18)], color.filled()))
        .map_err(draw_error)?;
    area.draw(&Rectangle::new(
        [(x, y), (x + 18, y + 18)],
        RGBColor(90, 90, 90).stroke_width(1),
    ))
    .map_err(draw_error)?;
    let style = font(LEGEND_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    area.draw_text(label, &style, (x + 26, y + 9))
        .map_err(draw_error)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A fresh scratch directory, removed on drop.
    struct Scratch(PathBuf);
    impl Scratch {
        fn new(name: &str) -> Scratch {
            let d =
                std::env::temp_dir().join(format!("vibrosync-plot-{name}-{}", std::process::id()));
            let _ = std::fs::remove_dir_all(&d);
            std::fs::create_dir_all(&d).expect("scratch directory");
            Scratch(d)
        }
    }
    impl Drop for Scratch {
        fn drop(&mut self) {
            if std::env::var_os("VIBROSYNC_KEEP_TEST_PLOTS").is_none() {
                let _ = std::fs::remove_dir_all(&self.0);
            }
        }
    }

    /// Decodes a PNG and returns (width, height, number of dark pixels, number of distinct colours).
    fn inspect_png(path: &Path) -> (u32, u32, usize, usize) {
        let img = image::open(path).expect("PNG decodes").to_rgb8();
        let dark = img
            .pixels()
            .filter(|p| p.0.iter().map(|&c| c as u32).sum::<u32>() < 150)
            .count();
        let mut colours: Vec<[u8; 3]> = img.pixels().map(|p| p.0).collect();
        colours.sort_unstable();
        colours.dedup();
        (img.width(), img.height(), dark, colours.len())
    }

    fn sine(n: usize, f: f64) -> Series {
        let x: Vec<f64> = (0..n).map(|i| i as f64 * 0.001).collect();
        let y = x
            .iter()
            .map(|t| (2.0 * std::f64::consts::PI * f * t).sin() * (1.0 + t))
            .collect();
        Series {
            label: format!("{f} Hz"),
            x,
            y,
            style: Style::Line,
        }
    }

    fn test_figure() -> Figure {
        let mut broken = sine(2000, 1.0);
        broken.label = "with gaps".into();
        broken.style = Style::Dashed;
        for v in broken.y.iter_mut().skip(500).take(300) {
            *v = f64::NAN;
        }
        Figure {
            title: "Test figure".into(),
            panels: vec![
                Panel {
                    title: "Dense signal".into(),
                    x_label: "time t (s)".into(),
                    y_label: "y (mm)".into(),
                    series: vec![sine(40_000, 15.0), broken],
                    shade_x: vec![
                        (10.0, 20.0, "shaded span".into()),
                        (30.0, 30.0, "marker".into()),
                    ],
                    ..Default::default()
                },
                Panel {
                    title: "Odd data".into(),
                    x_label: "x (-)".into(),
                    y_label: "constant (-)".into(),
                    series: vec![
                        Series {
                            label: "empty".into(),
                            x: vec![],
                            y: vec![],
                            style: Style::Line,
                        },
                        Series {
                            label: "all NaN".into(),
                            x: vec![1.0, 2.0],
                            y: vec![f64::NAN; 2],
                            style: Style::Line,
                        },
                        Series {
                            label: "constant".into(),
                            x: vec![3.0; 5],
                            y: vec![7.0; 5],
                            style: Style::Points,
                        },
                        Series {
                            label: String::new(),
                            x: vec![1.0, 2.0],
                            y: vec![f64::INFINITY, 1.0],
                            style: Style::Line,
                        },
                    ],
                    y_range: Some((f64::NAN, 1.0)),
                    ..Default::default()
                },
                Panel {
                    title: "Clipped to a fixed range".into(),
                    x_label: "t (s)".into(),
                    y_label: "y (-)".into(),
                    series: vec![sine(3000, 0.5)],
                    x_range: Some((0.5, 2.5)),
                    y_range: Some((-1.0, 1.0)),
                    ..Default::default()
                },
                Panel {
                    title: "Empty panel".into(),
                    ..Default::default()
                },
            ],
            columns: 2,
            panel_size: (520, 300),
        }
    }

    #[test]
    fn figure_png_and_svg() {
        let dir = Scratch::new("figure");
        let stem = dir.0.join("figure");
        draw_figure(&test_figure(), &stem).expect("figure drawn");
        let (w, h, dark, colours) = inspect_png(&with_extension(&stem, "png"));
        assert_eq!((w, h), (1040, 644));
        assert!(dark > 800, "text and axes are drawn ({dark} dark pixels)");
        assert!(
            colours > 20,
            "lines and antialiased text are drawn ({colours} colours)"
        );
        let svg = std::fs::read_to_string(with_extension(&stem, "svg")).expect("SVG written");
        assert!(
            svg.starts_with("<svg") && svg.contains("Dense signal") && svg.contains("sans-serif")
        );
        assert!(svg.len() < 2_000_000, "SVG of {} bytes", svg.len());
        // No temporary files are left behind.
        let names: Vec<String> = std::fs::read_dir(&dir.0)
            .expect("listing")
            .map(|e| e.expect("entry").file_name().to_string_lossy().into())
            .collect();
        assert_eq!(names.len(), 2, "{names:?}");
    }

    fn test_heatmap(categorical: bool) -> HeatMap {
        let x: Vec<f64> = (0..60).map(|i| 0.1 + i as f64 * 0.05).collect();
        let y: Vec<f64> = (0..40).map(|i| i as f64 * 0.025).collect();
        let mut values = Vec::new();
        for &yy in &y {
            for &xx in &x {
                let v = (xx * 2.0).sin() * yy;
                values.push(if categorical {
                    (v > 0.3) as i32 as f64 + (xx > 2.0) as i32 as f64
                } else {
                    v
                });
            }
        }
        values[5] = f64::NAN;
        HeatMap {
            title: if categorical {
                "Categorical map"
            } else {
                "Continuous map"
            }
            .into(),
            x_label: "frequency ratio (-)".into(),
            y_label: "mass ratio (-)".into(),
            x,
            y,
            values,
            color_label: if categorical { "region" } else { "value (-)" }.into(),
            categories: categorical.then(|| {
                vec![
                    (0.0, "stable".into()),
                    (1.0, "unstable".into()),
                    (2.0, "not buildable".into()),
                ]
            }),
            overlay: vec![Series {
                label: "boundary".into(),
                x: vec![0.5, 1.0, 2.0, 2.5],
                y: vec![0.2, 0.5, f64::NAN, 0.9],
                style: Style::Line,
            }],
        }
    }

    #[test]
    fn heatmap_png_and_svg() {
        let dir = Scratch::new("heatmap");
        for categorical in [false, true] {
            let stem = dir.0.join(if categorical {
                "categorical"
            } else {
                "continuous"
            });
            draw_heatmap(&test_heatmap(categorical), &stem).expect("heat map drawn");
            let (w, h, dark, colours) = inspect_png(&with_extension(&stem, "png"));
            assert_eq!((w, h), HEATMAP_SIZE);
            assert!(dark > 1000, "text and axes are drawn ({dark} dark pixels)");
            assert!(colours > 5);
            assert!(
                std::fs::metadata(with_extension(&stem, "svg"))
                    .expect("SVG written")
                    .len()
                    > 1000
            );
        }
    }

    #[test]
    fn odd_heatmaps() {
        let dir = Scratch::new("odd-heatmap");
        let empty = HeatMap {
            title: "empty".into(),
            ..Default::default()
        };
        draw_heatmap(&empty, &dir.0.join("empty")).expect("empty heat map drawn");
        let constant = HeatMap {
            x: vec![1.0],
            y: vec![2.0],
            values: vec![3.0],
            ..Default::default()
        };
        draw_heatmap(&constant, &dir.0.join("constant")).expect("one-cell heat map drawn");
        let wrong = HeatMap {
            x: vec![1.0, 2.0],
            y: vec![2.0],
            values: vec![3.0],
            ..Default::default()
        };
        assert!(draw_heatmap(&wrong, &dir.0.join("wrong")).is_err());
        let unsorted = HeatMap {
            x: vec![2.0, 1.0],
            y: vec![2.0],
            values: vec![3.0, 4.0],
            ..Default::default()
        };
        assert!(draw_heatmap(&unsorted, &dir.0.join("unsorted")).is_err());
    }

    #[test]
    fn decimation_keeps_extremes() {
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64, ((i as f64) * 0.7).sin()))
            .collect();
        let d = decimate_minmax(&pts, (0.0, 9999.0), 100);
        assert!(d.len() <= 4 * 101 && d.len() > 200);
        let max = d.iter().map(|p| p.1).fold(f64::MIN, f64::max);
        let min = d.iter().map(|p| p.1).fold(f64::MAX, f64::min);
        assert!(max > 0.999 && min < -0.999);
        assert_eq!(d.first(), pts.first());
        assert_eq!(d.last(), pts.last());
    }

    #[test]
    fn ranges_and_labels() {
        assert_eq!(pad_range(None, 0.1), (0.0, 1.0));
        let (a, b) = pad_range(Some((5.0, 5.0)), 0.1);
        assert!(a < 5.0 && b > 5.0);
        let (a, b) = pad_range(Some((0.0, 0.0)), 0.1);
        assert!(a < 0.0 && b > 0.0);
        let f = tick_formatter((0.0, 1.0), 5);
        assert_eq!(f(&0.30000000000000004), "0.3");
        assert_eq!(f(&-0.0), "0");
        let f = tick_formatter((0.0, 900.0), 5);
        assert_eq!(f(&800.0), "800");
        assert_eq!(
            clip_polyline(&[(0.0, 0.0), (2.0, 2.0)], (0.0, 1.0), (0.0, 1.0)),
            vec![vec![(0.0, 0.0), (1.0, 1.0)]]
        );
    }
}
