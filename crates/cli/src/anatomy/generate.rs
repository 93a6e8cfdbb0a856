//! `endonav anatomy generate` and `endonav anatomy augment`.
//!
//! `generate` draws a bilateral anterior circulation from a seed (optionally aiming at given
//! ICA tortuosities and ICA/MCA radii) and saves it as a case JSON file (docs/case-format.md);
//! `augment` applies the paper's random height/width scaling to a case.

use std::path::PathBuf;
use std::process::ExitCode;

use ::anatomy::{augment, generate_detailed, morphometry, GeneratorParams, Side};
use anyhow::Context;

use crate::common::load_case;

/// Arguments of `generate`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Generator seed (same seed and parameters give the same case, bit for bit).
    #[arg(long)]
    pub seed: u64,
    /// Where to write the case JSON.
    #[arg(long)]
    pub out: PathBuf,
    /// Case name written into the file. Default: the parameter file's `name`, else the
    /// output file's stem (`--out hard1.json` gives `hard1`), so that generated cases do
    /// not share a name in reports.
    #[arg(long)]
    pub name: Option<String>,
    /// Generator parameters as JSON (`GeneratorParams`; missing fields take defaults).
    /// The flags below override it.
    #[arg(long)]
    pub params: Option<PathBuf>,
    /// Target right ICA tortuosity (geodesic / euclidean length, 1.02–2.5).
    #[arg(long)]
    pub rica_tortuosity: Option<f64>,
    /// Target left ICA tortuosity (1.02–2.5).
    #[arg(long)]
    pub lica_tortuosity: Option<f64>,
    /// Right ICA radius at its cervical origin, mm.
    #[arg(long)]
    pub rica_radius_mm: Option<f64>,
    /// Right MCA (M1) radius at its origin, mm.
    #[arg(long)]
    pub rmca_radius_mm: Option<f64>,
    /// Left ICA radius at its cervical origin, mm.
    #[arg(long)]
    pub lica_radius_mm: Option<f64>,
    /// Left MCA (M1) radius at its origin, mm.
    #[arg(long)]
    pub lmca_radius_mm: Option<f64>,
}

/// Arguments of `augment`.
#[derive(clap::Args, Debug)]
pub struct AugmentArgs {
    /// A built-in case name (vasc01 … vasc12) or a case JSON file.
    pub case: String,
    /// Seed of the random scale factors.
    #[arg(long)]
    pub seed: u64,
    /// Where to write the augmented case JSON.
    #[arg(long)]
    pub out: PathBuf,
    /// Smallest scale factor (the paper: 0.7).
    #[arg(long, default_value_t = 0.7)]
    pub min_scale: f64,
    /// Largest scale factor (the paper: 1.3).
    #[arg(long, default_value_t = 1.3)]
    pub max_scale: f64,
}

/// Run `generate`.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let (mut params, file_names_it) = match &args.params {
        Some(path) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading generator parameters {}", path.display()))?;
            let p = serde_json::from_str::<GeneratorParams>(&text)
                .with_context(|| format!("parsing generator parameters {}", path.display()))?;
            let named = serde_json::from_str::<serde_json::Value>(&text)
                .is_ok_and(|v| v.get("name").is_some());
            (p, named)
        }
        None => (GeneratorParams::default(), false),
    };
    if let Some(n) = &args.name {
        params.name = n.clone();
    } else if !file_names_it {
        params.name = args
            .out
            .file_stem()
            .map(|s| s.to_string_lossy().trim().to_string())
            .filter(|s| !s.is_empty())
            .unwrap_or_else(|| format!("generated-seed{}", args.seed));
    }
    let asks = [
        (
            Side::Right,
            args.rica_tortuosity,
            args.rica_radius_mm,
            args.rmca_radius_mm,
        ),
        (
            Side::Left,
            args.lica_tortuosity,
            args.lica_radius_mm,
            args.lmca_radius_mm,
        ),
    ];
    for (side, t, ri, rm) in asks {
        let s = params.side_mut(side);
        s.ica_tortuosity = t.or(s.ica_tortuosity);
        s.ica_radius_mm = ri.or(s.ica_radius_mm);
        s.mca_radius_mm = rm.or(s.mca_radius_mm);
    }
    let g = generate_detailed(&params, args.seed)
        .with_context(|| format!("generating a case with seed {}", args.seed))?;
    g.case
        .save(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    let m = morphometry(&g.case);
    println!(
        "wrote {} ({} branches, seed {})",
        args.out.display(),
        g.case.tree.branches.len(),
        args.seed
    );
    for side in Side::BOTH {
        let v = g.side(side);
        println!(
            "  {}: ICA tortuosity {:.4}, ICA r {:.2} mm, MCA r {:.2} mm, siphon {:?}{}{}",
            side.letter(),
            m.ica_tortuosity(side).unwrap_or(f64::NAN),
            m.ica_radius_mm(side).unwrap_or(f64::NAN),
            m.mca_radius_mm(side).unwrap_or(f64::NAN),
            v.siphon_shape,
            if v.fetal_pca { ", fetal PCA" } else { "" },
            if v.hypoplastic_a1 {
                ", hypoplastic A1"
            } else {
                ""
            },
        );
    }
    Ok(ExitCode::SUCCESS)
}

/// Run `augment`.
pub fn run_augment(args: AugmentArgs) -> anyhow::Result<ExitCode> {
    let case = load_case(&args.case)?;
    let out = augment(&case, args.seed, args.min_scale, args.max_scale)
        .with_context(|| format!("augmenting {}", args.case))?;
    out.save(&args.out)
        .with_context(|| format!("writing {}", args.out.display()))?;
    println!("wrote {} ({})", args.out.display(), out.provenance.note);
    Ok(ExitCode::SUCCESS)
}
