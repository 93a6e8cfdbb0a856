//! `endonav anatomy import`: curves (and optionally a wall mesh) into a case file.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// A folder of curve files (.mrk.json / .json, .vtp, .csv; read sorted by name) or one file.
    pub input: PathBuf,
    /// Side file (TOML): labels, insertion point, targets, tolerances (see docs/import.md).
    #[arg(long)]
    pub spec: Option<PathBuf>,
    /// Name of the case.
    #[arg(long)]
    pub name: String,
    /// Where to write the case (JSON).
    #[arg(long)]
    pub out: PathBuf,
    /// A lumen wall surface (.obj, .stl or .vtp, mm, LPS) to store in the case.
    #[arg(long)]
    pub mesh: Option<PathBuf>,
}

/// Run it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let (mut case, report) = anatomy::import_folder(&args.input, args.spec.as_deref())
        .with_context(|| format!("importing {}", args.input.display()))?;
    case.name = args.name.clone();
    println!("branches:");
    for (i, b) in case.tree.branches.iter().enumerate() {
        println!(
            "  {i:>2} {:<28} {:<7} {:>4} points {:>7.1} mm  r {:.2}–{:.2} mm",
            b.name,
            b.label.display(),
            b.len(),
            b.length_mm(),
            b.radii_mm.iter().copied().fold(f64::INFINITY, f64::min),
            b.radii_mm.iter().copied().fold(0.0, f64::max),
        );
    }
    println!("joins ({}):", report.joins.len());
    for j in &report.joins {
        println!(
            "  {} {:?} -> {} point {} ({:?}, {:.2} mm from the centerline, host r {:.2} mm)",
            j.child, j.end, j.host, j.host_point, j.kind, j.gap_mm, j.host_radius_mm
        );
    }
    println!(
        "free ends (inlets/outlets, or joins that failed) ({}):",
        report.unjoined.len()
    );
    for u in &report.unjoined {
        match &u.nearest {
            Some(n) => println!(
                "  {} {:?}: {:.1} mm outside {}",
                u.branch, u.end, u.gap_mm, n
            ),
            None => println!("  {} {:?}", u.branch, u.end),
        }
    }
    for (title, lines) in [
        ("trimmed", &report.trimmed),
        ("dropped", &report.dropped),
        ("warnings", &report.warnings),
    ] {
        if !lines.is_empty() {
            println!("{title}:");
            for l in lines {
                println!("  {l}");
            }
        }
    }
    if let Some(mesh) = &args.mesh {
        let (m, r) = anatomy::read_mesh_report(mesh)
            .with_context(|| format!("reading wall mesh {}", mesh.display()))?;
        println!(
            "wall mesh: {} triangles, {} vertices ({} before welding), {} open boundary loops ({} edges), {} degenerate triangles dropped",
            m.triangles.len(),
            r.vertices_welded,
            r.vertices_read,
            r.edges.boundary_loops,
            r.edges.boundary_edges,
            r.degenerate_dropped
        );
        case.wall_mesh = Some(m);
        case.provenance.note += &format!("; wall mesh {}", mesh.display());
    }
    case.validate().context("the imported case is invalid")?;
    println!(
        "insertions: {}  targets: {}  navigable sides: {:?}",
        case.insertions.len(),
        case.targets.len(),
        case.navigable_sides()
    );
    case.save(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {}", args.out.display());
    Ok(ExitCode::SUCCESS)
}
