//! Morphometry: the numbers the paper's Table 1 reports, and the geometry the devices feel,
//! computed from the centerlines.
//!
//! Why: the built-in cases must match Table 1 *as measured*, not as declared; and whether
//! a task needs rotation depends on what a wire tip meets — the take-off of the branches at
//! the ICA terminus over the first millimetres, and the tightest turns of the siphon — which
//! an angle read on 10 mm chords hides (a branch that leaves along the ICA and bends away
//! later reads right on 10 mm chords and wrong where the wire meets it).
//!
//! **Definitions** (every angle is a change of direction: 0° = straight on; see
//! `docs/anatomy.md` for the table against the literature):
//! - *tortuosity* (paper, after Lahlouh 2023): the geodesic length of the whole ICA branch,
//!   cervical origin to terminus, over the distance between its end points; *radius at
//!   origin*: the first radius of the ICA / M1 branch.
//! - *take-off angle at c mm* ([`TAKEOFF_CHORDS_MM`]: 3 and 5 mm): between the chord over
//!   the ICA's last c mm (toward the terminus) and the chord over the branch's first c mm.
//!   The 10 mm-chord angles ([`ANGLE_CHORD_MM`]) are kept as the angiographic reading.
//! - *largest turn over 10 mm* ([`TURN_WINDOW_MM`]): the largest angle between the chords
//!   over the two 5 mm halves of any 10 mm of ICA centerline within its distal
//!   [`DISTAL_ICA_MM`] (chords, not point tangents: robust to point noise; a corner reads its
//!   angle, a circle of radius R reads 5 mm / R).
//! - *C4 / C5 bends*: the bends into and out of the clinoid (C5) segment, read as the
//!   angiographer does, between lines through the straight parts either side (after
//!   Bouthillier's segments: C4 cavernous, C5 clinoid, C6 ophthalmic). On an ICA with
//!   clinoid and supraclinoid marks (generated cases): C4 is the angle between the chord
//!   over [m − 12, m − 8] mm before the clinoid mark m and the clinoid direction (the chord
//!   m ± 0.5 mm); C5 the angle between the clinoid direction and the chord over the first
//!   4 mm of the supraclinoid segment. Without marks (most imports) the two strongest
//!   maxima of the 6 mm turn profile in the siphon (from 5 mm before a cavernous mark, else
//!   the last [`SIPHON_SEARCH_MM`]; ≥ 6 mm apart) are the apexes, in arc order C4 then C5,
//!   each read between 3 mm limb chords outside a 6 mm window about it.
//! - *terminus radius ratio*: the ICA radius 2 mm before the terminus over the M1 radius
//!   2 mm after it ([`TERMINUS_RADIUS_OFFSET_MM`]; away from the junction point, where
//!   imported inscribed-sphere radii swell).

mod curve;

use serde::{Deserialize, Serialize};

use crate::case::Case;
use crate::tree::{Artery, Branch, BranchEnd, IcaSegment, Side, VesselTree};

pub use curve::{angle_deg, tortuosity, Polyline};

/// Chord length of the angiographic terminus angles (`*_ica_mca_angle_deg` …), mm.
pub const ANGLE_CHORD_MM: f64 = 10.0;
/// Chord lengths of the take-off angles, mm: where a wire tip meets the branch.
pub const TAKEOFF_CHORDS_MM: [f64; 2] = [3.0, 5.0];
/// Arc window of the "largest turn" measure, mm.
pub const TURN_WINDOW_MM: f64 = 10.0;
/// The distal part of the ICA searched for its largest turn, mm (the siphon and petrous
/// segments of a typical ICA; the cervical segment below is left out).
pub const DISTAL_ICA_MM: f64 = 130.0;
/// Without segment marks, the siphon bends are searched in the ICA's last this many mm
/// (cavernous to terminus is 33 ± 6 mm).
pub const SIPHON_SEARCH_MM: f64 = 50.0;
/// Marked siphons: length of the limb chords of the C4/C5 bends, mm.
pub const SIPHON_LIMB_MM: f64 = 4.0;
/// Marked siphons: the C4 bend's incoming limb ends this far before the clinoid mark, mm
/// (the genu's arc fits in between).
pub const C4_LIMB_OFFSET_MM: f64 = 8.0;
/// Marked siphons: the clinoid direction is the chord ± this about its mark, mm.
pub const CLINOID_TANGENT_HALF_MM: f64 = 0.5;
/// Unmarked siphons: window of the turn profile whose maxima are the bend apexes, mm.
pub const BEND_WINDOW_MM: f64 = 6.0;
/// Unmarked siphons: half width of the window skipped around a bend apex before the limb
/// chords, mm.
pub const BEND_GAP_MM: f64 = 3.0;
/// Unmarked siphons: length of each limb chord of a bend angle, mm.
pub const BEND_LIMB_MM: f64 = 3.0;
/// Unmarked siphons: smallest separation of two bend apexes, mm.
pub const BEND_SEPARATION_MM: f64 = 6.0;
/// Smallest 10 mm turn that counts as a bend apex, degrees.
pub const BEND_MIN_TURN_DEG: f64 = 15.0;
/// Distance from the terminus at which the terminus radius ratio is read, mm.
pub const TERMINUS_RADIUS_OFFSET_MM: f64 = 2.0;

/// The morphometry of one side; `None` where the case lacks the vessel or it is too short.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct SideMorphometry {
    /// ICA tortuosity (dimensionless, ≥ 1).
    pub ica_tortuosity: Option<f64>,
    /// ICA radius at its origin, mm.
    pub ica_radius_mm: Option<f64>,
    /// M1 radius at its origin, mm.
    pub mca_radius_mm: Option<f64>,
    /// ICA centerline length, mm.
    pub ica_length_mm: Option<f64>,
    /// M1 centerline length, mm.
    pub m1_length_mm: Option<f64>,
    /// ICA–MCA angle between 10 mm chords, degrees.
    pub ica_mca_angle_deg: Option<f64>,
    /// ICA–ACA (A1) angle between 10 mm chords, degrees.
    pub ica_aca_angle_deg: Option<f64>,
    /// M1–A1 angle between their first 10 mm chords (total bifurcation angle), degrees.
    pub mca_aca_angle_deg: Option<f64>,
    /// MCA take-off on 3 mm chords, degrees.
    pub mca_takeoff_3mm_deg: Option<f64>,
    /// MCA take-off on 5 mm chords, degrees.
    pub mca_takeoff_5mm_deg: Option<f64>,
    /// ACA (A1) take-off on 3 mm chords, degrees.
    pub aca_takeoff_3mm_deg: Option<f64>,
    /// ACA (A1) take-off on 5 mm chords, degrees.
    pub aca_takeoff_5mm_deg: Option<f64>,
    /// Largest turn over 10 mm of the distal 130 mm of the ICA, degrees.
    pub max_turn_10mm_deg: Option<f64>,
    /// Where that turn is: its window centre's distance from the terminus along the ICA, mm.
    pub max_turn_from_terminus_mm: Option<f64>,
    /// The siphon's main (C4) bend, degrees.
    pub c4_bend_deg: Option<f64>,
    /// The siphon's distal (C5) bend, degrees.
    pub c5_bend_deg: Option<f64>,
    /// ICA radius over M1 radius, read 2 mm either side of the terminus (dimensionless).
    pub terminus_radius_ratio: Option<f64>,
}

/// Table 1 quantities of one case plus the device-relevant measures, flat with `r`/`l`
/// prefixes (the keys of `endonav anatomy table --json`); `None` where the case lacks the
/// vessel (e.g. an imported case with one side only).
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
    /// Right MCA take-off on 3 mm chords, degrees.
    pub r_mca_takeoff_3mm_deg: Option<f64>,
    /// Left MCA take-off on 3 mm chords, degrees.
    pub l_mca_takeoff_3mm_deg: Option<f64>,
    /// Right MCA take-off on 5 mm chords, degrees.
    pub r_mca_takeoff_5mm_deg: Option<f64>,
    /// Left MCA take-off on 5 mm chords, degrees.
    pub l_mca_takeoff_5mm_deg: Option<f64>,
    /// Right ACA take-off on 3 mm chords, degrees.
    pub r_aca_takeoff_3mm_deg: Option<f64>,
    /// Left ACA take-off on 3 mm chords, degrees.
    pub l_aca_takeoff_3mm_deg: Option<f64>,
    /// Right ACA take-off on 5 mm chords, degrees.
    pub r_aca_takeoff_5mm_deg: Option<f64>,
    /// Left ACA take-off on 5 mm chords, degrees.
    pub l_aca_takeoff_5mm_deg: Option<f64>,
    /// Right ICA: largest turn over 10 mm of its distal 130 mm, degrees.
    pub r_max_turn_10mm_deg: Option<f64>,
    /// Left ICA: largest turn over 10 mm of its distal 130 mm, degrees.
    pub l_max_turn_10mm_deg: Option<f64>,
    /// Right ICA: distance of that turn from the terminus, mm.
    pub r_max_turn_from_terminus_mm: Option<f64>,
    /// Left ICA: distance of that turn from the terminus, mm.
    pub l_max_turn_from_terminus_mm: Option<f64>,
    /// Right siphon C4 bend, degrees.
    pub r_c4_bend_deg: Option<f64>,
    /// Left siphon C4 bend, degrees.
    pub l_c4_bend_deg: Option<f64>,
    /// Right siphon C5 bend, degrees.
    pub r_c5_bend_deg: Option<f64>,
    /// Left siphon C5 bend, degrees.
    pub l_c5_bend_deg: Option<f64>,
    /// Right ICA/M1 radius ratio at the terminus (dimensionless).
    pub r_terminus_radius_ratio: Option<f64>,
    /// Left ICA/M1 radius ratio at the terminus (dimensionless).
    pub l_terminus_radius_ratio: Option<f64>,
}

impl Morphometry {
    /// The ICA tortuosity on `side`.
    pub fn ica_tortuosity(&self, side: Side) -> Option<f64> {
        self.side(side).ica_tortuosity
    }

    /// The ICA origin radius on `side`, mm.
    pub fn ica_radius_mm(&self, side: Side) -> Option<f64> {
        self.side(side).ica_radius_mm
    }

    /// The MCA origin radius on `side`, mm.
    pub fn mca_radius_mm(&self, side: Side) -> Option<f64> {
        self.side(side).mca_radius_mm
    }

    /// Everything measured on `side`.
    pub fn side(&self, side: Side) -> SideMorphometry {
        match side {
            Side::Right => SideMorphometry {
                ica_tortuosity: self.rica_tortuosity,
                ica_radius_mm: self.rica_radius_mm,
                mca_radius_mm: self.rmca_radius_mm,
                ica_length_mm: self.rica_length_mm,
                m1_length_mm: self.rm1_length_mm,
                ica_mca_angle_deg: self.r_ica_mca_angle_deg,
                ica_aca_angle_deg: self.r_ica_aca_angle_deg,
                mca_aca_angle_deg: self.r_mca_aca_angle_deg,
                mca_takeoff_3mm_deg: self.r_mca_takeoff_3mm_deg,
                mca_takeoff_5mm_deg: self.r_mca_takeoff_5mm_deg,
                aca_takeoff_3mm_deg: self.r_aca_takeoff_3mm_deg,
                aca_takeoff_5mm_deg: self.r_aca_takeoff_5mm_deg,
                max_turn_10mm_deg: self.r_max_turn_10mm_deg,
                max_turn_from_terminus_mm: self.r_max_turn_from_terminus_mm,
                c4_bend_deg: self.r_c4_bend_deg,
                c5_bend_deg: self.r_c5_bend_deg,
                terminus_radius_ratio: self.r_terminus_radius_ratio,
            },
            Side::Left => SideMorphometry {
                ica_tortuosity: self.lica_tortuosity,
                ica_radius_mm: self.lica_radius_mm,
                mca_radius_mm: self.lmca_radius_mm,
                ica_length_mm: self.lica_length_mm,
                m1_length_mm: self.lm1_length_mm,
                ica_mca_angle_deg: self.l_ica_mca_angle_deg,
                ica_aca_angle_deg: self.l_ica_aca_angle_deg,
                mca_aca_angle_deg: self.l_mca_aca_angle_deg,
                mca_takeoff_3mm_deg: self.l_mca_takeoff_3mm_deg,
                mca_takeoff_5mm_deg: self.l_mca_takeoff_5mm_deg,
                aca_takeoff_3mm_deg: self.l_aca_takeoff_3mm_deg,
                aca_takeoff_5mm_deg: self.l_aca_takeoff_5mm_deg,
                max_turn_10mm_deg: self.l_max_turn_10mm_deg,
                max_turn_from_terminus_mm: self.l_max_turn_from_terminus_mm,
                c4_bend_deg: self.l_c4_bend_deg,
                c5_bend_deg: self.l_c5_bend_deg,
                terminus_radius_ratio: self.l_terminus_radius_ratio,
            },
        }
    }

    fn from_sides(case: String, r: SideMorphometry, l: SideMorphometry) -> Morphometry {
        Morphometry {
            case,
            rica_tortuosity: r.ica_tortuosity,
            lica_tortuosity: l.ica_tortuosity,
            rica_radius_mm: r.ica_radius_mm,
            rmca_radius_mm: r.mca_radius_mm,
            lica_radius_mm: l.ica_radius_mm,
            lmca_radius_mm: l.mca_radius_mm,
            rica_length_mm: r.ica_length_mm,
            lica_length_mm: l.ica_length_mm,
            rm1_length_mm: r.m1_length_mm,
            lm1_length_mm: l.m1_length_mm,
            r_ica_mca_angle_deg: r.ica_mca_angle_deg,
            l_ica_mca_angle_deg: l.ica_mca_angle_deg,
            r_ica_aca_angle_deg: r.ica_aca_angle_deg,
            l_ica_aca_angle_deg: l.ica_aca_angle_deg,
            r_mca_aca_angle_deg: r.mca_aca_angle_deg,
            l_mca_aca_angle_deg: l.mca_aca_angle_deg,
            r_mca_takeoff_3mm_deg: r.mca_takeoff_3mm_deg,
            l_mca_takeoff_3mm_deg: l.mca_takeoff_3mm_deg,
            r_mca_takeoff_5mm_deg: r.mca_takeoff_5mm_deg,
            l_mca_takeoff_5mm_deg: l.mca_takeoff_5mm_deg,
            r_aca_takeoff_3mm_deg: r.aca_takeoff_3mm_deg,
            l_aca_takeoff_3mm_deg: l.aca_takeoff_3mm_deg,
            r_aca_takeoff_5mm_deg: r.aca_takeoff_5mm_deg,
            l_aca_takeoff_5mm_deg: l.aca_takeoff_5mm_deg,
            r_max_turn_10mm_deg: r.max_turn_10mm_deg,
            l_max_turn_10mm_deg: l.max_turn_10mm_deg,
            r_max_turn_from_terminus_mm: r.max_turn_from_terminus_mm,
            l_max_turn_from_terminus_mm: l.max_turn_from_terminus_mm,
            r_c4_bend_deg: r.c4_bend_deg,
            l_c4_bend_deg: l.c4_bend_deg,
            r_c5_bend_deg: r.c5_bend_deg,
            l_c5_bend_deg: l.c5_bend_deg,
            r_terminus_radius_ratio: r.terminus_radius_ratio,
            l_terminus_radius_ratio: l.terminus_radius_ratio,
        }
    }
}

/// True when `child` starts at the end of `ica`: a joint says so, or its first point lies
/// within the ICA's end radius of the ICA's last point (imported centerlines).
fn starts_at_terminus(tree: &VesselTree, ica: usize, child: usize) -> bool {
    let ib = &tree.branches[ica];
    let cb = &tree.branches[child];
    let joined = tree.joints.iter().any(|j| {
        j.branch == child
            && j.end == BranchEnd::Start
            && j.host == ica
            && j.host_point + 1 == ib.len()
    });
    let end = *ib.points_mm.last().expect("validated branch");
    let r = *ib.radii_mm.last().expect("validated branch");
    joined || cb.points_mm[0].distance(end) <= r
}

/// Angle between the ICA's last `chord_mm` and the first `chord_mm` of `child`, degrees.
fn terminus_angle(ica: &Branch, child: &Branch, chord_mm: f64) -> Option<f64> {
    let i = Polyline::new(&ica.points_mm);
    let c = Polyline::new(&child.points_mm);
    let (li, lc) = (i.length_mm(), c.length_mm());
    if li < chord_mm || lc < chord_mm {
        return None;
    }
    angle_deg(i.chord(li - chord_mm, li), c.chord(0.0, chord_mm))
}

/// Arc length of the first point of `segment` on an ICA that carries segment marks.
fn mark_arc(ica: &Branch, arcs: &[f64], segment: IcaSegment) -> Option<f64> {
    ica.segments
        .iter()
        .find(|m| m.segment == segment)
        .and_then(|m| arcs.get(m.start_point).copied())
}

/// The siphon bends (C4, C5) of an ICA, degrees (see the module doc).
fn siphon_bends(ica: &Branch) -> (Option<f64>, Option<f64>) {
    let line = Polyline::new(&ica.points_mm);
    let len = line.length_mm();
    let arcs = ica.arc_lengths_mm();
    let clinoid = mark_arc(ica, &arcs, IcaSegment::Clinoid);
    let supraclinoid = mark_arc(ica, &arcs, IcaSegment::Supraclinoid);
    if let (Some(cl), Some(sc)) = (clinoid, supraclinoid) {
        // Lines through the straight parts either side of each bend.
        let h = CLINOID_TANGENT_HALF_MM;
        let clinoid_dir = line.chord(cl - h, cl + h);
        let before = line.chord(
            cl - C4_LIMB_OFFSET_MM - SIPHON_LIMB_MM,
            cl - C4_LIMB_OFFSET_MM,
        );
        let after = line.chord(sc, (sc + SIPHON_LIMB_MM).min(len));
        return (
            angle_deg(before, clinoid_dir),
            angle_deg(clinoid_dir, after),
        );
    }
    let from = mark_arc(ica, &arcs, IcaSegment::Cavernous)
        .map(|s| (s - 5.0).max(0.0))
        .unwrap_or((len - SIPHON_SEARCH_MM).max(0.0));
    let profile = line.turn_profile(BEND_WINDOW_MM, from, len);
    let mut apexes = line.bend_apexes(
        BEND_WINDOW_MM,
        &profile,
        BEND_MIN_TURN_DEG,
        BEND_SEPARATION_MM,
    );
    apexes.truncate(2);
    apexes.sort_by(|a, b| a.0.total_cmp(&b.0));
    let bend = |k: usize| {
        apexes
            .get(k)
            .and_then(|a| line.bend_deg(a.0, BEND_GAP_MM, BEND_LIMB_MM))
    };
    (bend(0), bend(1))
}

/// Measure one side of a tree.
pub fn side_morphometry(tree: &VesselTree, side: Side) -> SideMorphometry {
    let ica_id = tree.find_one(Artery::Ica, side);
    let ica = ica_id.map(|i| &tree.branches[i]);
    let m1_id = tree.find_one(Artery::M1, side);
    let a1_id = tree.find_one(Artery::A1, side);
    let attached = |child: Option<usize>| match (ica_id, child) {
        (Some(i), Some(c)) if starts_at_terminus(tree, i, c) => Some(&tree.branches[c]),
        _ => None,
    };
    let (m1, a1) = (attached(m1_id), attached(a1_id));
    let angle = |child: Option<&Branch>, chord| terminus_angle(ica?, child?, chord);
    let m1_any = m1_id.map(|i| &tree.branches[i]);
    let bifurcation = match (m1, a1) {
        (Some(m), Some(a)) => angle_deg(
            Polyline::new(&m.points_mm).chord(0.0, ANGLE_CHORD_MM),
            Polyline::new(&a.points_mm).chord(0.0, ANGLE_CHORD_MM),
        ),
        _ => None,
    };
    let turn = ica.and_then(|b| {
        let line = Polyline::new(&b.points_mm);
        let len = line.length_mm();
        line.max_turn(TURN_WINDOW_MM, len - DISTAL_ICA_MM, len)
            .map(|(s, t)| (t, len - s))
    });
    let (c4, c5) = ica.map(siphon_bends).unwrap_or((None, None));
    let ratio = match (ica, m1) {
        (Some(i), Some(m)) => {
            let ri = i.sample(i.length_mm() - TERMINUS_RADIUS_OFFSET_MM).1;
            let rm = m.sample(TERMINUS_RADIUS_OFFSET_MM).1;
            Some(ri / rm)
        }
        _ => None,
    };
    SideMorphometry {
        ica_tortuosity: ica.and_then(|b| tortuosity(&b.points_mm)),
        ica_radius_mm: ica.map(|b| b.radii_mm[0]),
        mca_radius_mm: m1_any.map(|b| b.radii_mm[0]),
        ica_length_mm: ica.map(|b| b.length_mm()),
        m1_length_mm: m1_any.map(|b| b.length_mm()),
        ica_mca_angle_deg: angle(m1, ANGLE_CHORD_MM),
        ica_aca_angle_deg: angle(a1, ANGLE_CHORD_MM),
        mca_aca_angle_deg: bifurcation,
        mca_takeoff_3mm_deg: angle(m1, TAKEOFF_CHORDS_MM[0]),
        mca_takeoff_5mm_deg: angle(m1, TAKEOFF_CHORDS_MM[1]),
        aca_takeoff_3mm_deg: angle(a1, TAKEOFF_CHORDS_MM[0]),
        aca_takeoff_5mm_deg: angle(a1, TAKEOFF_CHORDS_MM[1]),
        max_turn_10mm_deg: turn.map(|t| t.0),
        max_turn_from_terminus_mm: turn.map(|t| t.1),
        c4_bend_deg: c4,
        c5_bend_deg: c5,
        terminus_radius_ratio: ratio,
    }
}

/// Compute the morphometry of a case from its geometry.
///
/// ```
/// let m = anatomy::morphometry(&anatomy::builtin_case("vasc05").unwrap());
/// assert!((m.rica_tortuosity.unwrap() - 1.10).abs() < 0.005); // Table 1: 1.10
/// assert_eq!(m.lica_radius_mm, Some(2.49));
/// assert!(m.r_mca_takeoff_3mm_deg.is_some() && m.l_c4_bend_deg.is_some());
/// ```
pub fn morphometry(case: &Case) -> Morphometry {
    Morphometry::from_sides(
        case.name.clone(),
        side_morphometry(&case.tree, Side::Right),
        side_morphometry(&case.tree, Side::Left),
    )
}

/// Parts of one vessel closer than this many lumen radii (plus
/// [`SELF_CLEARANCE_ARC_EXTRA_MM`]) along its centerline are neighbours, not a fold:
/// [`self_clearance`] only compares points farther apart.
pub const SELF_CLEARANCE_ARC_RADII: f64 = 3.0;
/// Added to the arc of [`SELF_CLEARANCE_ARC_RADII`], mm, so that on a thin straight vessel
/// (r < 0.5 mm) two compared points are never closer than their radii plus 1 mm.
pub const SELF_CLEARANCE_ARC_EXTRA_MM: f64 = 1.0;

/// The closest approach of a vessel's lumen to itself: over every pair of centerline
/// points i < j more than [`SELF_CLEARANCE_ARC_RADII`] × max(rᵢ, rⱼ) +
/// [`SELF_CLEARANCE_ARC_EXTRA_MM`] apart along the centerline, the smallest gap |pᵢ − pⱼ| − (rᵢ + rⱼ) between the two tube surfaces.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SelfClearance {
    /// Smallest surface gap, mm (negative: the lumen overlaps itself).
    pub gap_mm: f64,
    /// The pair's point indices.
    pub points: (usize, usize),
}

/// The self-clearance of a branch's lumen (see [`SelfClearance`]); `None` when no pair of
/// points is far enough apart along it (a short branch). O(n²) in the point count.
///
/// ```
/// use anatomy::{self_clearance, Artery, Branch, Label, Side};
/// # use glam::DVec3;
/// // A hairpin: two parallel 20 mm limbs 8 mm apart, lumen radius 2 mm: a 4 mm gap.
/// let mut pts: Vec<DVec3> = (0..=20).map(|k| DVec3::new(k as f64, 0.0, 0.0)).collect();
/// pts.extend((0..=20).rev().map(|k| DVec3::new(k as f64, 8.0, 0.0)));
/// let b = Branch { name: "hairpin".into(), label: Label::new(Artery::Ica, Side::Left),
///     radii_mm: vec![2.0; pts.len()], points_mm: pts, segments: vec![] };
/// assert!((self_clearance(&b).unwrap().gap_mm - 4.0).abs() < 1e-9);
/// ```
pub fn self_clearance(branch: &Branch) -> Option<SelfClearance> {
    let (p, r) = (&branch.points_mm, &branch.radii_mm);
    let s = branch.arc_lengths_mm();
    let mut best: Option<SelfClearance> = None;
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            if s[j] - s[i]
                <= SELF_CLEARANCE_ARC_RADII * r[i].max(r[j]) + SELF_CLEARANCE_ARC_EXTRA_MM
            {
                continue;
            }
            let gap = p[i].distance(p[j]) - (r[i] + r[j]);
            if best.is_none_or(|b| gap < b.gap_mm) {
                best = Some(SelfClearance {
                    gap_mm: gap,
                    points: (i, j),
                });
            }
        }
    }
    best
}

/// Summary of a sample of one measure: count, mean, SD, min, max.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Distribution {
    /// Number of values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub sd: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Distribution {
    /// Summarise the finite values of `values`; `None` when there are none.
    pub fn of(values: impl IntoIterator<Item = f64>) -> Option<Distribution> {
        let v: Vec<f64> = values.into_iter().filter(|x| x.is_finite()).collect();
        if v.is_empty() {
            return None;
        }
        let n = v.len();
        let mean = v.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        Some(Distribution {
            n,
            mean,
            sd: var.sqrt(),
            min: v.iter().copied().fold(f64::INFINITY, f64::min),
            max: v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::{Joint, Label, SegmentMark};
    use glam::DVec3;

    fn branch(name: &str, artery: Artery, points: Vec<DVec3>, r: f64) -> Branch {
        Branch {
            name: name.into(),
            label: Label::new(artery, Side::Left),
            radii_mm: vec![r; points.len()],
            points_mm: points,
            segments: Vec::new(),
        }
    }

    fn line(from: DVec3, dir: DVec3, len: f64, h: f64) -> Vec<DVec3> {
        let n = (len / h).ceil() as usize;
        (0..=n)
            .map(|k| from + dir.normalize() * (len * k as f64 / n as f64))
            .collect()
    }

    /// A terminus in the x–z plane: the ICA comes up +z; the M1 leaves at `m_deg` toward
    /// +x, straight; the A1 leaves at `a_deg` toward −x and bends back after `a_bend_mm`.
    fn terminus_tree(m_deg: f64, a_deg: f64, a_bend_mm: f64) -> VesselTree {
        let ica = line(DVec3::new(0.0, 0.0, -60.0), DVec3::Z, 60.0, 0.5);
        let dir = |deg: f64, sx: f64| {
            let a = f64::to_radians(deg);
            DVec3::new(sx * a.sin(), 0.0, a.cos())
        };
        let m1 = line(DVec3::ZERO, dir(m_deg, 1.0), 20.0, 0.5);
        let mut a1 = line(DVec3::ZERO, dir(a_deg, -1.0), a_bend_mm, 0.5);
        let bend_end = *a1.last().unwrap();
        a1.extend(line(bend_end, DVec3::Z, 12.0, 0.5).into_iter().skip(1));
        let n = ica.len();
        VesselTree {
            branches: vec![
                branch("ICA", Artery::Ica, ica, 1.45),
                branch("M1", Artery::M1, m1, 1.25),
                branch("A1", Artery::A1, a1, 0.95),
            ],
            joints: [1, 2]
                .map(|b| Joint {
                    branch: b,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: n - 1,
                })
                .to_vec(),
        }
    }

    #[test]
    fn takeoff_angles_on_a_planar_terminus_are_exact() {
        let m = side_morphometry(&terminus_tree(44.0, 100.0, 20.0), Side::Left);
        for got in [
            m.mca_takeoff_3mm_deg,
            m.mca_takeoff_5mm_deg,
            m.ica_mca_angle_deg,
        ] {
            assert!((got.unwrap() - 44.0).abs() < 1e-9, "{got:?}");
        }
        for got in [
            m.aca_takeoff_3mm_deg,
            m.aca_takeoff_5mm_deg,
            m.ica_aca_angle_deg,
        ] {
            assert!((got.unwrap() - 100.0).abs() < 1e-9, "{got:?}");
        }
        assert!((m.mca_aca_angle_deg.unwrap() - 144.0).abs() < 1e-9);
        assert!((m.terminus_radius_ratio.unwrap() - 1.45 / 1.25).abs() < 1e-12);
        assert!((m.m1_length_mm.unwrap() - 20.0).abs() < 1e-9);
    }

    #[test]
    fn augmentation_changes_planar_takeoff_angles_as_the_affine_map_predicts() {
        // A direction at angle θ from +z in the x–z plane becomes (w·sin θ, 0, h·cos θ)
        // under the paper's scaling, i.e. it leaves at atan2(w·sin θ, h·cos θ); the radii
        // are not scaled, so the terminus radius ratio is unchanged.
        let predicted = |deg: f64, h: f64, w: f64| {
            let a = deg.to_radians();
            (w * a.sin()).atan2(h * a.cos()).to_degrees()
        };
        for (h, w) in [(0.7, 1.3), (1.3, 0.7), (1.0, 1.0), (0.85, 1.15)] {
            let mut t = terminus_tree(44.0, 100.0, 20.0);
            let c = DVec3::new(3.0, -2.0, -10.0);
            for b in &mut t.branches {
                for p in &mut b.points_mm {
                    *p = crate::augment::scale_point(*p, c, h, w);
                }
            }
            let m = side_morphometry(&t, Side::Left);
            let (mca, aca) = (predicted(44.0, h, w), predicted(100.0, h, w));
            assert!(
                (m.mca_takeoff_3mm_deg.unwrap() - mca).abs() < 1e-9,
                "{h} {w}"
            );
            assert!(
                (m.aca_takeoff_5mm_deg.unwrap() - aca).abs() < 1e-9,
                "{h} {w}"
            );
            assert!((m.terminus_radius_ratio.unwrap() - 1.45 / 1.25).abs() < 1e-12);
            let a = 44f64.to_radians();
            let m1_mm = 20.0 * ((w * a.sin()).powi(2) + (h * a.cos()).powi(2)).sqrt();
            assert!((m.m1_length_mm.unwrap() - m1_mm).abs() < 1e-9, "{h} {w}");
        }
        // The extremes of 0.7–1.3 move a 44° MCA take-off to 27.5° and 60.9°.
        assert!((predicted(44.0, 1.3, 0.7) - 27.5).abs() < 0.05);
        assert!((predicted(44.0, 0.7, 1.3) - 60.9).abs() < 0.05);
    }

    #[test]
    fn a_branch_that_bends_away_later_reads_differently_on_short_chords() {
        // The A1 leaves at 100° but turns up after 4 mm: the 3 mm chord still reads 100°,
        // the 10 mm chord reads much less.
        let m = side_morphometry(&terminus_tree(44.0, 100.0, 4.0), Side::Left);
        assert!((m.aca_takeoff_3mm_deg.unwrap() - 100.0).abs() < 1e-9);
        let ten = m.ica_aca_angle_deg.unwrap();
        assert!(ten < 60.0, "{ten}");
        // A branch that does not start at the ICA end has no take-off angle.
        let mut t = terminus_tree(44.0, 100.0, 20.0);
        t.joints.clear();
        for p in &mut t.branches[1].points_mm {
            *p += DVec3::new(5.0, 0.0, 0.0);
        }
        let m = side_morphometry(&t, Side::Left);
        assert!(m.mca_takeoff_3mm_deg.is_none() && m.aca_takeoff_3mm_deg.is_some());
    }

    /// A polyline drawn from straight pieces and circular arcs in the y–z plane, every 0.5 mm
    /// or finer: `(length, turn_deg)` pieces, turning about −x (positive) or +x (negative).
    fn drawn(start: DVec3, pieces: &[(f64, f64)]) -> (Vec<DVec3>, Vec<f64>) {
        let mut pts = vec![start];
        let mut arcs = vec![0.0];
        let mut dir = DVec3::Z;
        for &(len, deg) in pieces {
            let n = ((len / 0.25).ceil() as usize).max(1);
            let (h, dturn) = (len / n as f64, f64::to_radians(deg) / n as f64);
            for _ in 0..n {
                let q = glam::DQuat::from_rotation_x(-dturn);
                let mid = q.slerp(glam::DQuat::IDENTITY, 0.5) * dir;
                // A chord of the arc piece: along the mid-direction, of chord length.
                let chord = if dturn.abs() > 1e-12 {
                    2.0 * (h / dturn.abs()) * (0.5 * dturn.abs()).sin()
                } else {
                    h
                };
                pts.push(*pts.last().unwrap() + mid.normalize() * chord);
                arcs.push(arcs.last().unwrap() + h);
                dir = q * dir;
            }
        }
        (pts, arcs)
    }

    fn measure(b: &Branch) -> SideMorphometry {
        side_morphometry(
            &VesselTree {
                branches: vec![b.clone()],
                joints: vec![],
            },
            Side::Left,
        )
    }

    #[test]
    fn siphon_bends_and_largest_turn_on_an_analytic_ica() {
        // Up 80 mm, a gentle 30° curve (radius 40 mm), 20 mm, a 90° corner (the genu, 30 mm
        // before the terminus), 16 mm, a 50° corner, 14 mm to the terminus.
        let (pts, _) = drawn(
            DVec3::new(0.0, 0.0, -150.0),
            &[
                (80.0, 0.0),
                (40.0 * 30f64.to_radians(), 30.0),
                (20.0, 0.0),
                (1e-3, 90.0),
                (16.0, 0.0),
                (1e-3, 50.0),
                (14.0, 0.0),
            ],
        );
        let mut ica = branch("ICA", Artery::Ica, pts, 2.0);
        let got = measure(&ica);
        assert!((got.c4_bend_deg.unwrap() - 90.0).abs() < 0.01, "{got:?}");
        assert!((got.c5_bend_deg.unwrap() - 50.0).abs() < 0.01, "{got:?}");
        assert!((got.max_turn_10mm_deg.unwrap() - 90.0).abs() < 0.01);
        assert!((got.max_turn_from_terminus_mm.unwrap() - 30.0).abs() < 0.01);
        // With a cavernous mark the search starts 5 mm before it: a mark beyond the genu
        // leaves only the distal corner.
        let arcs = ica.arc_lengths_mm();
        let k = arcs
            .iter()
            .position(|s| *s > arcs.last().unwrap() - 24.0)
            .unwrap();
        ica.segments = vec![SegmentMark {
            segment: IcaSegment::Cavernous,
            start_point: k,
        }];
        let got = measure(&ica);
        assert!((got.c4_bend_deg.unwrap() - 50.0).abs() < 0.01, "{got:?}");
        assert!(got.c5_bend_deg.is_none());
    }

    #[test]
    fn marked_siphon_bends_are_the_angles_between_the_straight_parts() {
        // Horizontal limb, C4 genu of 105° on a 3 mm radius, a 3 mm clinoid (marked at its
        // middle), the C5 bend of 60° on 3 mm, then 12 mm of supraclinoid ICA (marked at its
        // start). The 10 mm turn of this genu stays below the two bends' sum.
        let (t4, t5, r) = (105.0f64, 60.0f64, 3.0);
        let pieces = [
            (60.0, 0.0),
            (30.0, 0.0),
            (r * t4.to_radians(), t4),
            (1.5, 0.0),
            (1.5, 0.0),
            (r * t5.to_radians(), t5),
            (12.0, 0.0),
        ];
        let (pts, arcs) = drawn(DVec3::new(0.0, 0.0, -100.0), &pieces);
        let at = |piece: usize| -> f64 { pieces[..piece].iter().map(|p| p.0).sum() };
        let index = |s: f64| arcs.iter().position(|a| (a - s).abs() < 1e-6).unwrap();
        let mut ica = branch("ICA", Artery::Ica, pts, 1.5);
        ica.segments = vec![
            SegmentMark {
                segment: IcaSegment::Cavernous,
                start_point: index(at(1)),
            },
            SegmentMark {
                segment: IcaSegment::Clinoid,
                start_point: index(at(4)),
            },
            SegmentMark {
                segment: IcaSegment::Supraclinoid,
                start_point: index(at(6)),
            },
        ];
        let got = measure(&ica);
        assert!((got.c4_bend_deg.unwrap() - t4).abs() < 0.05, "{got:?}");
        assert!((got.c5_bend_deg.unwrap() - t5).abs() < 0.05, "{got:?}");
        let turn = got.max_turn_10mm_deg.unwrap();
        // The genu and the C5 bend are 1.5 mm apart on a 3 mm radius: ≈ 77° over 10 mm.
        assert!(turn > 60.0 && turn < t4 + t5, "{turn}");
    }

    #[test]
    fn a_missing_side_is_all_none() {
        let m = side_morphometry(&terminus_tree(44.0, 100.0, 20.0), Side::Right);
        assert_eq!(m, SideMorphometry::default());
    }

    #[test]
    fn distribution_summary() {
        let d = Distribution::of([1.0, 2.0, 3.0, f64::NAN]).unwrap();
        assert_eq!((d.n, d.mean, d.min, d.max), (3, 2.0, 1.0, 3.0));
        assert!((d.sd - 1.0).abs() < 1e-12);
        assert!(Distribution::of([f64::NAN]).is_none());
    }
}
