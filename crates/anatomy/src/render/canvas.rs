//! A small anti-aliased raster canvas: an RGB buffer with shapes, text and PNG/GIF output.
//!
//! Every shape is drawn through a signed distance to its boundary (in pixels) evaluated at
//! pixel centres, so edges are anti-aliased with coverage `clamp(0.5 − d, 0, 1)` and a
//! polyline's segments merge into one stroke (its joints are not over-painted). Pixel
//! `(i, j)` covers `[i, i+1) × [j, j+1)`: x grows to the right, y grows **down**.
//!
//! Text uses DejaVu Sans (a 36 KB subset, compiled in; see `crates/anatomy/assets/`), so
//! pictures look the same on every machine and need no system font libraries.

use std::path::Path;
use std::sync::OnceLock;

use ab_glyph::{point, Font, FontRef, PxScale, ScaleFont};

use super::color::Rgb;
use crate::error::{AnatomyError, Result};

static FONT_BYTES: &[u8] = include_bytes!("../../assets/DejaVuSans-subset.ttf");

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| {
        FontRef::try_from_slice(FONT_BYTES).expect("the embedded font parses (checked by a test)")
    })
}

/// Largest accepted canvas side, px.
pub const MAX_CANVAS_PX: u32 = 8192;

/// Largest accepted canvas area, px (40 Mpx ≈ 480 MB of working buffer).
pub const MAX_CANVAS_AREA_PX: u64 = 40_000_000;

/// An axis-aligned rectangle in pixel coordinates (x right, y down), `x0 ≤ x1`, `y0 ≤ y1`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Rect {
    /// Left edge, px.
    pub x0: f64,
    /// Top edge, px.
    pub y0: f64,
    /// Right edge, px.
    pub x1: f64,
    /// Bottom edge, px.
    pub y1: f64,
}

impl Rect {
    /// A rectangle from its top-left corner and size, px.
    pub fn from_xywh(x: f64, y: f64, w: f64, h: f64) -> Rect {
        Rect {
            x0: x,
            y0: y,
            x1: x + w.max(0.0),
            y1: y + h.max(0.0),
        }
    }

    /// Width, px.
    pub fn width(&self) -> f64 {
        self.x1 - self.x0
    }

    /// Height, px.
    pub fn height(&self) -> f64 {
        self.y1 - self.y0
    }

    /// Centre, px.
    pub fn center(&self) -> [f64; 2] {
        [0.5 * (self.x0 + self.x1), 0.5 * (self.y0 + self.y1)]
    }

    /// True when the rectangles overlap (touching edges do not count).
    pub fn intersects(&self, o: &Rect) -> bool {
        self.x0 < o.x1 && o.x0 < self.x1 && self.y0 < o.y1 && o.y0 < self.y1
    }

    /// True when `o` lies entirely inside `self`.
    pub fn contains_rect(&self, o: &Rect) -> bool {
        o.x0 >= self.x0 && o.x1 <= self.x1 && o.y0 >= self.y0 && o.y1 <= self.y1
    }

    /// True when the point lies inside (edges included).
    pub fn contains(&self, p: [f64; 2]) -> bool {
        p[0] >= self.x0 && p[0] <= self.x1 && p[1] >= self.y0 && p[1] <= self.y1
    }

    /// The rectangle grown by `d` px on every side (shrunk for negative `d`).
    pub fn inflate(&self, d: f64) -> Rect {
        Rect {
            x0: self.x0 - d,
            y0: self.y0 - d,
            x1: (self.x1 + d).max(self.x0 - d),
            y1: (self.y1 + d).max(self.y0 - d),
        }
    }

    /// The overlap of two rectangles (empty rectangles have zero width or height).
    pub fn intersection(&self, o: &Rect) -> Rect {
        let x0 = self.x0.max(o.x0);
        let y0 = self.y0.max(o.y0);
        Rect {
            x0,
            y0,
            x1: self.x1.min(o.x1).max(x0),
            y1: self.y1.min(o.y1).max(y0),
        }
    }

    /// The point of the rectangle closest to `p`.
    pub fn closest_point(&self, p: [f64; 2]) -> [f64; 2] {
        [p[0].clamp(self.x0, self.x1), p[1].clamp(self.y0, self.y1)]
    }
}

/// Which point of a text's bounding box sits at the given position.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Anchor {
    /// Top-left corner.
    #[default]
    TopLeft,
    /// Middle of the top edge.
    Top,
    /// Top-right corner.
    TopRight,
    /// Middle of the left edge.
    Left,
    /// Centre.
    Center,
    /// Middle of the right edge.
    Right,
    /// Bottom-left corner.
    BottomLeft,
    /// Middle of the bottom edge.
    Bottom,
    /// Bottom-right corner.
    BottomRight,
}

impl Anchor {
    /// Fractions (of width, of height) from the box's top-left corner to the anchor.
    fn fractions(self) -> (f64, f64) {
        match self {
            Anchor::TopLeft => (0.0, 0.0),
            Anchor::Top => (0.5, 0.0),
            Anchor::TopRight => (1.0, 0.0),
            Anchor::Left => (0.0, 0.5),
            Anchor::Center => (0.5, 0.5),
            Anchor::Right => (1.0, 0.5),
            Anchor::BottomLeft => (0.0, 1.0),
            Anchor::Bottom => (0.5, 1.0),
            Anchor::BottomRight => (1.0, 1.0),
        }
    }

    /// The anchor that puts a label on the side of its position pointed to by `offset`
    /// (e.g. an offset to the right gives [`Anchor::Left`]); zero offset gives the centre.
    pub fn away_from(offset: [f64; 2]) -> Anchor {
        let [dx, dy] = offset;
        if dx.hypot(dy) < 1e-9 {
            return Anchor::Center;
        }
        // Eight sectors of 45°, starting at "to the right".
        let a = dy.atan2(dx).to_degrees(); // y down: +90° is below
        let k = (((a + 360.0 + 22.5) % 360.0) / 45.0) as usize;
        [
            Anchor::Left,
            Anchor::TopLeft,
            Anchor::Top,
            Anchor::TopRight,
            Anchor::Right,
            Anchor::BottomRight,
            Anchor::Bottom,
            Anchor::BottomLeft,
        ][k.min(7)]
    }
}

/// How to draw a piece of text.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TextStyle {
    /// Font size (em height), px.
    pub size_px: f64,
    /// Text colour.
    pub colour: Rgb,
    /// Which point of the text box sits at the given position.
    pub anchor: Anchor,
    /// A soft outline of this colour around the glyphs (keeps text readable over vessels).
    pub halo: Option<Rgb>,
}

impl TextStyle {
    /// Text of `size_px` in `colour`, anchored top-left, no halo.
    pub fn new(size_px: f64, colour: Rgb) -> TextStyle {
        TextStyle {
            size_px,
            colour,
            anchor: Anchor::TopLeft,
            halo: None,
        }
    }

    /// The same style with another anchor.
    pub fn anchor(mut self, anchor: Anchor) -> TextStyle {
        self.anchor = anchor;
        self
    }

    /// The same style with a halo.
    pub fn halo(mut self, halo: Rgb) -> TextStyle {
        self.halo = Some(halo);
        self
    }
}

/// A signed-distance scratch layer over a pixel window: the minimum distance to any shape
/// added so far and the colour of that nearest shape.
pub(super) struct SdfLayer {
    pub(super) x0: i32,
    pub(super) y0: i32,
    pub(super) w: i32,
    pub(super) h: i32,
    pub(super) sdf: Vec<f32>,
    col: Vec<Rgb>,
    /// Two free values per pixel, interpolated like the colour (the lumen keeps depth and
    /// depth half-extent here).
    pub(super) aux: Vec<[f32; 2]>,
}

impl SdfLayer {
    /// A layer covering `bounds` (px) clipped to `clip`; `None` when nothing is visible.
    pub(super) fn new(bounds: Rect, clip: Rect) -> Option<SdfLayer> {
        let r = bounds.inflate(1.0).intersection(&clip);
        let x0 = r.x0.floor() as i32;
        let y0 = r.y0.floor() as i32;
        let x1 = r.x1.ceil() as i32;
        let y1 = r.y1.ceil() as i32;
        if x1 <= x0 || y1 <= y0 || !r.x0.is_finite() || !r.y0.is_finite() {
            return None;
        }
        let (w, h) = (x1 - x0, y1 - y0);
        let n = (w as usize) * (h as usize);
        Some(SdfLayer {
            x0,
            y0,
            w,
            h,
            sdf: vec![f32::INFINITY; n],
            col: vec![Rgb::BLACK; n],
            aux: vec![[0.0; 2]; n],
        })
    }

    /// Pixel index range of the layer that meets `[lo, hi]` (px).
    fn window(&self, lo: [f64; 2], hi: [f64; 2]) -> (i32, i32, i32, i32) {
        let xa = ((lo[0] - 1.0).floor() as i32).max(self.x0);
        let ya = ((lo[1] - 1.0).floor() as i32).max(self.y0);
        let xb = ((hi[0] + 1.0).ceil() as i32).min(self.x0 + self.w);
        let yb = ((hi[1] + 1.0).ceil() as i32).min(self.y0 + self.h);
        (xa, ya, xb, yb)
    }

    /// Add a shape given by its signed distance over a window.
    fn add(
        &mut self,
        lo: [f64; 2],
        hi: [f64; 2],
        mut f: impl FnMut(f64, f64) -> Option<(f64, Rgb, [f32; 2])>,
    ) {
        let (xa, ya, xb, yb) = self.window(lo, hi);
        for y in ya..yb {
            let py = y as f64 + 0.5;
            let row = ((y - self.y0) * self.w) as usize;
            for x in xa..xb {
                let px = x as f64 + 0.5;
                if let Some((s, c, v)) = f(px, py) {
                    let i = row + (x - self.x0) as usize;
                    if (s as f32) < self.sdf[i] {
                        self.sdf[i] = s as f32;
                        self.col[i] = c;
                        self.aux[i] = v;
                    }
                }
            }
        }
    }

    /// A tapered capsule from `a` (radius `ra`, colour `ca`) to `b` (`rb`, `cb`), px.
    fn capsule(&mut self, a: [f64; 2], b: [f64; 2], ra: f64, rb: f64, ca: Rgb, cb: Rgb) {
        self.capsule_aux(a, b, [ra, rb], [ca, cb], [[0.0; 2]; 2]);
    }

    /// A tapered capsule from `a` to `b` (px) with radius, colour and aux values given at
    /// both ends and interpolated between them.
    pub(super) fn capsule_aux(
        &mut self,
        a: [f64; 2],
        b: [f64; 2],
        [ra, rb]: [f64; 2],
        [ca, cb]: [Rgb; 2],
        [va, vb]: [[f32; 2]; 2],
    ) {
        let rmax = ra.max(rb);
        let lo = [a[0].min(b[0]) - rmax, a[1].min(b[1]) - rmax];
        let hi = [a[0].max(b[0]) + rmax, a[1].max(b[1]) + rmax];
        let ab = [b[0] - a[0], b[1] - a[1]];
        let len2 = ab[0] * ab[0] + ab[1] * ab[1];
        self.add(lo, hi, |px, py| {
            let ap = [px - a[0], py - a[1]];
            let t = if len2 > 1e-18 {
                ((ap[0] * ab[0] + ap[1] * ab[1]) / len2).clamp(0.0, 1.0)
            } else {
                0.0
            };
            let d = (ap[0] - t * ab[0]).hypot(ap[1] - t * ab[1]);
            let s = d - (ra + t * (rb - ra));
            let tf = t as f32;
            (s < 1.0).then(|| {
                (
                    s,
                    ca.lerp(cb, tf),
                    [va[0] + (vb[0] - va[0]) * tf, va[1] + (vb[1] - va[1]) * tf],
                )
            })
        });
    }

    /// A ring of centre radius `r` and stroke width `w`, px.
    fn ring(&mut self, c: [f64; 2], r: f64, w: f64, col: Rgb) {
        let e = r + 0.5 * w;
        self.add([c[0] - e, c[1] - e], [c[0] + e, c[1] + e], |px, py| {
            let s = ((px - c[0]).hypot(py - c[1]) - r).abs() - 0.5 * w;
            (s < 1.0).then_some((s, col, [0.0; 2]))
        });
    }

    /// A convex polygon (vertices in either winding), px.
    fn convex(&mut self, pts: &[[f64; 2]], col: Rgb) {
        if pts.len() < 3 {
            return;
        }
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in pts {
            lo = [lo[0].min(p[0]), lo[1].min(p[1])];
            hi = [hi[0].max(p[0]), hi[1].max(p[1])];
        }
        // Signed area decides which side of each edge is inside.
        let mut area2 = 0.0;
        for i in 0..pts.len() {
            let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
            area2 += p[0] * q[1] - q[0] * p[1];
        }
        if area2.abs() < 1e-12 {
            return;
        }
        let sign = area2.signum();
        let edges: Vec<([f64; 2], [f64; 2])> = (0..pts.len())
            .filter_map(|i| {
                let (p, q) = (pts[i], pts[(i + 1) % pts.len()]);
                let (dx, dy) = (q[0] - p[0], q[1] - p[1]);
                let l = dx.hypot(dy);
                // Outward normal for this winding.
                (l > 1e-12).then(|| (p, [sign * dy / l, -sign * dx / l]))
            })
            .collect();
        self.add(lo, hi, |px, py| {
            let s = edges
                .iter()
                .map(|(p, n)| (px - p[0]) * n[0] + (py - p[1]) * n[1])
                .fold(f64::NEG_INFINITY, f64::max);
            (s < 1.0).then_some((s, col, [0.0; 2]))
        });
    }

    /// Paint the layer onto the canvas with the given opacity.
    fn composite(&self, canvas: &mut Canvas, opacity: f32) {
        for y in 0..self.h {
            for x in 0..self.w {
                let i = (y * self.w + x) as usize;
                let cov = (0.5 - self.sdf[i]).clamp(0.0, 1.0);
                if cov > 0.0 {
                    canvas.blend(self.x0 + x, self.y0 + y, self.col[i], cov * opacity);
                }
            }
        }
    }
}

/// An RGB picture with anti-aliased drawing, clipping and collision-aware label placement.
///
/// Coordinates are pixels (x right, y down, fractional allowed). Mapping millimetres to
/// pixels is the job of [`super::Panel`]; the canvas knows nothing of anatomy.
#[derive(Clone, Debug)]
pub struct Canvas {
    width: u32,
    height: u32,
    px: Vec<[f32; 3]>,
    clip: Rect,
    taken: Vec<Rect>,
}

impl Canvas {
    /// A canvas of `width_px × height_px` filled with `background`. Sides must be
    /// 1..=[`MAX_CANVAS_PX`] and the area at most [`MAX_CANVAS_AREA_PX`].
    pub fn new(width_px: u32, height_px: u32, background: Rgb) -> Result<Canvas> {
        for (name, v) in [("width_px", width_px), ("height_px", height_px)] {
            if v == 0 || v > MAX_CANVAS_PX {
                return Err(AnatomyError::Param {
                    name,
                    message: format!("canvas side must be 1..={MAX_CANVAS_PX} px, got {v}"),
                });
            }
        }
        if width_px as u64 * height_px as u64 > MAX_CANVAS_AREA_PX {
            return Err(AnatomyError::Param {
                name: "height_px",
                message: format!(
                    "canvas {width_px}×{height_px} px exceeds {MAX_CANVAS_AREA_PX} px; \
                     use a smaller width"
                ),
            });
        }
        Ok(Canvas {
            width: width_px,
            height: height_px,
            px: vec![[background.r, background.g, background.b]; (width_px * height_px) as usize],
            clip: Rect::from_xywh(0.0, 0.0, width_px as f64, height_px as f64),
            taken: Vec::new(),
        })
    }

    /// Width, px.
    pub fn width(&self) -> u32 {
        self.width
    }

    /// Height, px.
    pub fn height(&self) -> u32 {
        self.height
    }

    /// The whole canvas as a rectangle.
    pub fn bounds(&self) -> Rect {
        Rect::from_xywh(0.0, 0.0, self.width as f64, self.height as f64)
    }

    /// The colour of pixel `(x, y)`, `None` outside the canvas.
    pub fn pixel(&self, x: u32, y: u32) -> Option<Rgb> {
        (x < self.width && y < self.height).then(|| {
            let p = self.px[(y * self.width + x) as usize];
            Rgb::new(p[0], p[1], p[2])
        })
    }

    /// Restrict all later drawing (and label placement) to `rect` (∩ the canvas);
    /// `None` lifts the restriction.
    pub fn set_clip(&mut self, rect: Option<Rect>) {
        self.clip = match rect {
            Some(r) => r.intersection(&self.bounds()),
            None => self.bounds(),
        };
    }

    /// The current clip rectangle.
    pub fn clip(&self) -> Rect {
        self.clip
    }

    /// Blend `colour` over pixel `(x, y)` with opacity `alpha` (0–1); ignores pixels
    /// outside the clip.
    pub fn blend(&mut self, x: i32, y: i32, colour: Rgb, alpha: f32) {
        let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
        if x < 0 || y < 0 || !self.clip.contains([fx, fy]) {
            return;
        }
        let (x, y) = (x as u32, y as u32);
        if x >= self.width || y >= self.height {
            return;
        }
        let a = alpha.clamp(0.0, 1.0);
        let p = &mut self.px[(y * self.width + x) as usize];
        p[0] += (colour.r - p[0]) * a;
        p[1] += (colour.g - p[1]) * a;
        p[2] += (colour.b - p[2]) * a;
    }

    /// Multiply pixel `(x, y)` channel-wise by `factor` blended in with weight `amount`
    /// (0–1): `p ← p · (1 − amount + amount · factor)`. This is how the lumen is drawn:
    /// like X-ray attenuation, overlapping layers darken each other.
    pub fn attenuate(&mut self, x: i32, y: i32, factor: Rgb, amount: f32) {
        let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
        if x < 0 || y < 0 || !self.clip.contains([fx, fy]) {
            return;
        }
        let (x, y) = (x as u32, y as u32);
        if x >= self.width || y >= self.height {
            return;
        }
        let a = amount.clamp(0.0, 1.0);
        let p = &mut self.px[(y * self.width + x) as usize];
        p[0] *= 1.0 - a + a * factor.r;
        p[1] *= 1.0 - a + a * factor.g;
        p[2] *= 1.0 - a + a * factor.b;
    }

    /// Fill every pixel whose centre lies in `rect` (no anti-aliasing).
    pub fn fill_rect(&mut self, rect: Rect, colour: Rgb) {
        let r = rect.intersection(&self.clip);
        let xa = (r.x0 - 0.5).ceil().max(0.0) as i32;
        let ya = (r.y0 - 0.5).ceil().max(0.0) as i32;
        let xb = (r.x1 - 0.5).ceil() as i32;
        let yb = (r.y1 - 0.5).ceil() as i32;
        for y in ya..yb {
            for x in xa..xb {
                self.blend(x, y, colour, 1.0);
            }
        }
    }

    /// Copy `other` onto this canvas with its top-left corner at `(x, y)` (clipped).
    pub fn draw_canvas(&mut self, other: &Canvas, x: i32, y: i32) {
        for j in 0..other.height {
            for i in 0..other.width {
                let p = other.px[(j * other.width + i) as usize];
                self.blend(x + i as i32, y + j as i32, Rgb::new(p[0], p[1], p[2]), 1.0);
            }
        }
    }

    fn layer(&self, bounds: Rect) -> Option<SdfLayer> {
        SdfLayer::new(bounds, self.clip)
    }

    /// A straight line of `width_px` with round caps.
    pub fn line(&mut self, a: [f64; 2], b: [f64; 2], width_px: f64, colour: Rgb) {
        self.polyline(&[a, b], width_px, colour);
    }

    /// A polyline of one colour, `width_px` wide, round joins and caps.
    pub fn polyline(&mut self, points: &[[f64; 2]], width_px: f64, colour: Rgb) {
        self.polyline_gradient(points, &[colour], width_px);
    }

    /// A polyline with one colour per vertex, interpolated along each segment (for device
    /// shapes or trajectories coloured by force). Vertices beyond the end of `colours`
    /// take its last colour; an empty `colours` draws black.
    pub fn polyline_gradient(&mut self, points: &[[f64; 2]], colours: &[Rgb], width_px: f64) {
        let pts: Vec<[f64; 2]> = points
            .iter()
            .copied()
            .filter(|p| p[0].is_finite() && p[1].is_finite())
            .collect();
        if pts.is_empty() || width_px.is_nan() || width_px <= 0.0 {
            return;
        }
        let col = |i: usize| {
            colours
                .get(i)
                .or(colours.last())
                .copied()
                .unwrap_or(Rgb::BLACK)
        };
        let r = 0.5 * width_px;
        let mut bb = Rect {
            x0: f64::INFINITY,
            y0: f64::INFINITY,
            x1: f64::NEG_INFINITY,
            y1: f64::NEG_INFINITY,
        };
        for p in &pts {
            bb = Rect {
                x0: bb.x0.min(p[0]),
                y0: bb.y0.min(p[1]),
                x1: bb.x1.max(p[0]),
                y1: bb.y1.max(p[1]),
            };
        }
        let Some(mut layer) = self.layer(bb.inflate(r + 1.0)) else {
            return;
        };
        if pts.len() == 1 {
            layer.capsule(pts[0], pts[0], r, r, col(0), col(0));
        }
        for (i, w) in pts.windows(2).enumerate() {
            layer.capsule(w[0], w[1], r, r, col(i), col(i + 1));
        }
        layer.composite(self, 1.0);
    }

    /// A filled disc of `radius_px`.
    pub fn disc(&mut self, center: [f64; 2], radius_px: f64, colour: Rgb) {
        if let Some(mut l) = self.layer(Rect::from_xywh(
            center[0] - radius_px,
            center[1] - radius_px,
            2.0 * radius_px,
            2.0 * radius_px,
        )) {
            l.capsule(center, center, radius_px, radius_px, colour, colour);
            l.composite(self, 1.0);
        }
    }

    /// A circle outline of centre radius `radius_px` and stroke `width_px`.
    pub fn ring(&mut self, center: [f64; 2], radius_px: f64, width_px: f64, colour: Rgb) {
        let e = radius_px + width_px;
        if let Some(mut l) = self.layer(Rect::from_xywh(
            center[0] - e,
            center[1] - e,
            2.0 * e,
            2.0 * e,
        )) {
            l.ring(center, radius_px, width_px, colour);
            l.composite(self, 1.0);
        }
    }

    /// A filled convex polygon (vertices in order, either winding).
    pub fn convex_polygon(&mut self, points: &[[f64; 2]], colour: Rgb) {
        if points.len() < 3
            || points
                .iter()
                .any(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return;
        }
        let mut bb = Rect::from_xywh(points[0][0], points[0][1], 0.0, 0.0);
        for p in points {
            bb = Rect {
                x0: bb.x0.min(p[0]),
                y0: bb.y0.min(p[1]),
                x1: bb.x1.max(p[0]),
                y1: bb.y1.max(p[1]),
            };
        }
        if let Some(mut l) = self.layer(bb) {
            l.convex(points, colour);
            l.composite(self, 1.0);
        }
    }

    /// An arrow from `from` to `to` (the head's tip), shaft `width_px`, head `head_px` long.
    /// A zero-length arrow draws a dot.
    pub fn arrow(
        &mut self,
        from: [f64; 2],
        to: [f64; 2],
        width_px: f64,
        head_px: f64,
        colour: Rgb,
    ) {
        let (dx, dy) = (to[0] - from[0], to[1] - from[1]);
        let len = dx.hypot(dy);
        if len.is_nan() || len <= 1e-6 {
            self.disc(from, width_px.max(1.0), colour);
            return;
        }
        let (ux, uy) = (dx / len, dy / len);
        let head = head_px.min(0.6 * len).max(0.0);
        let base = [to[0] - ux * head, to[1] - uy * head];
        let half = 0.5 * head.max(width_px * 1.5);
        let Some(mut l) = self.layer(
            Rect {
                x0: from[0].min(to[0]),
                y0: from[1].min(to[1]),
                x1: from[0].max(to[0]),
                y1: from[1].max(to[1]),
            }
            .inflate(half + width_px),
        ) else {
            return;
        };
        let shaft_end = [base[0] + ux * 0.5 * head, base[1] + uy * 0.5 * head];
        let r = 0.5 * width_px;
        l.capsule(from, shaft_end, r, r, colour, colour);
        l.convex(
            &[
                to,
                [base[0] - uy * half, base[1] + ux * half],
                [base[0] + uy * half, base[1] - ux * half],
            ],
            colour,
        );
        l.composite(self, 1.0);
    }

    /// Size of `text` at `size_px`: (width, height) in px (height = ascent − descent).
    pub fn text_size(text: &str, size_px: f64) -> (f64, f64) {
        let (_, w, asc, desc) = layout(text, size_px);
        (w, asc - desc)
    }

    /// The box `text` would occupy with `style` at `pos`.
    pub fn text_rect(text: &str, pos: [f64; 2], style: &TextStyle) -> Rect {
        let (w, h) = Canvas::text_size(text, style.size_px);
        let (fx, fy) = style.anchor.fractions();
        Rect::from_xywh(pos[0] - fx * w, pos[1] - fy * h, w, h)
    }

    /// Draw `text` (one line) with its anchor at `pos`; returns the box it occupies.
    pub fn text(&mut self, pos: [f64; 2], text: &str, style: &TextStyle) -> Rect {
        let rect = Canvas::text_rect(text, pos, style);
        if text.is_empty()
            || style.size_px.is_nan()
            || style.size_px <= 0.0
            || !pos[0].is_finite()
            || !pos[1].is_finite()
        {
            return rect;
        }
        let (glyphs, _, asc, _) = layout(text, style.size_px);
        let halo_r = if style.halo.is_some() {
            (style.size_px / 7.0).max(1.5)
        } else {
            0.0
        };
        let pad = halo_r.ceil() as i32 + 2;
        let ox = rect.x0.floor() as i32 - pad;
        let oy = rect.y0.floor() as i32 - pad;
        let (fx, fy) = (rect.x0 - (ox as f64), rect.y0 - (oy as f64));
        let w = rect.width().ceil() as i32 + 2 * pad + 2;
        let h = rect.height().ceil() as i32 + 2 * pad + 2;
        let mut cov = vec![0f32; (w * h) as usize];
        let f = font();
        for g in glyphs {
            let mut g = g;
            g.position = point(g.position.x + fx as f32, asc as f32 + fy as f32);
            if let Some(og) = f.outline_glyph(g) {
                let b = og.px_bounds();
                og.draw(|gx, gy, c| {
                    let x = b.min.x as i32 + gx as i32;
                    let y = b.min.y as i32 + gy as i32;
                    if x >= 0 && y >= 0 && x < w && y < h {
                        let i = (y * w + x) as usize;
                        cov[i] = cov[i].max(c);
                    }
                });
            }
        }
        if let Some(halo) = style.halo {
            let reach = halo_r.ceil() as i32 + 1;
            let mut offs = Vec::new();
            for dy in -reach..=reach {
                for dx in -reach..=reach {
                    let wgt = (halo_r + 0.5 - (dx as f64).hypot(dy as f64)).clamp(0.0, 1.0) as f32;
                    if wgt > 0.0 {
                        offs.push((dx, dy, wgt));
                    }
                }
            }
            for y in 0..h {
                for x in 0..w {
                    let mut a = 0f32;
                    for &(dx, dy, wgt) in &offs {
                        let (xx, yy) = (x + dx, y + dy);
                        if xx >= 0 && yy >= 0 && xx < w && yy < h {
                            a = a.max(cov[(yy * w + xx) as usize] * wgt);
                        }
                    }
                    if a > 0.0 {
                        self.blend(ox + x, oy + y, halo, (a * 1.6).min(1.0) * 0.9);
                    }
                }
            }
        }
        for y in 0..h {
            for x in 0..w {
                let c = cov[(y * w + x) as usize];
                if c > 0.0 {
                    self.blend(ox + x, oy + y, style.colour, c);
                }
            }
        }
        rect
    }

    /// Mark `rect` as occupied so that [`Canvas::place_label`] keeps out of it.
    pub fn reserve(&mut self, rect: Rect) {
        self.taken.push(rect);
    }

    /// Forget all reserved rectangles.
    pub fn clear_reserved(&mut self) {
        self.taken.clear();
    }

    /// Mean darkness (1 − brightness) of the pixels in `rect`, 0–1 (0 when empty).
    pub fn darkness(&self, rect: Rect) -> f32 {
        let r = rect.intersection(&self.bounds());
        let (xa, ya) = (r.x0.floor() as u32, r.y0.floor() as u32);
        let (xb, yb) = (r.x1.ceil() as u32, r.y1.ceil() as u32);
        let mut sum = 0.0;
        let mut n = 0usize;
        for y in ya..yb.min(self.height) {
            for x in xa..xb.min(self.width) {
                let p = self.px[(y * self.width + x) as usize];
                sum += 1.0 - Rgb::new(p[0], p[1], p[2]).luma();
                n += 1;
            }
        }
        if n == 0 {
            0.0
        } else {
            sum / n as f32
        }
    }

    /// Place a label at the best of several candidate spots. Each candidate is an
    /// `(anchor, offset)` pair: the label goes at `anchor + offset`, on the side the offset
    /// points to. Candidates whose box leaves the clip or overlaps a reserved box are
    /// skipped; of the rest the one over the emptiest background wins (earlier candidates
    /// win near-ties). The label is drawn (with `style`'s halo), its box reserved, and when
    /// it sits more than one text height from its anchor a thin leader line of `leader`
    /// colour joins them. Returns the box, or `None` if no candidate fit.
    pub fn place_label(
        &mut self,
        text: &str,
        style: &TextStyle,
        candidates: &[([f64; 2], [f64; 2])],
        leader: Option<Rgb>,
    ) -> Option<Rect> {
        struct Best {
            score: f32,
            anchor: [f64; 2],
            pos: [f64; 2],
            style: TextStyle,
            rect: Rect,
        }
        let mut best: Option<Best> = None;
        for (k, (anchor, o)) in candidates.iter().enumerate() {
            let pos = [anchor[0] + o[0], anchor[1] + o[1]];
            if !(pos[0].is_finite() && pos[1].is_finite()) {
                continue;
            }
            let st = style.anchor(Anchor::away_from(*o));
            let rect = Canvas::text_rect(text, pos, &st);
            if !self.clip.contains_rect(&rect) {
                continue;
            }
            let padded = rect.inflate(1.0);
            if self.taken.iter().any(|t| t.intersects(&padded)) {
                continue;
            }
            let score = self.darkness(rect) + 0.01 * k as f32;
            if best.as_ref().is_none_or(|b| score < b.score) {
                best = Some(Best {
                    score,
                    anchor: *anchor,
                    pos,
                    style: st,
                    rect,
                });
            }
        }
        let Best {
            anchor,
            pos,
            style: st,
            rect,
            ..
        } = best?;
        if let Some(lc) = leader {
            let q = rect.closest_point(anchor);
            if (q[0] - anchor[0]).hypot(q[1] - anchor[1]) > rect.height() {
                self.line(anchor, q, 1.0, lc);
            }
        }
        self.text(pos, text, &st);
        self.taken.push(rect);
        Some(rect)
    }

    /// The picture as an 8-bit RGB image.
    pub fn to_rgb_image(&self) -> image::RgbImage {
        let mut raw = Vec::with_capacity(self.px.len() * 3);
        for p in &self.px {
            raw.extend_from_slice(&Rgb::new(p[0], p[1], p[2]).to_u8());
        }
        image::RgbImage::from_raw(self.width, self.height, raw)
            .expect("buffer length is width × height × 3 by construction")
    }

    /// Write the picture as a PNG file.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        self.to_rgb_image()
            .save_with_format(path, image::ImageFormat::Png)
            .map_err(|e| AnatomyError::io(path, image_io_error(e)))
    }
}

fn image_io_error(e: image::ImageError) -> std::io::Error {
    match e {
        image::ImageError::IoError(io) => io,
        other => std::io::Error::other(other.to_string()),
    }
}

/// Glyphs of one line of text laid out from x = 0 on the baseline y = 0, with the line's
/// advance width, ascent (> 0) and descent (< 0), px.
fn layout(text: &str, size_px: f64) -> (Vec<ab_glyph::Glyph>, f64, f64, f64) {
    let f = font();
    let scale = PxScale::from(size_px.max(0.0) as f32);
    let sf = f.as_scaled(scale);
    let mut x = 0f32;
    let mut prev = None;
    let mut glyphs = Vec::with_capacity(text.len());
    for ch in text.chars() {
        let id = sf.glyph_id(ch);
        if let Some(p) = prev {
            x += sf.kern(p, id);
        }
        glyphs.push(id.with_scale_and_position(scale, point(x, 0.0)));
        x += sf.h_advance(id);
        prev = Some(id);
    }
    (glyphs, x as f64, sf.ascent() as f64, sf.descent() as f64)
}

/// Write `frames` as a looping animated GIF, each shown for `frame_delay_ms` (stored in
/// GIF's 10 ms units). All frames must have the same size.
///
/// Colours map through one fixed 256-entry palette (64 greys and a 6×6×5 colour cube)
/// with a lookup table, so encoding costs little more than the compression: these
/// pictures are mostly grey, and per-frame palette training (NeuQuant) was ~10× slower.
pub fn save_gif(path: impl AsRef<Path>, frames: &[Canvas], frame_delay_ms: u32) -> Result<()> {
    let path = path.as_ref();
    let Some(first) = frames.first() else {
        return Err(AnatomyError::Param {
            name: "frames",
            message: "a GIF needs at least one frame".into(),
        });
    };
    if let Some(k) = frames
        .iter()
        .position(|f| f.width != first.width || f.height != first.height)
    {
        return Err(AnatomyError::Param {
            name: "frames",
            message: format!(
                "frame {k} is {}×{} px but frame 0 is {}×{} px",
                frames[k].width, frames[k].height, first.width, first.height
            ),
        });
    }
    let (palette, lut) = gif_palette();
    let gif_err = |e: gif::EncodingError| match e {
        gif::EncodingError::Io(io) => AnatomyError::io(path, io),
        other => AnatomyError::io(path, std::io::Error::other(other.to_string())),
    };
    let file = std::fs::File::create(path).map_err(|e| AnatomyError::io(path, e))?;
    let (w, h) = (first.width as u16, first.height as u16);
    let mut enc =
        gif::Encoder::new(std::io::BufWriter::new(file), w, h, palette).map_err(gif_err)?;
    enc.set_repeat(gif::Repeat::Infinite).map_err(gif_err)?;
    let delay_cs = ((frame_delay_ms as f64 / 10.0).round() as u64).min(u16::MAX as u64) as u16;
    for f in frames {
        let idx: Vec<u8> =
            f.px.iter()
                .map(|p| {
                    let [r, g, b] = Rgb::new(p[0], p[1], p[2]).to_u8();
                    lut[((r as usize >> 3) << 11) | ((g as usize >> 2) << 5) | (b as usize >> 3)]
                })
                .collect();
        let mut frame = gif::Frame::from_indexed_pixels(w, h, idx, None);
        frame.delay = delay_cs;
        enc.write_frame(&frame).map_err(gif_err)?;
    }
    Ok(())
}

/// The fixed GIF palette (RGB triples) and a 5-6-5-bit colour → palette index table.
fn gif_palette() -> &'static (Vec<u8>, Vec<u8>) {
    static PALETTE: OnceLock<(Vec<u8>, Vec<u8>)> = OnceLock::new();
    PALETTE.get_or_init(|| {
        let mut pal: Vec<[u8; 3]> = (0..64u32).map(|i| [(i * 255 / 63) as u8; 3]).collect();
        for r in 0..6u32 {
            for g in 0..6u32 {
                for b in 0..5u32 {
                    pal.push([(r * 51) as u8, (g * 51) as u8, (b * 255 / 4) as u8]);
                }
            }
        }
        pal.resize(256, [0; 3]);
        let mut lut = vec![0u8; 1 << 16];
        for (key, slot) in lut.iter_mut().enumerate() {
            // Bin representatives spread over 0–255, so black and white map exactly.
            let r = (((key >> 11) & 31) * 255 / 31) as i32;
            let g = (((key >> 5) & 63) * 255 / 63) as i32;
            let b = ((key & 31) * 255 / 31) as i32;
            let mut best = (i32::MAX, 0u8);
            for (i, c) in pal.iter().enumerate().take(244) {
                let (dr, dg, db) = (r - c[0] as i32, g - c[1] as i32, b - c[2] as i32);
                // Weights ≈ perceived brightness contribution.
                let d = 3 * dr * dr + 6 * dg * dg + db * db;
                if d < best.0 {
                    best = (d, i as u8);
                }
            }
            *slot = best.1;
        }
        (pal.concat(), lut)
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn embedded_font_parses_and_measures() {
        let _ = font();
        let (w1, h) = Canvas::text_size("R ICA", 20.0);
        let (w2, _) = Canvas::text_size("R ICA R ICA", 20.0);
        assert!(w1 > 20.0 && w1 < 100.0, "width {w1}");
        assert!(h > 15.0 && h < 30.0, "height {h}");
        assert!(w2 > 2.0 * w1, "{w2} vs {w1}");
    }

    #[test]
    fn disc_is_antialiased_and_centred() {
        let mut c = Canvas::new(40, 40, Rgb::WHITE).unwrap();
        c.disc([20.0, 20.0], 8.0, Rgb::BLACK);
        assert_eq!(c.pixel(20, 20), Some(Rgb::BLACK));
        assert_eq!(c.pixel(2, 2), Some(Rgb::WHITE));
        // A pixel whose centre is ~8 px away is partly covered.
        let edge = c.pixel(27, 20).unwrap().r; // centre 27.5 → distance 7.5
        let out = c.pixel(28, 20).unwrap().r; // centre 28.5 → distance 8.5
        assert!(edge < 0.1 && out > 0.9, "edge {edge}, out {out}");
        let half = c.pixel(20, 12).unwrap().r; // centre y 12.5 → distance 7.5
        assert!(half < 0.1);
    }

    #[test]
    fn polyline_gradient_interpolates_colours() {
        let mut c = Canvas::new(100, 20, Rgb::WHITE).unwrap();
        let red = Rgb::new(1.0, 0.0, 0.0);
        let blue = Rgb::new(0.0, 0.0, 1.0);
        c.polyline_gradient(&[[10.0, 10.0], [90.0, 10.0]], &[red, blue], 6.0);
        let a = c.pixel(10, 9).unwrap();
        let m = c.pixel(50, 9).unwrap();
        let b = c.pixel(89, 9).unwrap();
        assert!(a.r > 0.95 && a.b < 0.05);
        assert!(b.b > 0.95 && b.r < 0.05);
        assert!((m.r - 0.5).abs() < 0.05 && (m.b - 0.5).abs() < 0.05);
    }

    #[test]
    fn clip_limits_drawing() {
        let mut c = Canvas::new(40, 40, Rgb::WHITE).unwrap();
        c.set_clip(Some(Rect::from_xywh(0.0, 0.0, 20.0, 40.0)));
        c.line([0.0, 20.0], [40.0, 20.0], 4.0, Rgb::BLACK);
        assert_eq!(c.pixel(10, 20), Some(Rgb::BLACK));
        assert_eq!(c.pixel(30, 20), Some(Rgb::WHITE));
    }

    #[test]
    fn labels_do_not_overlap() {
        let mut c = Canvas::new(200, 100, Rgb::WHITE).unwrap();
        let st = TextStyle::new(12.0, Rgb::BLACK);
        let at = [100.0, 50.0];
        let offs = [
            (at, [0.0, 0.0]),
            (at, [0.0, -14.0]),
            (at, [0.0, 14.0]),
            (at, [30.0, 0.0]),
        ];
        let a = c.place_label("first", &st, &offs, None).unwrap();
        let b = c.place_label("second", &st, &offs, None).unwrap();
        assert!(!a.intersects(&b));
    }

    #[test]
    fn bad_sizes_are_errors() {
        assert!(Canvas::new(0, 10, Rgb::WHITE).is_err());
        assert!(Canvas::new(10, MAX_CANVAS_PX + 1, Rgb::WHITE).is_err());
        assert!(Canvas::new(MAX_CANVAS_PX, MAX_CANVAS_PX, Rgb::WHITE).is_err());
    }
}
