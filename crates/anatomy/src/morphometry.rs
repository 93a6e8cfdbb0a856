//! Morphometry: the numbers the paper's Table 1 reports, computed from the geometry.
//!
//! Why: the built-in cases must match Table 1 *as measured*, not as declared, and imported
//! cases deserve the same description. Definitions follow the paper (after Lahlouh 2023):
//! tortuosity is the geodesic (polyline) length of the whole ICA branch, cervical origin to
//! terminus, divided by the euclidean distance between its first and last centerline points;
//! the radius "at origin" is the first radius of the branch (ICA: at its cervical origin;
//! MCA: at the first point of the M1).

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::case::Case;
use crate::tree::{Artery, Branch, BranchEnd, Side, VesselTree};

/// Arc length over which branch directions at the ICA terminus are measured, mm.
///
/// The angle between two vessels at a bifurcation is measured between chords of this
/// length (the way it is read off angiograms), not between the first tangents.
pub const ANGLE_CHORD_MM: f64 = 10.0;

/// Table 1 quantities of one case plus a few extra measures; `None` where the case lacks
/// the vessel (e.g. an imported case with one side only).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Morphometry {
    /// Case name.
    pub case: String,
    /// Right ICA tortuosity: geodesic length / end-to-end distance (dimensionless, ≥ 1).
    pub rica_tortuosity: Option<f64>,
    /// Left ICA tortuosity (dimensionless, ≥ 1).
    pub lica_tortuosity: Option<f64>,
    /// Right ICA radius at its cervical origin, mm.
    pub rica_radius_mm: Option<f64>,
    /// Right MCA (M1) radius at its origin, mm.
    pub rmca_radius_mm: Option<f64>,
    /// Left ICA radius at its cervical origin, mm.
    pub lica_radius_mm: Option<f64>,
    /// Left MCA (M1) radius at its origin, mm.
    pub lmca_radius_mm: Option<f64>,
    /// Right ICA centerline length, mm.
    pub rica_length_mm: Option<f64>,
    /// Left ICA centerline length, mm.
    pub lica_length_mm: Option<f64>,
    /// Right M1 centerline length, mm.
    pub rm1_length_mm: Option<f64>,
    /// Left M1 centerline length, mm.
    pub lm1_length_mm: Option<f64>,
    /// Right ICA–MCA angle at the terminus (between [`ANGLE_CHORD_MM`] chords), degrees.
    pub r_ica_mca_angle_deg: Option<f64>,
    /// Left ICA–MCA angle at the terminus, degrees.
    pub l_ica_mca_angle_deg: Option<f64>,
    /// Right ICA–ACA (A1) angle at the terminus, degrees.
    pub r_ica_aca_angle_deg: Option<f64>,
    /// Left ICA–ACA (A1) angle at the terminus, degrees.
    pub l_ica_aca_angle_deg: Option<f64>,
    /// Right total bifurcation angle (between the M1 and A1 chords), degrees.
    pub r_mca_aca_angle_deg: Option<f64>,
    /// Left total bifurcation angle (between the M1 and A1 chords), degrees.
    pub l_mca_aca_angle_deg: Option<f64>,
}

impl Morphometry {
    /// The ICA tortuosity on `side`.
    pub fn ica_tortuosity(&self, side: Side) -> Option<f64> {
        match side {
            Side::Right => self.rica_tortuosity,
            Side::Left => self.lica_tortuosity,
        }
    }

    /// The ICA origin radius on `side`, mm.
    pub fn ica_radius_mm(&self, side: Side) -> Option<f64> {
        match side {
            Side::Right => self.rica_radius_mm,
            Side::Left => self.lica_radius_mm,
        }
    }

    /// The MCA origin radius on `side`, mm.
    pub fn mca_radius_mm(&self, side: Side) -> Option<f64> {
        match side {
            Side::Right => self.rmca_radius_mm,
            Side::Left => self.lmca_radius_mm,
        }
    }
}

/// Tortuosity of a polyline: its length divided by the distance between its end points.
/// `None` for fewer than two points or coincident end points.
pub fn tortuosity(points_mm: &[DVec3]) -> Option<f64> {
    if points_mm.len() < 2 {
        return None;
    }
    let chord = points_mm[0].distance(points_mm[points_mm.len() - 1]);
    if chord <= 1e-9 {
        return None;
    }
    let len: f64 = points_mm.windows(2).map(|w| w[0].distance(w[1])).sum();
    Some(len / chord)
}

/// Unit direction of the chord over the first (`from_end == false`) or last `arc_mm` of a
/// branch, pointing away from the terminus for the first part and toward it for the last.
fn chord_direction(b: &Branch, arc_mm: f64, from_end: bool) -> Option<DVec3> {
    let len = b.length_mm();
    let d = if from_end {
        let (p, _) = b.sample((len - arc_mm).max(0.0));
        *b.points_mm.last()? - p
    } else {
        b.sample(arc_mm.min(len)).0 - b.points_mm[0]
    };
    let d = d.normalize_or_zero();
    (d != DVec3::ZERO).then_some(d)
}

/// Angle (degrees) between the ICA's last [`ANGLE_CHORD_MM`] and the first
/// [`ANGLE_CHORD_MM`] of `artery` leaving the ICA end on `side`; 0° means straight on.
fn terminus_angle_deg(tree: &VesselTree, side: Side, artery: Artery) -> Option<f64> {
    let ica = tree.find_one(Artery::Ica, side)?;
    let child = tree.find_one(artery, side)?;
    let ib = &tree.branches[ica];
    let cb = &tree.branches[child];
    // The child must start at the ICA end (a joint says so); otherwise there is no terminus angle.
    let attached = tree.joints.iter().any(|j| {
        j.branch == child
            && j.end == BranchEnd::Start
            && j.host == ica
            && j.host_point + 1 == ib.len()
    });
    if !attached {
        return None;
    }
    let a = chord_direction(ib, ANGLE_CHORD_MM, true)?;
    let c = chord_direction(cb, ANGLE_CHORD_MM, false)?;
    Some(a.dot(c).clamp(-1.0, 1.0).acos().to_degrees())
}

/// Angle (degrees) between the first [`ANGLE_CHORD_MM`] chords of the M1 and the A1 on `side`.
fn bifurcation_angle_deg(tree: &VesselTree, side: Side) -> Option<f64> {
    let m1 = &tree.branches[tree.find_one(Artery::M1, side)?];
    let a1 = &tree.branches[tree.find_one(Artery::A1, side)?];
    if m1.points_mm[0].distance(a1.points_mm[0]) > 1e-6 {
        return None;
    }
    let a = chord_direction(m1, ANGLE_CHORD_MM, false)?;
    let c = chord_direction(a1, ANGLE_CHORD_MM, false)?;
    Some(a.dot(c).clamp(-1.0, 1.0).acos().to_degrees())
}

/// Compute the morphometry of a case from its geometry.
///
/// ```
/// let m = anatomy::morphometry(&anatomy::builtin_case("vasc05").unwrap());
/// assert!((m.rica_tortuosity.unwrap() - 1.10).abs() < 0.005); // Table 1: 1.10
/// assert_eq!(m.lica_radius_mm, Some(2.49));
/// ```
pub fn morphometry(case: &Case) -> Morphometry {
    let tree = &case.tree;
    let ica = |side| tree.find_one(Artery::Ica, side).map(|i| &tree.branches[i]);
    let m1 = |side| tree.find_one(Artery::M1, side).map(|i| &tree.branches[i]);
    let tort = |side| ica(side).and_then(|b| tortuosity(&b.points_mm));
    let r0 = |b: Option<&Branch>| b.and_then(|b| b.radii_mm.first().copied());
    let len = |b: Option<&Branch>| b.map(|b| b.length_mm());
    Morphometry {
        case: case.name.clone(),
        rica_tortuosity: tort(Side::Right),
        lica_tortuosity: tort(Side::Left),
        rica_radius_mm: r0(ica(Side::Right)),
        rmca_radius_mm: r0(m1(Side::Right)),
        lica_radius_mm: r0(ica(Side::Left)),
        lmca_radius_mm: r0(m1(Side::Left)),
        rica_length_mm: len(ica(Side::Right)),
        lica_length_mm: len(ica(Side::Left)),
        rm1_length_mm: len(m1(Side::Right)),
        lm1_length_mm: len(m1(Side::Left)),
        r_ica_mca_angle_deg: terminus_angle_deg(tree, Side::Right, Artery::M1),
        l_ica_mca_angle_deg: terminus_angle_deg(tree, Side::Left, Artery::M1),
        r_ica_aca_angle_deg: terminus_angle_deg(tree, Side::Right, Artery::A1),
        l_ica_aca_angle_deg: terminus_angle_deg(tree, Side::Left, Artery::A1),
        r_mca_aca_angle_deg: bifurcation_angle_deg(tree, Side::Right),
        l_mca_aca_angle_deg: bifurcation_angle_deg(tree, Side::Left),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tortuosity_of_a_half_circle_is_pi_over_two() {
        // A half circle of radius 10 sampled finely: length π·10, chord 20.
        let n = 2000;
        let pts: Vec<DVec3> = (0..=n)
            .map(|i| {
                let a = std::f64::consts::PI * i as f64 / n as f64;
                DVec3::new(10.0 * a.cos(), 10.0 * a.sin(), 0.0)
            })
            .collect();
        let t = tortuosity(&pts).unwrap();
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < 1e-5, "{t}");
    }

    #[test]
    fn tortuosity_of_an_l_is_sqrt_two() {
        let pts = [
            DVec3::ZERO,
            DVec3::new(3.0, 0.0, 0.0),
            DVec3::new(3.0, 3.0, 0.0),
        ];
        let t = tortuosity(&pts).unwrap();
        assert!((t - 6.0 / 18f64.sqrt()).abs() < 1e-12);
        assert!(tortuosity(&pts[..1]).is_none());
        assert!(tortuosity(&[DVec3::ZERO, DVec3::X, DVec3::ZERO]).is_none());
    }
}
