//! Target sets, and the rule that a target can only be reached through its own vessels.
//!
//! **Why.** An episode succeeds when the guidewire tip comes within the success radius
//! ([`SUCCESS_RADIUS_MM`], 5 mm as in the paper) of the target. A target whose 5 mm sphere
//! reaches into the lumen of another vessel (the ICA terminus, an A1, the anterior choroidal
//! artery) can be scored by a tip that never enters the target's vessel, and then the task
//! no longer needs the skill the paper is about ("rotation of the micro-guidewire … is
//! required to avoid catheterization of incorrect branches such as the ipsilateral ACA").
//! Issue 11 found 34 of the 240 built-in targets like that.
//!
//! **The rule.** A target of set `S` on side `s` is admissible when its success sphere
//! touches no lumen but those of `S`'s own vessels ([`TargetSet::own_branches`]): for
//! every other centerline segment (lumen radius interpolated linearly along it), the
//! distance from the target to the segment's tube wall is at least the success radius.
//! Equivalently, for every point `q` of another centerline with local radius `r`,
//! `|target − q| ≥ radius + r`. The tube of one segment is the union of the spheres along it,
//! i.e. the round cone of the lumen module, whose exact distance is reused here.
//!
//! **Augmentation.** The env may scale a case's height (z) and width (x) by factors in
//! 0.7–1.3 ([`crate::scale`]), radii unchanged, and the targets move with the points. The
//! rule then holds for every such scaling if it holds at the corner where both factors are
//! smallest ([`MIN_AUGMENT_SCALE`]): for a fixed point `q(t)` of another segment,
//! `|S (target − q(t))| − r(t)` with `S = diag(w, 1, h)` is non-decreasing in `w` and in `h`
//! (the squared distance is `w² dx² + dy² + h² dz²`), so its minimum over `t` (the distance
//! to that tube's wall) is too, and the smallest factors give the smallest distance. So
//! placement and [`check_targets`] measure every distance in the metric scaled by
//! `(min_scale, 1, min_scale)`, which proves the rule for every factor pair ≥ `min_scale`,
//! the unaugmented case (1, 1) included; `tests` check the corners with [`crate::scale`].
//!
//! **Placement** ([`place_targets`]). Candidate points every [`CANDIDATE_STEP_MM`] along the
//! set's branches, kept when admissible with [`PLACEMENT_MARGIN_MM`] to spare. When the
//! first branch of the set (the M1, an M2 trunk, the A1) holds admissible points over at least
//! `(TARGETS_PER_SIDE − 1) ·` [`TARGET_SPACING_MM`], the ten targets are spread evenly over its
//! admissible points; otherwise the targets are taken in order of path distance from the
//! set's start, each at least [`TARGET_SPACING_MM`] from those already taken, continuing
//! into the following branches (the M2 trunks after a short M1, the A2 after the A1).
//! Targets come in increasing path distance, so index 0 is the most proximal and the
//! experiment-1 split by even/odd index keeps both halves spread along the vessel.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::case::{Case, Target, TARGETS_PER_SIDE};
use crate::lumen::RoundCone;
use crate::tree::{Artery, BranchEnd, BranchId, Side, VesselTree};

/// The success radius the rule keeps clear of other lumens, mm: 5 mm, the paper's success
/// criterion (tip within 5 mm of the target); `env::EnvParams::success_radius_mm` defaults
/// to the same value.
pub const SUCCESS_RADIUS_MM: f64 = 5.0;

/// The smallest height/width scale factor the rule is proven for: 0.7, the lower end of the
/// paper's augmentation ("random scaling (0.7 to 1.3) for height and width").
pub const MIN_AUGMENT_SCALE: f64 = 0.7;

/// Least distance between two targets of one set on one side when they do not fit evenly on
/// the set's first branch, mm. 1 mm is the spacing the paper's placement (ten points along
/// an M1 of ≈ 10–15 mm past its proximal quarter) gives on a short M1; closer targets would
/// be the same task.
pub const TARGET_SPACING_MM: f64 = 1.0;

/// Clearance placement keeps beyond the success radius, mm, so that the floating-point
/// rounding of scaling a case can never turn an admissible target into a violation.
pub const PLACEMENT_MARGIN_MM: f64 = 0.05;

/// Spacing of the candidate points placement considers along a branch, mm
/// ([`TARGET_SPACING_MM`] is a whole multiple of it).
pub const CANDIDATE_STEP_MM: f64 = 0.25;

/// A named set of targets on one side; a [`Target`] says which set it belongs to.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetSet {
    /// The paper's ten MCA targets: along the M1, continued into the M2 trunks on a short
    /// M1. Own vessels: the side's M1 and M2s.
    #[default]
    Mca,
    /// Beyond the paper: ten points on the superior M2 trunk, clear of the M1 and the
    /// inferior trunk, so that choosing the trunk decides success. Own vessel: that trunk.
    M2Superior,
    /// Beyond the paper: the same on the inferior M2 trunk.
    M2Inferior,
    /// Beyond the paper: ten points along the A1 and A2, where entering the ACA instead of
    /// the MCA decides success. Own vessels: both A1s, both A2s and the AComm (the two A2s
    /// run side by side in the interhemispheric fissure, a few mm apart, so no A2 point is
    /// 5 mm from the other; reaching either needs the ACA turn at the terminus).
    Aca,
}

impl TargetSet {
    /// Every set, the paper's first.
    pub const ALL: [TargetSet; 4] = [
        TargetSet::Mca,
        TargetSet::M2Superior,
        TargetSet::M2Inferior,
        TargetSet::Aca,
    ];

    /// The name used on the command line and in reports ("mca", "m2-superior", …).
    pub fn name(self) -> &'static str {
        match self {
            TargetSet::Mca => "mca",
            TargetSet::M2Superior => "m2-superior",
            TargetSet::M2Inferior => "m2-inferior",
            TargetSet::Aca => "aca",
        }
    }

    /// The branches whose lumens this set's targets on `side` may touch.
    pub fn own_branches(self, tree: &VesselTree, side: Side) -> Vec<BranchId> {
        match self {
            TargetSet::Mca => {
                let mut v = tree.find(Artery::M1, Some(side));
                v.extend(tree.find(Artery::M2, Some(side)));
                v
            }
            TargetSet::M2Superior | TargetSet::M2Inferior => self.path(tree, side),
            TargetSet::Aca => {
                let mut v = tree.find(Artery::A1, None);
                v.extend(tree.find(Artery::A2, None));
                v.extend(tree.find(Artery::AComm, None));
                v
            }
        }
    }

    /// The branches targets are placed on, in order: the first one, then those that
    /// continue it. Empty when the side lacks the vessel.
    fn path(self, tree: &VesselTree, side: Side) -> Vec<BranchId> {
        let trunks = m2_trunks(tree, side);
        match self {
            TargetSet::Mca => match tree.find_one(Artery::M1, side) {
                Some(m1) => std::iter::once(m1).chain(trunks).collect(),
                None => Vec::new(),
            },
            TargetSet::M2Superior if trunks.len() >= 2 => vec![trunks[0]],
            TargetSet::M2Inferior if trunks.len() >= 2 => vec![trunks[trunks.len() - 1]],
            TargetSet::M2Superior | TargetSet::M2Inferior => Vec::new(),
            TargetSet::Aca => match tree.find_one(Artery::A1, side) {
                Some(a1) => std::iter::once(a1)
                    .chain(tree.find_one(Artery::A2, side))
                    .collect(),
                None => Vec::new(),
            },
        }
    }
}

impl std::fmt::Display for TargetSet {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for TargetSet {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        TargetSet::ALL
            .into_iter()
            .find(|t| t.name() == s)
            .ok_or_else(|| {
                format!(
                    "unknown target set '{s}' (expected {})",
                    TargetSet::ALL.map(TargetSet::name).join(", ")
                )
            })
    }
}

/// The M2 trunks on `side`, superior first: a trunk whose name contains "sup" comes first,
/// one containing "inf" last (the generator's "M2 sup"/"M2 inf"), otherwise the one whose
/// centerline lies higher (larger mean z, LPS superior) comes first. Height scaling keeps
/// that order.
pub fn m2_trunks(tree: &VesselTree, side: Side) -> Vec<BranchId> {
    let mut v: Vec<(u8, f64, BranchId)> = tree
        .find(Artery::M2, Some(side))
        .into_iter()
        .map(|b| {
            let br = &tree.branches[b];
            let name = br.name.to_ascii_lowercase();
            let hint = if name.contains("sup") {
                0
            } else if name.contains("inf") {
                2
            } else {
                1
            };
            let mean_z = br.points_mm.iter().map(|p| p.z).sum::<f64>() / br.len().max(1) as f64;
            (hint, -mean_z, b)
        })
        .collect();
    v.sort_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)).then(a.2.cmp(&b.2)));
    v.into_iter().map(|(_, _, b)| b).collect()
}

/// What the rule keeps clear and for which scalings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TargetRule {
    /// Radius of the success sphere that must touch no other lumen, mm. Default
    /// [`SUCCESS_RADIUS_MM`] (5).
    pub radius_mm: f64,
    /// Smallest height and width scale factor the rule must hold for (every factor pair
    /// ≥ it, see the module doc). Default [`MIN_AUGMENT_SCALE`] (0.7); 1 checks the case as
    /// it is.
    pub min_scale: f64,
}

impl Default for TargetRule {
    fn default() -> Self {
        TargetRule {
            radius_mm: SUCCESS_RADIUS_MM,
            min_scale: MIN_AUGMENT_SCALE,
        }
    }
}

impl TargetRule {
    /// The rule for the case as it is (no augmentation), with the default radius.
    pub fn unaugmented() -> Self {
        TargetRule {
            min_scale: 1.0,
            ..TargetRule::default()
        }
    }

    fn scale(&self) -> DVec3 {
        DVec3::new(self.min_scale, 1.0, self.min_scale)
    }
}

/// The lumens of every branch but a set's own, in the rule's scaled metric.
struct OtherLumens {
    cones: Vec<(RoundCone, BranchId)>,
    scale: DVec3,
}

impl OtherLumens {
    fn new(tree: &VesselTree, own: &[BranchId], rule: &TargetRule) -> OtherLumens {
        let s = rule.scale();
        let mut cones = Vec::new();
        for (bi, b) in tree.branches.iter().enumerate() {
            if own.contains(&bi) {
                continue;
            }
            for k in 1..b.points_mm.len() {
                cones.push((
                    RoundCone::new(
                        b.points_mm[k - 1] * s,
                        b.radii_mm[k - 1],
                        b.points_mm[k] * s,
                        b.radii_mm[k],
                    ),
                    bi,
                ));
            }
        }
        // A joint whose child end is offset from its host point is bridged in the lumen by a
        // connector tube (lumen::tube::tree_cones); it belongs to the child.
        for j in &tree.joints {
            if own.contains(&j.branch) || j.branch >= tree.branches.len() {
                continue;
            }
            let (Some(child), Some(host)) =
                (tree.branches.get(j.branch), tree.branches.get(j.host))
            else {
                continue;
            };
            let k = match j.end {
                BranchEnd::Start => 0,
                BranchEnd::End => child.len().saturating_sub(1),
            };
            let (Some(&pc), Some(&rc)) = (child.points_mm.get(k), child.radii_mm.get(k)) else {
                continue;
            };
            let (Some(&ph), Some(&rh)) = (
                host.points_mm.get(j.host_point),
                host.radii_mm.get(j.host_point),
            ) else {
                continue;
            };
            if pc.distance(ph) > 1e-9 {
                cones.push((RoundCone::new(ph * s, rc.min(rh), pc * s, rc), j.branch));
            }
        }
        OtherLumens { cones, scale: s }
    }

    /// The nearest other lumen to `p_mm`: (distance to its wall in the scaled metric, mm,
    /// negative inside; its branch). `None` when there is no other branch.
    fn nearest(&self, p_mm: DVec3) -> Option<(f64, BranchId)> {
        let q = p_mm * self.scale;
        let mut best: Option<(f64, BranchId)> = None;
        for (c, b) in &self.cones {
            let d = c.distance(q);
            if best.is_none_or(|(bd, _)| d < bd) {
                best = Some((d, *b));
            }
        }
        best
    }
}

/// One target that breaks the rule.
#[derive(Clone, Debug, PartialEq)]
pub struct TargetViolation {
    /// Index into [`Case::targets`].
    pub index: usize,
    /// The target's side.
    pub side: Side,
    /// The target's set.
    pub set: TargetSet,
    /// The other branch whose lumen its success sphere touches (the nearest one).
    pub branch: BranchId,
    /// Distance from the target to that lumen's wall, mm, in the rule's worst scaling
    /// (negative: the target lies inside it); less than the rule's radius.
    pub wall_distance_mm: f64,
}

/// The targets of `case` whose success sphere touches a lumen other than their set's own
/// vessels (see the module doc), in target order. Empty when every target is admissible.
///
/// ```
/// let case = anatomy::builtin_case("vasc01").unwrap();
/// assert!(anatomy::check_targets(&case, &anatomy::TargetRule::default()).is_empty());
/// ```
pub fn check_targets(case: &Case, rule: &TargetRule) -> Vec<TargetViolation> {
    let mut lumens: Vec<((Side, TargetSet), OtherLumens)> = Vec::new();
    let mut out = Vec::new();
    for (index, t) in case.targets.iter().enumerate() {
        let key = (t.side, t.set);
        let pos = match lumens.iter().position(|(k, _)| *k == key) {
            Some(p) => p,
            None => {
                let own = t.set.own_branches(&case.tree, t.side);
                lumens.push((key, OtherLumens::new(&case.tree, &own, rule)));
                lumens.len() - 1
            }
        };
        if let Some((d, branch)) = lumens[pos].1.nearest(t.point_mm) {
            if d < rule.radius_mm {
                out.push(TargetViolation {
                    index,
                    side: t.side,
                    set: t.set,
                    branch,
                    wall_distance_mm: d,
                });
            }
        }
    }
    out
}

/// One admissible candidate point.
#[derive(Clone, Copy)]
struct Candidate {
    branch: BranchId,
    arc_mm: f64,
    point_mm: DVec3,
    /// Path distance from the start of the set's first branch, mm.
    path_mm: f64,
    /// Position of `branch` in the set's path (ties in `path_mm` go to the earlier one).
    rank: usize,
}

/// The targets of `set` on `side` of `tree` under the default [`TargetRule`]: up to
/// [`TARGETS_PER_SIDE`], in increasing path distance (module doc). Fewer only when the
/// vessels hold fewer admissible points (built-in and generated cases always have ten MCA
/// targets per side; tests check it). Deterministic.
pub fn place_targets(tree: &VesselTree, side: Side, set: TargetSet) -> Vec<Target> {
    place_targets_with(tree, side, set, &TargetRule::default())
}

/// [`place_targets`] under `rule`.
pub fn place_targets_with(
    tree: &VesselTree,
    side: Side,
    set: TargetSet,
    rule: &TargetRule,
) -> Vec<Target> {
    let path = set.path(tree, side);
    let Some(&first) = path.first() else {
        return Vec::new();
    };
    let lumens = OtherLumens::new(tree, &set.own_branches(tree, side), rule);
    let clear = rule.radius_mm + PLACEMENT_MARGIN_MM;
    let first_len = tree.branches[first].length_mm();
    let mut cands: Vec<Candidate> = Vec::new();
    for (rank, &bi) in path.iter().enumerate() {
        let b = &tree.branches[bi];
        let len = b.length_mm();
        // Branches after the first continue it from its distal end.
        let offset = if rank == 0 { 0.0 } else { first_len };
        let n = (len / CANDIDATE_STEP_MM).floor() as usize;
        for k in 0..=n {
            let arc_mm = k as f64 * CANDIDATE_STEP_MM;
            let point_mm = b.sample(arc_mm).0;
            if lumens.nearest(point_mm).is_none_or(|(d, _)| d >= clear) {
                cands.push(Candidate {
                    branch: bi,
                    arc_mm,
                    point_mm,
                    path_mm: offset + arc_mm,
                    rank,
                });
            }
        }
    }
    let on_first: Vec<Candidate> = cands.iter().copied().filter(|c| c.rank == 0).collect();
    let n = TARGETS_PER_SIDE;
    let stride = (TARGET_SPACING_MM / CANDIDATE_STEP_MM).round() as usize;
    let chosen: Vec<Candidate> = if on_first.len() > (n - 1) * stride {
        // Evenly over the first branch's admissible points (by count, so gaps are skipped
        // and consecutive targets are at least `stride` candidates apart).
        let m = on_first.len() - 1;
        (0..n)
            .map(|i| on_first[(i * m + (n - 1) / 2) / (n - 1)])
            .collect()
    } else {
        cands.sort_by(|a, b| a.path_mm.total_cmp(&b.path_mm).then(a.rank.cmp(&b.rank)));
        let mut out: Vec<Candidate> = Vec::with_capacity(n);
        for c in cands {
            if out.len() == n {
                break;
            }
            if out
                .iter()
                .all(|o| o.point_mm.distance(c.point_mm) >= TARGET_SPACING_MM - 1e-9)
            {
                out.push(c);
            }
        }
        out
    };
    chosen
        .into_iter()
        .map(|c| Target {
            side,
            set,
            point_mm: c.point_mm,
            branch: c.branch,
            arc_mm: c.arc_mm,
        })
        .collect()
}
