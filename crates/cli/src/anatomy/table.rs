//! `endonav anatomy table`: the paper's Table 1, measured from the built-in cases' geometry.
//!
//! Every number printed is computed from the centerlines (`anatomy::morphometry`); the
//! paper's values are shown beside them with the deviation, so a reader sees the match.

use std::process::ExitCode;

use ::anatomy::{builtin_case, morphometry, Morphometry, BUILTIN_SPECS};
use serde::Serialize;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print a JSON array (one object per case: `case`, `rica_tortuosity`,
    /// `lica_tortuosity`, `rica_radius_mm`, `rmca_radius_mm`, `lica_radius_mm`,
    /// `lmca_radius_mm`, plus extra measures, the split and the paper's values).
    #[arg(long)]
    pub json: bool,
}

/// The paper's six Table 1 values for one case.
#[derive(Serialize)]
struct Paper {
    rica_tortuosity: f64,
    lica_tortuosity: f64,
    rica_radius_mm: f64,
    rmca_radius_mm: f64,
    lica_radius_mm: f64,
    lmca_radius_mm: f64,
}

/// One JSON row: the measured morphometry (flattened), the split and the paper's values.
#[derive(Serialize)]
struct Row {
    #[serde(flatten)]
    measured: Morphometry,
    split: &'static str,
    paper: Paper,
}

/// The six measured values in Table 1 order; a missing value (a case without that vessel)
/// is NaN and shows as such.
fn measured(m: &Morphometry) -> [f64; 6] {
    [
        m.rica_tortuosity,
        m.lica_tortuosity,
        m.rica_radius_mm,
        m.rmca_radius_mm,
        m.lica_radius_mm,
        m.lmca_radius_mm,
    ]
    .map(|v| v.unwrap_or(f64::NAN))
}

/// Run it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut rows = Vec::new();
    for s in &BUILTIN_SPECS {
        let case = builtin_case(s.name)?;
        rows.push(Row {
            measured: morphometry(&case),
            split: if s.test { "test" } else { "train" },
            paper: Paper {
                rica_tortuosity: s.rica_tortuosity,
                lica_tortuosity: s.lica_tortuosity,
                rica_radius_mm: s.rica_radius_mm,
                rmca_radius_mm: s.rmca_radius_mm,
                lica_radius_mm: s.lica_radius_mm,
                lmca_radius_mm: s.lmca_radius_mm,
            },
        });
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(ExitCode::SUCCESS);
    }
    println!("Table 1: vasculature characteristics, measured from the built-in cases' centerlines");
    println!("(tortuosity = ICA centerline length / distance between its end points; radii at origin, mm)");
    println!();
    println!(
        "{:<14} | {:<57} | {:<41} | deviation",
        "", "measured from the geometry", "paper"
    );
    println!(
        "{:<8} {:<5} | {:>9} {:>9} {:>7} {:>7} {:>7} {:>7} | {:>6} {:>6} {:>6} {:>6} {:>6} {:>6} | {:>8} {:>7}",
        "case", "split", "RICA tort", "LICA tort", "RICA r", "RMCA r", "LICA r", "LMCA r",
        "RICA t", "LICA t", "RICA r", "RMCA r", "LICA r", "LMCA r", "max|Δt|", "max|Δr|"
    );
    let (mut worst_t, mut worst_r) = (0.0f64, 0.0f64);
    for row in &rows {
        let m = measured(&row.measured);
        let p = &row.paper;
        let paper = [
            p.rica_tortuosity,
            p.lica_tortuosity,
            p.rica_radius_mm,
            p.rmca_radius_mm,
            p.lica_radius_mm,
            p.lmca_radius_mm,
        ];
        let dt = (0..2).map(|k| (m[k] - paper[k]).abs()).fold(0.0, f64::max);
        let dr = (2..6)
            .map(|k| (m[k] / paper[k] - 1.0).abs())
            .fold(0.0, f64::max);
        worst_t = worst_t.max(dt);
        worst_r = worst_r.max(dr);
        println!(
            "{:<8} {:<5} | {:>9.4} {:>9.4} {:>7.3} {:>7.3} {:>7.3} {:>7.3} | {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} {:>6.2} | {:>8.5} {:>5.2} %",
            row.measured.case, row.split, m[0], m[1], m[2], m[3], m[4], m[5],
            paper[0], paper[1], paper[2], paper[3], paper[4], paper[5], dt, 100.0 * dr
        );
    }
    println!();
    println!(
        "largest deviation from the paper: tortuosity {worst_t:.5} (tolerance 0.02), radius {:.2} % (tolerance 5 %)",
        100.0 * worst_r
    );
    Ok(ExitCode::SUCCESS)
}
