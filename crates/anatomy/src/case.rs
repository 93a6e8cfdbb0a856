//! A case: a vessel tree plus where the devices start and where the targets lie.
//!
//! Saved as JSON (see `docs/case-format.md`); [`Case::load`] validates everything it reads.

use std::path::Path;

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::{AnatomyError, Result};
use crate::mesh::TriMesh;
use crate::targets::{place_targets, TargetSet};
use crate::tree::{Artery, BranchId, Side, VesselTree};

/// Version written into case files; readers accept files of this version.
pub const CASE_FORMAT_VERSION: u32 = 1;

/// Where the guide catheter tip sits in one cervical ICA: the devices' starting point.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Insertion {
    /// Which ICA.
    pub side: Side,
    /// The guide catheter tip, mm (world frame).
    pub point_mm: DVec3,
    /// Unit direction in which the devices leave the guide catheter (along the ICA, distal).
    pub direction: DVec3,
    /// The ICA branch that holds the insertion point.
    pub branch: BranchId,
    /// Arc length along that branch where the insertion point lies, mm.
    pub arc_mm: f64,
}

/// A navigation target: a centerline point in the vessels of its [`TargetSet`] (the MCA
/// for the paper's targets).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Target {
    /// Which side (reached from that side's insertion).
    pub side: Side,
    /// Which set it belongs to ([`TargetSet::Mca`], the paper's, when a file omits it).
    #[serde(default)]
    pub set: TargetSet,
    /// The target point, mm (on the centerline).
    pub point_mm: DVec3,
    /// The branch that holds it.
    pub branch: BranchId,
    /// Arc length along that branch, mm.
    pub arc_mm: f64,
}

/// Where a case came from (free-form provenance, kept for reports).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Provenance {
    /// e.g. "builtin", "generated", "imported", "augmented".
    pub source: String,
    /// Generator seed, when generated.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub seed: Option<u64>,
    /// Any further description (parameters, original files).
    #[serde(default, skip_serializing_if = "String::is_empty")]
    pub note: String,
}

/// A complete patient case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Case {
    /// File format version ([`CASE_FORMAT_VERSION`]).
    pub format_version: u32,
    /// Case name (e.g. "vasc01").
    pub name: String,
    /// Where it came from.
    #[serde(default)]
    pub provenance: Provenance,
    /// The vessel graph.
    pub tree: VesselTree,
    /// Insertion points, at most one per side.
    pub insertions: Vec<Insertion>,
    /// Targets, grouped by side and set: in built-in and generated cases ten per side of each
    /// set the anatomy holds room for (always ten of [`TargetSet::Mca`]).
    pub targets: Vec<Target>,
    /// Optional lumen wall surface (imported meshes); when present, lumen queries use it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub wall_mesh: Option<TriMesh>,
}

impl Case {
    /// The insertion on `side`, if the case has one.
    pub fn insertion(&self, side: Side) -> Option<&Insertion> {
        self.insertions.iter().find(|i| i.side == side)
    }

    /// The paper's MCA targets on `side` ([`TargetSet::Mca`]), in order along the MCA.
    pub fn targets_on(&self, side: Side) -> Vec<&Target> {
        self.targets_in(side, TargetSet::Mca)
    }

    /// The targets of `set` on `side`, in order (increasing path distance for placed ones).
    pub fn targets_in(&self, side: Side, set: TargetSet) -> Vec<&Target> {
        self.targets
            .iter()
            .filter(|t| t.side == side && t.set == set)
            .collect()
    }

    /// Sides that have both an insertion point and at least one target.
    pub fn navigable_sides(&self) -> Vec<Side> {
        Side::BOTH
            .into_iter()
            .filter(|s| self.insertion(*s).is_some() && !self.targets_on(*s).is_empty())
            .collect()
    }

    /// Validate the tree and every reference into it.
    pub fn validate(&self) -> Result<()> {
        if self.format_version != CASE_FORMAT_VERSION {
            return Err(AnatomyError::Invalid(format!(
                "case '{}': format_version {} is not supported (expected {CASE_FORMAT_VERSION})",
                self.name, self.format_version
            )));
        }
        self.tree.validate()?;
        let n = self.tree.branches.len();
        for (k, ins) in self.insertions.iter().enumerate() {
            if ins.branch >= n {
                return Err(AnatomyError::Invalid(format!(
                    "insertion {k}: branch {} does not exist",
                    ins.branch
                )));
            }
            if !ins.point_mm.is_finite() || !ins.arc_mm.is_finite() {
                return Err(AnatomyError::Invalid(format!(
                    "insertion {k}: point or arc length is not finite"
                )));
            }
            let len = ins.direction.length();
            if !(len.is_finite() && (len - 1.0).abs() < 1e-6) {
                return Err(AnatomyError::Invalid(format!(
                    "insertion {k}: direction must be a unit vector, has length {len}"
                )));
            }
            if self.insertions[..k].iter().any(|o| o.side == ins.side) {
                return Err(AnatomyError::Invalid(format!(
                    "insertion {k}: a second insertion on side {:?}",
                    ins.side
                )));
            }
        }
        for (k, t) in self.targets.iter().enumerate() {
            if t.branch >= n {
                return Err(AnatomyError::Invalid(format!(
                    "target {k}: branch {} does not exist",
                    t.branch
                )));
            }
            if !t.point_mm.is_finite() || !t.arc_mm.is_finite() {
                return Err(AnatomyError::Invalid(format!(
                    "target {k}: point or arc length is not finite"
                )));
            }
        }
        if let Some(m) = &self.wall_mesh {
            m.validate()?;
        }
        Ok(())
    }

    /// Serialise to pretty JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("a case always serialises")
    }

    /// Parse and validate a case from JSON text; `origin` names the source in errors.
    pub fn from_json(text: &str, origin: &Path) -> Result<Case> {
        let case: Case = serde_json::from_str(text).map_err(|e| {
            AnatomyError::format(
                origin,
                format!("line {}, column {}", e.line(), e.column()),
                e.to_string(),
            )
        })?;
        case.validate().map_err(|e| match e {
            AnatomyError::Invalid(m) => AnatomyError::format(origin, "case", m),
            other => other,
        })?;
        Ok(case)
    }

    /// Load and validate a case file.
    pub fn load(path: impl AsRef<Path>) -> Result<Case> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| AnatomyError::io(path, e))?;
        Case::from_json(&text, path)
    }

    /// Write the case as JSON.
    pub fn save(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        std::fs::write(path, self.to_json()).map_err(|e| AnatomyError::io(path, e))
    }

    /// The ICA branch on `side`.
    pub fn ica(&self, side: Side) -> Option<BranchId> {
        self.tree.find_one(Artery::Ica, side)
    }
}

/// Arc length from the ICA origin to the standard insertion point (guide catheter tip), mm.
///
/// 20 mm puts the guide catheter tip in the straight upper-cervical ICA as in the paper's
/// setup (a stable guide in the cervical ICA), clear of the bifurcation; on short ICAs it
/// is clamped to a quarter of the branch.
pub const INSERTION_ARC_MM: f64 = 20.0;

/// Number of targets per MCA (the paper's ten centerline points).
pub const TARGETS_PER_SIDE: usize = 10;

/// The standard insertion point on `side`: [`INSERTION_ARC_MM`] along the ICA from its
/// origin, pointing along the centerline tangent (distal). `None` without a labelled ICA.
pub fn standard_insertion(tree: &VesselTree, side: Side) -> Option<Insertion> {
    let branch = tree.find_one(Artery::Ica, side)?;
    let b = &tree.branches[branch];
    let arc_mm = INSERTION_ARC_MM.min(0.25 * b.length_mm());
    let (point_mm, _) = b.sample(arc_mm);
    let ahead = b.sample(arc_mm + 0.5).0;
    let behind = b.sample((arc_mm - 0.5).max(0.0)).0;
    let direction = (ahead - behind).normalize_or_zero();
    if direction == DVec3::ZERO {
        return None;
    }
    Some(Insertion {
        side,
        point_mm,
        direction,
        branch,
        arc_mm,
    })
}

/// The standard targets on `side`: each [`TargetSet`] in [`TargetSet::ALL`] order, placed
/// by [`place_targets`] (up to [`TARGETS_PER_SIDE`] each, admissible under the default
/// [`crate::TargetRule`], i.e. also under the paper's height/width augmentation). The paper's
/// MCA set comes first; a set whose vessels are missing on `side` contributes nothing.
pub fn standard_targets(tree: &VesselTree, side: Side) -> Vec<Target> {
    TargetSet::ALL
        .into_iter()
        .flat_map(|set| place_targets(tree, side, set))
        .collect()
}
