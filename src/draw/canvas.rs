//! An anti-aliased RGB canvas on tiny-skia, the 2-D rasteriser of resvg.
//!
//! Shapes are filled or stroked as paths with anti-aliasing: a pixel a shape
//! half covers takes half its colour. The canvas is always opaque (it starts
//! filled and every colour is opaque), so its premultiplied RGBA bytes are
//! plain RGBA.

use super::palette::{rgb, BACKGROUND, BLACK, PALE};
use tiny_skia::{
    Color, FillRule, LineCap, LineJoin, Paint, Path, PathBuilder, Pixmap, Rect, Stroke, Transform,
};

/// A picture, row-major, y pointing down; drawing calls take a named colour
/// (an index of [`super::PALETTE`]).
#[derive(Debug, Clone, PartialEq)]
pub struct Canvas {
    pixmap: Pixmap,
}

fn paint(color: u8) -> Paint<'static> {
    let [r, g, b] = rgb(color);
    let mut paint = Paint::default();
    paint.set_color_rgba8(r, g, b, 255);
    paint.anti_alias = true;
    paint
}

fn points_path(points: &[(f64, f64)], close: bool) -> Option<Path> {
    let (first, rest) = points.split_first()?;
    let mut path = PathBuilder::new();
    path.move_to(first.0 as f32, first.1 as f32);
    for p in rest {
        path.line_to(p.0 as f32, p.1 as f32);
    }
    if close {
        path.close();
    }
    path.finish()
}

impl Canvas {
    /// A canvas filled with the background colour (at least 1 × 1).
    pub fn new(width: usize, height: usize) -> Canvas {
        let side = |n: usize| u32::try_from(n.max(1)).unwrap_or(u32::MAX);
        let mut pixmap = Pixmap::new(side(width), side(height))
            .unwrap_or_else(|| Pixmap::new(1, 1).expect("a 1 × 1 pixmap"));
        let [r, g, b] = rgb(BACKGROUND);
        pixmap.fill(Color::from_rgba8(r, g, b, 255));
        Canvas { pixmap }
    }

    /// Its width in pixels.
    pub fn width(&self) -> usize {
        self.pixmap.width() as usize
    }

    /// Its height in pixels.
    pub fn height(&self) -> usize {
        self.pixmap.height() as usize
    }

    /// Every pixel as four bytes, red, green, blue and alpha (always 255),
    /// row-major.
    pub fn rgba(&self) -> &[u8] {
        self.pixmap.data()
    }

    /// The colour of pixel `(x, y)` (black outside the canvas).
    pub fn rgb_at(&self, x: usize, y: usize) -> [u8; 3] {
        let i = 4 * (y * self.width() + x);
        match self.rgba().get(i..i + 3) {
            Some(&[r, g, b]) if x < self.width() => [r, g, b],
            _ => [0, 0, 0],
        }
    }

    /// Whether pixel `(x, y)` is exactly the named colour `color` (not a
    /// blend of it along an edge).
    pub fn is(&self, (x, y): (usize, usize), color: u8) -> bool {
        x < self.width() && y < self.height() && self.rgb_at(x, y) == rgb(color)
    }

    /// Fills the canvas with one colour.
    pub fn clear(&mut self, color: u8) {
        let [r, g, b] = rgb(color);
        self.pixmap.fill(Color::from_rgba8(r, g, b, 255));
    }

    fn fill(&mut self, path: Option<Path>, rule: FillRule, color: u8) {
        if let Some(path) = path {
            self.pixmap
                .fill_path(&path, &paint(color), rule, Transform::identity(), None);
        }
    }

    fn stroke(&mut self, path: Option<Path>, width: f64, color: u8) {
        let stroke = Stroke {
            width: width.max(1.0) as f32,
            line_cap: LineCap::Round,
            line_join: LineJoin::Round,
            ..Stroke::default()
        };
        if let Some(path) = path {
            self.pixmap
                .stroke_path(&path, &paint(color), &stroke, Transform::identity(), None);
        }
    }

    /// Fills the axis-aligned rectangle between two corners.
    pub fn rect(&mut self, (x0, y0): (f64, f64), (x1, y1): (f64, f64), color: u8) {
        let (left, right) = (x0.min(x1) as f32, x0.max(x1) as f32);
        let (top, bottom) = (y0.min(y1) as f32, y0.max(y1) as f32);
        if let Some(rect) = Rect::from_ltrb(left, top, right, bottom) {
            self.pixmap
                .fill_rect(rect, &paint(color), Transform::identity(), None);
        }
    }

    /// Fills a disc.
    pub fn disc(&mut self, (cx, cy): (f64, f64), radius: f64, color: u8) {
        let path = PathBuilder::from_circle(cx as f32, cy as f32, radius as f32);
        self.fill(path, FillRule::Winding, color);
    }

    /// Draws a segment `width` pixels thick (at least 1), with round ends.
    pub fn line(&mut self, a: (f64, f64), b: (f64, f64), width: f64, color: u8) {
        self.polyline(&[a, b], width, color);
    }

    /// Draws the path through `points`, `width` pixels thick, with round
    /// ends and joins.
    pub fn polyline(&mut self, points: &[(f64, f64)], width: f64, color: u8) {
        self.stroke(points_path(points, false), width, color);
    }

    /// Fills a polygon (even-odd rule).
    pub fn polygon(&mut self, points: &[(f64, f64)], color: u8) {
        if points.len() >= 3 {
            self.fill(points_path(points, true), FillRule::EvenOdd, color);
        }
    }

    /// Draws a polygon's outline, `width` pixels thick.
    pub fn outline(&mut self, points: &[(f64, f64)], width: f64, color: u8) {
        if points.len() >= 2 {
            self.stroke(points_path(points, true), width, color);
        }
    }

    /// The width in pixels of `text` in glyphs `size` pixels tall.
    pub fn text_width(text: &str, size: f32) -> f64 {
        Self::lay_out(text, size, (0.0, 0.0), None)
    }

    /// Writes `text` with its top-left corner at `(x, y)`, glyphs `size`
    /// pixels tall (DejaVu Sans, the plots' font), filled from the font's
    /// outlines like any other shape; returns the width written.
    pub fn text(&mut self, at: (f64, f64), text: &str, size: f32, color: u8) -> f64 {
        let mut glyphs = PathBuilder::new();
        let width = Self::lay_out(text, size, at, Some(&mut glyphs));
        self.fill(glyphs.finish(), FillRule::Winding, color);
        width
    }

    /// Lays `text` out with its top-left corner at `(x, y)`, appending each
    /// glyph's outline to `glyphs` when given (measuring needs only the
    /// advances); returns the width.
    fn lay_out(
        text: &str,
        size: f32,
        (x, y): (f64, f64),
        mut glyphs: Option<&mut PathBuilder>,
    ) -> f64 {
        use ab_glyph::{Font, FontRef, ScaleFont};
        let Ok(font) = FontRef::try_from_slice(crate::plots::FONT) else {
            return 0.0;
        };
        let scaled = font.as_scaled(size);
        let (h_scale, v_scale) = (scaled.h_scale_factor(), scaled.v_scale_factor());
        let baseline = y as f32 + scaled.ascent();
        let mut caret = x as f32;
        let mut previous = None;
        for c in text.chars() {
            let id = scaled.glyph_id(c);
            if let Some(p) = previous {
                caret += scaled.kern(p, id);
            }
            if let Some(path) = glyphs.as_deref_mut() {
                if let Some(outline) = font.outline(id) {
                    let origin = caret;
                    // Font units point up; the canvas's y points down.
                    glyph_path(path, &outline, |p| {
                        (origin + p.x * h_scale, baseline - p.y * v_scale)
                    });
                }
            }
            caret += scaled.h_advance(id);
            previous = Some(id);
        }
        f64::from(caret) - x
    }

    /// Writes `text` on a pale box in the top-left corner, below the
    /// progress bar: the caption of a frame (laid out once: the box's width
    /// comes from the same layout as the glyphs).
    pub fn caption(&mut self, text: &str) {
        let mut glyphs = PathBuilder::new();
        let width = Self::lay_out(text, 14.0, (8.0, 10.0), Some(&mut glyphs));
        self.rect((4.0, 8.0), (width + 12.0, 28.0), PALE);
        self.fill(glyphs.finish(), FillRule::Winding, BLACK);
    }
}

/// Appends one glyph's contours to `path`, mapping each point with `to_px`.
fn glyph_path(
    path: &mut PathBuilder,
    outline: &ab_glyph::Outline,
    to_px: impl Fn(ab_glyph::Point) -> (f32, f32),
) {
    use ab_glyph::OutlineCurve;
    let mut pen: Option<ab_glyph::Point> = None;
    for curve in &outline.curves {
        let (start, end) = match *curve {
            OutlineCurve::Line(a, b) | OutlineCurve::Quad(a, _, b) => (a, b),
            OutlineCurve::Cubic(a, _, _, b) => (a, b),
        };
        // A curve that does not start where the last one ended opens a contour.
        if pen != Some(start) {
            if pen.is_some() {
                path.close();
            }
            let (x, y) = to_px(start);
            path.move_to(x, y);
        }
        match *curve {
            OutlineCurve::Line(_, b) => {
                let (x, y) = to_px(b);
                path.line_to(x, y);
            }
            OutlineCurve::Quad(_, c, b) => {
                let ((cx, cy), (x, y)) = (to_px(c), to_px(b));
                path.quad_to(cx, cy, x, y);
            }
            OutlineCurve::Cubic(_, c1, c2, b) => {
                let ((ax, ay), (bx, by), (x, y)) = (to_px(c1), to_px(c2), to_px(b));
                path.cubic_to(ax, ay, bx, by, x, y);
            }
        }
        pen = Some(end);
    }
    if pen.is_some() {
        path.close();
    }
}

#[cfg(test)]
mod tests {
    use super::super::palette::{BLUE, RED};
    use super::*;
    use std::f64::consts::PI;

    fn count(canvas: &Canvas, color: u8) -> usize {
        let c = rgb(color);
        canvas
            .rgba()
            .chunks_exact(4)
            .filter(|p| p[..3] == c)
            .count()
    }

    /// The colour a shape of `color` puts on the canvas, in pixels: a pixel
    /// it half covers counts half.
    fn coverage(canvas: &Canvas, color: u8) -> f64 {
        let (c, bg) = (rgb(color), rgb(BACKGROUND));
        canvas
            .rgba()
            .chunks_exact(4)
            .map(|p| {
                // The channel the colour differs most from the background in.
                let k = (0..3)
                    .max_by_key(|&k| (i32::from(c[k]) - i32::from(bg[k])).abs())
                    .unwrap();
                (f64::from(p[k]) - f64::from(bg[k])) / (f64::from(c[k]) - f64::from(bg[k]))
            })
            .sum()
    }

    #[test]
    fn shapes_cover_their_area_and_blend_their_edges() {
        let mut c = Canvas::new(100, 100);
        c.rect((10.0, 10.0), (20.0, 30.0), RED);
        assert_eq!(count(&c, RED), 200, "a rectangle on pixel edges is exact");
        c.clear(BACKGROUND);
        c.disc((50.0, 50.0), 10.0, RED);
        let area = coverage(&c, RED);
        // Within the 4 × 4 supersampling's rounding along the rim.
        assert!((area - PI * 100.0).abs() < 0.03 * PI * 100.0, "{area}");
        let blended = c
            .rgba()
            .chunks_exact(4)
            .filter(|p| p[..3] != rgb(RED) && p[..3] != rgb(BACKGROUND));
        assert!(blended.count() > 40, "the disc's rim is anti-aliased");
        c.clear(BACKGROUND);
        c.polygon(&[(0.0, 0.0), (40.0, 0.0), (0.0, 40.0)], RED);
        let triangle = coverage(&c, RED);
        assert!((triangle - 800.0).abs() < 8.0, "{triangle}");
        c.clear(BACKGROUND);
        c.line((10.0, 50.5), (90.0, 50.5), 4.0, RED);
        // 80 long, 4 wide, and two round caps of radius 2.
        let line = coverage(&c, RED);
        assert!((line - (320.0 + 4.0 * PI)).abs() < 8.0, "{line}");
        c.rect((-50.0, -50.0), (500.0, 500.0), BLUE);
        assert_eq!(count(&c, BLUE), 10_000);
        assert!(c.is((0, 0), BLUE) && !c.is((100, 0), BLUE));
    }

    #[test]
    fn captions_write_dark_glyphs_on_a_pale_box_in_the_corner() {
        let mut c = Canvas::new(200, 100);
        c.caption("t 12  return 3.5");
        let dark = |x: usize, y: usize| c.rgb_at(x, y)[0] < 100;
        let dark_in_corner = (8..28)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| dark(x, y))
            .count();
        assert!(dark_in_corner > 40, "{dark_in_corner} glyph pixels");
        let everywhere = (0..100)
            .flat_map(|y| (0..200).map(move |x| (x, y)))
            .filter(|&(x, y)| dark(x, y))
            .count();
        assert_eq!(everywhere, dark_in_corner, "text outside the caption");
        assert!(count(&c, PALE) > 500);
        let short = Canvas::text_width("t 1", 14.0);
        let long = Canvas::text_width("t 1  return 1.0", 14.0);
        assert!(short > 5.0 && long > 2.0 * short, "{short} {long}");
        let mut d = Canvas::new(10, 10);
        assert_eq!(d.text((0.0, 0.0), "t 1", 14.0, BLACK), short);
    }
}
