//! Panels: where a projection lands on the canvas (mm on the detector → pixels), and the
//! drawing helpers that work in millimetres (polylines, scale bar) plus the colour bar.

use glam::DVec3;

use super::canvas::{Anchor, Canvas, Rect, TextStyle};
use super::color::{Colormap, Rgb};
use super::projection::Projection;
use crate::tree::VesselTree;

/// One view on the canvas: a projection, the pixel rectangle it is drawn in, and a
/// uniform scale. Detector point `center_mm` sits at the rectangle's centre; detector y'
/// (up) maps to decreasing pixel rows.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Panel {
    /// The C-arm view.
    pub projection: Projection,
    /// The drawing area on the canvas, px.
    pub rect: Rect,
    /// Scale, px per mm on the detector.
    pub px_per_mm: f64,
    /// The detector point `[x', y']` (mm) shown at the centre of `rect`.
    pub center_mm: [f64; 2],
}

impl Panel {
    /// The panel that shows the detector box `[lo_mm, hi_mm]` as large as fits in `rect`,
    /// centred (a degenerate box is shown at 1 px/mm).
    pub fn fit(projection: Projection, lo_mm: [f64; 2], hi_mm: [f64; 2], rect: Rect) -> Panel {
        let ext = [hi_mm[0] - lo_mm[0], hi_mm[1] - lo_mm[1]];
        let sx = if ext[0] > 0.0 {
            rect.width() / ext[0]
        } else {
            f64::INFINITY
        };
        let sy = if ext[1] > 0.0 {
            rect.height() / ext[1]
        } else {
            f64::INFINITY
        };
        let s = sx.min(sy);
        Panel {
            projection,
            rect,
            px_per_mm: if s.is_finite() && s > 0.0 { s } else { 1.0 },
            center_mm: [0.5 * (lo_mm[0] + hi_mm[0]), 0.5 * (lo_mm[1] + hi_mm[1])],
        }
    }

    /// Detector coordinates (mm, y' up) to canvas pixels (y down).
    pub fn detector_to_px(&self, q_mm: [f64; 2]) -> [f64; 2] {
        let c = self.rect.center();
        [
            c[0] + (q_mm[0] - self.center_mm[0]) * self.px_per_mm,
            c[1] - (q_mm[1] - self.center_mm[1]) * self.px_per_mm,
        ]
    }

    /// Canvas pixels back to detector coordinates (mm).
    pub fn px_to_detector(&self, p_px: [f64; 2]) -> [f64; 2] {
        let c = self.rect.center();
        [
            self.center_mm[0] + (p_px[0] - c[0]) / self.px_per_mm,
            self.center_mm[1] - (p_px[1] - c[1]) / self.px_per_mm,
        ]
    }

    /// A patient point (mm, LPS) to canvas pixels.
    pub fn to_px(&self, p_mm: DVec3) -> [f64; 2] {
        self.detector_to_px(self.projection.project(p_mm))
    }

    /// A patient direction (unit-free) to a pixel-space direction (y down), scaled by
    /// `px_per_mm`: foreshortening shows as a shorter vector.
    pub fn dir_to_px(&self, v: DVec3) -> [f64; 2] {
        let q = self.projection.project_dir(v);
        [q[0] * self.px_per_mm, -q[1] * self.px_per_mm]
    }

    /// A length on the detector, mm → px.
    pub fn mm_to_px(&self, len_mm: f64) -> f64 {
        len_mm * self.px_per_mm
    }
}

/// Detector-plane bounds `(lo, hi)` of a tree's lumen (centerline ± radius), mm.
/// A tree with no points gives an empty box at the origin.
pub fn projected_bounds(tree: &VesselTree, projection: &Projection) -> ([f64; 2], [f64; 2]) {
    let mut lo = [f64::INFINITY; 2];
    let mut hi = [f64::NEG_INFINITY; 2];
    for b in &tree.branches {
        for (p, r) in b.points_mm.iter().zip(&b.radii_mm) {
            let q = projection.project(*p);
            for k in 0..2 {
                lo[k] = lo[k].min(q[k] - r);
                hi[k] = hi[k].max(q[k] + r);
            }
        }
    }
    if lo[0] > hi[0] {
        return ([0.0; 2], [0.0; 2]);
    }
    (lo, hi)
}

/// A 3D polyline (mm) drawn in `panel` with one colour per vertex (see
/// [`Canvas::polyline_gradient`]): device shapes, tip trajectories.
pub fn draw_polyline_mm(
    canvas: &mut Canvas,
    panel: &Panel,
    points_mm: &[DVec3],
    colours: &[Rgb],
    width_px: f64,
) {
    let pts: Vec<[f64; 2]> = points_mm.iter().map(|p| panel.to_px(*p)).collect();
    canvas.polyline_gradient(&pts, colours, width_px);
}

/// A 3D polyline (mm) coloured by a value per vertex through `cmap` on `[min, max]`: a
/// tip trajectory coloured by tip force, say. Pair it with [`draw_colorbar`].
#[allow(clippy::too_many_arguments)]
pub fn draw_trajectory_mm(
    canvas: &mut Canvas,
    panel: &Panel,
    points_mm: &[DVec3],
    values: &[f64],
    cmap: Colormap,
    min: f64,
    max: f64,
    width_px: f64,
) {
    let colours: Vec<Rgb> = values.iter().map(|v| cmap.map(*v, min, max)).collect();
    draw_polyline_mm(canvas, panel, points_mm, &colours, width_px);
}

/// A "nice" round number near `x` > 0: 1, 2 or 5 × 10^k, not above `x`.
pub fn nice_floor(x: f64) -> f64 {
    if !(x > 0.0 && x.is_finite()) {
        return 1.0;
    }
    let p = 10f64.powf(x.log10().floor());
    let m = x / p;
    let f = if m >= 5.0 {
        5.0
    } else if m >= 2.0 {
        2.0
    } else {
        1.0
    };
    f * p
}

/// A scale bar with its left end at `start_px`: the longest nice length (1/2/5 × 10^k mm)
/// that fits in `max_len_px`, labelled ("20 mm") below. Returns the occupied box.
pub fn draw_scale_bar(
    canvas: &mut Canvas,
    panel: &Panel,
    start_px: [f64; 2],
    max_len_px: f64,
    text: &TextStyle,
) -> Rect {
    let len_mm = nice_floor(max_len_px / panel.px_per_mm);
    let len_px = panel.mm_to_px(len_mm);
    let [x, y] = start_px;
    let th = (text.size_px / 6.0).max(2.0);
    let col = text.colour;
    canvas.fill_rect(Rect::from_xywh(x, y - 0.5 * th, len_px, th), col);
    let tick = 0.5 * text.size_px;
    canvas.fill_rect(Rect::from_xywh(x, y - tick, th * 0.6, 2.0 * tick), col);
    canvas.fill_rect(
        Rect::from_xywh(x + len_px - th * 0.6, y - tick, th * 0.6, 2.0 * tick),
        col,
    );
    let label = if len_mm >= 1.0 {
        format!("{len_mm:.0} mm")
    } else {
        format!("{len_mm} mm")
    };
    let r = canvas.text(
        [x + len_px + 0.6 * text.size_px, y],
        &label,
        &text.anchor(Anchor::Left),
    );
    Rect {
        x0: x,
        y0: (y - tick).min(r.y0),
        x1: r.x1,
        y1: (y + tick).max(r.y1),
    }
}

/// A horizontal colour bar filling `rect` (gradient of `cmap` from `min` at the left to
/// `max` at the right), with a title to its left and 3–6 round tick values below it.
/// Leave about 1.5 text heights under `rect` for the tick labels.
pub fn draw_colorbar(
    canvas: &mut Canvas,
    rect: Rect,
    cmap: Colormap,
    min: f64,
    max: f64,
    title: &str,
    text: &TextStyle,
) {
    let (x0, x1) = (rect.x0.floor() as i32, rect.x1.ceil() as i32);
    let w = (x1 - x0).max(1) as f64;
    for x in x0..x1 {
        let t = (x as f64 + 0.5 - x0 as f64) / w;
        canvas.fill_rect(
            Rect::from_xywh(x as f64, rect.y0, 1.0, rect.height()),
            cmap.at(t),
        );
    }
    let outline = Rgb::grey(0.3);
    for (a, b) in [
        ([rect.x0, rect.y0], [rect.x1, rect.y0]),
        ([rect.x1, rect.y0], [rect.x1, rect.y1]),
        ([rect.x1, rect.y1], [rect.x0, rect.y1]),
        ([rect.x0, rect.y1], [rect.x0, rect.y0]),
    ] {
        canvas.line(a, b, 1.0, outline);
    }
    canvas.text(
        [rect.x0 - 0.5 * text.size_px, rect.center()[1]],
        title,
        &text.anchor(Anchor::Right),
    );
    let span = max - min;
    if !(span > 0.0 && span.is_finite()) {
        canvas.text(
            [rect.x0, rect.y1 + 2.0],
            &format!("{min}"),
            &text.anchor(Anchor::Top),
        );
        return;
    }
    let step = nice_floor(span / 3.0);
    let first = (min / step).ceil() * step;
    let decimals = (-step.log10().floor()).max(0.0) as usize;
    let mut v = first;
    while v <= max + 1e-9 * span {
        let x = rect.x0 + (v - min) / span * rect.width();
        canvas.line([x, rect.y1], [x, rect.y1 + 3.0], 1.0, outline);
        canvas.text(
            [x, rect.y1 + 3.0],
            &format!("{v:.decimals$}"),
            &text.anchor(Anchor::Top),
        );
        v += step;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nice_floor_rounds_down_to_1_2_5() {
        assert_eq!(nice_floor(37.0), 20.0);
        assert_eq!(nice_floor(7.0), 5.0);
        assert_eq!(nice_floor(10.0), 10.0);
        assert_eq!(nice_floor(0.3), 0.2);
        assert_eq!(nice_floor(1.9), 1.0);
    }

    #[test]
    fn colorbar_runs_from_min_colour_to_max_colour() {
        let mut c = Canvas::new(300, 60, Rgb::WHITE).unwrap();
        let rect = Rect::from_xywh(100.0, 10.0, 150.0, 12.0);
        let st = TextStyle::new(10.0, Rgb::BLACK);
        draw_colorbar(
            &mut c,
            rect,
            Colormap::GreenRed,
            0.0,
            1.0,
            "tip force (N)",
            &st,
        );
        let lo = c.pixel(102, 16).unwrap();
        let hi = c.pixel(247, 16).unwrap();
        let (want_lo, want_hi) = (Colormap::GreenRed.at(0.0), Colormap::GreenRed.at(1.0));
        assert!((lo.g - want_lo.g).abs() < 0.03 && (lo.r - want_lo.r).abs() < 0.03);
        assert!((hi.r - want_hi.r).abs() < 0.03 && (hi.g - want_hi.g).abs() < 0.03);
        // The title sits left of the bar, tick labels below it.
        assert!(c.darkness(Rect::from_xywh(0.0, 10.0, 98.0, 12.0)) > 0.01);
        assert!(c.darkness(Rect::from_xywh(95.0, 25.0, 160.0, 14.0)) > 0.01);
    }

    #[test]
    fn trajectory_colours_follow_values() {
        let mut c = Canvas::new(120, 40, Rgb::WHITE).unwrap();
        let p = Panel::fit(
            Projection::anterior_posterior(),
            [0.0, -5.0],
            [30.0, 5.0],
            Rect::from_xywh(0.0, 0.0, 120.0, 40.0),
        );
        let pts = [DVec3::new(2.0, 0.0, 0.0), DVec3::new(28.0, 0.0, 0.0)];
        draw_trajectory_mm(
            &mut c,
            &p,
            &pts,
            &[0.0, 0.85],
            Colormap::GreenRed,
            0.0,
            0.85,
            4.0,
        );
        let a = p.to_px(pts[0]);
        let b = p.to_px(pts[1]);
        let ca = c.pixel(a[0] as u32, a[1] as u32).unwrap();
        let cb = c.pixel(b[0] as u32, b[1] as u32).unwrap();
        assert!(ca.g > ca.r, "low force is green: {ca:?}");
        assert!(cb.r > cb.g, "high force is red: {cb:?}");
    }

    #[test]
    fn fit_maps_box_corners_inside_and_round_trips() {
        let rect = Rect::from_xywh(100.0, 50.0, 400.0, 300.0);
        let p = Panel::fit(
            Projection::anterior_posterior(),
            [-50.0, 0.0],
            [50.0, 150.0],
            rect,
        );
        assert!((p.px_per_mm - 2.0).abs() < 1e-12); // height limits: 300 px / 150 mm
        let top = p.detector_to_px([0.0, 150.0]);
        let bottom = p.detector_to_px([0.0, 0.0]);
        assert!((top[1] - 50.0).abs() < 1e-9 && (bottom[1] - 350.0).abs() < 1e-9);
        assert!((top[0] - 300.0).abs() < 1e-9);
        let back = p.px_to_detector(p.detector_to_px([12.5, 33.0]));
        assert!((back[0] - 12.5).abs() < 1e-9 && (back[1] - 33.0).abs() < 1e-9);
    }
}
