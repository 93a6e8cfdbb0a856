//! `endonav anatomy ...`

use std::process::ExitCode;

use clap::Subcommand;

mod export;
mod generate;
mod import;
mod render;
mod table;

/// Anatomy subcommands.
#[derive(Subcommand, Debug)]
pub enum AnatomyCmd {
    /// Print Table 1 (ICA tortuosity, ICA/MCA radii) and the terminus/siphon morphometry,
    /// measured from the built-in (or given) cases' geometry.
    Table(table::Args),
    /// Generate a cerebral vasculature from a seed (optionally aiming at given morphometry).
    Generate(generate::Args),
    /// Scale a case's height and width randomly by 0.7–1.3 (the paper's augmentation).
    Augment(generate::AugmentArgs),
    /// Import centerlines (3D Slicer .mrk.json, VMTK .vtp, CSV) and meshes into a case.
    Import(import::Args),
    /// Export a case's lumen as a watertight surface (OBJ or STL) or its centerlines.
    Export(export::Args),
    /// Render anterior-posterior and lateral projections of a case to PNG.
    Render(render::Args),
}

/// Run an anatomy subcommand.
pub fn run(cmd: AnatomyCmd) -> anyhow::Result<ExitCode> {
    match cmd {
        AnatomyCmd::Table(a) => table::run(a),
        AnatomyCmd::Generate(a) => generate::run(a),
        AnatomyCmd::Augment(a) => generate::run_augment(a),
        AnatomyCmd::Import(a) => import::run(a),
        AnatomyCmd::Export(a) => export::run(a),
        AnatomyCmd::Render(a) => render::run(a),
    }
}
