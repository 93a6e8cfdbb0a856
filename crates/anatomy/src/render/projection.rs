//! C-arm projections: how a 3D point in the patient (LPS, mm) lands on the detector.
//!
//! A projection is a C-arm pose given by two angles, so a stored projection can never be
//! a non-orthonormal frame. The model is a **parallel** projection (source at infinity):
//! sizes do not depend on depth, so millimetres on the detector are millimetres in the
//! patient. A perspective source–detector model can be added later as a separate field.
//!
//! **Display convention** (radiological, as on a fluoroscopy monitor):
//! - Anterior–posterior (AP, `lao = 0, cranial = 0`): the viewer faces the patient, looking
//!   along +y (anterior → posterior). Image x' (to the viewer's right) = patient +x (patient
//!   left), image y' (up) = patient +z (superior). So the patient's right is on the
//!   viewer's **left**, and AP keeps (x, z): x' = x, y' = z.
//! - Lateral (`lao = 90°`): the detector on the patient's left, the viewer looking along −x
//!   (from the patient's left toward the right). Image x' = patient +y (posterior), y' = +z:
//!   the face (anterior) is on the viewer's **left**, and lateral keeps (y, z): x' = y, y' = z.
//! - LAO/RAO (`lao_rad`): rotation about the patient's long axis (+z). Positive is LAO: the
//!   detector swings from anterior toward the patient's left; negative is RAO. `c_arm(90°, 0)`
//!   is the left lateral above, `c_arm(−90°, 0)` the right lateral (x' = −y).
//! - Cranial/caudal (`cranial_rad`): tilt of the detector toward the head (positive, cranial)
//!   or the feet (negative, caudal), about the image's x' axis after the LAO/RAO rotation.

use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A parallel C-arm projection onto the detector plane (see the module doc for the axes).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Projection {
    /// LAO (positive) / RAO (negative) angle, rad. 0 = AP, π/2 = left lateral.
    pub lao_rad: f64,
    /// Cranial (positive) / caudal (negative) angle, rad.
    pub cranial_rad: f64,
}

impl Default for Projection {
    fn default() -> Self {
        Projection::anterior_posterior()
    }
}

impl Projection {
    /// The anterior–posterior view: x' = x (patient left to the viewer's right), y' = z.
    pub fn anterior_posterior() -> Self {
        Projection {
            lao_rad: 0.0,
            cranial_rad: 0.0,
        }
    }

    /// The left lateral view (detector on the patient's left): x' = y (posterior to the
    /// viewer's right, face on the left), y' = z. Same as `c_arm(π/2, 0)`.
    pub fn lateral() -> Self {
        Projection {
            lao_rad: std::f64::consts::FRAC_PI_2,
            cranial_rad: 0.0,
        }
    }

    /// A rotated C-arm view: `lao_rao_rad` > 0 is LAO, < 0 RAO; `cranial_caudal_rad` > 0
    /// is cranial, < 0 caudal. `c_arm(0, 0)` is AP.
    pub fn c_arm(lao_rao_rad: f64, cranial_caudal_rad: f64) -> Self {
        Projection {
            lao_rad: lao_rao_rad,
            cranial_rad: cranial_caudal_rad,
        }
    }

    /// The detector frame in patient coordinates: (image x' axis, image y' axis, viewing
    /// direction from the viewer into the patient). Orthonormal and right-handed in the
    /// sense `view × up = right`.
    pub fn axes(&self) -> (DVec3, DVec3, DVec3) {
        let (sa, ca) = self.lao_rad.sin_cos();
        let (sc, cc) = self.cranial_rad.sin_cos();
        // LAO/RAO: rotate the AP frame (right +x, up +z, view +y) about +z.
        let right = DVec3::new(ca, sa, 0.0);
        let view_flat = DVec3::new(-sa, ca, 0.0);
        // Cranial/caudal: tilt about `right`; the detector (opposite the view) moves to +z.
        let view = view_flat * cc - DVec3::Z * sc;
        let up = DVec3::Z * cc + view_flat * sc;
        (right, up, view)
    }

    /// Image x' axis (to the viewer's right on the monitor), unit vector in LPS.
    pub fn right(&self) -> DVec3 {
        self.axes().0
    }

    /// Image y' axis (up on the monitor), unit vector in LPS.
    pub fn up(&self) -> DVec3 {
        self.axes().1
    }

    /// Viewing direction (from the viewer/detector into the patient), unit vector in LPS.
    pub fn view_dir(&self) -> DVec3 {
        self.axes().2
    }

    /// Project a point (mm, LPS) to detector coordinates `[x', y']` in mm (parallel
    /// projection through the world origin; y' points up).
    pub fn project(&self, p_mm: DVec3) -> [f64; 2] {
        let (r, u, _) = self.axes();
        [r.dot(p_mm), u.dot(p_mm)]
    }

    /// Depth of a point along the viewing direction, mm (larger is farther from the viewer).
    pub fn depth_mm(&self, p_mm: DVec3) -> f64 {
        self.view_dir().dot(p_mm)
    }

    /// Project a direction (no translation): the in-plane part of `v`, `[x', y']`.
    pub fn project_dir(&self, v: DVec3) -> [f64; 2] {
        self.project(v)
    }

    /// Short name: "AP", "lateral", or e.g. "LAO 30° CRA 15°".
    pub fn name(&self) -> String {
        let eps = 1e-9;
        let lao_deg = self.lao_rad.to_degrees();
        let cra_deg = self.cranial_rad.to_degrees();
        if self.cranial_rad.abs() < eps {
            if self.lao_rad.abs() < eps {
                return "AP".into();
            }
            if (self.lao_rad - std::f64::consts::FRAC_PI_2).abs() < eps {
                return "lateral".into();
            }
        }
        let mut s = String::new();
        if lao_deg.abs() >= 0.05 {
            let side = if lao_deg > 0.0 { "LAO" } else { "RAO" };
            s.push_str(&format!("{side} {:.0}°", lao_deg.abs()));
        }
        if cra_deg.abs() >= 0.05 {
            if !s.is_empty() {
                s.push(' ');
            }
            let side = if cra_deg > 0.0 { "CRA" } else { "CAU" };
            s.push_str(&format!("{side} {:.0}°", cra_deg.abs()));
        }
        if s.is_empty() {
            s.push_str("AP");
        }
        s
    }

    /// Patient-direction letters at the image edges: `[left, right, top, bottom]`, each the
    /// anatomical direction (R/L, A/P, S/I) that the edge's axis is closest to, e.g.
    /// `["R", "L", "S", "I"]` for AP and `["A", "P", "S", "I"]` for the left lateral.
    pub fn edge_letters(&self) -> [&'static str; 4] {
        fn letters(v: DVec3) -> (&'static str, &'static str) {
            // (letter toward -v, letter toward +v)
            let a = v.abs();
            if a.x >= a.y && a.x >= a.z {
                if v.x > 0.0 {
                    ("R", "L")
                } else {
                    ("L", "R")
                }
            } else if a.y >= a.z {
                if v.y > 0.0 {
                    ("A", "P")
                } else {
                    ("P", "A")
                }
            } else if v.z > 0.0 {
                ("I", "S")
            } else {
                ("S", "I")
            }
        }
        let (r, u, _) = self.axes();
        let (left, right) = letters(r);
        let (bottom, top) = letters(u);
        [left, right, top, bottom]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axes_are_orthonormal_and_right_handed() {
        for (a, c) in [(0.0, 0.0), (0.3, 0.0), (-1.1, 0.4), (2.0, -0.7)] {
            let (r, u, v) = Projection::c_arm(a, c).axes();
            for w in [r, u, v] {
                assert!((w.length() - 1.0).abs() < 1e-12);
            }
            assert!(r.dot(u).abs() < 1e-12 && r.dot(v).abs() < 1e-12 && u.dot(v).abs() < 1e-12);
            assert!((v.cross(u) - r).length() < 1e-12);
        }
    }

    #[test]
    fn names() {
        assert_eq!(Projection::anterior_posterior().name(), "AP");
        assert_eq!(Projection::lateral().name(), "lateral");
        assert_eq!(
            Projection::c_arm(30f64.to_radians(), -15f64.to_radians()).name(),
            "LAO 30° CAU 15°"
        );
        assert_eq!(Projection::c_arm(-0.5, 0.0).name(), "RAO 29°");
    }
}
