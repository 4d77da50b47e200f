//! Pictures for all commands, by figure family: line-chart figures ([`line_charts`]), heat maps
//! ([`heat_maps`]) and the pictures of a simulation run ([`simulation`]). What they share lives
//! here: the embedded font, sizes and colours, the scale of a drawing, legends, and the writing
//! of the files; axis ticks, ranges and clipping live in [`axes`], the PNG renderer in [`raster`].
//!
//! Every picture is written twice, as `<stem>.png` and `<stem>.svg`, each through a temporary
//! file and a rename, so a reader never sees a half-written file. The PNG is drawn at a multiple
//! of its size and reduced with a box filter, which antialiases lines, edges and markers. Odd
//! data never panics: non-finite values break lines, empty or constant data get a sensible
//! range, and data outside a fixed range is clipped.

mod axes;
mod heat_maps;
mod line_charts;
mod raster;
pub mod simulation;

pub use heat_maps::{draw_heatmap, HeatMap};
pub use line_charts::{draw_figure, Figure, Panel};

use crate::output::with_temp_file;
use anyhow::{anyhow, bail, Result};
use axes::TickAxis;
use plotters::chart::{ChartContext, SeriesAnno, SeriesLabelPosition};
use plotters::coord::cartesian::Cartesian2d;
use plotters::coord::{CoordTranslate, Shift};
use plotters::element::{Circle, EmptyElement, MultiLineText, PathElement, Rectangle};
use plotters::prelude::{
    Color, DashedLineSeries, DrawingArea, DrawingBackend, IntoDrawingArea, LineSeries, RGBAColor,
    RGBColor, SVGBackend, ShapeStyle, TextStyle, BLACK,
};
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters::style::{register_font, FontStyle, IntoFont};
use std::path::{Path, PathBuf};
use std::sync::OnceLock;

/// The embedded font (DejaVu Sans, see `assets/LICENSE-DejaVu.txt`).
const FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");

/// The family name under which the embedded font is registered (and which the SVG files name).
const FONT_FAMILY: &str = "sans-serif";

/// Font sizes in picture pixels.
const FIGURE_TITLE_SIZE: f64 = 22.0;
const PANEL_TITLE_SIZE: f64 = 17.0;
const DESC_SIZE: f64 = 15.0;
const TICK_SIZE: f64 = 13.0;
const LEGEND_SIZE: f64 = 13.0;
const NOTE_SIZE: f64 = 12.0;

/// Longest tick marks on the axes, in picture pixels.
const TICK_MARK: i32 = 5;

/// Largest picture accepted, in picture pixels (width times height).
const MAX_PIXELS: u64 = 60_000_000;

/// Line colours, one per series of a panel (cycled); also the colours of categorical heat maps.
const PALETTE: [RGBColor; 10] = [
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

/// Colour of the axes and their tick marks.
const AXIS_COLOR: RGBColor = RGBColor(70, 70, 70);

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

/// The scale of a drawing: backend pixels per picture pixel (1 for SVG, the supersampling
/// factor for PNG). All sizes in this module are given in picture pixels and pass through it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
struct Px(u32);

impl Px {
    /// A length in backend pixels.
    fn u(self, v: u32) -> u32 {
        v.saturating_mul(self.0)
    }
    /// A signed offset in backend pixels.
    fn i(self, v: i32) -> i32 {
        v.saturating_mul(self.0 as i32)
    }
    /// A length in backend pixels, as a float.
    fn f(self, v: f64) -> f64 {
        v * self.0 as f64
    }
    /// A backend length back in picture pixels.
    fn to_picture(self, v: u32) -> u32 {
        v / self.0.max(1)
    }
    /// The embedded font at `size` picture pixels, black.
    fn font(self, size: f64) -> TextStyle<'static> {
        self.font_color(size, BLACK)
    }
    /// The embedded font at `size` picture pixels in a colour.
    fn font_color(self, size: f64, color: RGBColor) -> TextStyle<'static> {
        (FONT_FAMILY, self.f(size)).into_font().color(&color)
    }
    /// A line of `width` picture pixels.
    fn stroke(self, color: RGBColor, width: u32) -> ShapeStyle {
        color.stroke_width(self.u(width))
    }
}

/// Length in backend pixels of the tick marks of a chart whose plotting area is `dim` backend
/// pixels: 5 % of its smaller side, at most [`TICK_MARK`] picture pixels (the drawing library's
/// default, in picture pixels).
fn tick_mark_size(dim: (u32, u32), px: Px) -> i32 {
    let smaller = px.to_picture(dim.0.min(dim.1)) as f64;
    px.i(((0.05 * smaller).round() as i32).min(TICK_MARK))
}

/// A picture that can be drawn on any backend.
trait Picture {
    /// Size in picture pixels (checked against [`MAX_PIXELS`] before drawing).
    fn size(&self) -> (u32, u32);
    /// Draws the picture on `root`, whose size is [`Picture::size`] times `px`.
    fn render<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>, px: Px) -> Result<()>;
}

/// Writes a picture into `<stem>.png` (supersampled, see [`raster`]) and `<stem>.svg`, each
/// through a temporary file and a rename.
fn write_picture(picture: &impl Picture, stem: &Path) -> Result<()> {
    ensure_font()?;
    let (w, h) = picture.size();
    if (w as u64) * (h as u64) > MAX_PIXELS {
        bail!("picture of {w} x {h} pixels is too large (at most {MAX_PIXELS} pixels)");
    }
    with_temp_file(&with_extension(stem, "png"), |tmp| {
        raster::write_png(picture, tmp)
    })?;
    with_temp_file(&with_extension(stem, "svg"), |tmp| {
        let root = SVGBackend::new(tmp, (w, h)).into_drawing_area();
        picture.render(&root, Px(1))?;
        root.present().map_err(draw_error)
    })
}

/// Registers the embedded font with the text renderer (once per process).
fn ensure_font() -> Result<()> {
    static REGISTERED: OnceLock<bool> = OnceLock::new();
    let ok = *REGISTERED
        .get_or_init(|| register_font(FONT_FAMILY, FontStyle::Normal, FONT_BYTES).is_ok());
    if ok {
        Ok(())
    } else {
        bail!("the embedded font could not be loaded")
    }
}

fn draw_error<E: std::fmt::Display>(e: E) -> anyhow::Error {
    anyhow!("drawing failed: {e}")
}

fn with_extension(stem: &Path, ext: &str) -> PathBuf {
    let mut s = stem.as_os_str().to_owned();
    s.push(".");
    s.push(ext);
    PathBuf::from(s)
}

/// Backend-pixel size of a text in the embedded font at `size` picture pixels, as signed
/// offsets (a rough estimate if the backend cannot measure).
fn text_size<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
    px: Px,
) -> (i32, i32) {
    let (w, h) = area
        .estimate_text_size(text, &px.font(size))
        .unwrap_or_else(|_| {
            let size = px.f(size);
            (
                (text.chars().count() as f64 * size * 0.6) as u32,
                size as u32,
            )
        });
    (w.min(1_000_000) as i32, h.min(1_000_000) as i32)
}

/// Backend-pixel width of a text in the embedded font at `size` picture pixels.
fn text_width<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
    px: Px,
) -> u32 {
    text_size(area, text, size, px).0 as u32
}

/// Draws a caption centred at the top of `area` and returns the area below it.
fn captioned<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
    px: Px,
) -> Result<DrawingArea<DB, Shift>> {
    let (w, _) = area.dim_in_pixel();
    let (th, pad) = caption_metrics(area, text, size, px);
    let style = px.font(size).pos(Pos::new(HPos::Center, VPos::Top));
    area.draw_text(text, &style, ((w / 2) as i32, pad as i32))
        .map_err(draw_error)?;
    Ok(area.split_vertically(th + 2 * pad).1)
}

/// Height in backend pixels that [`captioned`] takes for its caption.
fn caption_height<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
    px: Px,
) -> u32 {
    let (th, pad) = caption_metrics(area, text, size, px);
    th + 2 * pad
}

/// Text height and padding above and below of a caption, in backend pixels: the padding is
/// half the text height, at most 5 picture pixels (the layout of the drawing library's own
/// chart captions, with the padding scaled).
fn caption_metrics<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    size: f64,
    px: Px,
) -> (u32, u32) {
    let th = text_size(area, text, size, px).1.max(0) as u32;
    (th, (th / 2).min(px.u(5)))
}

/// Draws the legend box of the labelled series of a chart (`labels`, in the order drawn) in a
/// corner of its plotting area, 5 picture pixels from the edges.
fn draw_legend<'a, DB: DrawingBackend + 'a, CT: CoordTranslate>(
    chart: &mut ChartContext<'a, DB, CT>,
    labels: &[&str],
    corner: SeriesLabelPosition,
    background: RGBAColor,
    border: RGBColor,
    px: Px,
) -> Result<()> {
    let (legend_area, margin) = (px.u(26), px.u(6));
    // The size of the box as the drawing library lays it out.
    let font = px.font(LEGEND_SIZE);
    let mut text = MultiLineText::<(i32, i32), &str>::new((0, 0), &font);
    for label in labels {
        text.push_line(*label);
    }
    let (tw, th) = text.estimate_dimension().map_err(draw_error)?;
    let (w, h) = (
        tw + (legend_area + 2 * margin) as i32,
        th + 2 * margin as i32,
    );
    let (aw, ah) = chart.plotting_area().dim_in_pixel();
    let (left, top) = (px.i(5), px.i(5));
    let (right, bottom) = (aw as i32 - w - px.i(5), ah as i32 - h - px.i(5));
    let (x, y) = match corner {
        SeriesLabelPosition::UpperLeft => (left, top),
        SeriesLabelPosition::LowerLeft => (left, bottom),
        SeriesLabelPosition::LowerRight => (right, bottom),
        SeriesLabelPosition::UpperMiddle => ((aw as i32 - w) / 2, top),
        SeriesLabelPosition::LowerMiddle => ((aw as i32 - w) / 2, bottom),
        _ => (right, top),
    };
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::Coordinate(x, y))
        .background_style(background)
        .border_style(px.stroke(border, 1))
        .label_font(font)
        .legend_area_size(legend_area)
        .margin(margin)
        .draw()
        .map_err(draw_error)
}

/// Draws one piece of a series in its style (points, dashes or a line; a line of a single
/// point as a dot) and, when `legend`, gives the series its legend entry: the one drawing of a
/// series shared by the line charts and the heat maps' overlays.
fn draw_piece<'a, DB: DrawingBackend + 'a>(
    chart: &mut ChartContext<'a, DB, Cartesian2d<TickAxis, TickAxis>>,
    piece: &[(f64, f64)],
    s: &Series,
    color: RGBColor,
    style: ShapeStyle,
    px: Px,
    legend: bool,
) -> Result<()> {
    let anno = match s.style {
        Style::Points => chart
            .draw_series(
                piece
                    .iter()
                    .map(|&q| Circle::new(q, px.u(3), color.filled())),
            )
            .map_err(draw_error)?,
        Style::Dashed => chart
            .draw_series(DashedLineSeries::new(
                piece.to_vec(),
                px.i(9),
                px.i(5),
                style,
            ))
            .map_err(draw_error)?,
        Style::Line if piece.len() == 1 => chart
            .draw_series(
                piece
                    .iter()
                    .map(|&q| Circle::new(q, px.u(1), color.filled())),
            )
            .map_err(draw_error)?,
        Style::Line => chart
            .draw_series(LineSeries::new(piece.to_vec(), style))
            .map_err(draw_error)?,
    };
    if legend {
        attach_legend(anno, s, color, px);
    }
    Ok(())
}

/// Gives a drawn series its legend entry: a line, dashes or a marker in its colour.
fn attach_legend<'a, DB: DrawingBackend + 'a>(
    anno: &mut SeriesAnno<'a, DB>,
    s: &Series,
    color: RGBColor,
    px: Px,
) {
    let line = px.stroke(color, 2);
    let anno = anno.label(s.label.clone());
    let (d10, d20) = (px.i(10), px.i(20));
    match s.style {
        Style::Points => {
            anno.legend(move |(x, y)| Circle::new((x + d10, y), px.u(3), color.filled()));
        }
        Style::Dashed => {
            let dashes = [(0, 7), (12, 19)].map(|(a, b)| (px.i(a), px.i(b)));
            anno.legend(move |(x, y)| {
                EmptyElement::at((x, y))
                    + PathElement::new(vec![(dashes[0].0, 0), (dashes[0].1, 0)], line)
                    + PathElement::new(vec![(dashes[1].0, 0), (dashes[1].1, 0)], line)
            });
        }
        Style::Line => {
            anno.legend(move |(x, y)| PathElement::new(vec![(x, y), (x + d20, y)], line));
        }
    }
}

/// A filled square with a label to its right, top-left corner at `at` (backend pixels).
fn draw_swatch<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    at: (i32, i32),
    color: RGBColor,
    label: &str,
    px: Px,
) -> Result<()> {
    let (x, y) = at;
    let corner = (x + px.i(18), y + px.i(18));
    area.draw(&Rectangle::new([(x, y), corner], color.filled()))
        .map_err(draw_error)?;
    area.draw(&Rectangle::new(
        [(x, y), corner],
        px.stroke(RGBColor(90, 90, 90), 1),
    ))
    .map_err(draw_error)?;
    let style = px.font(LEGEND_SIZE).pos(Pos::new(HPos::Left, VPos::Center));
    area.draw_text(label, &style, (x + px.i(26), y + px.i(9)))
        .map_err(draw_error)?;
    Ok(())
}

/// Helpers of the tests of the figure families.
#[cfg(test)]
mod test_util {
    use std::path::{Path, PathBuf};

    /// A fresh scratch directory, removed on drop (kept with `VIBROSYNC_KEEP_TEST_PLOTS`).
    pub struct Scratch(pub PathBuf);

    impl Scratch {
        pub fn new(name: &str) -> Scratch {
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

    /// Decodes a PNG and returns (width, height, number of dark pixels, number of distinct
    /// colours).
    pub fn inspect_png(path: &Path) -> (u32, u32, usize, usize) {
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
}
