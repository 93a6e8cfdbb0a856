//! An analytic S-bend tube: the scene of the peer benchmark against a MuJoCo capsule-chain
//! guidewire (issue 13; `endonav bench sim --scene s-bend`, `benches/peers/`).
//!
//! **Why a scene of its own.** A speed ratio against another simulator means something
//! only on the same geometry, lengths and actions. The tube is given by numbers (lumen
//! radius 2 mm, bend radius 40 mm, two arcs of +45° and −45°, straight lead-in and
//! lead-out, issue 13), so both sides build it exactly: here as a union of analytic tubes
//! ([`Tubes`], exact signed distance), in `benches/peers/mujoco_wire.py` as static boxes
//! around the same centerline.
//!
//! **Frame.** The devices leave the insertion point (the origin) along +z; the first arc
//! turns toward +x, the second back, so the lead-out is parallel to the lead-in, offset by
//! 2·R·(1 − cos 45°) ≈ 23.4 mm in x. The tube also extends `behind_mm` behind the origin.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::action::Insertion;
use crate::tube::Tubes;

/// The S-bend's dimensions, mm and rad.
///
/// ```
/// use physics::SBend;
///
/// let s = SBend::default();
/// let pts = s.centerline_mm(1.0);
/// // the lead-out is parallel to the lead-in, offset sideways by 2 R (1 − cos 45°)
/// let end = *pts.last().unwrap();
/// assert!((end.x - 80.0 * (1.0 - std::f64::consts::FRAC_PI_4.cos())).abs() < 1e-9);
/// assert!((s.centerline_length_mm() - (20.0 + 2.0 * 40.0 * std::f64::consts::FRAC_PI_4 + 60.0)).abs() < 1e-9);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SBend {
    /// Lumen radius, mm. Default 2 mm (issue 13).
    pub lumen_radius_mm: f64,
    /// Centerline radius of both arcs, mm. Default 40 mm (issue 13).
    pub bend_radius_mm: f64,
    /// Turning angle of each arc, rad (the first turns by +angle, the second by −angle).
    /// Default π/4 (45°, issue 13).
    pub bend_angle_rad: f64,
    /// Straight centerline from the insertion point to the first arc, mm. Default 20 mm.
    pub lead_in_mm: f64,
    /// Straight centerline after the second arc, mm. Default 60 mm (room for the 133 mm
    /// of the benchmark's push beyond the 83 mm to the end of the second arc).
    pub lead_out_mm: f64,
    /// Tube behind the insertion point, mm. Default 20 mm.
    pub behind_mm: f64,
}

impl Default for SBend {
    fn default() -> Self {
        SBend {
            lumen_radius_mm: 2.0,
            bend_radius_mm: 40.0,
            bend_angle_rad: std::f64::consts::FRAC_PI_4,
            lead_in_mm: 20.0,
            lead_out_mm: 60.0,
            behind_mm: 20.0,
        }
    }
}

/// One piece of the centerline: a straight run or an arc (start, unit tangent at the
/// start, unit direction toward the arc's centre, length in mm).
#[derive(Clone, Copy, Debug)]
struct Run {
    start: DVec3,
    dir: DVec3,
    /// `Some(toward)` for an arc of radius `bend_radius_mm`, `None` for a straight run.
    toward: Option<DVec3>,
    length_mm: f64,
}

impl SBend {
    /// Where and in which direction the devices enter: the origin, along +z.
    pub fn insertion(&self) -> Insertion {
        Insertion {
            point_mm: DVec3::ZERO,
            direction: DVec3::Z,
        }
    }

    /// Centerline length from the insertion point to the end of the lead-out, mm.
    pub fn centerline_length_mm(&self) -> f64 {
        self.lead_in_mm + 2.0 * self.bend_radius_mm * self.bend_angle_rad + self.lead_out_mm
    }

    /// Arc lengths from the insertion point at which the first and the second arc end, mm.
    pub fn arc_ends_mm(&self) -> (f64, f64) {
        let a = self.bend_radius_mm * self.bend_angle_rad;
        (self.lead_in_mm + a, self.lead_in_mm + 2.0 * a)
    }

    /// The four runs of the centerline from the insertion point: lead-in, arc toward +x,
    /// arc back, lead-out.
    fn runs(&self) -> [Run; 4] {
        let (r, a) = (self.bend_radius_mm, self.bend_angle_rad);
        let lead_in = Run {
            start: DVec3::ZERO,
            dir: DVec3::Z,
            toward: None,
            length_mm: self.lead_in_mm,
        };
        let arc1 = Run {
            start: DVec3::Z * self.lead_in_mm,
            dir: DVec3::Z,
            toward: Some(DVec3::X),
            length_mm: r * a,
        };
        let (p1, d1) = arc_point(&arc1, r, r * a);
        // the second arc turns the other way: toward −x, ⊥ its start tangent
        let toward2 = (d1 * DVec3::X.dot(d1) - DVec3::X).normalize();
        let arc2 = Run {
            start: p1,
            dir: d1,
            toward: Some(toward2),
            length_mm: r * a,
        };
        let (p2, d2) = arc_point(&arc2, r, r * a);
        let lead_out = Run {
            start: p2,
            dir: d2,
            toward: None,
            length_mm: self.lead_out_mm,
        };
        [lead_in, arc1, arc2, lead_out]
    }

    /// Points of the centerline from the insertion point to the end of the lead-out, mm,
    /// at most `spacing_mm` apart (each run sampled uniformly, both ends included).
    /// `spacing_mm` is clamped to ≥ 0.01 mm.
    pub fn centerline_mm(&self, spacing_mm: f64) -> Vec<DVec3> {
        self.samples(spacing_mm)
            .into_iter()
            .map(|(_, p)| p)
            .collect()
    }

    /// As [`SBend::centerline_mm`], each point with its arc length from the insertion
    /// point, mm.
    fn samples(&self, spacing_mm: f64) -> Vec<(f64, DVec3)> {
        let spacing = if spacing_mm.is_finite() {
            spacing_mm.max(0.01)
        } else {
            1.0
        };
        let mut pts = vec![(0.0, DVec3::ZERO)];
        let mut s0 = 0.0;
        for run in self.runs() {
            let n = (run.length_mm / spacing).ceil().max(1.0) as usize;
            for i in 1..=n {
                let s = run.length_mm * i as f64 / n as f64;
                pts.push((s0 + s, arc_point(&run, self.bend_radius_mm, s).0));
            }
            s0 += run.length_mm;
        }
        pts
    }

    /// The tube as a union of analytic tubes (exact signed distance: one radius).
    pub fn tubes(&self) -> Tubes {
        let rl = self.lumen_radius_mm;
        let [lead_in, arc1, arc2, lead_out] = self.runs();
        let mut t = Tubes::new().with_segment(
            lead_in.start - lead_in.dir * self.behind_mm,
            lead_in.start + lead_in.dir * lead_in.length_mm,
            rl,
        );
        for arc in [arc1, arc2] {
            let toward = arc.toward.unwrap_or(DVec3::X);
            t = t
                .with_arc(
                    arc.start,
                    arc.dir,
                    toward,
                    self.bend_radius_mm,
                    self.bend_angle_rad,
                    rl,
                )
                .0;
        }
        t.with_segment(
            lead_out.start,
            lead_out.start + lead_out.dir * lead_out.length_mm,
            rl,
        )
    }

    /// How far along the centerline a point has come: the arc length from the insertion
    /// point of the nearest centerline point (sampled every 0.1 mm), mm, and the point's
    /// distance from it, mm (negative arc lengths behind the insertion point).
    pub fn progress_mm(&self, p_mm: DVec3) -> (f64, f64) {
        if p_mm.z < 0.0 && p_mm.x.abs() < self.lumen_radius_mm * 2.0 {
            return (p_mm.z, p_mm.truncate().length());
        }
        let mut best = (0.0, f64::INFINITY);
        let mut s0 = 0.0;
        for run in self.runs() {
            let n = (run.length_mm / 0.1).ceil().max(1.0) as usize;
            for i in 0..=n {
                let s = run.length_mm * i as f64 / n as f64;
                let d = arc_point(&run, self.bend_radius_mm, s).0.distance(p_mm);
                if d < best.1 {
                    best = (s0 + s, d);
                }
            }
            s0 += run.length_mm;
        }
        best
    }
}

/// Point and unit tangent at arc length `s_mm` along a run.
fn arc_point(run: &Run, bend_radius_mm: f64, s_mm: f64) -> (DVec3, DVec3) {
    match run.toward {
        None => (run.start + run.dir * s_mm, run.dir),
        Some(toward) => {
            let center = run.start + toward * bend_radius_mm;
            let psi = s_mm / bend_radius_mm;
            let radial = -toward * psi.cos() + run.dir * psi.sin();
            let tangent = toward * psi.sin() + run.dir * psi.cos();
            (center + radial * bend_radius_mm, tangent)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Action, DeviceAction, DriveLimits, Sim, SimParams};
    use anatomy::Lumen;
    use std::f64::consts::FRAC_PI_4;

    /// Signed turning angle (rad, about +y: positive toward +x when heading +z) from the
    /// tangent a to the tangent b, both in the x–z plane.
    fn turn(a: DVec3, b: DVec3) -> f64 {
        let c = a.cross(b);
        c.y.atan2(a.dot(b))
    }

    #[test]
    fn centerline_turns_by_plus_then_minus_45_degrees_at_radius_40() {
        let s = SBend::default();
        let h = 0.5;
        let samples = s.samples(h);
        let (arc, pts): (Vec<f64>, Vec<DVec3>) = samples.into_iter().unzip();
        let (e1, e2) = s.arc_ends_mm();
        assert!((arc.last().unwrap() - s.centerline_length_mm()).abs() < 1e-9);
        // the chords' lengths sum to a little less than the arc length (the arcs' sagitta)
        let chords: f64 = pts.windows(2).map(|w| w[0].distance(w[1])).sum();
        assert!(chords < s.centerline_length_mm() && chords > s.centerline_length_mm() - 0.01);
        let (mut turn1, mut turn2) = (0.0, 0.0);
        for i in 1..pts.len() - 1 {
            let t = turn(pts[i] - pts[i - 1], pts[i + 1] - pts[i]);
            if arc[i] < s.lead_in_mm - 1e-9 || arc[i] > e2 + 1e-9 {
                assert!(
                    t.abs() < 1e-9,
                    "straight runs do not turn (at {} mm)",
                    arc[i]
                );
            } else if arc[i] < e1 - 1e-9 {
                turn1 += t;
            } else if arc[i] > e1 + 1e-9 {
                turn2 += t;
            }
            // radius of the circle through three consecutive samples inside an arc
            if arc[i - 1] > s.lead_in_mm + 1e-9 && arc[i + 1] < e2 - 1e-9 {
                // (not a triple that straddles the inflection between the arcs)
                if !(arc[i - 1] < e1 + 1e-9 && arc[i + 1] > e1 - 1e-9) {
                    let (a, b, c) = (pts[i - 1], pts[i], pts[i + 1]);
                    let r = a.distance(b) * b.distance(c) * c.distance(a)
                        / (2.0 * (b - a).cross(c - a).length());
                    assert!((r - 40.0).abs() < 1e-6, "radius {r} at {} mm", arc[i]);
                }
            }
        }
        // the samples at the arcs' joints split one chord pair each: allow one sample's turn
        let step = h / 40.0;
        assert!(
            (turn1.abs() - FRAC_PI_4).abs() < step + 1e-9,
            "arc 1 turns {turn1}"
        );
        assert!(
            (turn2.abs() - FRAC_PI_4).abs() < step + 1e-9,
            "arc 2 turns {turn2}"
        );
        assert!(
            turn1 > 0.0 && turn2 < 0.0,
            "opposite turns: {turn1}, {turn2}"
        );
        // exact end point and direction
        let end = *pts.last().unwrap();
        let dx = 2.0 * 40.0 * (1.0 - FRAC_PI_4.cos());
        let dz = 20.0 + 2.0 * 40.0 * FRAC_PI_4.sin() + 60.0;
        assert!((end - DVec3::new(dx, 0.0, dz)).length() < 1e-9, "end {end}");
        let d = (end - pts[pts.len() - 2]).normalize();
        assert!((d - DVec3::Z).length() < 1e-9);
    }

    #[test]
    fn tube_is_centred_on_the_centerline() {
        let s = SBend::default();
        let t = s.tubes();
        for p in s.centerline_mm(1.0) {
            let w = t.wall(p);
            assert!((w.signed_distance_mm + 2.0).abs() < 1e-9, "at {p}: {w:?}");
            // 1.9 mm off the centerline in the bend plane and out of it: inside
            for off in [DVec3::Y * 1.9, DVec3::X * 1.9] {
                assert!(t.wall(p + off).signed_distance_mm < 0.0);
            }
        }
        // the middle of the S (where the arcs meet) is 2.5 mm from the wall at 4.5 mm off
        let (e1, _) = s.arc_ends_mm();
        let mid = s.centerline_mm(0.1)[(e1 / 0.1).round() as usize];
        assert!((t.wall(mid + DVec3::Y * 4.5).signed_distance_mm - 2.5).abs() < 1e-6);
        let (prog, off) = s.progress_mm(mid + DVec3::Y * 0.5);
        assert!((prog - e1).abs() < 0.1 && (off - 0.5).abs() < 1e-3);
    }

    #[test]
    fn a_wire_pushed_into_the_s_bend_advances_inside_it() {
        let s = SBend::default();
        let tube = s.tubes();
        let mut sim =
            Sim::new(SimParams::default(), DriveLimits::default(), s.insertion()).unwrap();
        sim.reset(0.0, 0.0);
        let a = Action {
            guidewire: DeviceAction {
                translation_mm_s: 20.0,
                rotation_rad_s: 1.0,
            },
            catheter: DeviceAction::default(),
        };
        let mut out = None;
        for _ in 0..12 {
            out = Some(sim.step(&tube, &a).unwrap());
        }
        let out = out.unwrap();
        // 12 × 2.67 mm = 32 mm commanded, past the start of the first arc (a substep's
        // push may be paused while the rod settles: the drive slips)
        assert!(
            (28.0..32.01).contains(&out.guidewire_inserted_mm),
            "inserted {} mm",
            out.guidewire_inserted_mm
        );
        let (prog, off) = s.progress_mm(out.guidewire_tip_mm);
        assert!(prog > 25.0, "tip at {prog} mm");
        assert!(off < 2.0, "tip {off} mm off the centerline");
        assert!(out
            .nodes_mm
            .iter()
            .all(|p| tube.wall(*p).signed_distance_mm < 0.0));
    }
}
