//! Panels: where a projection lands on the canvas (mm on the detector → pixels), and the
//! drawing helpers that work in millimetres (polylines, trajectories).

use glam::DVec3;

use draw::{Canvas, Colormap, Rect, Rgb};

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
/// tip trajectory coloured by tip force, say. Pair it with [`draw::draw_colorbar`].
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

#[cfg(test)]
mod tests {
    use super::*;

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
