//! The fluoroscopy projection: how 3D tracking points become image coordinates (x', y').
//!
//! Why here and why orthographic: the agent sees only what a fluoroscope shows, which is a
//! 2D projection of the devices; a parallel (orthographic) projection keeps millimetres as
//! millimetres in the image plane, so speeds and curvatures look the same in every case.
//! The C-arm angles are the clinical ones (LAO/RAO, cranial/caudal).

use anatomy::Projection;
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{EnvError, Result};

/// C-arm orientation, in degrees for config files; the geometry is anatomy's
/// [`anatomy::Projection`] (its module documents the display convention), so observations
/// and pictures use the same projection. Both angles 0 is the anterior–posterior view, which
/// keeps (x, z): x' = x (toward the patient's left is image right), y' = z (superior is up);
/// `lao_deg = 90` is the left lateral view, keeping (y, z).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ProjectionParams {
    /// Left anterior oblique angle, degrees (negative = right anterior oblique), in
    /// [−180, 180]. Default: 0.
    pub lao_deg: f64,
    /// Cranial angulation, degrees (negative = caudal), in (−90, 90). Default: 0.
    pub cranial_deg: f64,
}

impl Default for ProjectionParams {
    fn default() -> Self {
        ProjectionParams::anterior_posterior()
    }
}

impl ProjectionParams {
    /// The anterior–posterior view (both angles 0).
    pub fn anterior_posterior() -> Self {
        ProjectionParams {
            lao_deg: 0.0,
            cranial_deg: 0.0,
        }
    }

    /// A rotated C-arm view.
    pub fn c_arm(lao_deg: f64, cranial_deg: f64) -> Self {
        ProjectionParams {
            lao_deg,
            cranial_deg,
        }
    }

    pub(crate) fn validate(&self) -> Result<()> {
        if !(self.lao_deg.is_finite() && self.lao_deg.abs() <= 180.0) {
            return Err(EnvError::param(
                "projection.lao_deg",
                format!("must be in [−180, 180], is {}", self.lao_deg),
            ));
        }
        if !(self.cranial_deg.is_finite() && self.cranial_deg.abs() < 90.0) {
            return Err(EnvError::param(
                "projection.cranial_deg",
                format!("must be in (−90, 90), is {}", self.cranial_deg),
            ));
        }
        Ok(())
    }

    /// The same view as anatomy's render layer sees it.
    pub fn to_projection(&self) -> Projection {
        Projection::c_arm(self.lao_deg.to_radians(), self.cranial_deg.to_radians())
    }

    /// Project a world point (mm) to image coordinates (x', y') in mm.
    pub fn project(&self, p_mm: DVec3) -> [f64; 2] {
        self.to_projection().project(p_mm)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anterior_posterior_keeps_x_and_z() {
        let p = ProjectionParams::anterior_posterior();
        let q = p.project(DVec3::new(3.0, -7.0, 11.0));
        assert!(
            (q[0] - 3.0).abs() < 1e-12 && (q[1] - 11.0).abs() < 1e-12,
            "{q:?}"
        );
    }

    #[test]
    fn lao_90_is_lateral_and_axes_are_orthonormal() {
        let p = ProjectionParams::c_arm(90.0, 0.0);
        let q = p.project(DVec3::new(3.0, -7.0, 11.0));
        // The left lateral view keeps (y, z).
        assert!(
            (q[0] + 7.0).abs() < 1e-12 && (q[1] - 11.0).abs() < 1e-12,
            "{q:?}"
        );
        for (a, b) in [(30.0, 20.0), (-45.0, -25.0), (170.0, 80.0)] {
            let (u, v, d) = ProjectionParams::c_arm(a, b).to_projection().axes();
            for w in [u, v, d] {
                assert!((w.length() - 1.0).abs() < 1e-12);
            }
            assert!(u.dot(v).abs() < 1e-12 && u.dot(d).abs() < 1e-12 && v.dot(d).abs() < 1e-12);
            // Points along the viewing direction project to the same image point.
            let p = DVec3::new(1.0, 2.0, 3.0);
            let a2 = ProjectionParams::c_arm(a, b).project(p);
            let b2 = ProjectionParams::c_arm(a, b).project(p + 17.0 * d);
            assert!((a2[0] - b2[0]).abs() < 1e-9 && (a2[1] - b2[1]).abs() < 1e-9);
        }
    }

    #[test]
    fn cranial_tilt_foreshortens_vertical_distances() {
        // A 10 mm vertical segment seen with 60° cranial tilt appears 10·cos 60° = 5 mm long.
        let p = ProjectionParams::c_arm(0.0, 60.0);
        let a = p.project(DVec3::ZERO);
        let b = p.project(DVec3::new(0.0, 0.0, 10.0));
        assert!(((b[1] - a[1]).abs() - 5.0).abs() < 1e-9);
        assert!(ProjectionParams::c_arm(0.0, 90.0).validate().is_err());
        assert!(ProjectionParams::c_arm(f64::NAN, 0.0).validate().is_err());
    }
}
