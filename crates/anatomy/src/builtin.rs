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

/// Build a built-in case by name (cached after the first call).
pub fn builtin_case(name: &str) -> Result<Case> {
    static CACHE: [OnceLock<std::result::Result<Case, String>>; 12] =
        [const { OnceLock::new() }; 12];
    let Some(k) = BUILTIN_NAMES.iter().position(|n| *n == name) else {
        return Err(AnatomyError::Unknown {
            kind: "case",
            name: name.to_string(),
            hint: format!(": built-in cases are {}", BUILTIN_NAMES.join(", ")),
        });
    };
    CACHE[k]
        .get_or_init(|| build(&BUILTIN_SPECS[k]))
        .clone()
        .map_err(|e| {
            AnatomyError::Invalid(format!("built-in case {name} could not be generated: {e}"))
        })
}
