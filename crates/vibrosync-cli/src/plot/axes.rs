//! Axes: ranges, tick positions and labels, clipping to the plotted range, and the reduction
//! of dense lines to what a pixel column can show.

use super::{text_width, Px, DESC_SIZE, TICK_SIZE};
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::coord::Shift;
use plotters::prelude::{DrawingArea, DrawingBackend};

/// Reduces a polyline with non-decreasing x to at most four points per pixel column (the first,
/// the lowest, the highest and the last of each column, in their order), so that a dense,
/// oscillating signal keeps its envelope. Lines with decreasing x, or short ones, come back
/// unchanged.
pub(super) fn decimate_minmax(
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
pub(super) fn finite_runs(x: &[f64], y: &[f64]) -> Vec<Vec<(f64, f64)>> {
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

/// A usable range: finite, increasing.
pub(super) fn valid_range(r: Option<(f64, f64)>) -> Option<(f64, f64)> {
    match r {
        Some((a, b)) if a.is_finite() && b.is_finite() && a != b => Some((a.min(b), a.max(b))),
        _ => None,
    }
}

/// Finite min and max of the values, if any.
pub(super) fn data_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((a, b)) => Some((a.min(v), b.max(v))),
        })
}

/// Widens a data range by `margin` of its span on each side; a constant or missing range gets
/// a sensible width around its value.
pub(super) fn pad_range(r: Option<(f64, f64)>, margin: f64) -> (f64, f64) {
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
pub(super) struct Ticks {
    bold: Vec<f64>,
    light: Vec<f64>,
    /// Distance of the labelled ticks.
    pub(super) step: f64,
}

/// A linear axis with its own tick positions.
pub(super) struct TickAxis {
    inner: RangedCoordf64,
    ticks: Ticks,
}

impl TickAxis {
    pub(super) fn new(range: (f64, f64), ticks: Ticks) -> TickAxis {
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
pub(super) fn is_degrees(label: &str) -> bool {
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
pub(super) fn ticks(range: (f64, f64), n: usize, degrees: bool) -> Ticks {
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

/// Number formatting for tick labels at multiples of `step` over `range`.
pub(super) fn step_formatter(range: (f64, f64), step: f64) -> impl Fn(&f64) -> String {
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
pub(super) fn clip_polyline(
    run: &[(f64, f64)],
    xr: (f64, f64),
    yr: (f64, f64),
) -> Vec<Vec<(f64, f64)>> {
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

/// Label-area sizes (bottom, left) in backend pixels for a chart with these ranges and axis
/// labels: room for the widest tick label, the tick marks and the axis description.
pub(super) fn label_areas<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    yr: (f64, f64),
    n_y: usize,
    x_desc: &str,
    y_desc: &str,
    px: Px,
) -> (u32, u32) {
    let yt = ticks(yr, n_y, is_degrees(y_desc));
    let fy = step_formatter(yr, yt.step);
    let widest = yt
        .bold
        .iter()
        .map(|v| text_width(area, &fy(v), TICK_SIZE, px))
        .max()
        .unwrap_or(px.u(20));
    let desc_h = (DESC_SIZE * 1.3) as u32;
    let desc = |label: &str| {
        if label.trim().is_empty() {
            0
        } else {
            px.u(desc_h + 4)
        }
    };
    let left = widest + px.u(14) + desc(y_desc);
    let bottom = px.u((TICK_SIZE * 1.3) as u32 + 12) + desc(x_desc);
    (bottom, left)
}

#[cfg(test)]
mod tests {
    use super::*;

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
        let label =
            |range: (f64, f64), v: f64| step_formatter(range, ticks(range, 5, false).step)(&v);
        assert_eq!(label((0.0, 1.0), 0.30000000000000004), "0.3");
        assert_eq!(label((0.0, 1.0), -0.0), "0");
        assert_eq!(label((0.0, 900.0), 800.0), "800");
        assert_eq!(
            clip_polyline(&[(0.0, 0.0), (2.0, 2.0)], (0.0, 1.0), (0.0, 1.0)),
            vec![vec![(0.0, 0.0), (1.0, 1.0)]]
        );
    }

    #[test]
    fn degree_axes_tick_at_multiples_of_45_or_90() {
        let t = ticks((0.0, 360.0), 4, true);
        assert_eq!(t.bold, vec![0.0, 90.0, 180.0, 270.0, 360.0]);
        let t = ticks((-90.0, 270.0), 8, true);
        assert_eq!(t.step, 45.0);
    }
}
