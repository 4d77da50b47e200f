//! The PNG renderer. A picture is drawn at [`SUPERSAMPLING`] times its size on a bitmap backend
//! with its own lines and glyphs, then each block of backend pixels is averaged into one picture
//! pixel (a box filter), which antialiases lines, edges and markers. Lines parallel to the axes
//! (axes, ticks, grid lines, frames) are moved onto whole picture pixels first, so that they stay
//! as sharp as if drawn at picture size.

use super::{draw_error, Picture, Px, FONT_BYTES};
use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont};
use anyhow::{anyhow, Result};
use plotters::coord::Shift;
use plotters::prelude::{BitMapBackend, DrawingArea, DrawingBackend, IntoDrawingArea};
use plotters::style::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingErrorKind,
};
use std::path::Path;

/// Backend pixels per picture pixel, in each direction.
const SUPERSAMPLING: u32 = 3;

/// Most backend pixels of a drawing (3 bytes each); larger pictures get a smaller factor.
const MAX_BACKEND_PIXELS: u64 = 64_000_000;

/// The supersampling factor for a picture of `size` picture pixels: [`SUPERSAMPLING`], or less
/// where the drawing would exceed [`MAX_BACKEND_PIXELS`].
fn supersampling(size: (u32, u32)) -> u32 {
    let pixels = size.0 as u64 * size.1 as u64;
    (1..=SUPERSAMPLING)
        .rev()
        .find(|&k| pixels * (k * k) as u64 <= MAX_BACKEND_PIXELS)
        .unwrap_or(1)
}

/// Draws a picture supersampled and writes it as a PNG file at `path`.
pub(super) fn write_png(picture: &impl Picture, path: &Path) -> Result<()> {
    let size = picture.size();
    let k = supersampling(size);
    let pixels = render_rgb(size, k, |root| picture.render(root, Px(k)))?;
    let mut png = BitMapBackend::new(path, size);
    png.blit_bitmap((0, 0), size, &pixels).map_err(draw_error)?;
    png.present().map_err(draw_error)
}

/// Lets `draw` draw on a drawing area of `k` times `size` (black until `draw` paints its
/// background) and returns the drawing reduced to `size` by the box filter (RGB, row by row).
fn render_rgb(
    size: (u32, u32),
    k: u32,
    draw: impl FnOnce(&DrawingArea<Raster<'_>, Shift>) -> Result<()>,
) -> Result<Vec<u8>> {
    let big = (size.0 * k, size.1 * k);
    let mut buf = vec![0u8; big.0 as usize * big.1 as usize * 3];
    {
        let root = Raster::new(&mut buf, big, k)?.into_drawing_area();
        draw(&root)?;
        root.present().map_err(draw_error)?;
    }
    Ok(box_filter(&buf, big, k))
}

/// Averages each `k` x `k` block of an RGB image of `size` pixels into one pixel (rounded);
/// a rest of fewer than `k` rows or columns is dropped.
fn box_filter(src: &[u8], size: (u32, u32), k: u32) -> Vec<u8> {
    let k = k.max(1) as usize;
    let (w, h) = (size.0 as usize, size.1 as usize);
    let (ow, oh) = (w / k, h / k);
    let n = (k * k) as u32;
    let mut out = Vec::with_capacity(ow * oh * 3);
    // Column sums of the k rows of a block row, then sums over k neighbours in a row.
    let mut columns = vec![0u32; w * 3];
    for oy in 0..oh {
        columns.fill(0);
        for row in src[oy * k * w * 3..(oy + 1) * k * w * 3].chunks_exact(w * 3) {
            for (sum, &v) in columns.iter_mut().zip(row) {
                *sum += v as u32;
            }
        }
        for block in columns.chunks_exact(3 * k).take(ow) {
            let mut rgb = [0u32; 3];
            for pixel in block.chunks_exact(3) {
                rgb[0] += pixel[0];
                rgb[1] += pixel[1];
                rgb[2] += pixel[2];
            }
            out.extend(rgb.map(|s| ((s + n / 2) / n) as u8));
        }
    }
    out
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

/// The bitmap backend of the supersampled drawing. Beyond the plain bitmap it places every glyph
/// at its side bearing on a common baseline, with kerning, antialiased (the generic text path of
/// the drawing library drops the side bearings, which makes words look unevenly spaced); draws
/// thick lines as one quadrilateral per segment with round joins (the library's polygon outline
/// puts long miter spikes on sharp turns); and snaps lines parallel to the axes to whole
/// picture pixels.
///
/// Lines are filled where pixel centres fall inside them; segments and joins of a translucent
/// line overlap, which is fine for the opaque lines drawn here.
pub(super) struct Raster<'a> {
    inner: BitMapBackend<'a>,
    font: FontRef<'static>,
    /// Backend pixels per picture pixel.
    k: i32,
}

type RasterError = <BitMapBackend<'static> as DrawingBackend>::ErrorType;
type RasterResult = Result<(), DrawingErrorKind<RasterError>>;

impl<'a> Raster<'a> {
    fn new(buf: &'a mut [u8], size: (u32, u32), k: u32) -> Result<Raster<'a>> {
        let font = FontRef::try_from_slice(FONT_BYTES)
            .map_err(|_| anyhow!("the embedded font could not be loaded"))?;
        let inner = BitMapBackend::with_buffer_and_format(buf, size)
            .map_err(|e| anyhow!("drawing buffer of {} x {} pixels: {e}", size.0, size.1))?;
        Ok(Raster {
            inner,
            font,
            k: k.max(1) as i32,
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

    /// Fills the pixels `x0..x1` x `y0..y1` (ends excluded; clipped to the bitmap).
    fn fill(
        &mut self,
        (x0, y0): (i32, i32),
        (x1, y1): (i32, i32),
        color: BackendColor,
    ) -> RasterResult {
        if x1 > x0 && y1 > y0 {
            self.inner.draw_rect((x0, y0), (x1, y1), &color, true)?;
        }
        Ok(())
    }

    /// A line parallel to an axis, `width` pixels wide, through the pixels from `from` to `to`.
    /// When its width is a whole number n of picture pixels it covers whole picture pixels: n
    /// across, centred on the picture pixel that holds the line, and along it those that hold
    /// its ends; otherwise it covers `width` pixels across, centred on the line, with square
    /// ends half as long as it is wide.
    fn rule(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        width: u32,
        color: BackendColor,
    ) -> RasterResult {
        let (k, w) = (self.k, width.min(1 << 16) as i32);
        let n = w / k;
        // The pixel range [lo, hi) of the line for centre pixels a..=b (across: a = b).
        let cover = |a: i32, b: i32| {
            if w % k == 0 {
                let lo = a.div_euclid(k) - (n - 1) / 2;
                let hi = b.div_euclid(k) - (n - 1) / 2 + n;
                (lo * k, hi * k)
            } else {
                (a - (w - 1) / 2, b - (w - 1) / 2 + w)
            }
        };
        let (xs, ys) = if from.1 == to.1 {
            (
                cover(from.0.min(to.0), from.0.max(to.0)),
                cover(from.1, from.1),
            )
        } else {
            (
                cover(from.0, from.0),
                cover(from.1.min(to.1), from.1.max(to.1)),
            )
        };
        self.fill((xs.0, ys.0), (xs.1, ys.1), color)
    }

    /// Fills the pixels whose centres lie inside a convex polygon (vertices in pixel units, the
    /// centre of pixel `(i, j)` at `(i, j)`).
    fn fill_convex(&mut self, vertices: &[(f64, f64)], color: BackendColor) -> RasterResult {
        let (_, h) = self.inner.get_size();
        let ys = vertices.iter().map(|v| v.1);
        let y_lo = ys.clone().fold(f64::INFINITY, f64::min).ceil().max(0.0);
        let y_hi = ys
            .fold(f64::NEG_INFINITY, f64::max)
            .floor()
            .min(h as f64 - 1.0);
        // The vertices come from pixel coordinates: finite, so the bounds compare.
        if y_lo > y_hi {
            return Ok(());
        }
        for y in y_lo as i32..=y_hi as i32 {
            let yf = y as f64;
            let (mut xl, mut xr) = (f64::INFINITY, f64::NEG_INFINITY);
            for (i, a) in vertices.iter().enumerate() {
                let b = vertices[(i + 1) % vertices.len()];
                if (a.1 <= yf && yf <= b.1) || (b.1 <= yf && yf <= a.1) {
                    let xs = if a.1 == b.1 {
                        [a.0, b.0]
                    } else {
                        let x = a.0 + (yf - a.1) * (b.0 - a.0) / (b.1 - a.1);
                        [x, x]
                    };
                    for x in xs {
                        xl = xl.min(x);
                        xr = xr.max(x);
                    }
                }
            }
            if xl <= xr {
                let (x0, x1) = (xl.ceil() as i32, xr.floor() as i32 + 1);
                self.fill((x0, y), (x1, y + 1), color)?;
            }
        }
        Ok(())
    }

    /// Fills the pixels whose centres lie within `r` of `c`.
    fn fill_disc(&mut self, c: (f64, f64), r: f64, color: BackendColor) -> RasterResult {
        let (_, h) = self.inner.get_size();
        let y_lo = (c.1 - r).ceil().max(0.0) as i32;
        let y_hi = (c.1 + r).floor().min(h as f64 - 1.0) as i32;
        for y in y_lo..=y_hi {
            let d = r * r - (y as f64 - c.1).powi(2);
            if d >= 0.0 {
                let half = d.sqrt();
                let (x0, x1) = ((c.0 - half).ceil() as i32, (c.0 + half).floor() as i32 + 1);
                self.fill((x0, y), (x1, y + 1), color)?;
            }
        }
        Ok(())
    }

    /// A straight segment `width` pixels wide, without caps.
    fn segment(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        width: u32,
        color: BackendColor,
    ) -> RasterResult {
        let (x0, y0) = (a.0 as f64, a.1 as f64);
        let (x1, y1) = (b.0 as f64, b.1 as f64);
        let len = (x1 - x0).hypot(y1 - y0);
        if len == 0.0 {
            return Ok(());
        }
        let half = width as f64 / 2.0;
        let (nx, ny) = (-(y1 - y0) / len * half, (x1 - x0) / len * half);
        self.fill_convex(
            &[
                (x0 + nx, y0 + ny),
                (x1 + nx, y1 + ny),
                (x1 - nx, y1 - ny),
                (x0 - nx, y0 - ny),
            ],
            color,
        )
    }
}

impl DrawingBackend for Raster<'_> {
    type ErrorType = RasterError;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> RasterResult {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> RasterResult {
        self.inner.present()
    }
    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> RasterResult {
        self.inner.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> RasterResult {
        let (width, color) = (style.stroke_width(), style.color());
        if width == 0 || color.alpha == 0.0 {
            Ok(())
        } else if from.0 == to.0 || from.1 == to.1 {
            self.rule(from, to, width, color)
        } else if width == 1 {
            self.inner.draw_line(from, to, style)
        } else {
            self.segment(from, to, width, color)
        }
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> RasterResult {
        if fill {
            return self.inner.draw_rect(upper_left, bottom_right, style, true);
        }
        let (width, color) = (style.stroke_width(), style.color());
        if width == 0 || color.alpha == 0.0 {
            return Ok(());
        }
        let ((x0, y0), (x1, y1)) = (upper_left, bottom_right);
        self.rule((x0, y0), (x1, y0), width, color)?;
        self.rule((x0, y1), (x1, y1), width, color)?;
        self.rule((x0, y0), (x0, y1), width, color)?;
        self.rule((x1, y0), (x1, y1), width, color)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> RasterResult {
        let (width, color) = (style.stroke_width(), style.color());
        if width == 0 || color.alpha == 0.0 {
            return Ok(());
        }
        let pts: Vec<BackendCoord> = path.into_iter().collect();
        if let [a, b] = pts[..] {
            if a.0 == b.0 || a.1 == b.1 {
                return self.rule(a, b, width, color);
            }
        }
        if width == 1 {
            return self.inner.draw_path(pts, style);
        }
        for seg in pts.windows(2) {
            self.segment(seg[0], seg[1], width, color)?;
        }
        if width >= 3 || pts.len() == 1 {
            for &p in &pts {
                self.fill_disc((p.0 as f64, p.1 as f64), width as f64 / 2.0, color)?;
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
    ) -> RasterResult {
        self.inner.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> RasterResult {
        self.inner.fill_polygon(vert, style)
    }
    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> RasterResult {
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
    ) -> RasterResult {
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
                        pixels.push((b.min.x as i32 + gx as i32, b.min.y as i32 + gy as i32, c));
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

#[cfg(test)]
mod tests {
    use super::*;
    use plotters::element::PathElement;
    use plotters::prelude::{BLACK, WHITE};

    /// A black line `width` picture pixels wide from `a` to `b` (picture pixels) on a white
    /// picture of 40 x 40 pixels, drawn with supersampling factor `k`; returns the red channel.
    fn line(a: (i32, i32), b: (i32, i32), width: u32, k: u32) -> Vec<u8> {
        let px = Px(k);
        let rgb = render_rgb((40, 40), k, |root| {
            root.fill(&WHITE).map_err(draw_error)?;
            // Picture pixel i spans backend pixels k i .. k i + k - 1.
            let c = |p: (i32, i32)| (px.i(p.0) + px.i(1) / 2, px.i(p.1) + px.i(1) / 2);
            root.draw(&PathElement::new(vec![c(a), c(b)], px.stroke(BLACK, width)))
                .map_err(draw_error)
        })
        .expect("drawn");
        rgb.chunks_exact(3).map(|p| p[0]).collect()
    }

    /// Ink of a picture: the sum of the darkness of its pixels (1 for black).
    fn ink(img: &[u8]) -> f64 {
        img.iter().map(|&v| (255 - v) as f64 / 255.0).sum()
    }

    #[test]
    fn a_diagonal_line_is_antialiased_and_keeps_its_ink() {
        let (a, b) = ((3, 4), (36, 17));
        let greys = |img: &[u8]| img.iter().filter(|&&v| v > 20 && v < 235).count();
        // Without supersampling a thick line has hard, stepped edges.
        assert_eq!(greys(&line(a, b, 2, 1)), 0);
        let smooth = line(a, b, 2, SUPERSAMPLING);
        assert!(greys(&smooth) > 30, "{} grey pixels", greys(&smooth));
        let mut levels: Vec<u8> = smooth.iter().copied().filter(|&v| v < 255).collect();
        levels.sort_unstable();
        levels.dedup();
        assert!(levels.len() >= 6, "grey levels {levels:?}");
        // The ink is the area of the line: length times width plus its round ends.
        let length = 33f64.hypot(13.0);
        for width in [1, 2] {
            let area = length * width as f64 + std::f64::consts::PI * (width as f64 / 2.0).powi(2);
            let ink = ink(&line(a, b, width, SUPERSAMPLING));
            assert!(
                (ink / area - 1.0).abs() < 0.05,
                "width {width}: ink {ink}, area {area}"
            );
        }
    }

    #[test]
    fn lines_along_the_axes_stay_sharp() {
        for k in [1, 2, SUPERSAMPLING] {
            let img = line((4, 10), (30, 10), 1, k);
            let row = |y: usize| &img[y * 40..(y + 1) * 40];
            assert!(
                row(10)[4..=30].iter().all(|&v| v == 0),
                "k = {k}: {:?}",
                row(10)
            );
            assert!(row(9).iter().chain(row(11)).all(|&v| v == 255), "k = {k}");
            let img = line((7, 3), (7, 33), 2, k);
            assert!(
                (3..=33).all(|y| img[y * 40 + 7] == 0 && img[y * 40 + 8] == 0),
                "k = {k}"
            );
            assert!((0..40).all(|y| img[y * 40 + 6] == 255 && img[y * 40 + 9] == 255));
        }
    }

    #[test]
    fn box_filter_averages_blocks() {
        // 4 x 2 pixels, blocks of 2 x 2: black and white halves, then a mixed block.
        let src: Vec<u8> = [0, 255, 0, 0, 0, 255, 0, 255]
            .iter()
            .flat_map(|&v| [v, v, 128])
            .collect();
        let out = box_filter(&src, (4, 2), 2);
        assert_eq!(out, vec![128, 128, 128, 64, 64, 128]);
        assert_eq!(supersampling((900, 640)), SUPERSAMPLING);
        assert_eq!(supersampling((8000, 7000)), 1);
    }
}
