//! Import and export of real geometry.
//!
//! *Why:* the built-in and generated cases are synthetic; real patient geometry arrives as
//! centerline curves (3D Slicer markups, VMTK centerlines, plain CSV) and surface meshes.
//! This module reads those into [`Curve`]s and [`TriMesh`]es, assembles curves into a
//! [`VesselTree`](crate::VesselTree) with joints and labels ([`assemble`], guided by an
//! [`ImportSpec`] side file), and writes meshes and watertight lumen surfaces back out for
//! other tools ([`write_obj`], [`write_stl`], [`lumen_surface`], [`tree_surface`]).
//!
//! Every reader returns [`AnatomyError::Format`](crate::AnatomyError::Format) naming the
//! file, the location (line, JSON path, VTK array) and the problem; none panics on bad input.
//! All coordinates are mm in the LPS world frame (Slicer RAS files are converted).

mod assemble;
mod csv_curve;
mod mesh_io;
mod slicer;
mod spec;
mod surface;
mod vtp;

use std::path::{Path, PathBuf};

use glam::DVec3;

use crate::case::{Case, Provenance, CASE_FORMAT_VERSION};
use crate::error::{AnatomyError, Result};

pub use assemble::{assemble, ImportReport, JoinKind, JoinRecord, Unjoined};
pub use csv_curve::{read_csv_curve, write_csv_curves, write_tree_csv};
pub use mesh_io::{
    check_manifold, read_mesh, read_mesh_report, weld_vertices, write_mesh, write_obj, write_stl,
    EdgeStats, ManifoldError, MeshReport,
};
pub use slicer::{read_slicer_curve, write_slicer_curve};
pub use spec::{parse_label, BranchSelector, CurveSpec, ImportSpec, InsertionSpec, TargetSpec};
pub use surface::{enclosed_volume_mm3, lumen_surface, tree_surface};
pub use vtp::{read_vtp_centerlines, write_vtp_centerlines};

/// One centerline curve as read from a file, before it is assembled into a tree.
#[derive(Clone, Debug, PartialEq)]
pub struct Curve {
    /// Name: the markup's name, the CSV `name` column, or the file stem (with `#k` for the
    /// k-th curve of a file that holds several).
    pub name: String,
    /// Centerline points, mm, LPS world frame. At least two, consecutive points distinct.
    pub points_mm: Vec<DVec3>,
    /// Lumen radius at each point, mm (> 0), same length as `points_mm`.
    pub radii_mm: Vec<f64>,
    /// The file it came from.
    pub source: PathBuf,
}

/// Curve formats the importer recognises by file name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum CurveFormat {
    /// 3D Slicer markups JSON (`*.mrk.json`, or any `*.json`).
    Slicer,
    /// VTK XML poly data with line cells (`*.vtp`), e.g. VMTK centerlines.
    Vtp,
    /// Comma-separated x,y,z,r (`*.csv`).
    Csv,
}

/// The curve format of `path` from its extension, `None` if it is not a curve file.
pub fn curve_format(path: &Path) -> Option<CurveFormat> {
    let name = path.file_name()?.to_str()?.to_ascii_lowercase();
    if name.ends_with(".json") {
        Some(CurveFormat::Slicer)
    } else if name.ends_with(".vtp") {
        Some(CurveFormat::Vtp)
    } else if name.ends_with(".csv") {
        Some(CurveFormat::Csv)
    } else {
        None
    }
}

/// Read every curve in one file, choosing the reader by extension.
pub fn read_curves(path: &Path) -> Result<Vec<Curve>> {
    match curve_format(path) {
        Some(CurveFormat::Slicer) => read_slicer_curve(path),
        Some(CurveFormat::Vtp) => read_vtp_centerlines(path),
        Some(CurveFormat::Csv) => read_csv_curve(path),
        None => Err(AnatomyError::format(
            path,
            "file name",
            "not a curve file (expected .mrk.json, .json, .vtp or .csv)",
        )),
    }
}

/// The supported curve files directly inside `dir`, sorted by file name.
pub fn curve_files(dir: &Path) -> Result<Vec<PathBuf>> {
    let entries = std::fs::read_dir(dir).map_err(|e| AnatomyError::io(dir, e))?;
    let mut files = Vec::new();
    for entry in entries {
        let entry = entry.map_err(|e| AnatomyError::io(dir, e))?;
        let path = entry.path();
        if path.is_file() && curve_format(&path).is_some() {
            files.push(path);
        }
    }
    files.sort();
    Ok(files)
}

/// Import a case from a folder of curve files (or one curve file) and an optional side file.
///
/// Reads every supported curve file in `dir` (sorted by name; `.toml` files are ignored),
/// assembles them with [`assemble`] under the spec read from `spec_path` (defaults when
/// `None`), and builds a [`Case`] named after the folder with insertions and targets from
/// the spec or the standard ones. A folder without curve files is an error.
pub fn import_folder(dir: &Path, spec_path: Option<&Path>) -> Result<(Case, ImportReport)> {
    let spec = match spec_path {
        Some(p) => ImportSpec::load(p)?,
        None => ImportSpec::default(),
    };
    let files = if dir.is_dir() {
        curve_files(dir)?
    } else {
        vec![dir.to_path_buf()]
    };
    if files.is_empty() {
        return Err(AnatomyError::format(
            dir,
            "folder",
            "no curve files (.mrk.json, .json, .vtp, .csv) found",
        ));
    }
    let mut curves = Vec::new();
    for f in &files {
        curves.extend(read_curves(f)?);
    }
    let name = dir
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("imported")
        .trim_end_matches(".mrk")
        .to_string();
    let origin = spec_path.unwrap_or(dir);
    build_case(&name, curves, &spec, origin)
}

/// Assemble `curves` under `spec` and complete the case (insertions, targets, provenance).
///
/// `origin` names the side file (or input) in errors about the spec.
pub fn build_case(
    name: &str,
    curves: Vec<Curve>,
    spec: &ImportSpec,
    origin: &Path,
) -> Result<(Case, ImportReport)> {
    let mut note_files: Vec<String> = curves
        .iter()
        .filter_map(|c| c.source.file_name().and_then(|f| f.to_str()))
        .map(str::to_string)
        .collect();
    note_files.dedup();
    let (tree, mut report) = assemble(curves, spec)?;
    let insertions = spec::resolve_insertions(&tree, spec, origin)?;
    let targets = spec::resolve_targets(&tree, spec, origin)?;
    for side in crate::tree::Side::BOTH {
        let has_ins = insertions.iter().any(|i| i.side == side);
        let has_tgt = targets.iter().any(|t| t.side == side);
        if has_ins != has_tgt {
            report.warnings.push(format!(
                "side {}: {} but {}; that side is not navigable",
                side.letter(),
                if has_ins {
                    "an insertion"
                } else {
                    "no insertion"
                },
                if has_tgt { "targets" } else { "no targets" }
            ));
        }
    }
    target_warnings(&tree, &insertions, &targets, &mut report.warnings);
    if insertions.is_empty() {
        report
            .warnings
            .push("no insertion point: label an ICA (e.g. \"R ICA\") in the side file".into());
    }
    let case = Case {
        format_version: CASE_FORMAT_VERSION,
        name: name.to_string(),
        provenance: Provenance {
            source: "imported".into(),
            seed: None,
            note: format!("curves from {}", note_files.join(", ")),
        },
        tree,
        insertions,
        targets,
        wall_mesh: None,
    };
    case.validate().map_err(|e| match e {
        AnatomyError::Invalid(m) => AnatomyError::format(origin, "assembled case", m),
        other => other,
    })?;
    Ok((case, report))
}

/// Import warnings about targets: a navigable side with fewer than [`TARGETS_PER_SIDE`] MCA
/// targets (a short M1 and M2s; the experiment-1 split then has fewer per half), and any
/// target, placed or given in the side file, that breaks the target rule
/// ([`crate::check_targets`]: its success sphere touches another vessel's lumen, also under
/// the 0.7–1.3 height/width augmentation).
fn target_warnings(
    tree: &crate::VesselTree,
    insertions: &[crate::Insertion],
    targets: &[crate::Target],
    warnings: &mut Vec<String>,
) {
    use crate::{TargetSet, TARGETS_PER_SIDE};
    for ins in insertions {
        let n = targets
            .iter()
            .filter(|t| t.side == ins.side && t.set == TargetSet::Mca)
            .count();
        if n > 0 && n < TARGETS_PER_SIDE {
            warnings.push(format!(
                "side {}: only {n} of {TARGETS_PER_SIDE} MCA targets fit where the 5 mm success sphere touches no other lumen (short M1 and M2s); target indices {n}..{} do not exist on this side",
                ins.side.letter(),
                TARGETS_PER_SIDE - 1
            ));
        }
    }
    // The rule only reads the tree and the targets.
    let probe = Case {
        format_version: CASE_FORMAT_VERSION,
        name: String::new(),
        provenance: Provenance::default(),
        tree: tree.clone(),
        insertions: Vec::new(),
        targets: targets.to_vec(),
        wall_mesh: None,
    };
    for v in crate::check_targets(&probe, &crate::TargetRule::default()) {
        let t = &targets[v.index];
        warnings.push(format!(
            "target {} ({} {}, '{}' at {:.1} mm): its 5 mm success sphere reaches the lumen of '{}' ({:.1} mm from its wall at the 0.7 augmentation corner), so a tip there scores without entering the target's vessel",
            v.index,
            t.side.letter(),
            t.set,
            tree.branches[t.branch].name,
            t.arc_mm,
            tree.branches[v.branch].name,
            v.wall_distance_mm
        ));
    }
}

/// Check a curve's points and radii; `loc(i, is_radius)` names point `i` in the file.
///
/// Drops consecutive points closer than 1e-6 mm (keeping the first) and returns an error
/// for an empty or single-point curve, a non-finite coordinate or a radius that is not > 0.
pub(crate) fn check_curve(
    path: &Path,
    curve_loc: &str,
    points: Vec<DVec3>,
    radii: Vec<f64>,
    loc: &dyn Fn(usize, bool) -> String,
) -> Result<(Vec<DVec3>, Vec<f64>)> {
    if points.is_empty() {
        return Err(AnatomyError::format(
            path,
            curve_loc,
            "the curve is empty (no points)",
        ));
    }
    if points.len() != radii.len() {
        return Err(AnatomyError::format(
            path,
            curve_loc,
            format!("{} points but {} radii", points.len(), radii.len()),
        ));
    }
    for (i, (p, r)) in points.iter().zip(&radii).enumerate() {
        if !p.is_finite() {
            return Err(AnatomyError::format(
                path,
                loc(i, false),
                format!("coordinate is not finite ({}, {}, {})", p.x, p.y, p.z),
            ));
        }
        if !(r.is_finite() && *r > 0.0) {
            return Err(AnatomyError::format(
                path,
                loc(i, true),
                format!("radius must be > 0 mm, is {r}"),
            ));
        }
    }
    let mut pts = Vec::with_capacity(points.len());
    let mut rs = Vec::with_capacity(points.len());
    for (p, r) in points.into_iter().zip(radii) {
        if pts.last().is_some_and(|q: &DVec3| q.distance(p) < 1e-6) {
            continue;
        }
        pts.push(p);
        rs.push(r);
    }
    if pts.len() < 2 {
        return Err(AnatomyError::format(
            path,
            curve_loc,
            "the curve needs at least 2 distinct points",
        ));
    }
    Ok((pts, rs))
}

/// The file stem of `path` without a `.mrk` suffix ("ica.mrk.json" → "ica").
pub(crate) fn stem(path: &Path) -> String {
    let s = path
        .file_name()
        .and_then(|s| s.to_str())
        .unwrap_or("curve")
        .to_string();
    let lower = s.to_ascii_lowercase();
    for ext in [".mrk.json", ".json", ".vtp", ".csv"] {
        if lower.ends_with(ext) {
            return s[..s.len() - ext.len()].to_string();
        }
    }
    s
}
