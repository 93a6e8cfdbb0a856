//! The import side file (TOML): which curve is which artery, where the devices enter,
//! where the targets are, and how tolerant joining is. Format in `docs/import.md`.
//!
//! *Why:* centerline files carry geometry but rarely anatomy; a person who knows the case
//! says once, in a small file next to the curves, which branch is the right ICA or the left
//! M1. Everything has a default, so an empty (or absent) side file is valid.

use std::path::{Path, PathBuf};

use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::case::{standard_insertion, Insertion, Target};
use crate::error::{AnatomyError, Result};
use crate::targets::{m2_trunks, place_targets, TargetSet};
use crate::tree::{Artery, Label, Side, VesselTree};

fn default_join_tolerance_mm() -> f64 {
    0.5
}
fn default_overlap_fraction() -> f64 {
    0.5
}

/// The import side file.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportSpec {
    /// A curve end joins another curve when it lies within that curve's radius plus this
    /// much of its centerline, mm. Default 0.5.
    #[serde(default = "default_join_tolerance_mm")]
    pub join_tolerance_mm: f64,
    /// Points of a curve closer to an already-read curve's centerline than this fraction of
    /// that curve's radius count as shared (overlapping VMTK centerlines) and are trimmed
    /// from its start and end. Default 0.5.
    #[serde(default = "default_overlap_fraction")]
    pub overlap_fraction: f64,
    /// Keep only the part connected to the (first) ICA instead of failing when some curves
    /// cannot be joined. Default false.
    #[serde(default)]
    pub allow_disconnected: bool,
    /// Labels, one `[[curve]]` table each.
    #[serde(default, rename = "curve")]
    pub curves: Vec<CurveSpec>,
    /// Insertion points, one `[[insertion]]` table per side (default: the standard one on
    /// each side with a labelled ICA).
    #[serde(default, rename = "insertion")]
    pub insertions: Vec<InsertionSpec>,
    /// Explicit targets, `[[target]]` tables; those of one side and set replace that side's
    /// standard targets of that set.
    #[serde(default, rename = "target")]
    pub targets: Vec<TargetSpec>,
    /// The file this spec was read from (set by [`ImportSpec::load`]; names it in errors).
    #[serde(skip)]
    pub source: Option<PathBuf>,
}

impl Default for ImportSpec {
    fn default() -> Self {
        ImportSpec {
            join_tolerance_mm: default_join_tolerance_mm(),
            overlap_fraction: default_overlap_fraction(),
            allow_disconnected: false,
            curves: Vec::new(),
            insertions: Vec::new(),
            targets: Vec::new(),
            source: None,
        }
    }
}

/// Labels one branch. Give exactly one of `curve`, `file`, `branch`, `near_mm`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CurveSpec {
    /// A curve name as read (markup name, CSV name column, file stem, `stem#k`). When the
    /// curve was split at a bifurcation, this selects its distal piece (the one holding
    /// the curve's last point).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub curve: Option<String>,
    /// A file name (without folder): the curves read from that file (distal pieces).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub file: Option<String>,
    /// A branch name as printed in the import report (e.g. `centerlines#0.1` for a piece
    /// of a split curve).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub branch: Option<String>,
    /// The branch whose centerline passes closest to this point, mm (LPS).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub near_mm: Option<[f64; 3]>,
    /// The label: side letter and artery, e.g. "R ICA", "L M1", "AComm" (see [`parse_label`]).
    pub label: String,
}

/// Where the devices enter on one side.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InsertionSpec {
    /// "right" or "left".
    pub side: Side,
    /// Branch (final name, e.g. "R ICA"); default the ICA on `side`.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub branch: Option<String>,
    /// Arc length from the branch start, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arc_mm: Option<f64>,
    /// A point, mm (LPS), projected onto the branch centerline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_mm: Option<[f64; 3]>,
}

/// One explicit target.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TargetSpec {
    /// "right" or "left".
    pub side: Side,
    /// The target set: "mca" (default, the paper's), "m2_superior", "m2_inferior" or "aca".
    #[serde(default)]
    pub set: TargetSet,
    /// Branch (final name); default the set's first branch on `side` (the M1 for "mca",
    /// the trunk for an M2 set, the A1 for "aca").
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub branch: Option<String>,
    /// Arc length from the branch start, mm.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub arc_mm: Option<f64>,
    /// A point, mm (LPS), projected onto the branch centerline.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_mm: Option<[f64; 3]>,
}

/// How a [`CurveSpec`] picks its branch.
#[derive(Clone, Debug, PartialEq)]
pub enum BranchSelector {
    /// By curve name.
    Curve(String),
    /// By source file name.
    File(String),
    /// By branch (piece) name.
    Branch(String),
    /// The branch nearest to a point, mm.
    Near(DVec3),
}

impl CurveSpec {
    /// The selector, or an error message when not exactly one is given.
    pub fn selector(&self) -> std::result::Result<BranchSelector, String> {
        let mut sel = Vec::new();
        if let Some(c) = &self.curve {
            sel.push(BranchSelector::Curve(c.clone()));
        }
        if let Some(f) = &self.file {
            sel.push(BranchSelector::File(f.clone()));
        }
        if let Some(b) = &self.branch {
            sel.push(BranchSelector::Branch(b.clone()));
        }
        if let Some(p) = self.near_mm {
            sel.push(BranchSelector::Near(DVec3::from_array(p)));
        }
        match sel.len() {
            1 => Ok(sel.pop().expect("one selector")),
            0 => Err("give one of curve, file, branch or near_mm".into()),
            _ => Err("give only one of curve, file, branch or near_mm".into()),
        }
    }
}

/// Parse a label such as "R ICA", "left M1", "L OphA", "AComm", "?" (unlabelled).
///
/// Side: `R`, `L`, `right`, `left` (any case), optional. Artery (any case): ICA, M1, M2,
/// A1, A2, AComm (ACoA), PComm (PCoA), OphA (ophthalmic), AChA (anterior choroidal), PCA,
/// other (or `?`).
///
/// ```
/// use anatomy::{parse_label, Artery, Side};
/// let l = parse_label("left M1").unwrap();
/// assert_eq!((l.artery, l.side), (Artery::M1, Some(Side::Left)));
/// assert_eq!(parse_label("AComm").unwrap().side, None);
/// assert!(parse_label("R ICB").is_err());
/// ```
pub fn parse_label(text: &str) -> std::result::Result<Label, String> {
    let mut words: Vec<&str> = text.split_whitespace().collect();
    let side = match words.first().map(|w| w.to_ascii_lowercase()) {
        Some(w) if w == "r" || w == "right" => Some(Side::Right),
        Some(w) if w == "l" || w == "left" => Some(Side::Left),
        _ => None,
    };
    if side.is_some() {
        words.remove(0);
    }
    let name = words.join("").to_ascii_lowercase();
    let artery = match name.as_str() {
        "ica" => Artery::Ica,
        "m1" => Artery::M1,
        "m2" => Artery::M2,
        "a1" => Artery::A1,
        "a2" => Artery::A2,
        "acomm" | "acoa" => Artery::AComm,
        "pcomm" | "pcoa" => Artery::PComm,
        "opha" | "ophthalmic" => Artery::Ophthalmic,
        "acha" | "antchoroidal" | "anteriorchoroidal" => Artery::AntChoroidal,
        "pca" => Artery::Pca,
        "other" | "?" => Artery::Other,
        "" => return Err(format!("label '{text}' names no artery")),
        _ => {
            return Err(format!(
                "unknown artery in label '{text}' (expected ICA, M1, M2, A1, A2, AComm, PComm, OphA, AChA, PCA or other, after an optional R/L)"
            ))
        }
    };
    Ok(Label { artery, side })
}

impl ImportSpec {
    /// Parse a side file's TOML text; `path` names it in errors.
    pub fn from_toml(text: &str, path: &Path) -> Result<ImportSpec> {
        let mut spec: ImportSpec = toml::from_str(text).map_err(|e| {
            let loc = match e.span() {
                Some(span) => format!(
                    "line {}",
                    text[..span.start.min(text.len())].lines().count().max(1)
                ),
                None => "TOML".into(),
            };
            AnatomyError::format(path, loc, e.message().to_string())
        })?;
        spec.source = Some(path.to_path_buf());
        spec.check()?;
        Ok(spec)
    }

    /// Read a side file (TOML).
    pub fn load(path: &Path) -> Result<ImportSpec> {
        let text = std::fs::read_to_string(path).map_err(|e| AnatomyError::io(path, e))?;
        ImportSpec::from_toml(&text, path)
    }

    /// The path used in errors about the spec.
    pub fn origin(&self) -> PathBuf {
        self.source
            .clone()
            .unwrap_or_else(|| PathBuf::from("<import spec>"))
    }

    /// Check values and selectors (done by [`ImportSpec::from_toml`] and by `assemble`).
    pub fn check(&self) -> Result<()> {
        let err = |loc: String, m: String| AnatomyError::format(self.origin(), loc, m);
        if !(self.join_tolerance_mm.is_finite() && self.join_tolerance_mm >= 0.0) {
            return Err(err(
                "join_tolerance_mm".into(),
                format!("must be ≥ 0 mm, is {}", self.join_tolerance_mm),
            ));
        }
        if !(self.overlap_fraction.is_finite() && (0.0..=1.0).contains(&self.overlap_fraction)) {
            return Err(err(
                "overlap_fraction".into(),
                format!("must be in [0, 1], is {}", self.overlap_fraction),
            ));
        }
        for (i, c) in self.curves.iter().enumerate() {
            c.selector().map_err(|m| err(format!("curve[{i}]"), m))?;
            parse_label(&c.label).map_err(|m| err(format!("curve[{i}].label"), m))?;
            if c.near_mm.is_some_and(|p| p.iter().any(|x| !x.is_finite())) {
                return Err(err(format!("curve[{i}].near_mm"), "not finite".into()));
            }
        }
        for (i, s) in self.insertions.iter().enumerate() {
            check_place(s.arc_mm, s.point_mm).map_err(|m| err(format!("insertion[{i}]"), m))?;
            if self.insertions[..i].iter().any(|o| o.side == s.side) {
                return Err(err(
                    format!("insertion[{i}]"),
                    format!("a second insertion on side {:?}", s.side),
                ));
            }
        }
        for (i, t) in self.targets.iter().enumerate() {
            check_place(t.arc_mm, t.point_mm).map_err(|m| err(format!("target[{i}]"), m))?;
            if t.arc_mm.is_none() && t.point_mm.is_none() {
                return Err(err(
                    format!("target[{i}]"),
                    "give arc_mm or point_mm".into(),
                ));
            }
        }
        Ok(())
    }
}

fn check_place(arc: Option<f64>, point: Option<[f64; 3]>) -> std::result::Result<(), String> {
    if arc.is_some() && point.is_some() {
        return Err("give arc_mm or point_mm, not both".into());
    }
    if arc.is_some_and(|a| !(a.is_finite() && a >= 0.0)) {
        return Err("arc_mm must be ≥ 0 and finite".into());
    }
    if point.is_some_and(|p| p.iter().any(|x| !x.is_finite())) {
        return Err("point_mm must be finite".into());
    }
    Ok(())
}

/// Arc length of the point of `points` nearest to `p`, mm.
fn project_arc(points: &[DVec3], p: DVec3) -> f64 {
    let mut best = (f64::INFINITY, 0.0);
    let mut acc = 0.0;
    for w in points.windows(2) {
        let ab = w[1] - w[0];
        let len = ab.length();
        let t = if len > 0.0 {
            ((p - w[0]).dot(ab) / (len * len)).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let d = p.distance(w[0] + t * ab);
        if d < best.0 {
            best = (d, acc + t * len);
        }
        acc += len;
    }
    best.1
}

fn pick_branch(
    tree: &VesselTree,
    name: Option<&str>,
    artery: Artery,
    side: Side,
    origin: &Path,
    loc: &str,
) -> Result<Option<usize>> {
    match name {
        Some(n) => tree.branch_by_name(n).map(Some).ok_or_else(|| {
            AnatomyError::format(
                origin,
                format!("{loc}.branch"),
                format!(
                    "no branch named '{n}' (branches: {})",
                    tree.branches
                        .iter()
                        .map(|b| b.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            )
        }),
        None => Ok(tree.find_one(artery, side)),
    }
}

/// Insertions for the assembled tree: the spec's where given, else the standard one on
/// each side with a labelled ICA.
pub(crate) fn resolve_insertions(
    tree: &VesselTree,
    spec: &ImportSpec,
    origin: &Path,
) -> Result<Vec<Insertion>> {
    let origin = spec.source.as_deref().unwrap_or(origin);
    let mut out = Vec::new();
    for side in Side::BOTH {
        let given = spec.insertions.iter().position(|s| s.side == side);
        let Some(k) = given else {
            out.extend(standard_insertion(tree, side));
            continue;
        };
        let s = &spec.insertions[k];
        let loc = format!("insertion[{k}]");
        let Some(bi) = pick_branch(tree, s.branch.as_deref(), Artery::Ica, side, origin, &loc)?
        else {
            return Err(AnatomyError::format(
                origin,
                loc,
                format!("no ICA labelled on side {side:?}: label one or name a branch"),
            ));
        };
        let b = &tree.branches[bi];
        let len = b.length_mm();
        let arc_mm = match (s.arc_mm, s.point_mm) {
            (Some(a), _) => a,
            (None, Some(p)) => project_arc(&b.points_mm, DVec3::from_array(p)),
            (None, None) => crate::case::INSERTION_ARC_MM.min(0.25 * len),
        };
        if arc_mm > len {
            return Err(AnatomyError::format(
                origin,
                loc,
                format!(
                    "arc {arc_mm:.1} mm is beyond the end of '{}' ({len:.1} mm)",
                    b.name
                ),
            ));
        }
        let (point_mm, _) = b.sample(arc_mm);
        let ahead = b.sample((arc_mm + 0.5).min(len)).0;
        let behind = b.sample((arc_mm - 0.5).max(0.0)).0;
        let direction = (ahead - behind).normalize_or_zero();
        if direction == DVec3::ZERO {
            return Err(AnatomyError::format(
                origin,
                loc,
                "no direction at that point",
            ));
        }
        out.push(Insertion {
            side,
            point_mm,
            direction,
            branch: bi,
            arc_mm,
        });
    }
    Ok(out)
}

/// Targets for the assembled tree: per side and [`TargetSet`], the spec's where it gives any,
/// else the standard ones ([`place_targets`]).
pub(crate) fn resolve_targets(
    tree: &VesselTree,
    spec: &ImportSpec,
    origin: &Path,
) -> Result<Vec<Target>> {
    let origin = spec.source.as_deref().unwrap_or(origin);
    let mut out = Vec::new();
    for side in Side::BOTH {
        for set in TargetSet::ALL {
            let given: Vec<(usize, &TargetSpec)> = spec
                .targets
                .iter()
                .enumerate()
                .filter(|(_, t)| t.side == side && t.set == set)
                .collect();
            if given.is_empty() {
                out.extend(place_targets(tree, side, set));
                continue;
            }
            for (k, t) in given {
                out.push(explicit_target(tree, t, origin, &format!("target[{k}]"))?);
            }
        }
    }
    Ok(out)
}

/// The set's default branch for an explicit target on `side`.
fn default_target_branch(tree: &VesselTree, set: TargetSet, side: Side) -> Option<usize> {
    let trunks = m2_trunks(tree, side);
    match set {
        TargetSet::Mca => tree.find_one(Artery::M1, side),
        TargetSet::M2Superior if trunks.len() >= 2 => trunks.first().copied(),
        TargetSet::M2Inferior if trunks.len() >= 2 => trunks.last().copied(),
        TargetSet::M2Superior | TargetSet::M2Inferior => None,
        TargetSet::Aca => tree.find_one(Artery::A1, side),
    }
}

fn explicit_target(tree: &VesselTree, t: &TargetSpec, origin: &Path, loc: &str) -> Result<Target> {
    let side = t.side;
    let bi = match &t.branch {
        Some(n) => pick_branch(tree, Some(n), Artery::M1, side, origin, loc)?,
        None => default_target_branch(tree, t.set, side),
    };
    let Some(bi) = bi else {
        let what = match t.set {
            TargetSet::Mca => "no M1",
            TargetSet::M2Superior | TargetSet::M2Inferior => "not two M2 trunks",
            TargetSet::Aca => "no A1",
        };
        return Err(AnatomyError::format(
            origin,
            loc,
            format!(
                "{what} labelled on side {side:?} for target set '{}': label one or name a branch",
                t.set
            ),
        ));
    };
    let b = &tree.branches[bi];
    let len = b.length_mm();
    let arc_mm = match (t.arc_mm, t.point_mm) {
        (Some(a), _) => a,
        (None, Some(p)) => project_arc(&b.points_mm, DVec3::from_array(p)),
        (None, None) => return Err(AnatomyError::format(origin, loc, "give arc_mm or point_mm")),
    };
    if arc_mm > len {
        return Err(AnatomyError::format(
            origin,
            loc,
            format!(
                "arc {arc_mm:.1} mm is beyond the end of '{}' ({len:.1} mm)",
                b.name
            ),
        ));
    }
    Ok(Target {
        side,
        set: t.set,
        point_mm: b.sample(arc_mm).0,
        branch: bi,
        arc_mm,
    })
}
