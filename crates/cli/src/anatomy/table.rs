//! `endonav anatomy table`: the paper's Table 1 and the geometry the devices feel, measured
//! from the built-in cases' (or any given cases') centerlines.
//!
//! Every number printed is computed from the centerlines (`anatomy::morphometry`); the
//! paper's values are shown beside them with the deviation, and the device-relevant measures
//! (take-off angles on 3/5 mm chords, the siphon's tightest turn and C4/C5 bends, the
//! terminus radius ratio, the M1 length) are summarised against the literature. The keys of
//! `--json` are documented in docs/anatomy.md.

use std::process::ExitCode;

use ::anatomy::{
    augmented_morphometry, builtin_case, morphometry, Distribution, Morphometry, Side,
    BUILTIN_SPECS,
};
use anyhow::Context;
use serde::Serialize;

use crate::common::load_case;

/// Arguments.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Print a JSON array (one object per case: `case`, `rica_tortuosity`, …, the
    /// device-relevant measures with `r_`/`l_` prefixes, and for built-in cases the split
    /// and the paper's values; keys in docs/anatomy.md).
    #[arg(long)]
    pub json: bool,
    /// Measure these cases instead of the built-ins (built-in names, `hard` for the hard
    /// cases hard01 … hard20, or case JSON files; repeat the flag or separate with commas).
    #[arg(long = "case", visible_alias = "cases", value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Also measure this many augmented copies of every case (the paper's height/width
    /// scaling, as the env draws it) and summarise them beside the unaugmented cases, with
    /// the share of values outside the literature's mean ± 2 SD (0 = off).
    #[arg(long, default_value_t = 0, value_name = "DRAWS")]
    pub augmented: usize,
    /// First seed of the augmentation draws (draw k uses seed + k).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Smallest augmentation scale factor (the paper: 0.7).
    #[arg(long, default_value_t = 0.7)]
    pub min_scale: f64,
    /// Largest augmentation scale factor (the paper: 1.3).
    #[arg(long, default_value_t = 1.3)]
    pub max_scale: f64,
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

/// One JSON row: the measured morphometry (flattened), and for built-ins the split and the
/// paper's values.
#[derive(Serialize)]
struct Row {
    #[serde(flatten)]
    measured: Morphometry,
    #[serde(skip_serializing_if = "Option::is_none")]
    split: Option<&'static str>,
    #[serde(skip_serializing_if = "Option::is_none")]
    paper: Option<Paper>,
    /// With `--augmented N`: per device-relevant measure (`SideMorphometry` key), the
    /// distribution over the N augmented copies, both sides pooled.
    #[serde(skip_serializing_if = "Option::is_none")]
    augmented: Option<std::collections::BTreeMap<&'static str, Distribution>>,
    /// The augmented copies' morphometry (not printed; summarised above and in the text).
    #[serde(skip)]
    draws: Vec<Morphometry>,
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

/// A device-relevant measure: its column title, how to read it from one side, and the
/// literature's value for the summary (text, with its source in docs/anatomy.md).
struct Measure {
    title: &'static str,
    /// The key of the measure in `--json`'s `augmented` object (a `SideMorphometry` field).
    key: &'static str,
    get: fn(&::anatomy::SideMorphometry) -> Option<f64>,
    literature: &'static str,
    /// The literature's mean ± 2 SD where it gives a mean and SD (≈ 95 % of a population;
    /// for tortuosity, the range of the paper's Table 1), for the share of values outside
    /// it; `None` where it gives no spread.
    range: Option<(f64, f64)>,
}

const MEASURES: [Measure; 11] = [
    Measure {
        title: "MCA 3mm",
        key: "mca_takeoff_3mm_deg",
        get: |s| s.mca_takeoff_3mm_deg,
        literature: "44 ± 9°",
        range: Some((26.0, 62.0)),
    },
    Measure {
        title: "MCA 5mm",
        key: "mca_takeoff_5mm_deg",
        get: |s| s.mca_takeoff_5mm_deg,
        literature: "44 ± 9°",
        range: Some((26.0, 62.0)),
    },
    Measure {
        title: "ACA 3mm",
        key: "aca_takeoff_3mm_deg",
        get: |s| s.aca_takeoff_3mm_deg,
        literature: "≈ 100 ± 11°",
        range: Some((78.0, 122.0)),
    },
    Measure {
        title: "ACA 5mm",
        key: "aca_takeoff_5mm_deg",
        get: |s| s.aca_takeoff_5mm_deg,
        literature: "≈ 100 ± 11°",
        range: Some((78.0, 122.0)),
    },
    Measure {
        title: "M1–A1 10mm",
        key: "mca_aca_angle_deg",
        get: |s| s.mca_aca_angle_deg,
        literature: "143.7 ± 10.7°",
        range: Some((122.3, 165.1)),
    },
    Measure {
        title: "turn 10mm",
        key: "max_turn_10mm_deg",
        get: |s| s.max_turn_10mm_deg,
        literature: "tight loops 95–110°",
        range: None,
    },
    Measure {
        title: "C4 bend",
        key: "c4_bend_deg",
        get: |s| s.c4_bend_deg,
        literature: "87 ± 17°",
        range: Some((53.0, 121.0)),
    },
    Measure {
        title: "C5 bend",
        key: "c5_bend_deg",
        get: |s| s.c5_bend_deg,
        literature: "49 ± 16°",
        range: Some((17.0, 81.0)),
    },
    Measure {
        title: "ICA/M1 r",
        key: "terminus_radius_ratio",
        get: |s| s.terminus_radius_ratio,
        literature: "1.16 (2.9 / 2.5 mm)",
        range: None,
    },
    Measure {
        title: "M1 mm",
        key: "m1_length_mm",
        get: |s| s.m1_length_mm,
        literature: "22.5 ± 8.1 mm",
        range: Some((6.3, 38.7)),
    },
    Measure {
        title: "ICA tort",
        key: "ica_tortuosity",
        get: |s| s.ica_tortuosity,
        literature: "Table 1: 1.10–1.60",
        // Table 1 prints two decimals: its 1.10 and 1.60 stand for [1.095, 1.605).
        range: Some((1.095, 1.605)),
    },
];

/// Run it.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    let mut rows = Vec::new();
    if args.cases.is_empty() {
        for s in &BUILTIN_SPECS {
            let case = builtin_case(s.name)?;
            rows.push(Row {
                measured: morphometry(&case),
                draws: augmented_draws(&case, &args)?,
                split: Some(if s.test { "test" } else { "train" }),
                paper: Some(Paper {
                    rica_tortuosity: s.rica_tortuosity,
                    lica_tortuosity: s.lica_tortuosity,
                    rica_radius_mm: s.rica_radius_mm,
                    rmca_radius_mm: s.rmca_radius_mm,
                    lica_radius_mm: s.lica_radius_mm,
                    lmca_radius_mm: s.lmca_radius_mm,
                }),
                augmented: None,
            });
        }
    } else {
        for name in crate::common::expand_case_names(&args.cases) {
            let case = load_case(&name)?;
            rows.push(Row {
                measured: morphometry(&case),
                draws: augmented_draws(&case, &args)?,
                split: None,
                paper: None,
                augmented: None,
            });
        }
    }
    if args.augmented > 0 {
        for row in &mut rows {
            row.augmented = Some(
                MEASURES
                    .iter()
                    .filter_map(|m| {
                        Distribution::of(side_values(&row.draws, m)).map(|d| (m.key, d))
                    })
                    .collect(),
            );
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&rows)?);
        return Ok(ExitCode::SUCCESS);
    }
    print_table1(&rows);
    println!();
    print_device_measures(&rows);
    if args.augmented > 0 {
        println!();
        print_augmented(&rows, &args);
    }
    Ok(ExitCode::SUCCESS)
}

/// The morphometry of `args.augmented` augmented copies of `case` (none when 0).
fn augmented_draws(case: &::anatomy::Case, args: &Args) -> anyhow::Result<Vec<Morphometry>> {
    if args.augmented == 0 {
        return Ok(Vec::new());
    }
    augmented_morphometry(
        case,
        args.augmented,
        args.seed,
        args.min_scale,
        args.max_scale,
    )
    .with_context(|| format!("augmenting case '{}'", case.name))
}

/// The values of measure `m` on both sides of every case in `cases`.
fn side_values<'a>(cases: &'a [Morphometry], m: &'a Measure) -> impl Iterator<Item = f64> + 'a {
    cases
        .iter()
        .flat_map(move |c| Side::BOTH.map(|side| (m.get)(&c.side(side))))
        .flatten()
}

/// Percent of `values` outside `range` (`None` without a range or values).
fn outside_pct(values: &[f64], range: Option<(f64, f64)>) -> Option<f64> {
    let (lo, hi) = range?;
    if values.is_empty() {
        return None;
    }
    let out = values.iter().filter(|v| **v < lo || **v > hi).count();
    Some(100.0 * out as f64 / values.len() as f64)
}

fn print_augmented(rows: &[Row], args: &Args) {
    println!(
        "Under augmentation: {} draws per case, height (z) and width (x) each uniform in [{}, {}], seeds {}…; radii and depth (y) unscaled",
        args.augmented, args.min_scale, args.max_scale, args.seed
    );
    println!("(outside = share of side values outside the literature's mean ± 2 SD; tortuosity: outside Table 1's range)");
    println!();
    println!(
        "{:<10} | {:<34} | {:<34} | {:>12} | literature",
        "measure",
        "unaugmented: mean ± SD [min, max]",
        "augmented: mean ± SD [min, max]",
        "outside u/a"
    );
    let plain: Vec<Morphometry> = rows.iter().map(|r| r.measured.clone()).collect();
    let draws: Vec<Morphometry> = rows.iter().flat_map(|r| r.draws.iter().cloned()).collect();
    let cell = |d: Option<Distribution>| match d {
        Some(d) => format!("{:.2} ± {:.2} [{:.2}, {:.2}]", d.mean, d.sd, d.min, d.max),
        None => "–".into(),
    };
    for m in &MEASURES {
        let u: Vec<f64> = side_values(&plain, m).collect();
        let a: Vec<f64> = side_values(&draws, m).collect();
        let pct =
            |v: &[f64]| outside_pct(v, m.range).map_or("–".to_string(), |p| format!("{p:.0} %"));
        println!(
            "{:<10} | {:<34} | {:<34} | {:>5} / {:>4} | {}",
            m.title,
            cell(Distribution::of(u.iter().copied())),
            cell(Distribution::of(a.iter().copied())),
            pct(&u),
            pct(&a),
            m.literature
        );
    }
    let loops = |v: &[Morphometry]| {
        let t: Vec<f64> = v
            .iter()
            .flat_map(|c| Side::BOTH.map(|side| c.side(side).max_turn_10mm_deg))
            .flatten()
            .collect();
        (t.iter().filter(|x| **x >= 100.0).count(), t.len())
    };
    let ((lu, nu), (la, na)) = (loops(&plain), loops(&draws));
    println!("tight siphon loops (≥ 100° over 10 mm): {lu} of {nu} sides unaugmented, {la} of {na} augmented");
}

fn print_table1(rows: &[Row]) {
    let builtin = rows.iter().all(|r| r.paper.is_some());
    println!("Table 1: vasculature characteristics, measured from the centerlines");
    println!("(tortuosity = ICA centerline length / distance between its end points; radii at origin, mm)");
    println!();
    if !builtin {
        println!(
            "{:<14} | {:>9} {:>9} {:>7} {:>7} {:>7} {:>7}",
            "case", "RICA tort", "LICA tort", "RICA r", "RMCA r", "LICA r", "LMCA r"
        );
        for row in rows {
            let m = measured(&row.measured);
            println!(
                "{:<14} | {:>9.4} {:>9.4} {:>7.3} {:>7.3} {:>7.3} {:>7.3}",
                row.measured.case, m[0], m[1], m[2], m[3], m[4], m[5]
            );
        }
        return;
    }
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
    for row in rows {
        let m = measured(&row.measured);
        let p = row
            .paper
            .as_ref()
            .expect("built-in rows carry the paper's values");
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
            row.measured.case, row.split.unwrap_or(""), m[0], m[1], m[2], m[3], m[4], m[5],
            paper[0], paper[1], paper[2], paper[3], paper[4], paper[5], dt, 100.0 * dr
        );
    }
    println!();
    println!(
        "largest deviation from the paper: tortuosity {worst_t:.5} (tolerance 0.02), radius {:.2} % (tolerance 5 %)",
        100.0 * worst_r
    );
}

fn print_device_measures(rows: &[Row]) {
    println!("What the devices feel (degrees unless stated; take-off = ICA's last c mm vs the branch's first c mm;");
    println!("turn 10mm = largest angle between the two 5 mm halves of any 10 mm of the distal 130 mm of the ICA;");
    println!("C4/C5 = the bends into and out of the clinoid segment; ICA/M1 r = radii 2 mm either side of the terminus)");
    println!();
    print!("{:<14} {:<4}", "case", "side");
    for m in &MEASURES {
        print!(" {:>9}", m.title);
    }
    println!();
    let fmt = |v: Option<f64>, title: &str| match v {
        Some(v) if title.starts_with("ICA/M1") => format!("{v:>9.2}"),
        Some(v) if title == "ICA tort" => format!("{v:>9.3}"),
        Some(v) => format!("{v:>9.1}"),
        None => format!("{:>9}", "–"),
    };
    for row in rows {
        for side in Side::BOTH {
            let s = row.measured.side(side);
            print!("{:<14} {:<4}", row.measured.case, side.letter());
            for m in &MEASURES {
                print!(" {}", fmt((m.get)(&s), m.title));
            }
            println!();
        }
    }
    println!();
    println!(
        "{:<10} | {:>24} | literature",
        "measure", "these cases: mean ± SD [min, max]"
    );
    for m in &MEASURES {
        let values = rows
            .iter()
            .flat_map(|r| Side::BOTH.map(|side| (m.get)(&r.measured.side(side))))
            .flatten();
        match Distribution::of(values) {
            Some(d) => println!(
                "{:<10} | {:>8.2} ± {:<6.2} [{:.2}, {:.2}] (n {}) | {}",
                m.title, d.mean, d.sd, d.min, d.max, d.n, m.literature
            ),
            None => println!("{:<10} | {:>24} | {}", m.title, "–", m.literature),
        }
    }
    let sides: Vec<_> = rows
        .iter()
        .flat_map(|r| Side::BOTH.map(|side| r.measured.side(side).max_turn_10mm_deg))
        .flatten()
        .collect();
    let loops = sides.iter().filter(|t| **t >= 100.0).count();
    println!(
        "tight siphon loops (≥ 100° over 10 mm): {loops} of {} sides",
        sides.len()
    );
}
