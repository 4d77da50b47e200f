//! Line-chart figures: panels of x-y series on a grid under a common title, with shaded spans,
//! marker lines and legends (the simulation pictures, the paper's figures, work-precision
//! diagrams, one-axis sweeps).

use super::axes::{
    clip_polyline, data_range, decimate_minmax, finite_runs, is_degrees, label_areas, pad_range,
    step_formatter, ticks, valid_range, TickAxis,
};
use super::raster::text_advance;
use super::{
    caption_height, captioned, draw_error, draw_legend, draw_piece, tick_mark_size, write_picture,
    Picture, Px, Series, Style, AXIS_COLOR, DESC_SIZE, FIGURE_TITLE_SIZE, NOTE_SIZE, PALETTE,
    PANEL_TITLE_SIZE, TICK_SIZE,
};
use anyhow::Result;
use plotters::chart::SeriesLabelPosition;
use plotters::coord::Shift;
use plotters::element::{EmptyElement, Rectangle, Text};
use plotters::prelude::{
    ChartBuilder, Color, DashedLineSeries, DrawingArea, DrawingBackend, RGBColor, WHITE,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Margins around each panel's chart, in picture pixels.
const MARGIN_TOP: u32 = 6;
const MARGIN_BOTTOM: u32 = 6;
const MARGIN_LEFT: u32 = 8;
const MARGIN_RIGHT: u32 = 18;

/// Fill colours of the shaded x spans (cycled).
const SHADES: [RGBColor; 3] = [
    RGBColor(150, 150, 150),
    RGBColor(255, 170, 90),
    RGBColor(120, 170, 230),
];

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
    write_picture(&FigureLayout::new(fig, options), stem)
}

/// A figure with its grid, picture size and wrapped title.
struct FigureLayout<'a> {
    fig: &'a Figure,
    options: FigureOptions,
    cols: usize,
    rows: usize,
    /// Size of the picture in picture pixels.
    size: (u32, u32),
    /// Height of the title band in picture pixels (0: no title).
    title_h: u32,
    title_lines: Vec<String>,
}

impl<'a> FigureLayout<'a> {
    fn new(fig: &'a Figure, options: &FigureOptions) -> FigureLayout<'a> {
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
        FigureLayout {
            fig,
            options: *options,
            cols,
            rows,
            size: (w, h),
            title_h,
            title_lines,
        }
    }
}

impl Picture for FigureLayout<'_> {
    fn size(&self) -> (u32, u32) {
        self.size
    }

    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> Result<()> {
        root.fill(&WHITE).map_err(draw_error)?;
        let area = if self.title_h > 0 {
            let (w, _) = root.dim_in_pixel();
            let style = px
                .font(FIGURE_TITLE_SIZE)
                .pos(Pos::new(HPos::Center, VPos::Top));
            for (i, line) in self.title_lines.iter().enumerate() {
                root.draw_text(line, &style, ((w / 2) as i32, px.i(10 + 28 * i as i32)))
                    .map_err(draw_error)?;
            }
            root.split_vertically(px.u(self.title_h)).1
        } else {
            root.clone()
        };
        let cells = area.split_evenly((self.rows, self.cols));
        for (panel, cell) in self.fig.panels.iter().zip(cells.iter()) {
            draw_panel(cell, panel, &self.options, px)?;
        }
        Ok(())
    }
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
        if cur.is_empty() || text_advance(&candidate, size) <= max_width {
            cur = candidate;
            continue;
        }
        if lines.len() + 1 == max_lines {
            // Last line: keep what fits, then an ellipsis.
            let mut rest = format!("{cur} {}", words[i..].join(" "));
            while !rest.is_empty() && text_advance(&format!("{rest} …"), size) > max_width {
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

/// Picks the place of the legend least covered by the points (normalised coordinates): a
/// corner, else the middle of the top or bottom edge; a place over a marker's label (`labels`:
/// text the legend would hide) only when every place is.
fn legend_corner(
    points: &[(f64, f64)],
    labels: &[(f64, f64)],
    n_entries: usize,
) -> SeriesLabelPosition {
    let h = (0.12 * n_entries as f64 + 0.08).min(0.6);
    let w = 0.4;
    let mid = (0.5 - w / 2.0, 0.5 + w / 2.0);
    let places = [
        (
            SeriesLabelPosition::UpperRight,
            (1.0 - w, 1.0),
            (1.0 - h, 1.0),
        ),
        (SeriesLabelPosition::UpperLeft, (0.0, w), (1.0 - h, 1.0)),
        (SeriesLabelPosition::LowerRight, (1.0 - w, 1.0), (0.0, h)),
        (SeriesLabelPosition::LowerLeft, (0.0, w), (0.0, h)),
        (SeriesLabelPosition::UpperMiddle, mid, (1.0 - h, 1.0)),
        (SeriesLabelPosition::LowerMiddle, mid, (0.0, h)),
    ];
    let inside = |v: &[(f64, f64)], (x0, x1): (f64, f64), (y0, y1): (f64, f64)| {
        v.iter()
            .filter(|p| p.0 >= x0 && p.0 <= x1 && p.1 >= y0 && p.1 <= y1)
            .count()
    };
    let mut best = ((usize::MAX, usize::MAX), SeriesLabelPosition::UpperRight);
    for (pos, xs, ys) in places {
        let count = (inside(labels, xs, ys), inside(points, xs, ys));
        if count < best.0 {
            best = (count, pos);
        }
    }
    best.1
}

/// Draws one panel into its cell of the figure.
fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    p: &Panel,
    options: &FigureOptions,
    px: Px,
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
    let n_y = (px.to_picture(h) as usize).saturating_sub(90) / 30;
    let n_y = n_y.clamp(2, 10);
    let (mut bottom, mut left) = label_areas(area, yr, n_y, &p.x_label, &p.y_label, px);
    let mut xr = xr;
    let margins = (
        px.u(MARGIN_TOP),
        px.u(MARGIN_BOTTOM),
        px.u(MARGIN_LEFT),
        px.u(MARGIN_RIGHT),
    );
    if options.equal_aspect {
        let caption_h = if p.title.trim().is_empty() {
            0
        } else {
            caption_height(area, &p.title, PANEL_TITLE_SIZE, px)
        };
        for _ in 0..2 {
            let pw = w.saturating_sub(margins.2 + margins.3 + left).max(10) as f64;
            let ph = h
                .saturating_sub(margins.0 + margins.1 + bottom + caption_h)
                .max(10) as f64;
            let scale = ((xr.1 - xr.0) / pw).max((yr.1 - yr.0) / ph);
            let (cx, cy) = (0.5 * (xr.0 + xr.1), 0.5 * (yr.0 + yr.1));
            xr = (cx - 0.5 * scale * pw, cx + 0.5 * scale * pw);
            yr = (cy - 0.5 * scale * ph, cy + 0.5 * scale * ph);
            (bottom, left) = label_areas(area, yr, n_y, &p.x_label, &p.y_label, px);
        }
    }

    let inner = area.margin(
        margins.0 as i32,
        margins.1 as i32,
        margins.2 as i32,
        margins.3 as i32,
    );
    let chart_area = if p.title.trim().is_empty() {
        inner
    } else {
        captioned(&inner, &p.title, PANEL_TITLE_SIZE, px)?
    };
    let n_x =
        (px.to_picture(w.saturating_sub(left + margins.2 + margins.3)) as usize / 85).clamp(2, 12);
    let xt = ticks(xr, n_x, is_degrees(&p.x_label));
    let yt = ticks(yr, n_y, is_degrees(&p.y_label));
    let fx = step_formatter(xr, xt.step);
    let fy = step_formatter(yr, yt.step);
    let mut chart = ChartBuilder::on(&chart_area)
        .x_label_area_size(bottom)
        .y_label_area_size(left)
        .build_cartesian_2d(TickAxis::new(xr, xt), TickAxis::new(yr, yt))
        .map_err(draw_error)?;
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    {
        let mut mesh = chart.configure_mesh();
        mesh.x_label_formatter(&fx)
            .y_label_formatter(&fy)
            .label_style(px.font(TICK_SIZE))
            .axis_desc_style(px.font(DESC_SIZE))
            .bold_line_style(px.stroke(RGBColor(215, 215, 215), 1))
            .light_line_style(px.stroke(RGBColor(238, 238, 238), 1))
            .axis_style(px.stroke(AXIS_COLOR, 1))
            .set_all_tick_mark_size(tick_mark_size((pw, ph), px));
        if !p.x_label.trim().is_empty() {
            mesh.x_desc(&p.x_label);
        }
        if !p.y_label.trim().is_empty() {
            mesh.y_desc(&p.y_label);
        }
        mesh.draw().map_err(draw_error)?;
    }

    // Normalised positions of what is drawn, for the placement of the legend.
    let mut occupied: Vec<(f64, f64)> = Vec::new();
    // The marker labels' boxes: text the legend must not cover.
    let mut labels: Vec<(f64, f64)> = Vec::new();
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
        let note = px.font_color(NOTE_SIZE, RGBColor(60, 60, 60));
        if hi - lo <= (xr.1 - xr.0) * 1e-9 {
            let marker = px.stroke(RGBColor(90, 90, 90), 1);
            chart
                .draw_series(DashedLineSeries::new(
                    vec![(lo, yr.0), (lo, yr.1)],
                    px.i(6),
                    px.i(4),
                    marker,
                ))
                .map_err(draw_error)?;
            if !label.is_empty() {
                let (tw, th) = super::text_size(area, label, NOTE_SIZE, px);
                let style = note.pos(Pos::new(HPos::Left, VPos::Top));
                let at = (lo, yr.1);
                let end = lo + (tw + px.i(8)) as f64 * per_px;
                let row = match label_rows.iter().position(|&e| e < lo) {
                    Some(r) => r,
                    None => {
                        label_rows.push(f64::NEG_INFINITY);
                        label_rows.len() - 1
                    }
                };
                label_rows[row] = end;
                let dy = row as i32 * (th + px.i(4));
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(at)
                            + Rectangle::new(
                                [(px.i(2), px.i(2) + dy), (tw + px.i(6), th + px.i(5) + dy)],
                                WHITE.mix(0.85).filled(),
                            )
                            + Text::new(label.clone(), (px.i(4), px.i(4) + dy), style),
                    ))
                    .map_err(draw_error)?;
                // The label's box as it is drawn (its row included), so that the legend
                // keeps clear of it.
                let per_py = (yr.1 - yr.0) / ph.max(1) as f64;
                let y_mid = yr.1 - (dy + th / 2 + px.i(4)) as f64 * per_py;
                for i in 0..=8 {
                    labels.push(norm(&(lo + (end - lo) * i as f64 / 8.0, y_mid)));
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
                let (tw, th) = super::text_size(area, label, NOTE_SIZE, px);
                let style = note.pos(Pos::new(HPos::Center, VPos::Top));
                let at = (0.5 * (lo + hi), yr.1);
                chart
                    .draw_series(std::iter::once(
                        EmptyElement::at(at)
                            + Rectangle::new(
                                [
                                    (-tw / 2 - px.i(2), px.i(2)),
                                    (tw / 2 + px.i(2), th + px.i(5)),
                                ],
                                WHITE.mix(0.6).filled(),
                            )
                            + Text::new(label.clone(), (0, px.i(4)), style),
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
    let mut labelled: Vec<&str> = Vec::new();
    let mut anything = false;
    for (i, (s, series_runs)) in p.series.iter().zip(&runs).enumerate() {
        let color = PALETTE[i % PALETTE.len()];
        let mut pieces: Vec<Vec<(f64, f64)>> = Vec::new();
        for run in series_runs {
            // Two columns per picture pixel, as in the SVG.
            let run = decimate_minmax(run, xr, 2 * px.to_picture(pw) as usize);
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
        let style = px.stroke(color, width);
        for piece in &pieces {
            occupied.extend(piece.iter().step_by((piece.len() / 400).max(1)).map(&norm));
        }
        anything |= !pieces.is_empty();
        let mut first = true;
        let empty = vec![Vec::new()];
        let to_draw = if pieces.is_empty() { &empty } else { &pieces };
        for piece in to_draw {
            let legend = first && !s.label.is_empty();
            if legend {
                labelled.push(&s.label);
            }
            draw_piece(&mut chart, piece, s, color, style, px, legend)?;
            first = false;
        }
    }
    if !anything {
        let style = px
            .font_color(DESC_SIZE, RGBColor(120, 120, 120))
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
    if !labelled.is_empty() {
        draw_legend(
            &mut chart,
            &labelled,
            legend_corner(&occupied, &labels, labelled.len()),
            WHITE.mix(0.88),
            RGBColor(170, 170, 170),
            px,
        )?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{inspect_png, Scratch};
    use super::super::with_extension;
    use super::*;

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

    #[test]
    fn overlong_titles_wrap_and_end_in_an_ellipsis() {
        let text = "word ".repeat(200);
        let lines = wrap_text(&text, FIGURE_TITLE_SIZE, 400.0, 3);
        assert_eq!(lines.len(), 3);
        assert!(lines[2].ends_with('…'), "{:?}", lines[2]);
        for l in &lines {
            assert!(text_advance(l, FIGURE_TITLE_SIZE) <= 400.0, "{l:?}");
        }
        assert_eq!(
            wrap_text("short title", FIGURE_TITLE_SIZE, 400.0, 3).len(),
            1
        );
    }
}
