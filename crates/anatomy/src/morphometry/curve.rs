//! Measures of one centerline polyline: tortuosity, chord directions, the turn over a
//! window of arc length, and bend angles between limb chords.
//!
//! Why chords and not point-to-point tangents: centerlines extracted from CTA (VMTK, 3D
//! Slicer) zig-zag by a fraction of a voxel from point to point, so a tangent taken from two
//! neighbouring points is noise. Every direction here is a chord over a stated arc length,
//! which on a circle equals the tangent at the chord's middle exactly; the tests check the
//! measures on circles and corners with known angles.

use glam::DVec3;

/// Step at which turn profiles are sampled, mm.
pub const PROFILE_STEP_MM: f64 = 0.25;
/// A bend apex sits in the middle of the run of its turn profile within this of its peak, degrees.
pub const PLATEAU_DEG: f64 = 0.5;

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

/// Angle between two directions, degrees (0 = same direction); `None` if either is zero.
pub fn angle_deg(a: DVec3, b: DVec3) -> Option<f64> {
    let (a, b) = (a.normalize_or_zero(), b.normalize_or_zero());
    if a == DVec3::ZERO || b == DVec3::ZERO {
        return None;
    }
    // atan2 of |a×b| and a·b is accurate near 0° and 180°, unlike acos.
    Some(a.cross(b).length().atan2(a.dot(b)).to_degrees())
}

/// A polyline with its cumulative arc lengths, for queries by arc length.
#[derive(Clone, Debug)]
pub struct Polyline<'a> {
    points: &'a [DVec3],
    arc: Vec<f64>,
}

impl<'a> Polyline<'a> {
    /// Wrap `points` (≥ 2 for any query to succeed).
    pub fn new(points: &'a [DVec3]) -> Self {
        let mut arc = Vec::with_capacity(points.len());
        let mut acc = 0.0;
        for (i, p) in points.iter().enumerate() {
            if i > 0 {
                acc += p.distance(points[i - 1]);
            }
            arc.push(acc);
        }
        Polyline { points, arc }
    }

    /// Total length, mm.
    pub fn length_mm(&self) -> f64 {
        self.arc.last().copied().unwrap_or(0.0)
    }

    /// Point at arc length `s` (clamped to the polyline), mm.
    pub fn at(&self, s: f64) -> DVec3 {
        let n = self.points.len();
        if n == 1 {
            return self.points[0];
        }
        let s = s.clamp(0.0, self.length_mm());
        // First index whose arc length is ≥ s.
        let i = self.arc.partition_point(|a| *a < s).clamp(1, n - 1);
        let (a, b) = (self.arc[i - 1], self.arc[i]);
        let t = if b > a { (s - a) / (b - a) } else { 0.0 };
        self.points[i - 1].lerp(self.points[i], t)
    }

    /// Direction of the chord from arc `s0` to arc `s1` (both clamped), unnormalised; zero
    /// when the clamped chord is shorter than 1 µm.
    pub fn chord(&self, s0: f64, s1: f64) -> DVec3 {
        let d = self.at(s1) - self.at(s0);
        if d.length() < 1e-3 {
            DVec3::ZERO
        } else {
            d
        }
    }

    /// Turn over the `window_mm` of arc centred on `s`, degrees: the angle between the
    /// chords over its two halves. A corner inside the window reads its exact angle; a
    /// circular arc of radius R reads window / (2R) (the chords are the tangents half a
    /// window apart).
    pub fn turn_deg(&self, s: f64, window_mm: f64) -> Option<f64> {
        let h = 0.5 * window_mm;
        angle_deg(self.chord(s - h, s), self.chord(s, s + h))
    }

    /// The turn profile over windows of `window_mm` that lie inside arc [`from`, `to`]:
    /// (window centre arc, turn in degrees), every [`PROFILE_STEP_MM`].
    pub fn turn_profile(&self, window_mm: f64, from: f64, to: f64) -> Vec<(f64, f64)> {
        let (lo, hi) = (
            from.max(0.0) + 0.5 * window_mm,
            to.min(self.length_mm()) - 0.5 * window_mm,
        );
        if hi < lo {
            return Vec::new();
        }
        let n = ((hi - lo) / PROFILE_STEP_MM).floor() as usize;
        (0..=n)
            .filter_map(|k| {
                let s = lo + k as f64 * PROFILE_STEP_MM;
                self.turn_deg(s, window_mm).map(|t| (s, t))
            })
            .collect()
    }

    /// The largest turn over any `window_mm` of arc inside [`from`, `to`]: (centre arc,
    /// degrees). `None` when the span is shorter than the window.
    pub fn max_turn(&self, window_mm: f64, from: f64, to: f64) -> Option<(f64, f64)> {
        let best = self
            .turn_profile(window_mm, from, to)
            .into_iter()
            .max_by(|a, b| a.1.total_cmp(&b.1))?;
        let (lo, hi) = (
            from.max(0.0) + 0.5 * window_mm,
            to.min(self.length_mm()) - 0.5 * window_mm,
        );
        Some(self.refine_peak(best, window_mm, lo, hi))
    }

    /// Refine a sampled maximum of the turn profile between its neighbouring samples
    /// (ternary search; the peak of a corner is a kink, of an arc a plateau), within [lo, hi].
    fn refine_peak(&self, (s, t): (f64, f64), window_mm: f64, lo: f64, hi: f64) -> (f64, f64) {
        let f = |x: f64| self.turn_deg(x, window_mm).unwrap_or(0.0);
        let (mut a, mut b) = ((s - PROFILE_STEP_MM).max(lo), (s + PROFILE_STEP_MM).min(hi));
        for _ in 0..40 {
            let (m1, m2) = (a + (b - a) / 3.0, b - (b - a) / 3.0);
            if f(m1) < f(m2) {
                a = m1;
            } else {
                b = m2;
            }
        }
        let m = 0.5 * (a + b);
        let fm = f(m);
        if fm > t {
            (m, fm)
        } else {
            (s, t)
        }
    }

    /// Bend angle at apex `s`, degrees: the angle between the incoming limb chord over
    /// [s − gap − limb, s − gap] and the outgoing one over [s + gap, s + gap + limb] (clamped
    /// to the polyline; each clamped chord must keep ≥ 2 mm). A corner between straight
    /// limbs reads its exact angle; a circular arc of radius R reads (2·gap + limb) / R.
    pub fn bend_deg(&self, s: f64, gap_mm: f64, limb_mm: f64) -> Option<f64> {
        let len = self.length_mm();
        let (a0, a1) = ((s - gap_mm - limb_mm).max(0.0), (s - gap_mm).max(0.0));
        let (b0, b1) = ((s + gap_mm).min(len), (s + gap_mm + limb_mm).min(len));
        if a1 - a0 < 2.0 || b1 - b0 < 2.0 {
            return None;
        }
        angle_deg(self.chord(a0, a1), self.chord(b0, b1))
    }

    /// Local maxima of a turn profile at least `min_deg` high, strongest first, each at
    /// least `separation_mm` from every stronger one (non-maximum suppression). A maximum's
    /// arc is the middle of the run around it within [`PLATEAU_DEG`] of its height, so a
    /// sharp corner (whose 10 mm turn is flat while the window straddles it) sits at the
    /// corner.
    pub fn bend_apexes(
        &self,
        window_mm: f64,
        profile: &[(f64, f64)],
        min_deg: f64,
        separation_mm: f64,
    ) -> Vec<(f64, f64)> {
        let mut peaks: Vec<(f64, f64)> = (0..profile.len())
            .filter(|&i| {
                let t = profile[i].1;
                let left = i == 0 || profile[i - 1].1 <= t;
                let right = i + 1 == profile.len() || profile[i + 1].1 < t;
                t >= min_deg && left && right
            })
            .map(|i| {
                let t = profile[i].1;
                let (mut lo, mut hi) = (i, i);
                while lo > 0 && profile[lo - 1].1 >= t - PLATEAU_DEG {
                    lo -= 1;
                }
                while hi + 1 < profile.len() && profile[hi + 1].1 >= t - PLATEAU_DEG {
                    hi += 1;
                }
                if hi > lo {
                    (0.5 * (profile[lo].0 + profile[hi].0), t)
                } else {
                    let (a, b) = (profile[0].0, profile[profile.len() - 1].0);
                    self.refine_peak(profile[i], window_mm, a, b)
                }
            })
            .collect();
        peaks.sort_by(|a, b| b.1.total_cmp(&a.1));
        let mut kept: Vec<(f64, f64)> = Vec::new();
        for p in peaks {
            if kept.iter().all(|k| (k.0 - p.0).abs() >= separation_mm) {
                kept.push(p);
            }
        }
        kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::PI;

    /// A straight limb of `l0` along +x, an arc of radius `r` turning by `theta` toward +y,
    /// then a straight limb of `l1`, sampled every ≈`h` mm.
    fn limb_arc_limb(l0: f64, r: f64, theta: f64, l1: f64, h: f64) -> Vec<DVec3> {
        let mut pts = Vec::new();
        let n0 = (l0 / h).ceil() as usize;
        for k in 0..n0 {
            pts.push(DVec3::new(-l0 + l0 * k as f64 / n0 as f64, 0.0, 0.0));
        }
        let na = ((r * theta / h).ceil() as usize).max(1);
        for k in 0..=na {
            let a = theta * k as f64 / na as f64;
            pts.push(DVec3::new(r * a.sin(), r * (1.0 - a.cos()), 0.0));
        }
        let end = *pts.last().unwrap();
        let dir = DVec3::new(theta.cos(), theta.sin(), 0.0);
        let n1 = (l1 / h).ceil() as usize;
        for k in 1..=n1 {
            pts.push(end + dir * (l1 * k as f64 / n1 as f64));
        }
        pts
    }

    #[test]
    fn tortuosity_of_a_half_circle_is_pi_over_two() {
        let n = 2000;
        let pts: Vec<DVec3> = (0..=n)
            .map(|i| {
                let a = PI * i as f64 / n as f64;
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

    #[test]
    fn turn_over_a_window_on_a_circle_is_half_the_window_over_radius() {
        // Radius 3 mm: the two 5 mm chords of 10 mm of arc differ by 5/3 rad = 95.5°.
        let r = 3.0;
        let pts = limb_arc_limb(20.0, r, 1.5 * PI, 20.0, 0.15);
        let line = Polyline::new(&pts);
        let mid = 20.0 + 0.75 * PI * r;
        let want = (5.0 / r).to_degrees();
        let got = line.turn_deg(mid, 10.0).unwrap();
        // Sampling: the polygon is ≈0.1 % shorter than the circle it is inscribed in.
        assert!((got - want).abs() < 0.15, "{got} vs {want}");
        let (at, max) = line.max_turn(10.0, 0.0, line.length_mm()).unwrap();
        assert!((max - want).abs() < 0.15, "{max}");
        assert!(at > 20.0 + 4.0 && at < 20.0 + 1.5 * PI * r - 4.0, "{at}");
        // On the straight limbs nothing turns.
        assert!(line.turn_deg(8.0, 10.0).unwrap() < 1e-6);
    }

    #[test]
    fn bend_between_limb_chords_reads_a_corner_exactly() {
        for deg in [30.0f64, 87.0, 120.0] {
            // A sharp corner (tiny arc) between long straight limbs.
            let pts = limb_arc_limb(30.0, 1e-4, deg.to_radians(), 30.0, 0.5);
            let line = Polyline::new(&pts);
            let got = line.bend_deg(30.0, 5.0, 5.0).unwrap();
            assert!((got - deg).abs() < 0.01, "{got} vs {deg}");
            // A 10 mm window across the corner sees all of it.
            let (_, max) = line.max_turn(10.0, 0.0, line.length_mm()).unwrap();
            // (a corner rounded on 0.1 µm)
            assert!((max - deg).abs() < 0.05, "{max} vs {deg}");
        }
        // A rounded bend shorter than the 10 mm gap reads its full angle too.
        let pts = limb_arc_limb(30.0, 4.0, 1.5, 30.0, 0.4);
        let line = Polyline::new(&pts);
        let apex = 30.0 + 0.5 * 4.0 * 1.5;
        let got = line.bend_deg(apex, 5.0, 5.0).unwrap();
        assert!((got - 1.5f64.to_degrees()).abs() < 0.01, "{got}");
        // Too close to an end for a 2 mm limb: no reading.
        assert!(line.bend_deg(1.0, 5.0, 5.0).is_none());
    }

    #[test]
    fn apexes_are_separated_and_strongest_first() {
        // Two corners 25 mm apart: 90° then 45°.
        let mut pts = limb_arc_limb(20.0, 1e-4, PI / 2.0, 25.0, 0.5);
        let end = *pts.last().unwrap();
        let d = DVec3::new(-(PI / 4.0).sin(), (PI / 4.0).cos(), 0.0);
        for k in 1..=40 {
            pts.push(end + d * (0.5 * k as f64));
        }
        let line = Polyline::new(&pts);
        let prof = line.turn_profile(10.0, 0.0, line.length_mm());
        let apexes = line.bend_apexes(10.0, &prof, 20.0, 10.0);
        assert_eq!(apexes.len(), 2, "{apexes:?}");
        assert!((apexes[0].1 - 90.0).abs() < 0.05 && (apexes[0].0 - 20.0).abs() < 0.02);
        assert!((apexes[1].1 - 45.0).abs() < 0.05 && (apexes[1].0 - 45.0).abs() < 0.02);
    }

    #[test]
    fn chord_tangents_ignore_point_noise() {
        // A straight line whose points zig-zag by ±0.15 mm every 0.5 mm: point-to-point
        // directions swing by ≈31°, the 5 mm chords by under 3.5° each.
        let pts: Vec<DVec3> = (0..200)
            .map(|k| DVec3::new(0.5 * k as f64, if k % 2 == 0 { 0.15 } else { -0.15 }, 0.0))
            .collect();
        let line = Polyline::new(&pts);
        let (_, max) = line.max_turn(10.0, 0.0, line.length_mm()).unwrap();
        assert!(max < 7.0, "{max}");
        assert!(angle_deg(pts[1] - pts[0], DVec3::X).unwrap() > 25.0);
    }

    #[test]
    fn angles_are_accurate_at_both_extremes() {
        assert!(angle_deg(DVec3::X, DVec3::X).unwrap().abs() < 1e-12);
        assert!((angle_deg(DVec3::X, -DVec3::X).unwrap() - 180.0).abs() < 1e-12);
        assert!((angle_deg(DVec3::X, DVec3::new(1.0, 1e-7, 0.0)).unwrap() - 5.73e-6).abs() < 1e-8);
        assert!(angle_deg(DVec3::ZERO, DVec3::X).is_none());
    }
}
