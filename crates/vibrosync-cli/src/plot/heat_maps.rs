//! Heat maps over a regular grid (the sweep maps and the paper's Fig. 3): continuous values in
//! the viridis colour map with a colour bar, or categories with a legend of swatches, with lines
//! drawn on top.

use super::axes::{
    clip_polyline, data_range, finite_runs, is_degrees, label_areas, pad_range, step_formatter,
    ticks, TickAxis,
};
use super::{
    draw_error, draw_legend, draw_piece, draw_swatch, text_width, tick_mark_size, write_picture,
    Picture, Px, Series, Style, AXIS_COLOR, DESC_SIZE, FIGURE_TITLE_SIZE, LEGEND_SIZE, PALETTE,
    TICK_SIZE,
};
use anyhow::{bail, Result};
use plotters::chart::SeriesLabelPosition;
use plotters::coord::Shift;
use plotters::element::{Rectangle, Text};
use plotters::prelude::{
    ChartBuilder, Color, DrawingArea, DrawingBackend, RGBColor, ViridisRGB, BLACK, WHITE,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use std::path::Path;

/// Size of a heat map picture in pixels.
const HEATMAP_SIZE: (u32, u32) = (900, 640);

/// Colours of the lines drawn over a heat map (cycled).
const OVERLAY_COLORS: [RGBColor; 4] = [BLACK, WHITE, RGBColor(214, 39, 40), RGBColor(255, 127, 14)];

/// Colour of heat-map cells without a value.
const NO_VALUE: RGBColor = RGBColor(205, 205, 205);

/// Number of bands of the colour bar.
const BAR_LEVELS: usize = 128;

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

/// Draws a heat map into `<stem>.png` and `<stem>.svg` (atomic writes); a grid that does not
/// match its values, or grid values that are not finite and increasing, are an error.
pub fn draw_heatmap(map: &HeatMap, stem: &Path) -> Result<()> {
    write_picture(&HeatGrid::new(map)?, stem)
}

/// The colour of `t` in [0, 1] in the viridis colour map of the drawing library (values outside
/// are clamped, non-finite ones count as 0).
fn colormap(t: f64) -> RGBColor {
    let t = if t.is_finite() {
        t.clamp(0.0, 1.0)
    } else {
        0.0
    };
    ViridisRGB::get_color(t)
}

/// A heat map with its cell edges and value range, checked.
struct HeatGrid<'a> {
    map: &'a HeatMap,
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

impl<'a> HeatGrid<'a> {
    fn new(map: &'a HeatMap) -> Result<HeatGrid<'a>> {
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
            map,
            xe: cell_edges(&map.x),
            ye: cell_edges(&map.y),
            vrange,
        })
    }

    /// Colour of a heat-map value.
    fn cell_color(&self, v: f64) -> RGBColor {
        if !v.is_finite() {
            return NO_VALUE;
        }
        match &self.map.categories {
            Some(cats) => cats
                .iter()
                .position(|(c, _)| (v - c).abs() <= 1e-9 * c.abs().max(1.0))
                .map(|k| PALETTE[k % PALETTE.len()])
                .unwrap_or(NO_VALUE),
            None => {
                // 256 levels: indistinguishable from a continuous map, and equal neighbours merge.
                let t = (v - self.vrange.0) / (self.vrange.1 - self.vrange.0);
                colormap((t * 255.0).round() / 255.0)
            }
        }
    }
}

impl Picture for HeatGrid<'_> {
    fn size(&self) -> (u32, u32) {
        HEATMAP_SIZE
    }

    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> Result<()> {
        let (map, grid) = (self.map, self);
        root.fill(&WHITE).map_err(draw_error)?;
        let (w, _) = root.dim_in_pixel();
        let area = if map.title.trim().is_empty() {
            root.clone()
        } else {
            let style = px
                .font(FIGURE_TITLE_SIZE - 2.0)
                .pos(Pos::new(HPos::Center, VPos::Center));
            root.draw_text(&map.title, &style, ((w / 2) as i32, px.i(20)))
                .map_err(draw_error)?;
            root.split_vertically(px.u(40)).1
        };
        let side_w = match &map.categories {
            None => px.u(130),
            Some(cats) => {
                let widest = cats
                    .iter()
                    .map(|(_, l)| text_width(root, l, LEGEND_SIZE, px))
                    .max()
                    .unwrap_or(px.u(40));
                let head = text_width(root, &map.color_label, LEGEND_SIZE, px);
                (widest.max(head) + px.u(60)).clamp(px.u(120), w / 2)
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
        let (mw, mh) = main.dim_in_pixel();
        let n_y = ((px.to_picture(mh) as usize).saturating_sub(90) / 45).clamp(2, 10);
        let (bottom, left) = label_areas(&main, yr, n_y, &map.x_label, &map.y_label, px);
        let margin = px.u(10);
        let n_x = (px.to_picture(mw.saturating_sub(left + 2 * margin)) as usize / 90).clamp(2, 12);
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
        let ticks_len = tick_mark_size(chart.plotting_area().dim_in_pixel(), px);
        {
            let mut mesh = chart.configure_mesh();
            mesh.disable_mesh()
                .x_label_formatter(&fx)
                .y_label_formatter(&fy)
                .label_style(px.font(TICK_SIZE))
                .axis_desc_style(px.font(DESC_SIZE))
                .axis_style(px.stroke(AXIS_COLOR, 1))
                .set_all_tick_mark_size(ticks_len);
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
                let c = grid.cell_color(map.values[iy * nx + ix]);
                any_missing |= !map.values[iy * nx + ix].is_finite();
                let mut end = ix + 1;
                while end < nx && grid.cell_color(map.values[iy * nx + end]) == c {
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

        // Overlays.
        let mut labelled: Vec<&str> = Vec::new();
        for (i, (s, runs)) in map.overlay.iter().zip(&overlay_runs).enumerate() {
            let color = OVERLAY_COLORS[i % OVERLAY_COLORS.len()];
            let style = px.stroke(color, 2);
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
                let legend = j == 0 && !s.label.is_empty();
                if legend {
                    labelled.push(&s.label);
                }
                draw_piece(&mut chart, piece, s, color, style, px, legend)?;
            }
        }
        if !labelled.is_empty() {
            draw_legend(
                &mut chart,
                &labelled,
                SeriesLabelPosition::UpperRight,
                WHITE.mix(0.85),
                RGBColor(120, 120, 120),
                px,
            )?;
        }

        // Colour bar or categorical legend.
        match &map.categories {
            None => {
                let mut bar = ChartBuilder::on(&side)
                    .margin_top(margin)
                    .margin_bottom(margin)
                    .margin_left(px.u(14))
                    .margin_right(px.u(4))
                    .x_label_area_size(bottom)
                    .right_y_label_area_size(side_w.saturating_sub(px.u(14 + 4 + 24)))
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
                let ticks_len = tick_mark_size(bar.plotting_area().dim_in_pixel(), px);
                {
                    let mut mesh = bar.configure_mesh();
                    mesh.disable_mesh()
                        .disable_x_axis()
                        .y_label_formatter(&fv)
                        .label_style(px.font(TICK_SIZE))
                        .axis_desc_style(px.font(DESC_SIZE))
                        .axis_style(px.stroke(AXIS_COLOR, 1))
                        .set_all_tick_mark_size(ticks_len);
                    if !map.color_label.trim().is_empty() {
                        mesh.y_desc(&map.color_label);
                    }
                    mesh.draw().map_err(draw_error)?;
                }
                let (v0, v1) = grid.vrange;
                let level = |k: usize| v0 + (v1 - v0) * k as f64 / BAR_LEVELS as f64;
                bar.draw_series((0..BAR_LEVELS).map(|k| {
                    Rectangle::new(
                        [(0.0, level(k)), (1.0, level(k + 1))],
                        colormap((k as f64 + 0.5) / BAR_LEVELS as f64).filled(),
                    )
                }))
                .map_err(draw_error)?;
                bar.draw_series(std::iter::once(Rectangle::new(
                    [(0.0, v0), (1.0, v1)],
                    px.stroke(AXIS_COLOR, 1),
                )))
                .map_err(draw_error)?;
                if any_missing {
                    let (_, sh) = side.dim_in_pixel();
                    let y = sh as i32 - margin as i32 - bottom as i32 + px.i(16);
                    draw_swatch(&side, (px.i(14), y), NO_VALUE, "no value", px)?;
                }
            }
            Some(cats) => {
                let mut y = margin as i32 + px.i(6);
                if !map.color_label.trim().is_empty() {
                    let style = px
                        .font(LEGEND_SIZE + 1.0)
                        .pos(Pos::new(HPos::Left, VPos::Top));
                    side.draw_text(&map.color_label, &style, (px.i(14), y))
                        .map_err(draw_error)?;
                    y += px.i(28);
                }
                for (k, (_, label)) in cats.iter().enumerate() {
                    draw_swatch(&side, (px.i(14), y), PALETTE[k % PALETTE.len()], label, px)?;
                    y += px.i(26);
                }
                if any_missing {
                    draw_swatch(&side, (px.i(14), y), NO_VALUE, "no value", px)?;
                }
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{inspect_png, Scratch};
    use super::super::with_extension;
    use super::*;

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
    fn colour_map_is_viridis_from_dark_blue_to_yellow_with_rising_lightness() {
        assert_eq!(colormap(0.0), RGBColor(68, 1, 84));
        assert_eq!(colormap(1.0), RGBColor(254, 232, 37));
        assert_eq!(colormap(-3.0), colormap(0.0));
        assert_eq!(colormap(7.0), colormap(1.0));
        assert_eq!(colormap(f64::NAN), colormap(0.0));
        // Lightness (Rec. 709 luma) never falls along the map.
        let luma = |c: RGBColor| 0.2126 * c.0 as f64 + 0.7152 * c.1 as f64 + 0.0722 * c.2 as f64;
        let l: Vec<f64> = (0..=255)
            .map(|k| luma(colormap(k as f64 / 255.0)))
            .collect();
        assert!(l.windows(2).all(|w| w[1] >= w[0] - 0.5), "{l:?}");
        assert!(l[255] - l[0] > 180.0);
    }

    /// The colour bar shows the map of the cells: the colour of the smallest value at its
    /// bottom, of the largest at its top, rising in between.
    #[test]
    fn colour_bar_runs_from_the_smallest_to_the_largest_value_colour() {
        let dir = Scratch::new("colour-bar");
        let stem = dir.0.join("bar");
        draw_heatmap(&test_heatmap(false), &stem).expect("heat map drawn");
        let img = image::open(with_extension(&stem, "png"))
            .expect("PNG decodes")
            .to_rgb8();
        let levels: Vec<RGBColor> = (0..=255).map(|k| colormap(k as f64 / 255.0)).collect();
        // Map level of a pixel, if its colour is one of the map's.
        let level_of = |p: &image::Rgb<u8>| {
            levels
                .iter()
                .enumerate()
                .map(|(k, c)| {
                    let d = [c.0, c.1, c.2]
                        .iter()
                        .zip(p.0)
                        .map(|(&a, b)| (a as i32 - b as i32).abs())
                        .max()
                        .unwrap_or(0);
                    (d, k)
                })
                .min()
                .filter(|(d, _)| *d <= 2)
                .map(|(_, k)| k)
        };
        // The middle column of the bar: 14 pixels right of the side band, plus half its width.
        let x = HEATMAP_SIZE.0 - 130 + 14 + 12;
        let bar: Vec<usize> = (0..img.height())
            .filter_map(|y| level_of(img.get_pixel(x, y)))
            .collect();
        assert!(bar.len() > 400, "bar of {} pixels", bar.len());
        assert!(bar[0] >= 253, "top of the bar at level {}", bar[0]);
        assert!(
            bar[bar.len() - 1] <= 2,
            "bottom at level {}",
            bar[bar.len() - 1]
        );
        assert!(bar.windows(2).all(|w| w[1] <= w[0]), "{bar:?}");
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
}
