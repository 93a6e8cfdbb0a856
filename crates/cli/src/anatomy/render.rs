//! `endonav anatomy render`: AP and lateral pictures of a case, to check it by eye.

use std::path::PathBuf;
use std::process::ExitCode;

use anatomy::render::{render_case, Projection, RenderOptions};
use anyhow::Context;

/// Which panels to draw.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum Views {
    /// Anterior–posterior only.
    Ap,
    /// Lateral (seen from the patient's left) only.
    Lateral,
    /// AP and lateral side by side.
    Both,
    /// One rotated C-arm view given by --lao-deg and --cranial-deg.
    CArm,
}

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Built-in case name (vasc01 … vasc12) or a case JSON file.
    pub case: String,
    /// Output PNG file.
    #[arg(long)]
    pub out: PathBuf,
    /// Width of the picture, px (the height follows from the case).
    #[arg(long, default_value_t = 1600)]
    pub width_px: u32,
    /// Which panels to draw.
    #[arg(long, value_enum, default_value_t = Views::Both)]
    pub projection: Views,
    /// With --projection c-arm: LAO (positive) / RAO (negative) angle, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub lao_deg: f64,
    /// With --projection c-arm: cranial (positive) / caudal (negative) angle, degrees.
    #[arg(long, default_value_t = 0.0, allow_negative_numbers = true)]
    pub cranial_deg: f64,
    /// Leave out branch labels.
    #[arg(long)]
    pub no_labels: bool,
}

/// Run it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let case = crate::common::load_case(&args.case)?;
    if args.projection != Views::CArm && (args.lao_deg != 0.0 || args.cranial_deg != 0.0) {
        anyhow::bail!("--lao-deg and --cranial-deg need --projection c-arm");
    }
    if !(args.lao_deg.is_finite() && args.cranial_deg.is_finite()) {
        anyhow::bail!("--lao-deg and --cranial-deg must be finite numbers of degrees");
    }
    let projections = match args.projection {
        Views::Ap => vec![Projection::anterior_posterior()],
        Views::Lateral => vec![Projection::lateral()],
        Views::Both => vec![Projection::anterior_posterior(), Projection::lateral()],
        Views::CArm => vec![Projection::c_arm(
            args.lao_deg.to_radians(),
            args.cranial_deg.to_radians(),
        )],
    };
    let opts = RenderOptions {
        width_px: args.width_px,
        projections,
        branch_labels: !args.no_labels,
        ..RenderOptions::default()
    };
    let fig = render_case(&case, &opts).with_context(|| format!("rendering {}", case.name))?;
    fig.save_png(&args.out)?;
    let views: Vec<String> = fig.panels.iter().map(|p| p.projection.name()).collect();
    println!(
        "wrote {} ({}×{} px; {}; {:.2} px/mm)",
        args.out.display(),
        fig.canvas.width(),
        fig.canvas.height(),
        views.join(" | "),
        fig.panels[0].px_per_mm
    );
    Ok(ExitCode::SUCCESS)
}
