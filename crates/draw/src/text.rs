//! Text: one-line labels in DejaVu Sans (a 36 KB subset compiled in, see
//! `crates/draw/assets/`), so pictures look the same on every machine and need no system
//! font libraries, plus collision-aware label placement.
//!
//! ab_glyph lays the glyphs out (advances, kerning) and computes their exact area coverage;
//! the optional halo is the glyph outlines stroked by tiny-skia. Both are coverage masks
//! painted onto the canvas within the clip.

use std::sync::OnceLock;

use ab_glyph::{point, Font, FontRef, Glyph, OutlineCurve, PxScale, ScaleFont};
use tiny_skia::{FillRule, Mask, PathBuilder, Stroke, Transform};

use crate::canvas::{Canvas, Source};
use crate::color::Rgb;
use crate::geom::{Anchor, Rect};

static FONT_BYTES: &[u8] = include_bytes!("../assets/DejaVuSans-subset.ttf");

fn font() -> &'static FontRef<'static> {
    static FONT: OnceLock<FontRef<'static>> = OnceLock::new();
    FONT.get_or_init(|| {
        FontRef::try_from_slice(FONT_BYTES).expect("the embedded font parses (checked by a test)")
    })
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

impl Canvas {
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
        // A window around the text box, with room for the halo and the glyphs' overhang.
        let pad = halo_r.ceil() as i32 + 2;
        let ox = rect.x0.floor() as i32 - pad;
        let oy = rect.y0.floor() as i32 - pad;
        let w = (rect.width().ceil() as i32 + 2 * pad + 2) as u32;
        let h = (rect.height().ceil() as i32 + 2 * pad + 2) as u32;
        // The baseline origin inside the window.
        let origin = [
            (rect.x0 - ox as f64) as f32,
            (rect.y0 - oy as f64 + asc) as f32,
        ];
        if let Some(halo) = style.halo {
            if let Some(mut cover) = Mask::new(w, h) {
                let stroke = Stroke {
                    width: (2.0 * halo_r) as f32,
                    line_join: tiny_skia::LineJoin::Round,
                    ..Stroke::default()
                };
                // Each contour stroked on its own: the mask accumulates, so a glyph's outer
                // contour and its hole (opposite windings) never cancel.
                for contour in contours(&glyphs, origin) {
                    if let Some(band) = contour.stroke(&stroke, 1.0) {
                        cover.fill_path(&band, FillRule::Winding, true, Transform::identity());
                    }
                }
                self.composite(ox, oy, &cover, Source::Solid(halo), 0.9);
            }
        }
        if let Some(mut cover) = Mask::new(w, h) {
            let f = font();
            let data = cover.data_mut();
            for g in glyphs {
                let mut g = g;
                g.position = point(g.position.x + origin[0], origin[1]);
                if let Some(og) = f.outline_glyph(g) {
                    let b = og.px_bounds();
                    og.draw(|gx, gy, c| {
                        let x = b.min.x as i32 + gx as i32;
                        let y = b.min.y as i32 + gy as i32;
                        if x >= 0 && y >= 0 && x < w as i32 && y < h as i32 {
                            let i = (y * w as i32 + x) as usize;
                            let v = (c.clamp(0.0, 1.0) * 255.0).round() as u8;
                            data[i] = data[i].max(v);
                        }
                    });
                }
            }
            self.composite(ox, oy, &cover, Source::Solid(style.colour), 1.0);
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
        if !(r.width() > 0.0 && r.height() > 0.0) {
            return 0.0;
        }
        let (xa, ya) = (r.x0.floor() as usize, r.y0.floor() as usize);
        let (w, h) = (self.width() as usize, self.height() as usize);
        let (xb, yb) = ((r.x1.ceil() as usize).min(w), (r.y1.ceil() as usize).min(h));
        let data = self.pixmap.data();
        // Brightness is linear in the channels: sum them, weigh once.
        let mut sum = [0u64; 3];
        for y in ya..yb {
            let row = &data[4 * (y * w + xa)..4 * (y * w + xb)];
            for p in row.chunks_exact(4) {
                sum[0] += p[0] as u64;
                sum[1] += p[1] as u64;
                sum[2] += p[2] as u64;
            }
        }
        let n = (yb.saturating_sub(ya) * xb.saturating_sub(xa)) as f32;
        if n == 0.0 {
            return 0.0;
        }
        let mean = Rgb::new(sum[0] as f32, sum[1] as f32, sum[2] as f32);
        1.0 - mean.luma() / (255.0 * n)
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
            if !self.clip().contains_rect(&rect) {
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
}

/// Glyphs of one line of text laid out from x = 0 on the baseline y = 0, with the line's
/// advance width, ascent (> 0) and descent (< 0), px.
fn layout(text: &str, size_px: f64) -> (Vec<Glyph>, f64, f64, f64) {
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

/// The glyphs' outline contours as closed tiny-skia paths, with the baseline origin at
/// `origin` (px, y down).
fn contours(glyphs: &[Glyph], origin: [f32; 2]) -> Vec<tiny_skia::Path> {
    let f = font();
    let mut out = Vec::new();
    for g in glyphs {
        let Some(outline) = f.outline(g.id) else {
            continue;
        };
        let sf = f.as_scaled(g.scale);
        let (hx, vy) = (sf.h_scale_factor(), sf.v_scale_factor());
        let (gx, gy) = (origin[0] + g.position.x, origin[1] + g.position.y);
        let map = |p: &ab_glyph::Point| (gx + p.x * hx, gy - p.y * vy);
        let mut pb = PathBuilder::new();
        let mut last: Option<(f32, f32)> = None;
        for c in &outline.curves {
            let start = match c {
                OutlineCurve::Line(p0, _)
                | OutlineCurve::Quad(p0, _, _)
                | OutlineCurve::Cubic(p0, _, _, _) => map(p0),
            };
            let joined = last.is_some_and(|l| (l.0 - start.0).abs() + (l.1 - start.1).abs() < 1e-3);
            if !joined {
                if last.is_some() {
                    pb.close();
                    out.extend(pb.finish());
                    pb = PathBuilder::new();
                }
                pb.move_to(start.0, start.1);
            }
            last = Some(match c {
                OutlineCurve::Line(_, p1) => {
                    let e = map(p1);
                    pb.line_to(e.0, e.1);
                    e
                }
                OutlineCurve::Quad(_, p1, p2) => {
                    let (c1, e) = (map(p1), map(p2));
                    pb.quad_to(c1.0, c1.1, e.0, e.1);
                    e
                }
                OutlineCurve::Cubic(_, p1, p2, p3) => {
                    let (c1, c2, e) = (map(p1), map(p2), map(p3));
                    pb.cubic_to(c1.0, c1.1, c2.0, c2.1, e.0, e.1);
                    e
                }
            });
        }
        if last.is_some() {
            pb.close();
            out.extend(pb.finish());
        }
    }
    out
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
    fn glyph_contours_are_closed_paths_inside_the_text_box() {
        let (glyphs, w, asc, desc) = layout("gOB", 30.0);
        let paths = contours(&glyphs, [0.0, asc as f32]);
        // g: 2 contours, O: 2, B: 3.
        assert_eq!(paths.len(), 7);
        for p in &paths {
            let b = p.bounds();
            assert!(b.left() >= -1.0 && b.right() as f64 <= w + 1.0, "{b:?}");
            assert!(
                b.top() >= -1.0 && b.bottom() as f64 <= asc - desc + 1.0,
                "{b:?}"
            );
        }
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
}
