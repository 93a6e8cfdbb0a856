//! The vessel tree: centerline polylines with radii, anatomical labels, and joints.
//!
//! Branches are polylines (points in mm, world frame LPS) with one lumen radius per point.
//! Branches meet at [`Joint`]s: one end of a child branch attaches to a point of a host
//! branch (a bifurcation at the host's end, or a side branch leaving mid-host). The graph
//! may contain cycles (Circle of Willis, AComm), so it is a graph, not a strict tree.

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{AnatomyError, Result};

/// Index of a branch in [`VesselTree::branches`].
pub type BranchId = usize;

/// Patient side.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Side {
    /// Patient right (negative x in LPS).
    Right,
    /// Patient left (positive x in LPS).
    Left,
}

impl Side {
    /// Both sides, right first (the paper's column order).
    pub const BOTH: [Side; 2] = [Side::Right, Side::Left];

    /// "R" or "L".
    pub fn letter(self) -> &'static str {
        match self {
            Side::Right => "R",
            Side::Left => "L",
        }
    }

    /// The other side.
    pub fn opposite(self) -> Side {
        match self {
            Side::Right => Side::Left,
            Side::Left => Side::Right,
        }
    }
}

/// Which artery a branch is (where known).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Artery {
    /// Internal carotid artery, from its cervical origin to the terminus.
    Ica,
    /// Middle cerebral artery, first (horizontal) segment, terminus to bifurcation.
    M1,
    /// Middle cerebral artery, a second-order (insular) trunk.
    M2,
    /// Anterior cerebral artery, precommunicating segment.
    A1,
    /// Anterior cerebral artery, postcommunicating segment.
    A2,
    /// Anterior communicating artery.
    AComm,
    /// Posterior communicating artery.
    PComm,
    /// Ophthalmic artery.
    Ophthalmic,
    /// Anterior choroidal artery.
    AntChoroidal,
    /// Posterior cerebral artery (present as a fetal-type PCA fed by PComm).
    Pca,
    /// Not labelled (e.g. an imported curve nobody named).
    Other,
}

impl Artery {
    /// Short display name ("ICA", "M1", ...).
    pub fn short_name(self) -> &'static str {
        match self {
            Artery::Ica => "ICA",
            Artery::M1 => "M1",
            Artery::M2 => "M2",
            Artery::A1 => "A1",
            Artery::A2 => "A2",
            Artery::AComm => "AComm",
            Artery::PComm => "PComm",
            Artery::Ophthalmic => "OphA",
            Artery::AntChoroidal => "AChA",
            Artery::Pca => "PCA",
            Artery::Other => "?",
        }
    }

    /// True for the MCA (M1 or M2).
    pub fn is_mca(self) -> bool {
        matches!(self, Artery::M1 | Artery::M2)
    }
}

/// Named segments of the ICA (Bouthillier's scheme, condensed to the five the paper's task
/// crosses).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum IcaSegment {
    /// C1: from the carotid bifurcation to the skull base.
    Cervical,
    /// C2: in the petrous bone, with its genu.
    Petrous,
    /// C3–C4: the lacerum and cavernous segments of the siphon, up to its genu.
    Cavernous,
    /// C5: the clinoid segment, between the cavernous genu (C4 bend) and the bend into the
    /// ophthalmic segment (C5 bend). Cases made before this variant existed count it as
    /// part of the cavernous segment.
    Clinoid,
    /// C6–C7: ophthalmic and communicating segments up to the terminus.
    Supraclinoid,
}

/// Anatomical label of a branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub struct Label {
    /// Which artery.
    pub artery: Artery,
    /// Patient side, `None` for midline vessels (AComm) or unknown.
    pub side: Option<Side>,
}

impl Label {
    /// A label with a side.
    pub fn new(artery: Artery, side: Side) -> Self {
        Label {
            artery,
            side: Some(side),
        }
    }

    /// Display text such as "R ICA" or "AComm".
    pub fn display(&self) -> String {
        match self.side {
            Some(s) => format!("{} {}", s.letter(), self.artery.short_name()),
            None => self.artery.short_name().to_string(),
        }
    }
}

/// Where a named ICA segment begins along its branch.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SegmentMark {
    /// The segment that starts here.
    pub segment: IcaSegment,
    /// Index of the centerline point where it starts.
    pub start_point: usize,
}

/// One vessel: a centerline polyline with a lumen radius per point.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Branch {
    /// Unique name within the tree (e.g. "R ICA", "L M2 sup").
    pub name: String,
    /// Anatomical label.
    pub label: Label,
    /// Centerline points, mm, world frame (LPS). At least two, consecutive points distinct.
    pub points_mm: Vec<DVec3>,
    /// Lumen radius at each point, mm (> 0). Same length as `points_mm`.
    pub radii_mm: Vec<f64>,
    /// ICA segment boundaries (empty for other arteries), ordered by `start_point`.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub segments: Vec<SegmentMark>,
}

impl Branch {
    /// Number of centerline points.
    pub fn len(&self) -> usize {
        self.points_mm.len()
    }

    /// True when the branch has no points (never true for a validated tree).
    pub fn is_empty(&self) -> bool {
        self.points_mm.is_empty()
    }

    /// Cumulative arc length at each point, mm (first is 0).
    pub fn arc_lengths_mm(&self) -> Vec<f64> {
        let mut s = Vec::with_capacity(self.points_mm.len());
        let mut acc = 0.0;
        for (i, p) in self.points_mm.iter().enumerate() {
            if i > 0 {
                acc += p.distance(self.points_mm[i - 1]);
            }
            s.push(acc);
        }
        s
    }

    /// Total centerline length, mm.
    pub fn length_mm(&self) -> f64 {
        self.points_mm.windows(2).map(|w| w[0].distance(w[1])).sum()
    }

    /// Point and radius at arc length `s_mm` (clamped to the branch), linearly interpolated.
    pub fn sample(&self, s_mm: f64) -> (DVec3, f64) {
        let mut acc = 0.0;
        for i in 1..self.points_mm.len() {
            let seg = self.points_mm[i].distance(self.points_mm[i - 1]);
            if acc + seg >= s_mm || i == self.points_mm.len() - 1 {
                let t = if seg > 0.0 {
                    ((s_mm - acc) / seg).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let p = self.points_mm[i - 1].lerp(self.points_mm[i], t);
                let r = self.radii_mm[i - 1] + t * (self.radii_mm[i] - self.radii_mm[i - 1]);
                return (p, r);
            }
            acc += seg;
        }
        (self.points_mm[0], self.radii_mm[0])
    }

    /// The ICA segment containing point `index`, if this branch carries segment marks.
    pub fn segment_at(&self, index: usize) -> Option<IcaSegment> {
        self.segments
            .iter()
            .rev()
            .find(|m| m.start_point <= index)
            .map(|m| m.segment)
    }
}

/// Which end of a branch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BranchEnd {
    /// The first centerline point.
    Start,
    /// The last centerline point.
    End,
}

/// One end of `branch` attaches to point `host_point` of branch `host`.
///
/// The attached end's centerline point should coincide with the host point (within the
/// host's radius); the lumen is the union of both tubes, so the junction is watertight.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    /// The attached (child) branch.
    pub branch: BranchId,
    /// Which of its ends attaches.
    pub end: BranchEnd,
    /// The host branch.
    pub host: BranchId,
    /// Index of the host's centerline point where it attaches.
    pub host_point: usize,
}

/// A vessel graph: branches and the joints between them.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct VesselTree {
    /// All branches; a [`BranchId`] indexes this list.
    pub branches: Vec<Branch>,
    /// All joints.
    pub joints: Vec<Joint>,
}

impl VesselTree {
    /// Find a branch by name.
    pub fn branch_by_name(&self, name: &str) -> Option<BranchId> {
        self.branches.iter().position(|b| b.name == name)
    }

    /// Branches carrying `artery` on `side`, in tree order.
    pub fn find(&self, artery: Artery, side: Option<Side>) -> Vec<BranchId> {
        self.branches
            .iter()
            .enumerate()
            .filter(|(_, b)| b.label.artery == artery && (side.is_none() || b.label.side == side))
            .map(|(i, _)| i)
            .collect()
    }

    /// The first branch carrying `artery` on `side`, if any.
    pub fn find_one(&self, artery: Artery, side: Side) -> Option<BranchId> {
        self.find(artery, Some(side)).into_iter().next()
    }

    /// Axis-aligned bounds of all lumens (centerline ± radius), mm: (min, max).
    pub fn bounds_mm(&self) -> (DVec3, DVec3) {
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for b in &self.branches {
            for (p, r) in b.points_mm.iter().zip(&b.radii_mm) {
                lo = lo.min(*p - DVec3::splat(*r));
                hi = hi.max(*p + DVec3::splat(*r));
            }
        }
        (lo, hi)
    }

    /// Check the structural invariants: every branch has ≥ 2 finite points, as many
    /// positive finite radii, distinct consecutive points, unique names; every joint
    /// refers to existing branches and points; every branch is reachable from branch 0.
    pub fn validate(&self) -> Result<()> {
        if self.branches.is_empty() {
            return Err(AnatomyError::Invalid("the tree has no branches".into()));
        }
        let mut names = std::collections::HashSet::new();
        for (bi, b) in self.branches.iter().enumerate() {
            let who = format!("branch {bi} '{}'", b.name);
            if !names.insert(b.name.as_str()) {
                return Err(AnatomyError::Invalid(format!("{who}: duplicate name")));
            }
            if b.points_mm.len() < 2 {
                return Err(AnatomyError::Invalid(format!(
                    "{who}: needs at least 2 centerline points, has {}",
                    b.points_mm.len()
                )));
            }
            if b.radii_mm.len() != b.points_mm.len() {
                return Err(AnatomyError::Invalid(format!(
                    "{who}: {} points but {} radii",
                    b.points_mm.len(),
                    b.radii_mm.len()
                )));
            }
            for (i, (p, r)) in b.points_mm.iter().zip(&b.radii_mm).enumerate() {
                if !p.is_finite() {
                    return Err(AnatomyError::Invalid(format!(
                        "{who}: point {i} is not finite ({p})"
                    )));
                }
                if !(r.is_finite() && *r > 0.0) {
                    return Err(AnatomyError::Invalid(format!(
                        "{who}: radius at point {i} must be > 0 mm, is {r}"
                    )));
                }
                if i > 0 && p.distance(b.points_mm[i - 1]) < 1e-9 {
                    return Err(AnatomyError::Invalid(format!(
                        "{who}: points {} and {i} coincide",
                        i - 1
                    )));
                }
            }
        }
        let n = self.branches.len();
        for (ji, j) in self.joints.iter().enumerate() {
            if j.branch >= n || j.host >= n {
                return Err(AnatomyError::Invalid(format!(
                    "joint {ji}: branch {} or host {} does not exist ({n} branches)",
                    j.branch, j.host
                )));
            }
            if j.branch == j.host {
                return Err(AnatomyError::Invalid(format!(
                    "joint {ji}: branch {} attaches to itself",
                    j.branch
                )));
            }
            if j.host_point >= self.branches[j.host].len() {
                return Err(AnatomyError::Invalid(format!(
                    "joint {ji}: host point {} beyond host '{}' ({} points)",
                    j.host_point,
                    self.branches[j.host].name,
                    self.branches[j.host].len()
                )));
            }
        }
        // Connectivity from branch 0.
        let mut seen = vec![false; n];
        let mut stack = vec![0usize];
        seen[0] = true;
        while let Some(b) = stack.pop() {
            for j in &self.joints {
                let other = if j.branch == b {
                    Some(j.host)
                } else if j.host == b {
                    Some(j.branch)
                } else {
                    None
                };
                if let Some(o) = other {
                    if !seen[o] {
                        seen[o] = true;
                        stack.push(o);
                    }
                }
            }
        }
        // A bilateral case has two ICAs that may connect only through the AComm; that is
        // still one graph. Disconnected pieces are an error.
        if let Some(lost) = seen.iter().position(|s| !s) {
            return Err(AnatomyError::Invalid(format!(
                "the tree is disconnected: branch {lost} '{}' cannot be reached from '{}'",
                self.branches[lost].name, self.branches[0].name
            )));
        }
        Ok(())
    }
}
