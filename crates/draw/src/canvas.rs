//! The canvas: an opaque RGB picture drawn with tiny-skia's anti-aliased rasteriser.
//!
//! Shapes are tiny-skia paths filled with the non-zero rule (strokes are turned into
//! outlines first), so a polyline is one path and its joints are not over-painted. The
//! clip is a rectangle, applied through a tiny-skia mask of the pixels whose centres lie
//! inside it. Pixel `(i, j)` covers `[i, i+1) × [j, j+1)`: x grows to the right, y grows
//! **down**. Colours blend as stored (sRGB-encoded values, no linearisation), as they did
//! before tiny-skia and as most plotting tools do.

use std::path::Path;

use tiny_skia::{
    FillRule, GradientStop, LineCap, LineJoin, LinearGradient, Mask, Paint, PathBuilder, Pixmap,
    PixmapPaint, Shader, SpreadMode, Stroke, Transform,
};

use crate::color::Rgb;
use crate::error::{DrawError, Result};
use crate::geom::Rect;

/// Largest accepted canvas side, px.
pub const MAX_CANVAS_PX: u32 = 8192;

/// Largest accepted canvas area, px (40 Mpx ≈ 160 MB of RGBA buffer).
pub const MAX_CANVAS_AREA_PX: u64 = 40_000_000;

/// An RGB picture with anti-aliased drawing, clipping and collision-aware label placement.
///
/// Coordinates are pixels (x right, y down, fractional allowed); mapping physical units to
/// pixels is the caller's job. Every pixel stays opaque.
///
/// ```
/// use draw::{Canvas, Rgb};
/// let mut c = Canvas::new(40, 20, Rgb::WHITE).unwrap();
/// c.polyline(&[[4.0, 10.0], [36.0, 10.0]], 3.0, Rgb::BLACK);
/// assert_eq!(c.pixel(20, 10), Some(Rgb::BLACK));
/// assert_eq!(c.pixel(20, 2), Some(Rgb::WHITE));
/// ```
#[derive(Clone)]
pub struct Canvas {
    pub(crate) pixmap: Pixmap,
    clip: Rect,
    /// The clip as a mask; `None` while the clip is the whole canvas.
    pub(crate) clip_mask: Option<Mask>,
    pub(crate) taken: Vec<Rect>,
}

impl std::fmt::Debug for Canvas {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Canvas")
            .field("width", &self.width())
            .field("height", &self.height())
            .field("clip", &self.clip)
            .field("reserved", &self.taken.len())
            .finish()
    }
}

impl Canvas {
    /// A canvas of `width_px × height_px` filled with `background`. Sides must be
    /// 1..=[`MAX_CANVAS_PX`] and the area at most [`MAX_CANVAS_AREA_PX`].
    pub fn new(width_px: u32, height_px: u32, background: Rgb) -> Result<Canvas> {
        for (name, v) in [("width_px", width_px), ("height_px", height_px)] {
            if v == 0 || v > MAX_CANVAS_PX {
                return Err(DrawError::Param {
                    name,
                    message: format!("canvas side must be 1..={MAX_CANVAS_PX} px, got {v}"),
                });
            }
        }
        if width_px as u64 * height_px as u64 > MAX_CANVAS_AREA_PX {
            return Err(DrawError::Param {
                name: "height_px",
                message: format!(
                    "canvas {width_px}×{height_px} px exceeds {MAX_CANVAS_AREA_PX} px; \
                     use a smaller width"
                ),
            });
        }
        let mut pixmap = Pixmap::new(width_px, height_px).ok_or_else(|| DrawError::Param {
            name: "width_px",
            message: format!("cannot allocate a {width_px}×{height_px} px picture"),
        })?;
        pixmap.fill(background.to_skia());
        Ok(Canvas {
            pixmap,
            clip: Rect::from_xywh(0.0, 0.0, width_px as f64, height_px as f64),
            clip_mask: None,
            taken: Vec::new(),
        })
    }

    /// Width, px.
    pub fn width(&self) -> u32 {
        self.pixmap.width()
    }

    /// Height, px.
    pub fn height(&self) -> u32 {
        self.pixmap.height()
    }

    /// The whole canvas as a rectangle.
    pub fn bounds(&self) -> Rect {
        Rect::from_xywh(0.0, 0.0, self.width() as f64, self.height() as f64)
    }

    /// The colour of pixel `(x, y)`, `None` outside the canvas.
    pub fn pixel(&self, x: u32, y: u32) -> Option<Rgb> {
        let p = self.pixmap.pixel(x, y)?;
        Some(Rgb::from_u8(p.red(), p.green(), p.blue()))
    }

    /// Restrict all later drawing (and label placement) to `rect` (∩ the canvas): the
    /// pixels whose centres lie in it. `None` lifts the restriction.
    pub fn set_clip(&mut self, rect: Option<Rect>) {
        let bounds = self.bounds();
        self.clip = rect.map_or(bounds, |r| r.intersection(&bounds));
        let (xa, ya, xb, yb) = self.pixel_span(self.clip);
        let whole = (xa, ya, xb, yb) == (0, 0, self.width() as i32, self.height() as i32);
        self.clip_mask = if whole {
            None
        } else {
            let mut m = Mask::new(self.width(), self.height())
                .expect("the canvas has a valid size, so a mask of it does");
            let w = self.width() as usize;
            for y in ya..yb {
                let row = y as usize * w;
                m.data_mut()[row + xa as usize..row + xb as usize].fill(255);
            }
            Some(m)
        };
    }

    /// The current clip rectangle.
    pub fn clip(&self) -> Rect {
        self.clip
    }

    /// Pixel index ranges `x0..x1, y0..y1` of the pixels whose centres lie in `rect`
    /// (clamped to the canvas).
    fn pixel_span(&self, rect: Rect) -> (i32, i32, i32, i32) {
        if ![rect.x0, rect.y0, rect.x1, rect.y1]
            .iter()
            .all(|v| v.is_finite())
        {
            return (0, 0, 0, 0);
        }
        let first = |v: f64| (v - 0.5).ceil().max(0.0);
        let end = |v: f64, n: u32| ((v - 0.5).ceil().min(n as f64)).max(0.0);
        let (xa, ya) = (first(rect.x0), first(rect.y0));
        let (xb, yb) = (end(rect.x1, self.width()), end(rect.y1, self.height()));
        if !(xa < xb && ya < yb) {
            return (0, 0, 0, 0);
        }
        (xa as i32, ya as i32, xb as i32, yb as i32)
    }

    /// The byte offset of pixel `(x, y)` when it lies inside the canvas and the clip.
    fn clipped_offset(&self, x: i32, y: i32) -> Option<usize> {
        let (fx, fy) = (x as f64 + 0.5, y as f64 + 0.5);
        if x < 0 || y < 0 || x >= self.width() as i32 || y >= self.height() as i32 {
            return None;
        }
        self.clip
            .contains([fx, fy])
            .then(|| 4 * (y as usize * self.width() as usize + x as usize))
    }

    /// Blend `colour` over pixel `(x, y)` with opacity `alpha` (0–1); ignores pixels
    /// outside the clip.
    pub fn blend(&mut self, x: i32, y: i32, colour: Rgb, alpha: f32) {
        let Some(i) = self.clipped_offset(x, y) else {
            return;
        };
        let a = alpha.clamp(0.0, 1.0);
        let c = colour.to_u8();
        let p = &mut self.pixmap.data_mut()[i..i + 3];
        for (pk, ck) in p.iter_mut().zip(c) {
            *pk = (*pk as f32 + (ck as f32 - *pk as f32) * a + 0.5) as u8;
        }
    }

    /// Multiply pixel `(x, y)` channel-wise by `factor` blended in with weight `amount`
    /// (0–1): `p ← p · (1 − amount + amount · factor)`. Like X-ray attenuation, overlapping
    /// layers darken each other (the vessel pictures are drawn this way).
    pub fn attenuate(&mut self, x: i32, y: i32, factor: Rgb, amount: f32) {
        let Some(i) = self.clipped_offset(x, y) else {
            return;
        };
        let a = amount.clamp(0.0, 1.0);
        let f = [factor.r, factor.g, factor.b];
        let p = &mut self.pixmap.data_mut()[i..i + 3];
        for (pk, fk) in p.iter_mut().zip(f) {
            *pk = (*pk as f32 * (1.0 - a + a * fk.clamp(0.0, 1.0)) + 0.5) as u8;
        }
    }

    /// Fill every pixel whose centre lies in `rect` (no anti-aliasing).
    pub fn fill_rect(&mut self, rect: Rect, colour: Rgb) {
        let (xa, ya, xb, yb) = self.pixel_span(rect.intersection(&self.clip));
        if xa >= xb || ya >= yb {
            return;
        }
        let Some(r) = tiny_skia::Rect::from_ltrb(xa as f32, ya as f32, xb as f32, yb as f32) else {
            return;
        };
        let mut paint = solid(colour);
        paint.anti_alias = false;
        self.pixmap
            .fill_rect(r, &paint, Transform::identity(), self.clip_mask.as_ref());
    }

    /// Copy `other` onto this canvas with its top-left corner at `(x, y)` (clipped).
    pub fn draw_canvas(&mut self, other: &Canvas, x: i32, y: i32) {
        self.pixmap.draw_pixmap(
            x,
            y,
            other.pixmap.as_ref(),
            &PixmapPaint::default(),
            Transform::identity(),
            self.clip_mask.as_ref(),
        );
    }

    /// Fill a tiny-skia path (non-zero rule) in one colour, anti-aliased and clipped.
    pub(crate) fn fill_path(&mut self, path: &tiny_skia::Path, paint: &Paint) {
        self.pixmap.fill_path(
            path,
            paint,
            FillRule::Winding,
            Transform::identity(),
            self.clip_mask.as_ref(),
        );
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
    /// take its last colour; an empty `colours` draws black. Non-finite points are skipped.
    ///
    /// The stroke's coverage is rasterised once (one path), and the colours are painted
    /// through it, so overlapping segments do not darken each other's edges.
    pub fn polyline_gradient(&mut self, points: &[[f64; 2]], colours: &[Rgb], width_px: f64) {
        let pts: Vec<(usize, [f64; 2])> = points
            .iter()
            .copied()
            .enumerate()
            .filter(|(_, p)| p[0].is_finite() && p[1].is_finite())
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
        if pts.len() == 1 {
            self.disc(pts[0].1, 0.5 * width_px, col(pts[0].0));
            return;
        }
        let Some(outline) = stroke_outline(&pts, width_px) else {
            // All points coincide: a round dot, as a round-capped stroke would be.
            self.disc(pts[0].1, 0.5 * width_px, col(pts[0].0));
            return;
        };
        let first = col(pts[0].0);
        if pts.iter().all(|(i, _)| col(*i) == first) {
            self.fill_path(&outline, &solid(first));
            return;
        }
        // Gradient: a colour field over the stroke's window, then the coverage applied.
        let b = outline.bounds();
        let win = Rect {
            x0: b.left() as f64 - 1.0,
            y0: b.top() as f64 - 1.0,
            x1: b.right() as f64 + 1.0,
            y1: b.bottom() as f64 + 1.0,
        }
        .intersection(&self.clip);
        let (x0, y0) = (win.x0.floor() as i32, win.y0.floor() as i32);
        let (w, h) = (
            (win.x1.ceil() as i32 - x0).max(0) as u32,
            (win.y1.ceil() as i32 - y0).max(0) as u32,
        );
        let (Some(mut layer), Some(mut cover)) = (Pixmap::new(w, h), Mask::new(w, h)) else {
            return; // nothing visible
        };
        let shift = Transform::from_translate(-x0 as f32, -y0 as f32);
        for win2 in pts.windows(2) {
            let ((ia, a), (ib, b)) = (win2[0], win2[1]);
            let seg = stroke_outline(&[(ia, a), (ib, b)], width_px + 2.0);
            let Some(seg) = seg else { continue };
            let (ca, cb) = (col(ia).to_skia(), col(ib).to_skia());
            let shader = LinearGradient::new(
                pt(a),
                pt(b),
                vec![GradientStop::new(0.0, ca), GradientStop::new(1.0, cb)],
                SpreadMode::Pad,
                Transform::identity(),
            )
            .unwrap_or(Shader::SolidColor(ca));
            let paint = Paint {
                shader,
                anti_alias: false,
                ..Paint::default()
            };
            layer.fill_path(&seg, &paint, FillRule::Winding, shift, None);
        }
        cover.fill_path(&outline, FillRule::Winding, true, shift);
        self.composite(x0, y0, &cover, Source::Layer(&layer), 1.0);
    }

    /// Paint through `cover` (a coverage mask of a window whose top-left pixel is
    /// `(x0, y0)`) at `opacity`, clipped: each covered pixel blends towards the source's
    /// colour by its coverage. Only covered pixels are touched, so a large, mostly empty
    /// window (a long trajectory's bounding box) costs little.
    pub(crate) fn composite(
        &mut self,
        x0: i32,
        y0: i32,
        cover: &Mask,
        source: Source<'_>,
        opacity: f32,
    ) {
        let (cw, ch) = (cover.width() as i32, cover.height() as i32);
        let win = Rect::from_xywh(x0 as f64, y0 as f64, cw as f64, ch as f64);
        let (xa, ya, xb, yb) = self.pixel_span(win.intersection(&self.clip));
        let w = self.width() as usize;
        let opacity = opacity.clamp(0.0, 1.0);
        let (solid, layer) = match source {
            Source::Solid(c) => (c.to_u8(), None),
            Source::Layer(l) => ([0; 3], Some(l)),
        };
        let data = self.pixmap.data_mut();
        for y in ya..yb {
            let crow = ((y - y0) * cw) as usize;
            let cov = &cover.data()[crow + (xa - x0) as usize..crow + (xb - x0) as usize];
            for (k, &c) in cov.iter().enumerate() {
                if c == 0 {
                    continue;
                }
                let x = xa + k as i32;
                let colour = match layer {
                    None => solid,
                    Some(l) => {
                        let i = 4 * (crow + (x - x0) as usize);
                        let p = &l.data()[i..i + 4];
                        if p[3] == 0 {
                            continue; // no colour painted here
                        }
                        [p[0], p[1], p[2]]
                    }
                };
                let a = c as f32 / 255.0 * opacity;
                let i = 4 * (y as usize * w + x as usize);
                for (pk, ck) in data[i..i + 3].iter_mut().zip(colour) {
                    *pk = (*pk as f32 + (ck as f32 - *pk as f32) * a + 0.5) as u8;
                }
            }
        }
    }

    /// A filled disc of `radius_px`.
    pub fn disc(&mut self, center: [f64; 2], radius_px: f64, colour: Rgb) {
        if !(radius_px > 0.0 && center[0].is_finite() && center[1].is_finite()) {
            return;
        }
        let mut pb = PathBuilder::new();
        push_circle(&mut pb, center, radius_px, false);
        if let Some(p) = pb.finish() {
            self.fill_path(&p, &solid(colour));
        }
    }

    /// A circle outline of centre radius `radius_px` and stroke `width_px`.
    pub fn ring(&mut self, center: [f64; 2], radius_px: f64, width_px: f64, colour: Rgb) {
        if !(radius_px > 0.0 && width_px > 0.0 && center[0].is_finite() && center[1].is_finite()) {
            return;
        }
        let mut pb = PathBuilder::new();
        push_circle(&mut pb, center, radius_px + 0.5 * width_px, false);
        let inner = radius_px - 0.5 * width_px;
        if inner > 0.0 {
            push_circle(&mut pb, center, inner, true); // the opposite winding: a hole
        }
        if let Some(p) = pb.finish() {
            self.fill_path(&p, &solid(colour));
        }
    }

    /// A filled polygon (vertices in order, either winding; self-intersections are filled
    /// by the non-zero rule). Fewer than three or non-finite vertices draw nothing.
    pub fn polygon(&mut self, points: &[[f64; 2]], colour: Rgb) {
        if points.len() < 3
            || points
                .iter()
                .any(|p| !(p[0].is_finite() && p[1].is_finite()))
        {
            return;
        }
        let mut pb = PathBuilder::new();
        pb.move_to(points[0][0] as f32, points[0][1] as f32);
        for p in &points[1..] {
            pb.line_to(p[0] as f32, p[1] as f32);
        }
        pb.close();
        if let Some(p) = pb.finish() {
            self.fill_path(&p, &solid(colour));
        }
    }

    /// An arrow from `from` to `to` (the head's tip), shaft `width_px`, head `head_px` long:
    /// one polygon (shaft and head), so the join is not over-painted. A zero-length arrow
    /// draws a dot.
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
        let r = 0.5 * width_px.max(0.0);
        let side = |p: [f64; 2], d: f64| [p[0] - uy * d, p[1] + ux * d];
        self.polygon(
            &[
                side(from, r),
                side(base, r),
                side(base, half),
                to,
                side(base, -half),
                side(base, -r),
                side(from, -r),
            ],
            colour,
        );
    }

    /// The picture as 8-bit RGB bytes, row by row from the top.
    pub fn to_rgb8(&self) -> Vec<u8> {
        let mut raw = Vec::with_capacity(self.pixmap.data().len() / 4 * 3);
        for p in self.pixmap.data().chunks_exact(4) {
            raw.extend_from_slice(&p[..3]);
        }
        raw
    }

    /// Write the picture as an RGB PNG file.
    pub fn save_png(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let file = std::fs::File::create(path).map_err(|e| DrawError::io(path, e))?;
        let mut enc = png::Encoder::new(std::io::BufWriter::new(file), self.width(), self.height());
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        // Fast deflate (fdeflate) with adaptive filters: as `image` wrote these pictures
        // before, a few times quicker than zlib's default level for a few % larger files.
        enc.set_compression(png::Compression::Fast);
        let png_err = |e: png::EncodingError| match e {
            png::EncodingError::IoError(io) => DrawError::io(path, io),
            other => DrawError::io(path, std::io::Error::other(other.to_string())),
        };
        let mut writer = enc.write_header().map_err(png_err)?;
        writer.write_image_data(&self.to_rgb8()).map_err(png_err)?;
        writer.finish().map_err(png_err)
    }
}

/// Where [`Canvas::composite`] takes its colour from.
pub(crate) enum Source<'a> {
    /// One colour.
    Solid(Rgb),
    /// A colour field of the window's size (opaque where painted).
    Layer(&'a Pixmap),
}

/// A solid, anti-aliased paint.
pub(crate) fn solid(colour: Rgb) -> Paint<'static> {
    let mut paint = Paint::default();
    paint.set_color(colour.to_skia());
    paint
}

/// Add a circle to `pb` as a polygon fine enough that it departs from the circle by less
/// than 1/100 px, its vertices pushed out so that its area is the circle's. (tiny-skia's
/// own curve flattening leaves small circles about 2 % short of their area.)
fn push_circle(pb: &mut PathBuilder, c: [f64; 2], r: f64, reverse: bool) {
    const SAGITTA_PX: f64 = 0.01;
    let step = (1.0 - (SAGITTA_PX / r).min(1.0)).acos();
    let n = ((std::f64::consts::PI / step).ceil() as usize).clamp(8, 4096);
    let da = std::f64::consts::TAU / n as f64;
    let rv = r * (da / da.sin()).sqrt();
    for k in 0..n {
        let a = if reverse {
            -(k as f64) * da
        } else {
            k as f64 * da
        };
        let (x, y) = ((c[0] + rv * a.cos()) as f32, (c[1] + rv * a.sin()) as f32);
        if k == 0 {
            pb.move_to(x, y);
        } else {
            pb.line_to(x, y);
        }
    }
    pb.close();
}

fn pt(p: [f64; 2]) -> tiny_skia::Point {
    tiny_skia::Point::from_xy(p[0] as f32, p[1] as f32)
}

/// The fill outline of a polyline (indexed points) stroked `width` wide with round joins
/// and caps; `None` when it has no area.
fn stroke_outline(pts: &[(usize, [f64; 2])], width: f64) -> Option<tiny_skia::Path> {
    let mut pb = PathBuilder::new();
    let (_, p0) = pts[0];
    pb.move_to(p0[0] as f32, p0[1] as f32);
    for (_, p) in &pts[1..] {
        pb.line_to(p[0] as f32, p[1] as f32);
    }
    let stroke = Stroke {
        width: width as f32,
        line_cap: LineCap::Round,
        line_join: LineJoin::Round,
        ..Stroke::default()
    };
    pb.finish()?.stroke(&stroke, 1.0)
}
