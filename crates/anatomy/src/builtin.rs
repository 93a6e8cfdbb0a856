//! The twelve built-in cases `vasc01` … `vasc12`, made by the generator so that their
//! measured morphometry matches the paper's Table 1.
//!
//! Why: the paper's CTAs are not public; these stand in for them with the same ICA
//! tortuosities and ICA/MCA origin radii (Table 1), vasculatures 1–10 for training and
//! 11–12 held out for testing. Each case has a fixed seed and explicit Circle-of-Willis and
//! siphon choices (listed in [`BUILTIN_SPECS`]); everything else comes from the seed.
//! Cases are generated once per process and cached.
//!
//! | case | split | seed | siphon R / L | variants |
//! |---|---|---|---|---|
//! | vasc01 | train | 1 | U / V | — |
//! | vasc02 | train | 2 | C / U | fetal PCA right |
//! | vasc03 | train | 3 | S / U | hypoplastic A1 left |
//! | vasc04 | train | 4 | V / C | — |
//! | vasc05 | train | 5 | U / V | fetal PCA left |
//! | vasc06 | train | 6 | C / U | — |
//! | vasc07 | train | 7 | V / S | — |
//! | vasc08 | train | 8 | U / C | — |
//! | vasc09 | train | 9 | V / U | fetal PCA right, hypoplastic A1 right |
//! | vasc10 | train | 10 | C / V | — |
//! | vasc11 | test | 11 | U / C | — |
//! | vasc12 | test | 12 | V / U | fetal PCA left |

use std::sync::OnceLock;

use crate::case::Case;
use crate::error::{AnatomyError, Result};
use crate::generate::{generate, GeneratorParams, SideSpec, SiphonShape};

/// Names of the built-in cases, in order (`vasc01` … `vasc12`).
pub const BUILTIN_NAMES: [&str; 12] = [
    "vasc01", "vasc02", "vasc03", "vasc04", "vasc05", "vasc06", "vasc07", "vasc08", "vasc09",
    "vasc10", "vasc11", "vasc12",
];

/// One row of the paper's Table 1 and the choices made for the built-in case.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BuiltinSpec {
    /// Case name.
    pub name: &'static str,
    /// True for the held-out test cases (11 and 12).
    pub test: bool,
    /// Paper: right ICA tortuosity.
    pub rica_tortuosity: f64,
    /// Paper: left ICA tortuosity.
    pub lica_tortuosity: f64,
    /// Paper: right ICA radius at origin, mm.
    pub rica_radius_mm: f64,
    /// Paper: right MCA radius at origin, mm.
    pub rmca_radius_mm: f64,
    /// Paper: left ICA radius at origin, mm.
    pub lica_radius_mm: f64,
    /// Paper: left MCA radius at origin, mm.
    pub lmca_radius_mm: f64,
    /// Generator seed.
    pub seed: u64,
    /// Siphon shapes (right, left).
    pub siphon: [SiphonShape; 2],
    /// Fetal PCA (right, left).
    pub fetal_pca: [bool; 2],
    /// Hypoplastic A1 (right, left).
    pub hypoplastic_a1: [bool; 2],
}

const fn spec(
    name: &'static str,
    test: bool,
    row: [f64; 6],
    seed: u64,
    siphon: [SiphonShape; 2],
    fetal_pca: [bool; 2],
    hypoplastic_a1: [bool; 2],
) -> BuiltinSpec {
    BuiltinSpec {
        name,
        test,
        rica_tortuosity: row[0],
        lica_tortuosity: row[1],
        rica_radius_mm: row[2],
        rmca_radius_mm: row[3],
        lica_radius_mm: row[4],
        lmca_radius_mm: row[5],
        seed,
        siphon,
        fetal_pca,
        hypoplastic_a1,
    }
}

use SiphonShape::{C, S, U, V};
const NO: [bool; 2] = [false, false];

/// Table 1 of the paper (RICA tort, LICA tort, RICA r, RMCA r, LICA r, LMCA r) and the
/// variants chosen for each built-in case. Across the twelve cases the siphon shapes come
/// out U 9, V 7, C 6, S 2 of 24 sides, one fetal PCA in four cases and a hypoplastic A1 in
/// two, close to the population frequencies.
pub const BUILTIN_SPECS: [BuiltinSpec; 12] = [
    spec(
        "vasc01",
        false,
        [1.16, 1.14, 2.05, 1.21, 1.51, 2.18],
        1,
        [U, V],
        NO,
        NO,
    ),
    spec(
        "vasc02",
        false,
        [1.25, 1.18, 2.13, 1.28, 2.48, 1.15],
        2,
        [C, U],
        [true, false],
        NO,
    ),
    spec(
        "vasc03",
        false,
        [1.35, 1.42, 3.46, 1.00, 3.30, 0.77],
        3,
        [S, U],
        NO,
        [false, true],
    ),
    spec(
        "vasc04",
        false,
        [1.16, 1.13, 0.99, 1.19, 3.66, 1.19],
        4,
        [V, C],
        NO,
        NO,
    ),
    spec(
        "vasc05",
        false,
        [1.10, 1.24, 3.80, 1.66, 2.49, 1.58],
        5,
        [U, V],
        [false, true],
        NO,
    ),
    spec(
        "vasc06",
        false,
        [1.19, 1.27, 3.10, 1.40, 1.33, 1.02],
        6,
        [C, U],
        NO,
        NO,
    ),
    spec(
        "vasc07",
        false,
        [1.47, 1.60, 2.87, 1.78, 3.56, 1.59],
        7,
        [V, S],
        NO,
        NO,
    ),
    spec(
        "vasc08",
        false,
        [1.41, 1.33, 3.27, 1.13, 2.83, 1.10],
        8,
        [U, C],
        NO,
        NO,
    ),
    spec(
        "vasc09",
        false,
        [1.39, 1.23, 2.36, 1.61, 4.26, 1.51],
        9,
        [V, U],
        [true, false],
        [true, false],
    ),
    spec(
        "vasc10",
        false,
        [1.27, 1.42, 3.51, 1.64, 3.52, 1.44],
        10,
        [C, V],
        NO,
        NO,
    ),
    spec(
        "vasc11",
        true,
        [1.15, 1.11, 5.80, 0.98, 5.35, 0.93],
        11,
        [U, C],
        NO,
        NO,
    ),
    spec(
        "vasc12",
        true,
        [1.21, 1.21, 3.33, 0.98, 3.20, 0.84],
        12,
        [V, U],
        [false, true],
        NO,
    ),
];

/// The generator parameters that make built-in case `spec`.
pub fn builtin_params(spec: &BuiltinSpec) -> GeneratorParams {
    let side = |k: usize, tort, r_ica, r_mca| SideSpec {
        ica_tortuosity: Some(tort),
        ica_radius_mm: Some(r_ica),
        mca_radius_mm: Some(r_mca),
        siphon_shape: Some(spec.siphon[k]),
        fetal_pca: Some(spec.fetal_pca[k]),
        hypoplastic_a1: Some(spec.hypoplastic_a1[k]),
        ..SideSpec::default()
    };
    GeneratorParams {
        name: spec.name.to_string(),
        right: side(
            0,
            spec.rica_tortuosity,
            spec.rica_radius_mm,
            spec.rmca_radius_mm,
        ),
        left: side(
            1,
            spec.lica_tortuosity,
            spec.lica_radius_mm,
            spec.lmca_radius_mm,
        ),
        ..GeneratorParams::default()
    }
}

fn build(spec: &BuiltinSpec) -> std::result::Result<Case, String> {
    let mut case = generate(&builtin_params(spec), spec.seed).map_err(|e| e.to_string())?;
    case.provenance.source = "builtin".into();
    Ok(case)
}

/// Names of the hard cases, in order (`hard01` … `hard20`): see [`hard_params`].
pub const HARD_NAMES: [&str; 20] = [
    "hard01", "hard02", "hard03", "hard04", "hard05", "hard06", "hard07", "hard08", "hard09",
    "hard10", "hard11", "hard12", "hard13", "hard14", "hard15", "hard16", "hard17", "hard18",
    "hard19", "hard20",
];

/// Seeds of the hard cases: for each k, the first seed from 1001 on (continuing after the
/// previous case's) whose case generates, whose two siphons both turn ≥ 100° over 10 mm
/// and whose lumens keep 0.5 mm clear of themselves (`examples/hard_seeds.rs`; with the drawn siphon model and a bend radius ≥ 1.1 lumen radii, only about one side
/// in four reaches that even with the hard cases' C4 bends; see docs/anatomy.md).
const HARD_SEEDS: [u64; 20] = [
    1017, 1046, 1061, 1105, 1106, 1109, 1116, 1128, 1141, 1142, 1148, 1152, 1165, 1172, 1233, 1241,
    1258, 1271, 1361, 1369,
];

/// The generator seed of hard case `k` (0-based; `k` wraps around the 20 cases).
pub const fn hard_seed(k: usize) -> u64 {
    HARD_SEEDS[k % HARD_SEEDS.len()]
}

/// The generator parameters of hard case `k` (0-based, `hard01` is 0): a test set at the
/// difficult end of the literature ranges, never beyond them.
///
/// - **Tight siphon loops** on both sides: the drawn siphon model
///   ([`SiphonModel::Drawn`](crate::SiphonModel::Drawn)), V class (the angled genu, bend
///   radius 1.1–1.2 lumen radii), C4 bend 104–121° (the literature's 87.2 ± 16.7°, mean
///   + 1 to + 2 SD); seeds chosen so that both siphons turn ≥ 100° over 10 mm.
/// - **Tortuous ICAs**: tortuosity 1.40–1.60 (Table 1's upper range: its largest is 1.60).
/// - **Short M1s**: mean M1 length 15 mm (the literature's 22.5 ± 8.1 mm, ≈ − 1 SD; the
///   generator draws SD 4 mm within [10, 21.3] mm about it).
///
/// Radii, Circle-of-Willis variants and everything else are drawn from the seed
/// ([`hard_seed`]).
pub fn hard_params(k: usize) -> GeneratorParams {
    let step = |j: usize| (j % 5) as f64 / 4.0;
    let side = |tort: f64, c4: f64| SideSpec {
        ica_tortuosity: Some(tort),
        siphon_shape: Some(SiphonShape::V),
        c4_bend_deg: Some(c4),
        ..SideSpec::default()
    };
    GeneratorParams {
        name: HARD_NAMES[k % HARD_NAMES.len()].to_string(),
        right: side(1.40 + 0.20 * step(k), 104.0 + 17.0 * step(k + 2)),
        left: side(1.60 - 0.20 * step(k + 1), 104.0 + 17.0 * step(k + 4)),
        m1_length_mm: 15.0,
        siphon_model: crate::generate::SiphonModel::Drawn,
        ..GeneratorParams::default()
    }
}

fn build_hard(k: usize) -> std::result::Result<Case, String> {
    let mut case = generate(&hard_params(k), hard_seed(k)).map_err(|e| e.to_string())?;
    case.provenance.source = "builtin".into();
    case.provenance.note = format!("hard case; {}", case.provenance.note);
    Ok(case)
}

/// Build a built-in case by name (`vasc01` … `vasc12`, or a hard case `hard01` …
/// `hard20`), cached after the first call.
pub fn builtin_case(name: &str) -> Result<Case> {
    static CACHE: [OnceLock<std::result::Result<Case, String>>; 12] =
        [const { OnceLock::new() }; 12];
    static HARD: [OnceLock<std::result::Result<Case, String>>; 20] =
        [const { OnceLock::new() }; 20];
    let failed = |e: &String| {
        AnatomyError::Invalid(format!("built-in case {name} could not be generated: {e}"))
    };
    if let Some(k) = HARD_NAMES.iter().position(|n| *n == name) {
        return HARD[k]
            .get_or_init(|| build_hard(k))
            .clone()
            .map_err(|e| failed(&e));
    }
    let Some(k) = BUILTIN_NAMES.iter().position(|n| *n == name) else {
        return Err(AnatomyError::Unknown {
            kind: "case",
            name: name.to_string(),
            hint: format!(
                ": built-in cases are {}, and the hard cases hard01 … hard20",
                BUILTIN_NAMES.join(", ")
            ),
        });
    };
    CACHE[k]
        .get_or_init(|| build(&BUILTIN_SPECS[k]))
        .clone()
        .map_err(|e| failed(&e))
}
