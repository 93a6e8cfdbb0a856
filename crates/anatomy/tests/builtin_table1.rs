//! The twelve built-in cases reproduce the paper's Table 1, measured from their geometry.

use anatomy::{builtin_case, morphometry, AnatomyError, Side, BUILTIN_NAMES, BUILTIN_SPECS};

/// The paper's Table 1, typed in again here (independently of `BUILTIN_SPECS`):
/// RICA tort, LICA tort, RICA r, RMCA r, LICA r, LMCA r (radii in mm).
const TABLE1: [[f64; 6]; 12] = [
    [1.16, 1.14, 2.05, 1.21, 1.51, 2.18],
    [1.25, 1.18, 2.13, 1.28, 2.48, 1.15],
    [1.35, 1.42, 3.46, 1.00, 3.30, 0.77],
    [1.16, 1.13, 0.99, 1.19, 3.66, 1.19],
    [1.10, 1.24, 3.80, 1.66, 2.49, 1.58],
    [1.19, 1.27, 3.10, 1.40, 1.33, 1.02],
    [1.47, 1.60, 2.87, 1.78, 3.56, 1.59],
    [1.41, 1.33, 3.27, 1.13, 2.83, 1.10],
    [1.39, 1.23, 2.36, 1.61, 4.26, 1.51],
    [1.27, 1.42, 3.51, 1.64, 3.52, 1.44],
    [1.15, 1.11, 5.80, 0.98, 5.35, 0.93],
    [1.21, 1.21, 3.33, 0.98, 3.20, 0.84],
];

#[test]
fn builtins_match_table1_from_geometry() {
    for (k, name) in BUILTIN_NAMES.iter().enumerate() {
        let case = builtin_case(name).unwrap();
        assert_eq!(case.name, *name);
        let m = morphometry(&case);
        let row = TABLE1[k];
        let tort = [m.rica_tortuosity, m.lica_tortuosity].map(Option::unwrap);
        for (got, want) in tort.iter().zip(&row[..2]) {
            // The issue allows ±0.02; the generator solves to 1e-6, so hold it to 0.005.
            assert!(
                (got - want).abs() <= 0.005,
                "{name}: tortuosity {got} vs Table 1 {want}"
            );
        }
        let radii = [
            m.rica_radius_mm,
            m.rmca_radius_mm,
            m.lica_radius_mm,
            m.lmca_radius_mm,
        ]
        .map(Option::unwrap);
        for (got, want) in radii.iter().zip(&row[2..]) {
            assert!(
                (got / want - 1.0).abs() <= 0.01,
                "{name}: radius {got} mm vs Table 1 {want} mm"
            );
        }
    }
}

#[test]
fn builtin_specs_agree_with_table1() {
    for (k, s) in BUILTIN_SPECS.iter().enumerate() {
        let row = [
            s.rica_tortuosity,
            s.lica_tortuosity,
            s.rica_radius_mm,
            s.rmca_radius_mm,
            s.lica_radius_mm,
            s.lmca_radius_mm,
        ];
        assert_eq!(row, TABLE1[k], "{}", s.name);
        assert_eq!(s.name, BUILTIN_NAMES[k]);
        assert_eq!(
            s.test,
            k >= 10,
            "{}: cases 11 and 12 are the test split",
            s.name
        );
    }
}

#[test]
fn builtins_have_the_declared_variants_and_are_navigable() {
    for s in &BUILTIN_SPECS {
        let case = builtin_case(s.name).unwrap();
        case.validate().unwrap();
        assert_eq!(case.navigable_sides(), vec![Side::Right, Side::Left]);
        for (k, side) in Side::BOTH.into_iter().enumerate() {
            let pca = case.tree.find_one(anatomy::Artery::Pca, side).is_some();
            assert_eq!(pca, s.fetal_pca[k], "{} {side:?}: fetal PCA", s.name);
            let note = &case.provenance.note;
            let part = note
                .split("; ")
                .find(|p| p.starts_with(side.letter()))
                .unwrap();
            assert!(
                part.contains(&format!("siphon {:?}", s.siphon[k])),
                "{note}"
            );
            assert_eq!(
                part.contains("hypoplastic A1"),
                s.hypoplastic_a1[k],
                "{note}"
            );
        }
    }
}

#[test]
fn builtins_are_cached_and_identical() {
    let a = builtin_case("vasc07").unwrap();
    let b = builtin_case("vasc07").unwrap();
    assert_eq!(a, b);
    assert_ne!(a, builtin_case("vasc08").unwrap());
}

#[test]
fn unknown_builtin_names_the_valid_ones() {
    let err = builtin_case("vasc13").unwrap_err();
    assert!(matches!(err, AnatomyError::Unknown { .. }));
    let msg = err.to_string();
    assert!(
        msg.contains("vasc13")
            && msg.contains("vasc01")
            && msg.contains("vasc12")
            && msg.contains("hard01"),
        "{msg}"
    );
}

#[test]
fn hard_cases_have_tight_loops_tortuous_icas_and_short_m1s() {
    assert_eq!(anatomy::HARD_NAMES.len(), 20);
    let mut short = 0;
    for (k, name) in anatomy::HARD_NAMES.iter().enumerate() {
        let case = builtin_case(name).unwrap();
        assert_eq!(case.name, *name);
        assert_eq!(case.provenance.seed, Some(anatomy::hard_seed(k)));
        let m = anatomy::morphometry(&case);
        let p = anatomy::hard_params(k);
        for side in anatomy::Side::BOTH {
            let s = m.side(side);
            let asked = p.side(side).ica_tortuosity.unwrap();
            let t = s.ica_tortuosity.unwrap();
            assert!((t - asked).abs() < 0.02, "{name} {side:?}: tortuosity {t}");
            assert!(
                (1.39..=1.61).contains(&t),
                "{name} {side:?}: tortuosity {t}"
            );
            let turn = s.max_turn_10mm_deg.unwrap();
            assert!(
                turn >= 100.0,
                "{name} {side:?}: largest 10 mm turn {turn:.1}°"
            );
            let m1 = s.m1_length_mm.unwrap();
            assert!(m1 < 22.5, "{name} {side:?}: M1 {m1:.1} mm");
            short += (m1 < 16.0) as usize;
        }
        for side in anatomy::Side::BOTH {
            // The paper's MCA set (the case also holds the M2 and ACA sets).
            assert_eq!(
                case.targets_on(side).len(),
                anatomy::TARGETS_PER_SIDE,
                "{name} {side:?}"
            );
        }
    }
    // Most M1s are short (mean 15 mm, SD 4 mm within [10, 21.3] mm).
    assert!(short >= 20, "{short} of 40 M1s under 16 mm");
}
