//! `endonav anatomy export`: a case's lumen as a watertight surface, its centerlines, or the
//! whole case (tree, insertions, targets of every set) as a case file to inspect and edit.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{bail, Context};

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A built-in case name (e.g. vasc01) or a case JSON file.
    pub case: String,
    /// Output file: .obj or .stl (lumen surface), .csv, .vtp or .mrk.json (centerlines), or
    /// .case.json (the case itself: tree, insertions and targets, docs/case-format.md).
    #[arg(long)]
    pub out: PathBuf,
    /// Write the case file (as for .case.json) whatever the output's extension.
    #[arg(long)]
    pub case_file: bool,
    /// Voxel size of the surface extraction, mm.
    #[arg(long, default_value_t = 0.2)]
    pub voxel_mm: f64,
    /// Extract the tube lumen from the centerlines even when the case carries a wall mesh.
    #[arg(long)]
    pub tubes: bool,
}

/// Run it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let case = crate::common::load_case(&args.case)?;
    let out = &args.out;
    let lower = out.to_string_lossy().to_ascii_lowercase();
    if args.case_file || lower.ends_with(".case.json") {
        case.save(out)
            .with_context(|| format!("writing {}", out.display()))?;
        let sets: Vec<String> = anatomy::TargetSet::ALL
            .into_iter()
            .map(|set| {
                let per_side: Vec<String> = anatomy::Side::BOTH
                    .into_iter()
                    .map(|s| format!("{} {}", s.letter(), case.targets_in(s, set).len()))
                    .collect();
                format!("{set} {}", per_side.join("/"))
            })
            .collect();
        println!(
            "wrote case '{}' to {}: {} branches, {} insertions, targets {}",
            case.name,
            out.display(),
            case.tree.branches.len(),
            case.insertions.len(),
            sets.join(", ")
        );
    } else if lower.ends_with(".obj") || lower.ends_with(".stl") {
        let mesh = match (&case.wall_mesh, args.tubes) {
            (Some(m), false) => {
                println!("writing the case's wall mesh (use --tubes for the centerline lumen)");
                m.clone()
            }
            _ => anatomy::tree_surface(&case.tree, args.voxel_mm)
                .context("extracting the lumen surface")?,
        };
        let stats = anatomy::check_manifold(&mesh)
            .map_err(|e| anyhow::anyhow!("the surface is not manifold: {e}"))?;
        anatomy::write_mesh(out, &mesh)?;
        println!(
            "wrote {}: {} triangles, {} vertices, {} open boundary edges, volume {:.1} mm³",
            out.display(),
            mesh.triangles.len(),
            mesh.vertices_mm.len(),
            stats.boundary_edges,
            anatomy::enclosed_volume_mm3(&mesh)
        );
    } else if lower.ends_with(".csv") || lower.ends_with(".vtp") || lower.ends_with(".json") {
        let curves: Vec<anatomy::Curve> = case
            .tree
            .branches
            .iter()
            .map(|b| anatomy::Curve {
                name: b.name.clone(),
                points_mm: b.points_mm.clone(),
                radii_mm: b.radii_mm.clone(),
                source: out.clone(),
            })
            .collect();
        if lower.ends_with(".csv") {
            anatomy::write_csv_curves(out, &curves)?;
        } else if lower.ends_with(".vtp") {
            anatomy::write_vtp_centerlines(out, &curves)?;
        } else {
            anatomy::write_slicer_curve(out, &curves)?;
        }
        println!("wrote {} centerlines to {}", curves.len(), out.display());
    } else {
        bail!(
            "{}: unknown output type (use .obj or .stl for the lumen surface, .csv, .vtp or .mrk.json for centerlines, .case.json for the case file)",
            out.display()
        );
    }
    Ok(ExitCode::SUCCESS)
}
