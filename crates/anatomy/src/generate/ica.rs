//! The internal carotid artery: landmarks, the shape knob, and the tortuosity solve.
//!
//! Built in a side-local frame (ℓ, y, z): ℓ is the distance from the midline (lateral
//! positive), y and z are LPS (posterior, superior). The caller mirrors ℓ onto ±x.

use glam::{DQuat, DVec3};

use super::curves::{catmull_rom, cumulative, perpendicular, resample, resample_with, smoothstep};
use super::{Draw, GeneratorParams, SideDraws, SiphonModel, SiphonShape};
use crate::error::{AnatomyError, Result};
use crate::morphometry::tortuosity;
use crate::tree::{IcaSegment, SegmentMark};

/// Smallest ICA tortuosity the generator accepts as a request.
pub const MIN_TORTUOSITY: f64 = 1.02;
/// Largest ICA tortuosity the generator accepts as a request.
pub const MAX_TORTUOSITY: f64 = 2.5;

/// Cervical coil amplitude per unit of knob above 1, mm.
const COIL_MM_PER_KNOB: f64 = 5.0;
/// How much deeper the petrous and siphon curves get as the knob goes from 1 to 2.
const SIPHON_GAIN_ABOVE_ONE: f64 = 0.15;
/// The origin radius eases to the cavernous radius over this arc length at most, mm (the
/// carotid bulb and the proximal cervical ICA).
const BULB_MM: f64 = 60.0;
/// The cavernous-to-terminus taper is applied over at most this length, mm (the
/// literature's 33 ± 6 mm), so long siphons do not get over-wide.
const TAPER_SPAN_MM: f64 = 33.0;
/// Length over which the cervical ICA is turned back to its natural orientation below the
/// skull base, mm (a gentle bend; see [`shaped`]).
const REALIGN_MM: f64 = 25.0;
/// Fraction of the skull base's horizontal drift (caused by the changed turns) that is
/// undone; see [`shaped`]. 1 would keep the neck exactly in place but leave no room for
/// straight ICAs (tortuosity below ≈1.15); 0 lets a straight ICA's neck drift ≈35 mm forward.
const SKULL_BASE_RESTORE: f64 = 0.5;
/// Bends of the natural course are widened to at least this many lumen radii (so that
/// even at the largest curvature gain, 1.15, they stay above 1.35 radii).
const NATURAL_MIN_BEND: f64 = 1.6;
/// Iteration cap of the bend relaxation (it typically needs a few dozen).
const RELAX_MAX_ITERATIONS: usize = 400;
/// How much the siphon's bends (genu to terminus) follow a knob below 1: its curvature is
/// scaled by 1 − SIPHON_FOLLOW × (1 − gain), and never tightened above 1. An acute siphon
/// goes with a tortuous ICA (cadaveric morphometry of 56 ICAs, PMC5639169: the siphon angle
/// correlates positively with the other bends), and Table 1's straightest ICAs (1.10) leave
/// no room for a full literature siphon; 0.5 is an assumption.
const SIPHON_FOLLOW: f64 = 0.5;
/// The siphon's weight fades in over this arc before the genu, mm.
const SIPHON_KEEP_RAMP_MM: f64 = 5.0;
/// Dense sampling step of the natural course, mm.
const DENSE_STEP_MM: f64 = 0.5;
/// The last part of the ICA that keeps its natural shape whatever the knob (the
/// supraclinoid segment, so the terminus geometry is stable): weight ramps over
/// [S − END_KEEP_FROM, S − END_KEEP_TO] of the natural length S.
const END_KEEP_FROM_MM: f64 = 20.0;
const END_KEEP_TO_MM: f64 = 8.0;

/// Siphon literature (CTA of 206 patients, Zhou, Chen & Duan 2015, Chinese J Tissue Eng
/// Res, doi 10.3969/j.issn.2095-4344.2015.15.015): C4 bend 87.23 ± 16.66°, C5 bend
/// 49.21 ± 16.01°, lumen diameter 4.92 ± 0.63 mm. Draws are kept within ±2.5 SD.
const C4_BEND_DEG: (f64, f64) = (87.23, 16.66);
/// See [`C4_BEND_DEG`].
const C5_BEND_DEG: (f64, f64) = (49.21, 16.01);
/// The C4 bends the generator makes, degrees: the literature's mean ± 2.5 SD.
pub(crate) const C4_RANGE_DEG: (f64, f64) = (
    C4_BEND_DEG.0 - 2.5 * C4_BEND_DEG.1,
    C4_BEND_DEG.0 + 2.5 * C4_BEND_DEG.1,
);
/// The C5 bends the generator makes, degrees: the literature's mean ± 2.5 SD.
pub(crate) const C5_RANGE_DEG: (f64, f64) = (
    C5_BEND_DEG.0 - 2.5 * C5_BEND_DEG.1,
    C5_BEND_DEG.0 + 2.5 * C5_BEND_DEG.1,
);
/// Smallest siphon bend radius, in lumen radii: the lumen (radius r) must fit inside the
/// bend with a margin, so the centreline's bend radius is at least 1.2 r (the inner wall's
/// radius of curvature ≥ 0.2 r). Not scaled by the shape knob (the siphon keeps its drawn
/// shape; see [`shaped`]).
pub(crate) const SIPHON_MIN_BEND: f64 = 1.1;
/// Genu (C4 bend) radius per siphon class, in lumen radii (mean, SD, lower clamp, upper
/// clamp). Assumption calibrated on the largest 10 mm turn: the V class (the angled genu,
/// 30.7 % of sides in the CTA series above) gets a bend of 1.3–1.6 radii, which makes the
/// tight loops (≥ 100° over 10 mm); U and S a round genu, C an open one.
fn genu_radius_factor(shape: SiphonShape) -> (f64, f64, f64, f64) {
    match shape {
        SiphonShape::V => (1.12, 0.03, SIPHON_MIN_BEND, 1.2),
        SiphonShape::U => (2.1, 0.2, 1.8, 2.6),
        SiphonShape::S => (2.1, 0.2, 1.8, 2.6),
        SiphonShape::C => (2.8, 0.25, 2.3, 3.4),
    }
}

/// A polyline walked backward (proximally) from a start point: `dir` is the distal
/// direction at the current point.
struct Turtle {
    points: Vec<DVec3>,
    dir: DVec3,
}

impl Turtle {
    fn at(&self) -> DVec3 {
        *self.points.last().unwrap()
    }

    /// Walk `len_mm` straight back, a point every ≤ 1 mm.
    fn straight(&mut self, len_mm: f64) {
        let n = ((len_mm / TURTLE_STEP_MM).ceil() as usize).max(1);
        let (p, h) = (self.at(), len_mm / n as f64);
        for k in 1..=n {
            self.points.push(p - self.dir * (h * k as f64));
        }
    }

    /// Walk back along a circular arc of `radius_mm` while the distal direction turns by
    /// `angle` (rad) toward `toward` (any direction not parallel to it).
    fn arc(&mut self, angle: f64, radius_mm: f64, toward: DVec3) {
        let t = (toward - self.dir * toward.dot(self.dir)).normalize();
        let axis = self.dir.cross(t).normalize();
        let n = ((radius_mm * angle / TURTLE_STEP_MM).ceil() as usize).max(2);
        let da = angle / n as f64;
        let chord = 2.0 * radius_mm * (0.5 * da).sin();
        for _ in 0..n {
            let half = DQuat::from_axis_angle(axis, 0.5 * da) * self.dir;
            let p = self.at() - half * chord;
            self.points.push(p);
            self.dir = (DQuat::from_axis_angle(axis, da) * self.dir).normalize();
        }
    }
}

/// Point spacing of the drawn siphon, mm.
const TURTLE_STEP_MM: f64 = 1.0;

/// Siphon landmark templates (dy, dz) in mm relative to the clinoid point (C6 start),
/// ordered from distal (just below the clinoid: the anterior genu) to proximal (the top of
/// the posterior bend, where the ascending cavernous segment turns forward). The petrous
/// apex (foramen lacerum) lies [`LACERUM_BELOW_BEND`] below the last point.
fn siphon_template(shape: SiphonShape) -> &'static [(f64, f64)] {
    match shape {
        SiphonShape::U => &[
            (-5.0, -2.5),
            (-6.5, -6.0),
            (-4.5, -9.5),
            (1.0, -11.0),
            (7.0, -11.0),
            (11.0, -12.5),
        ],
        SiphonShape::V => &[
            (-4.5, -3.0),
            (-5.5, -6.5),
            (-1.0, -10.0),
            (4.5, -13.0),
            (9.0, -15.5),
        ],
        SiphonShape::C => &[
            (-5.5, -2.0),
            (-8.0, -6.0),
            (-7.0, -11.0),
            (-2.5, -14.5),
            (3.5, -16.0),
            (9.0, -16.5),
        ],
        SiphonShape::S => &[
            (-5.0, -2.5),
            (-6.5, -6.5),
            (-3.0, -9.5),
            (2.0, -8.5),
            (6.0, -10.5),
            (7.5, -14.5),
            (11.0, -17.0),
        ],
    }
}

/// Offset (dy, dz) of the petrous apex from the last siphon landmark, mm: the ascending
/// cavernous segment rises about 7 mm from the foramen lacerum to the posterior bend.
const LACERUM_BELOW_BEND: (f64, f64) = (1.5, -7.0);

/// Random draws for the siphon (lacerum to clinoid), see [`draw_siphon`].
#[derive(Clone, Debug)]
struct SiphonDraws {
    /// C4 (genu) bend, degrees.
    c4_deg: f64,
    /// C5 bend, degrees.
    c5_deg: f64,
    /// Standard score of the genu radius within its class ([`genu_radius_factor`]).
    genu_z: f64,
    /// C5 bend radius, lumen radii (assumption: a bend over the anterior clinoid a little
    /// wider than the tightest genu).
    c5_radius_factor: f64,
    /// Straight clinoid (C5) segment between the two bends, mm (assumption: C5 is the short
    /// segment between the proximal and distal dural rings, a few mm; Bouthillier 1996).
    clinoid_mm: f64,
    /// Straight horizontal cavernous segment before the genu, mm (assumption ≈ 5 mm, so that
    /// cavernous start → terminus stays near the literature's 33 ± 6 mm).
    horizontal_mm: f64,
    /// S class only: each half of the extra double bend in the horizontal segment, degrees.
    double_bend_deg: f64,
    /// Posterior bend (ascending → horizontal cavernous) radius, mm (assumption; at least
    /// the natural minimum bend).
    posterior_radius_mm: f64,
    /// Ascending cavernous direction: posterior (y) and lateral (ℓ) parts of (ℓ, y, 1).
    ascending_dy: f64,
    ascending_dl: f64,
    /// Straight ascending cavernous length from the foramen lacerum to the posterior bend, mm
    /// (it rises about 7 mm, with the bend's arc).
    ascending_mm: f64,
}

/// Random draws for one ICA (side-local frame, mm).
#[derive(Clone, Debug)]
pub(crate) struct IcaDraws {
    terminus: DVec3,
    supraclinoid_dir: DVec3,
    supraclinoid_len: f64,
    siphon_scale: f64,
    siphon_jitter: [(f64, f64); 8],
    lacerum_ell: f64,
    lacerum_dy: f64,
    lacerum_dz: f64,
    siphon: SiphonDraws,
    petrous_h_len: f64,
    petrous_h_dir: DVec3,
    petrous_v_len: f64,
    cervical_len: f64,
    origin_dl: f64,
    origin_dy: f64,
    cervical_jitter: [(f64, f64); 2],
    coil_phase: f64,
    coil_turns: f64,
    coil_right_handed: bool,
}

impl IcaDraws {
    /// Draw from `d`; the drawn siphon's values come from their own stream `ds`, so that
    /// the landmark siphon's cases do not change with them.
    pub(crate) fn draw(d: &mut Draw, ds: &mut Draw, params: &GeneratorParams) -> Self {
        let terminus = DVec3::new(
            d.normal(13.0, 1.0, 11.0, 15.0),
            d.normal(0.0, 1.5, -3.0, 3.0),
            d.normal(0.0, 1.0, -2.0, 2.0),
        );
        let supraclinoid_dir = DVec3::new(
            d.normal(0.3, 0.08, 0.1, 0.5),
            d.normal(0.35, 0.1, 0.1, 0.6),
            0.88,
        )
        .normalize();
        let supraclinoid_len = d.normal(12.0, 2.0, 9.0, 16.0);
        let siphon_scale = d.normal(1.3, 0.1, 1.1, 1.5);
        let mut siphon_jitter = [(0.0, 0.0); 8];
        for j in &mut siphon_jitter {
            *j = (d.normal(0.0, 0.5, -1.0, 1.0), d.normal(0.0, 0.5, -1.0, 1.0));
        }
        let lacerum_ell = d.normal(12.5, 1.0, 10.5, 14.5);
        let lacerum_dy = d.normal(0.0, 1.0, -1.5, 1.5);
        let lacerum_dz = d.normal(0.0, 1.0, -2.0, 2.0);
        let siphon = SiphonDraws {
            c4_deg: ds.normal(C4_BEND_DEG.0, C4_BEND_DEG.1, C4_RANGE_DEG.0, C4_RANGE_DEG.1),
            c5_deg: ds.normal(C5_BEND_DEG.0, C5_BEND_DEG.1, C5_RANGE_DEG.0, C5_RANGE_DEG.1),
            genu_z: ds.normal(0.0, 1.0, -2.5, 2.5),
            c5_radius_factor: ds.normal(1.8, 0.15, 1.5, 2.2),
            clinoid_mm: ds.normal(4.0, 1.0, 2.5, 6.0),
            horizontal_mm: ds.normal(5.0, 1.5, 2.0, 8.0),
            double_bend_deg: ds.normal(30.0, 5.0, 20.0, 40.0),
            posterior_radius_mm: ds.normal(4.5, 0.8, 3.5, 6.0),
            ascending_dy: ds.normal(-0.2, 0.1, -0.4, 0.0),
            ascending_dl: ds.normal(0.0, 0.1, -0.2, 0.2),
            ascending_mm: ds.normal(5.0, 1.0, 3.5, 7.0),
        };
        let petrous_h_len = d.normal(20.0, 2.5, 15.0, 25.0);
        let petrous_h_dir = DVec3::new(
            0.65 + d.normal(0.0, 0.08, -0.15, 0.15),
            0.72 + d.normal(0.0, 0.08, -0.15, 0.15),
            -0.2 + d.normal(0.0, 0.05, -0.1, 0.1),
        )
        .normalize();
        let petrous_v_len = d.normal(12.0, 2.0, 8.0, 16.0);
        let mean = params.cervical_length_mm;
        let cervical_len = d.normal(mean, 10.0, mean - 20.0, mean + 25.0);
        let origin_dl = d.normal(-2.0, 2.0, -6.0, 2.0);
        let origin_dy = d.normal(-4.0, 3.0, -10.0, 2.0);
        let mut cervical_jitter = [(0.0, 0.0); 2];
        for j in &mut cervical_jitter {
            *j = (d.normal(0.0, 2.0, -4.0, 4.0), d.normal(0.0, 2.0, -4.0, 4.0));
        }
        IcaDraws {
            terminus,
            supraclinoid_dir,
            supraclinoid_len,
            siphon_scale,
            siphon_jitter,
            lacerum_ell,
            lacerum_dy,
            lacerum_dz,
            siphon,
            petrous_h_len,
            petrous_h_dir,
            petrous_v_len,
            cervical_len,
            origin_dl,
            origin_dy,
            cervical_jitter,
            coil_phase: d.uniform(0.0, std::f64::consts::TAU),
            coil_turns: d.uniform(1.0, 1.5),
            coil_right_handed: d.chance(0.5),
        }
    }
}

impl IcaDraws {
    /// Replace the drawn siphon bends by asked ones (degrees), after drawing (so a seed's
    /// other draws do not move).
    pub(crate) fn ask_bends(&mut self, c4_deg: Option<f64>, c5_deg: Option<f64>) {
        if let Some(v) = c4_deg {
            self.siphon.c4_deg = v;
        }
        if let Some(v) = c5_deg {
            self.siphon.c5_deg = v;
        }
    }
}

/// The natural course and everything the knob needs, precomputed.
struct Natural {
    /// Dense natural centerline, side-local frame, mm.
    points: Vec<DVec3>,
    /// Lumen radius at each dense point, mm.
    radii: Vec<f64>,
    /// Arc length of each dense point, mm.
    arc: Vec<f64>,
    /// Length of segment j (points j → j + 1), mm.
    steps: Vec<f64>,
    /// Turn from segment j to j + 1: angle (rad) and axis in the segments' parallel-transport
    /// frame (frame-independent, see [`shaped`]).
    turns: Vec<(f64, DVec3)>,
    /// Orientation of the last segment's parallel-transport frame (x axis = tangent).
    end_frame: DQuat,
    /// Orientation of the natural frame at the skull base (petrous start).
    skull_base_frame: DQuat,
    /// Weight in [0, 1] (per turn) that keeps the natural shape near the terminus.
    keep: Vec<f64>,
    /// Weight in [0, 1] (per turn) of the drawn siphon (genu to terminus), whose bends follow
    /// the knob only below 1 and only by [`SIPHON_FOLLOW`].
    siphon: Vec<f64>,
    /// Cervical coil envelope and phase (rad) at each point (envelope 0 outside the coil).
    coil: Vec<(f64, f64)>,
    /// Dense indices where the petrous, cavernous, clinoid and supraclinoid segments start
    /// (the landmark siphon has no clinoid mark: it repeats the supraclinoid one).
    marks: [usize; 4],
    /// Whether the siphon is the drawn one (else the landmark siphon; no clinoid mark).
    drawn: bool,
    /// +1 or −1: the coil's winding sense.
    coil_handedness: f64,
}

/// Circumradius of three points, mm (infinite when collinear).
fn circumradius(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let area2 = (b - a).cross(c - a).length();
    if area2 < 1e-12 {
        f64::INFINITY
    } else {
        a.distance(b) * b.distance(c) * c.distance(a) / (2.0 * area2)
    }
}

/// Relax a ≈1 mm polyline where its bend radius (over ±2 points) is below `r_min[i]`:
/// local Laplacian smoothing until every bend is wide enough (end points fixed).
fn relax(mut pts: Vec<DVec3>, r_min: &[f64]) -> Vec<DVec3> {
    let n = pts.len();
    let m = 2;
    let mut flag = vec![false; n];
    for _ in 0..RELAX_MAX_ITERATIONS {
        flag.iter_mut().for_each(|f| *f = false);
        let mut any = false;
        for i in m..n.saturating_sub(m) {
            let r = circumradius(pts[i - m], pts[i], pts[i + m]).min(circumradius(
                pts[i - 1],
                pts[i],
                pts[i + 1],
            ));
            if r < r_min[i] {
                any = true;
                flag[i - m..=i + m].iter_mut().for_each(|f| *f = true);
            }
        }
        if !any {
            break;
        }
        let old = pts.clone();
        for j in 1..n - 1 {
            if flag[j] {
                pts[j] = old[j] + ((old[j - 1] + old[j + 1]) * 0.5 - old[j]) * 0.5;
            }
        }
    }
    pts
}

/// The ICA radius profile at arc length `s` of a course of length `len` whose cavernous
/// segment starts at `s_cav`: `r0` at the origin easing to the cavernous radius within
/// [`BULB_MM`], then a linear taper to `r_end` (the ICA terminus radius) at the terminus.
fn radius_at(s: f64, len: f64, s_cav: f64, r0: f64, r_end: f64, taper: f64) -> f64 {
    let r_cav =
        (r_end + taper * (len - s_cav).min(TAPER_SPAN_MM)).clamp(r0.min(r_end), r0.max(r_end));
    if s <= s_cav {
        r0 + (r_cav - r0) * smoothstep(s / s_cav.min(BULB_MM))
    } else {
        r_cav + (r_end - r_cav) * ((s - s_cav) / (len - s_cav)).clamp(0.0, 1.0)
    }
}

/// The siphon from the clinoid point `c6` (the supraclinoid start) back to the foramen
/// lacerum, walked proximally from `c6` (whose distal direction is the supraclinoid
/// direction): the C5 bend, the clinoid segment, the C4 genu, the horizontal cavernous
/// segment (with the S class's double bend), the posterior bend and the ascending cavernous
/// segment. Each bend is a circular arc whose angle is the drawn one, so the morphometry's
/// C4/C5 readings between the straight parts recover the draws. Bend radii are factors of
/// an upper bound of the lumen radius where they end (the taper is at most `taper` mm per
/// mm). Returns the points from `c6` to the lacerum, the index of the clinoid mark in them
/// (0.5 mm distal to the genu) and that of the genu's proximal end.
fn draw_siphon(sd: &SideDraws, c6: DVec3, taper: f64) -> (Vec<DVec3>, usize, usize) {
    // The taper spreads min(L, TAPER_SPAN_MM) × taper over the cavernous-to-terminus length
    // L (radius_at): walk once with the steepest slope, then with the one the walked L gives.
    let first = walk_siphon(sd, c6, taper, taper);
    let l = cumulative(&first.0).last().unwrap() + sd.ica.supraclinoid_len;
    walk_siphon(sd, c6, taper, taper * l.min(TAPER_SPAN_MM) / l)
}

/// [`draw_siphon`] for a lumen radius growing by at most `slope` mm per mm from the terminus.
fn walk_siphon(sd: &SideDraws, c6: DVec3, taper: f64, slope: f64) -> (Vec<DVec3>, usize, usize) {
    let s = &sd.ica.siphon;
    let (r0, r_end) = (sd.ica_radius_mm, sd.ica_terminus_radius_mm());
    // The lumen radius tapers toward the terminus by at most `taper` mm per mm, so at
    // `d` mm from it the radius is at most this (radius_at).
    let r_sip = (r_end + taper * TAPER_SPAN_MM).clamp(r0.min(r_end), r0.max(r_end));
    let mut tu = Turtle {
        points: vec![c6],
        dir: sd.ica.supraclinoid_dir,
    };
    let mut walked = sd.ica.supraclinoid_len;
    // The radius of a bend of `angle` (rad) whose far end is `walked` + R·angle from the
    // terminus, as `factor` lumen radii there: R = f·(r_end + taper·(w + R·θ)).
    let bend_radius = |walked: f64, angle: f64, factor: f64| {
        let r = factor * (r_end + slope * walked) / (1.0 - factor * slope * angle).max(0.5);
        r.min(factor * r_sip)
    };
    let (mean, sdev, lo, hi) = genu_radius_factor(sd.siphon_shape);
    let genu_factor = (mean + sdev * s.genu_z).clamp(lo, hi);
    // Every siphon bend turns the distal direction anteriorly as one walks back (−y).
    let c5 = s.c5_deg.to_radians();
    let r5 = bend_radius(
        walked,
        c5,
        s.c5_radius_factor.min(genu_factor).max(SIPHON_MIN_BEND),
    );
    tu.arc(c5, r5, -DVec3::Y);
    walked += r5 * c5;
    let clinoid_mm = if sd.siphon_shape == SiphonShape::V {
        // The angled genu: the C4 and C5 bends close together.
        V_CLINOID_MM
    } else {
        s.clinoid_mm
    };
    tu.straight(clinoid_mm - CLINOID_MARK_MM);
    let clinoid = tu.points.len() - 1;
    tu.straight(CLINOID_MARK_MM);
    walked += clinoid_mm;
    let c4 = s.c4_deg.to_radians();
    tu.arc(c4, bend_radius(walked, c4, genu_factor), -DVec3::Y);
    let genu_start = tu.points.len() - 1;
    if sd.siphon_shape == SiphonShape::S {
        // The double siphon: an extra down-and-up bend in the horizontal segment.
        let r = 2.0 * r_sip;
        let b = s.double_bend_deg.to_radians();
        tu.straight(0.25 * s.horizontal_mm);
        tu.arc(b, r, DVec3::Z);
        tu.straight(0.15 * s.horizontal_mm);
        tu.arc(b, r, -DVec3::Z);
        tu.straight(0.25 * s.horizontal_mm);
    } else {
        tu.straight(s.horizontal_mm);
    }
    let ascending = DVec3::new(s.ascending_dl, s.ascending_dy, 1.0).normalize();
    let angle = tu.dir.angle_between(ascending);
    tu.arc(
        angle,
        s.posterior_radius_mm.max(NATURAL_MIN_BEND * r_sip),
        ascending,
    );
    tu.straight(s.ascending_mm);
    (tu.points, clinoid, genu_start)
}

/// V class: length of the straight clinoid segment between the genu and the C5 bend, mm
/// (the angled genu, where the two bends nearly merge; assumption).
const V_CLINOID_MM: f64 = 1.0;

/// The clinoid mark sits this far distal to the end of the genu, mm (so the clinoid
/// direction, read on ± 0.5 mm about it, lies on the straight clinoid segment).
const CLINOID_MARK_MM: f64 = 0.5;

/// The landmark siphon (the generator's siphon before issue 11, kept for the built-ins):
/// points from `c6` back to the lacerum (`c6` first).
fn landmark_siphon(sd: &SideDraws, c6: DVec3) -> Vec<DVec3> {
    let a = &sd.ica;
    let template = siphon_template(sd.siphon_shape);
    let n = template.len();
    let (last_dy, last_dz) = template[n - 1];
    let la = DVec3::new(
        a.lacerum_ell,
        c6.y + a.siphon_scale * last_dy + LACERUM_BELOW_BEND.0 + a.lacerum_dy,
        c6.z + a.siphon_scale * last_dz + LACERUM_BELOW_BEND.1 + a.lacerum_dz,
    );
    let mut siphon: Vec<DVec3> = template
        .iter()
        .enumerate()
        .map(|(i, (dy, dz))| {
            let f = (i + 1) as f64 / (n + 1) as f64;
            let ell = c6.x + 0.5 + f * (la.x - c6.x - 0.5);
            let (jy, jz) = a.siphon_jitter[i];
            DVec3::new(
                ell,
                c6.y + a.siphon_scale * dy + 0.4 * jy,
                c6.z + a.siphon_scale * dz + 0.4 * jz,
            )
        })
        .collect();
    siphon.insert(0, c6);
    siphon.push(la);
    siphon
}

fn natural(sd: &SideDraws, taper: f64, drawn: bool) -> Natural {
    let a = &sd.ica;
    let t = a.terminus;
    let c6 = t - a.supraclinoid_dir * a.supraclinoid_len;
    let (r0, r_end) = (sd.ica_radius_mm, sd.ica_terminus_radius_mm());
    let (siphon, clinoid, genu_start) = if drawn {
        let (p, c, g) = draw_siphon(sd, c6, taper);
        (p, Some(c), Some(g))
    } else {
        (landmark_siphon(sd, c6), None, None)
    };
    let la = *siphon.last().unwrap();
    let gp = la + a.petrous_h_dir * a.petrous_h_len;
    let sb = gp + DVec3::new(0.5, 1.0, -a.petrous_v_len);
    let o = sb + DVec3::new(a.origin_dl, a.origin_dy, -0.99 * a.cervical_len);
    let cj = a.cervical_jitter;
    let c1 = sb + (o - sb) * (2.0 / 3.0) + DVec3::new(cj[0].0, cj[0].1, 0.0);
    let c2 = sb + (o - sb) * (1.0 / 3.0) + DVec3::new(cj[1].0, cj[1].1, 0.0);

    let mut ctrl = vec![o - (c1 - o).normalize() * 10.0, o, c1, c2, sb, gp];
    // ctrl[6] is the lacerum; the clinoid mark's control index follows from it.
    let to_ctrl = |k: usize| ctrl.len() + siphon.len() - 1 - k;
    let (clinoid_ctrl, genu_ctrl) = (clinoid.map(to_ctrl), genu_start.map(to_ctrl));
    ctrl.extend(siphon.iter().rev());
    ctrl.push(t);
    ctrl.push(t + a.supraclinoid_dir * 10.0);
    // Stage 1: a ≈1 mm spline through the landmarks; cmarks[k] is the index of ctrl[k + 1]
    // (o = 0, c1, c2, sb = 3, gp, la = 5, …, c6 = second to last).
    let (coarse, cmarks) = catmull_rom(&ctrl, 1.0);
    let supraclinoid = cmarks[cmarks.len() - 2];
    let coarse_marks = [
        cmarks[3],
        cmarks[5],
        clinoid_ctrl.map_or(supraclinoid, |c| cmarks[c - 1]),
        supraclinoid,
    ];
    let coarse_genu = genu_ctrl.map(|g| cmarks[g - 1]);
    // Stage 2: widen any bend tighter than NATURAL_MIN_BEND lumen radii below the
    // cavernous segment, SIPHON_MIN_BEND in the siphon.
    let cum = cumulative(&coarse);
    let len = *cum.last().unwrap();
    let s_cav = cum[coarse_marks[1]];
    let r_min: Vec<f64> = cum
        .iter()
        .map(|s| {
            let f = if drawn && *s > s_cav + 1.0 {
                SIPHON_MIN_BEND
            } else {
                NATURAL_MIN_BEND
            };
            f * radius_at(*s, len, s_cav, r0, r_end, taper)
        })
        .collect();
    let relaxed = relax(coarse, &r_min);
    // Stage 3: a dense spline through the relaxed points.
    let k = relaxed.len();
    let mut ctrl = Vec::with_capacity(k + 2);
    ctrl.push(relaxed[0] * 2.0 - relaxed[1]);
    ctrl.extend_from_slice(&relaxed);
    ctrl.push(relaxed[k - 1] * 2.0 - relaxed[k - 2]);
    let (points, dmarks) = catmull_rom(&ctrl, DENSE_STEP_MM);
    let marks = coarse_marks.map(|m| dmarks[m]);
    let genu = coarse_genu.map(|g| dmarks[g]);

    let cum = cumulative(&points);
    let total = *cum.last().unwrap();
    let s_cav = cum[marks[1]];
    let radii = cum
        .iter()
        .map(|s| radius_at(*s, total, s_cav, r0, r_end, taper))
        .collect();
    let steps: Vec<f64> = points.windows(2).map(|w| w[0].distance(w[1])).collect();
    let tangents: Vec<DVec3> = points
        .windows(2)
        .map(|w| (w[1] - w[0]) / w[0].distance(w[1]))
        .collect();
    // Parallel-transport frames along the segments, and each turn's axis in them.
    let mut frame = DQuat::from_rotation_arc(DVec3::X, tangents[0]);
    let mut turns = Vec::with_capacity(tangents.len().saturating_sub(1));
    let mut skull_base_frame = frame;
    for (j, w) in tangents.windows(2).enumerate() {
        if j == marks[0] {
            skull_base_frame = frame;
        }
        let axis = w[0].cross(w[1]);
        let angle = axis.length().atan2(w[0].dot(w[1]));
        if axis.length() < 1e-12 {
            turns.push((0.0, DVec3::Y));
            continue;
        }
        let axis = axis.normalize();
        turns.push((angle, frame.inverse() * axis));
        frame = (DQuat::from_axis_angle(axis, angle) * frame).normalize();
    }
    // Keep the natural curvature near the terminus, in the siphon (from the foramen
    // lacerum on: its bends are drawn from the literature) and below the skull base (the
    // cervical segment keeps its shape; only its coil changes).
    let s_sb = cum[marks[0]];
    // (no drawn siphon: nothing is kept beyond the end and the neck)
    let s_genu = genu.map_or(f64::INFINITY, |g| cum[g]);
    let keep = cum[1..cum.len() - 1]
        .iter()
        .map(|s| {
            let end =
                smoothstep((s - (total - END_KEEP_FROM_MM)) / (END_KEEP_FROM_MM - END_KEEP_TO_MM));
            let neck = smoothstep((s_sb - s) / 5.0);
            end.max(neck)
        })
        .collect();
    let siphon = cum[1..cum.len() - 1]
        .iter()
        .map(|s| smoothstep((s - (s_genu - SIPHON_KEEP_RAMP_MM)) / SIPHON_KEEP_RAMP_MM))
        .collect();
    // Helical coil over [25 mm, skull base − 8 mm] of the cervical segment.
    let (sa, sbm) = (25.0, cum[marks[0]] - 8.0);
    let coil = cum
        .iter()
        .map(|s| {
            if sbm <= sa || *s <= sa || *s >= sbm {
                return (0.0, 0.0);
            }
            let v = (s - sa) / (sbm - sa);
            let env = (std::f64::consts::PI * v).sin().powi(2);
            (env, std::f64::consts::TAU * a.coil_turns * v + a.coil_phase)
        })
        .collect();
    Natural {
        points,
        radii,
        arc: cum,
        steps,
        turns,
        end_frame: frame,
        skull_base_frame,
        keep,
        siphon,
        coil,
        marks,
        drawn,
        coil_handedness: if a.coil_right_handed { 1.0 } else { -1.0 },
    }
}

/// Curvature gain at knob `k`: `k` up to 1, then up to [`SIPHON_GAIN_ABOVE_ONE`] more
/// between knob 1 and 2.
fn curvature_gain(k: f64) -> f64 {
    if k <= 1.0 {
        k
    } else {
        1.0 + SIPHON_GAIN_ABOVE_ONE * (k - 1.0).min(1.0)
    }
}

/// The dense ICA for knob `k`.
///
/// Every turn of the natural course is scaled by the curvature gain (blended back to 1 near
/// the terminus) and the course is re-integrated from the terminus backward in its
/// parallel-transport frame: arc length is kept, curvature is scaled exactly (so a flatter
/// ICA never gets a tighter bend), and the terminus and its tangent never move. Below the
/// skull base the cervical segment keeps its natural shape and is turned back to its
/// natural orientation; a smooth displacement then undoes [`SKULL_BASE_RESTORE`] of the
/// skull base's horizontal drift. Above knob 1 a cervical coil of amplitude
/// (k − 1) × [`COIL_MM_PER_KNOB`] is added.
fn shaped(nat: &Natural, k: f64) -> Vec<DVec3> {
    let g = curvature_gain(k);
    let gs = if g < 1.0 {
        1.0 - SIPHON_FOLLOW * (1.0 - g)
    } else {
        1.0
    };
    let n = nat.points.len();
    let mut pts = vec![DVec3::ZERO; n];
    pts[n - 1] = nat.points[n - 1];
    let mut frame = nat.end_frame;
    pts[n - 2] = pts[n - 1] - (frame * DVec3::X) * nat.steps[n - 2];
    let sb = nat.marks[0];
    let fix_steps = ((REALIGN_MM / DENSE_STEP_MM).round() as usize).clamp(1, sb.max(1));
    let mut fix = DQuat::IDENTITY;
    for j in (0..n - 2).rev() {
        // Turn j goes from segment j to segment j + 1; undo it (scaled) to get segment j.
        let (angle, local_axis) = nat.turns[j];
        if angle != 0.0 {
            let (e, m) = (nat.keep[j], nat.siphon[j]);
            let free = g * (1.0 - m) + gs * m;
            let w = free + (1.0 - free) * e;
            let axis = frame * local_axis;
            frame = (DQuat::from_axis_angle(axis, -w * angle) * frame).normalize();
        }
        if j == sb {
            // The scaled turns above the skull base changed the direction the course arrives
            // from; turn it back gradually over REALIGN_MM so the cervical ICA keeps its
            // natural orientation (the neck stays below the skull base).
            let (axis, angle) = (nat.skull_base_frame * frame.inverse()).to_axis_angle();
            fix = DQuat::from_axis_angle(axis, angle / fix_steps as f64);
        }
        if j < sb && j + fix_steps >= sb {
            frame = (fix * frame).normalize();
        }
        pts[j] = pts[j + 1] - (frame * DVec3::X) * nat.steps[j];
    }
    // The changed turns also moved the skull base; slide it back horizontally to its
    // natural place (its height may change: that is where the length goes) with a smooth
    // displacement that fades out toward the terminus (whose last part is fixed), so the
    // neck stays lateral to and behind the terminus as in the natural course.
    let shift =
        (nat.points[sb] - pts[sb]) * DVec3::new(SKULL_BASE_RESTORE, SKULL_BASE_RESTORE, 0.0);
    let s_keep = if nat.drawn {
        nat.arc[nat.marks[1]] - SIPHON_KEEP_RAMP_MM
    } else {
        nat.arc[n - 1] - END_KEEP_FROM_MM
    };
    let s_sb = nat.arc[sb];
    for (p, s) in pts.iter_mut().zip(&nat.arc) {
        let f = if *s <= s_sb {
            1.0
        } else {
            1.0 - smoothstep((s - s_sb) / (s_keep - s_sb).max(1.0))
        };
        *p += shift * f;
    }
    let amp = (k - 1.0).max(0.0) * COIL_MM_PER_KNOB;
    if amp > 0.0 {
        let axis = (pts[nat.marks[0]] - pts[0]).normalize();
        let e1 = perpendicular(DVec3::X, axis);
        let e2 = axis.cross(e1) * nat.coil_handedness;
        for (p, (env, ph)) in pts.iter_mut().zip(&nat.coil) {
            if *env > 0.0 {
                *p += (e1 * ph.cos() + e2 * ph.sin()) * (amp * env);
            }
        }
    }
    pts
}

/// An ICA built for one side (side-local frame).
pub(crate) struct BuiltIca {
    pub points: Vec<DVec3>,
    pub radii: Vec<f64>,
    pub segments: Vec<SegmentMark>,
    /// Point spacing used, mm.
    pub spacing_mm: f64,
    pub knob: f64,
    pub target_tortuosity: f64,
}

fn tortuosity_at(nat: &Natural, k: f64, spacing: f64) -> f64 {
    let (pts, _) = resample(&shaped(nat, k), spacing, 2);
    tortuosity(&pts).unwrap_or(f64::INFINITY)
}

/// The solve stops when the tortuosity is within this of the target.
const SOLVE_TOLERANCE: f64 = 1e-6;

/// Knob values scanned to bracket the target before bisection.
const KNOB_GRID: [f64; 14] = [
    0.3, 0.4, 0.5, 0.6, 0.7, 0.8, 0.9, 1.0, 1.25, 1.5, 2.0, 3.0, 4.0, 5.0,
];

/// Solve the knob for `target` by a bracketing scan and bisection. Returns the knob, or the
/// reachable range when the target lies outside it.
fn solve_knob(nat: &Natural, target: f64, spacing: f64) -> std::result::Result<f64, (f64, f64)> {
    let ts: Vec<f64> = KNOB_GRID
        .iter()
        .map(|k| tortuosity_at(nat, *k, spacing))
        .collect();
    let lo = ts.iter().cloned().fold(f64::INFINITY, f64::min);
    let hi = ts.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let Some(i) = (0..ts.len() - 1)
        .find(|&i| ts[i].min(ts[i + 1]) <= target && target <= ts[i].max(ts[i + 1]))
    else {
        return Err((lo, hi));
    };
    // Illinois (modified regula falsi) on f(k) = T(k) − target within the bracket.
    let (mut a, mut b) = (KNOB_GRID[i], KNOB_GRID[i + 1]);
    let (mut fa, mut fb) = (ts[i] - target, ts[i + 1] - target);
    let mut side = 0;
    for _ in 0..60 {
        if fa.abs() < SOLVE_TOLERANCE {
            return Ok(a);
        }
        if fb.abs() < SOLVE_TOLERANCE {
            return Ok(b);
        }
        let m = (a * fb - b * fa) / (fb - fa);
        let fm = tortuosity_at(nat, m, spacing) - target;
        if (fm > 0.0) == (fb > 0.0) {
            b = m;
            fb = fm;
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        } else {
            a = m;
            fa = fm;
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        }
    }
    Ok(if fa.abs() < fb.abs() { a } else { b })
}

/// Build one ICA: solve the knob for the side's target tortuosity, resample, set radii and
/// segment marks.
pub(crate) fn build_ica(
    sd: &SideDraws,
    params: &GeneratorParams,
    spacing: f64,
) -> Result<BuiltIca> {
    let nat = natural(
        sd,
        params.ica_taper_mm_per_mm,
        params.siphon_model == SiphonModel::Drawn,
    );
    let knob = match solve_knob(&nat, sd.target_tortuosity, spacing) {
        Ok(k) => k,
        Err((lo, hi)) if !sd.target_is_asked => {
            // A drawn (not asked) target outside this anatomy's range: take the nearest end.
            let t = sd.target_tortuosity.clamp(lo + 1e-9, hi - 1e-9);
            solve_knob(&nat, t, spacing).unwrap_or(1.0)
        }
        Err((lo, hi)) => {
            return Err(AnatomyError::Param {
                name: "ica_tortuosity",
                message: format!(
                    "{}ICA tortuosity {} is unreachable for this seed's anatomy \
                     (reachable: {lo:.3} to {hi:.3}); try another seed or target",
                    sd.side.letter(),
                    sd.target_tortuosity
                ),
            })
        }
    };
    let dense = shaped(&nat, knob);
    let index: Vec<f64> = (0..dense.len()).map(|i| i as f64).collect();
    let (points, at, h) = resample_with(&dense, &index, spacing);
    let n = points.len();
    // Radii come from the natural course (they do not depend on the knob).
    let mut radii: Vec<f64> = at
        .iter()
        .map(|x| {
            let i = (x.floor() as usize).min(nat.radii.len() - 2);
            let f = x - i as f64;
            nat.radii[i] * (1.0 - f) + nat.radii[i + 1] * f
        })
        .collect();
    radii[n - 1] = sd.ica_terminus_radius_mm();
    radii[0] = sd.ica_radius_mm;
    let mark = |m: usize| {
        at.iter()
            .position(|x| *x >= m as f64)
            .unwrap_or(n - 2)
            .clamp(1, n - 2)
    };
    let mut segments = vec![
        SegmentMark {
            segment: IcaSegment::Cervical,
            start_point: 0,
        },
        SegmentMark {
            segment: IcaSegment::Petrous,
            start_point: mark(nat.marks[0]),
        },
        SegmentMark {
            segment: IcaSegment::Cavernous,
            start_point: mark(nat.marks[1]),
        },
        SegmentMark {
            segment: IcaSegment::Supraclinoid,
            start_point: mark(nat.marks[3]),
        },
    ];
    if nat.drawn {
        segments.insert(
            3,
            SegmentMark {
                segment: IcaSegment::Clinoid,
                start_point: mark(nat.marks[2]),
            },
        );
    }
    let reached = tortuosity(&points).unwrap_or(f64::NAN);
    Ok(BuiltIca {
        points,
        radii,
        segments,
        spacing_mm: h,
        knob,
        target_tortuosity: if sd.target_is_asked {
            sd.target_tortuosity
        } else {
            reached
        },
    })
}
