//! Plotting helpers shared by all commands: line-chart figures and heat maps, written as PNG
//! and SVG with an embedded font (no system fonts needed).
//!
//! STUB: interface fixed, implementation pending.

#![allow(dead_code)]

use anyhow::Result;
use std::path::Path;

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
    /// Shaded x spans with a label, e.g. `(4.1, 7.0, "not buildable")`.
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

/// Draws a figure into `<stem>.png` and `<stem>.svg` (atomic writes).
pub fn draw_figure(_fig: &Figure, _stem: &Path) -> Result<()> {
    Ok(())
}

/// Draws a heat map into `<stem>.png` and `<stem>.svg` (atomic writes).
pub fn draw_heatmap(_map: &HeatMap, _stem: &Path) -> Result<()> {
    Ok(())
}
