//! The procedural generator: determinism, validity, anatomy, junctions, variant frequencies,
//! targets and errors.

use anatomy::{
    generate, generate_detailed, morphometry, AnatomyError, Artery, BranchEnd, Case,
    GeneratorParams, Side, SiphonShape, VesselTree,
};
use glam::DVec3;

fn default_case(seed: u64) -> Case {
    generate(&GeneratorParams::default(), seed).unwrap()
}

#[test]
fn same_seed_same_case_bit_for_bit_and_seeds_differ() {
    let p = GeneratorParams::default();
    let a = generate(&p, 42).unwrap();
    let b = generate(&p, 42).unwrap();
    assert_eq!(a, b);
    assert_eq!(a.to_json(), b.to_json());
    let c = generate(&p, 43).unwrap();
    assert_ne!(a.tree, c.tree);
    assert_eq!(a.provenance.seed, Some(42));
    assert_eq!(a.provenance.source, "generated");
}

/// Every expected vessel on both sides, once, with the expected names.
fn assert_complete(case: &Case, fetal: [bool; 2]) {
    let t = &case.tree;
    for (k, side) in Side::BOTH.into_iter().enumerate() {
        let l = side.letter();
        for (artery, count, names) in [
            (Artery::Ica, 1, vec!["ICA"]),
            (Artery::M1, 1, vec!["M1"]),
            (Artery::M2, 2, vec!["M2 sup", "M2 inf"]),
            (Artery::A1, 1, vec!["A1"]),
            (Artery::A2, 1, vec!["A2"]),
            (Artery::Ophthalmic, 1, vec!["OphA"]),
            (Artery::PComm, 1, vec!["PComm"]),
            (Artery::AntChoroidal, 1, vec!["AChA"]),
            (Artery::Pca, fetal[k] as usize, vec!["PCA"]),
        ] {
            let ids = t.find(artery, Some(side));
            assert_eq!(ids.len(), count, "{} {l} {artery:?}", case.name);
            for (id, name) in ids.iter().zip(&names) {
                assert_eq!(t.branches[*id].name, format!("{l} {name}"));
            }
        }
        let ica = &t.branches[case.ica(side).unwrap()];
        let segs: Vec<_> = ica.segments.iter().map(|m| m.segment).collect();
        assert_eq!(
            segs,
            [
                anatomy::IcaSegment::Cervical,
                anatomy::IcaSegment::Petrous,
                anatomy::IcaSegment::Cavernous,
                anatomy::IcaSegment::Supraclinoid
            ]
        );
        assert!(ica
            .segments
            .windows(2)
            .all(|w| w[0].start_point < w[1].start_point));
        assert_eq!(case.targets_on(side).len(), anatomy::TARGETS_PER_SIDE);
        assert!(case.insertion(side).is_some());
    }
    let acomm = t.find(Artery::AComm, None);
    assert_eq!(acomm.len(), 1);
    assert_eq!(t.branches[acomm[0]].label.side, None);
    assert_eq!(t.branches[acomm[0]].name, "AComm");
}

#[test]
fn two_hundred_seeds_validate_and_are_complete() {
    let p = GeneratorParams::default();
    for seed in 0..200 {
        let g = generate_detailed(&p, seed).unwrap();
        g.case.validate().unwrap();
        assert_complete(&g.case, [g.right.fetal_pca, g.left.fetal_pca]);
        // Anatomical placement in LPS: right ICA at −x, left at +x, the neck far below
        // the termini (z ≈ 0), M1 lateral, A1 medial and anterior.
        let t = &g.case.tree;
        for side in Side::BOTH {
            let sign = if side == Side::Right { -1.0 } else { 1.0 };
            let ica = &t.branches[t.find_one(Artery::Ica, side).unwrap()];
            let term = *ica.points_mm.last().unwrap();
            let origin = ica.points_mm[0];
            assert!(
                term.z.abs() < 3.0 && sign * term.x > 8.0,
                "seed {seed}: terminus {term}"
            );
            assert!(
                origin.z < -90.0 && sign * origin.x > 8.0,
                "seed {seed}: origin {origin}"
            );
            let m1 = &t.branches[t.find_one(Artery::M1, side).unwrap()];
            let m1_end = *m1.points_mm.last().unwrap();
            assert!(
                sign * (m1_end.x - term.x) > 10.0,
                "seed {seed}: M1 runs laterally"
            );
            let a1 = &t.branches[t.find_one(Artery::A1, side).unwrap()];
            let a1_end = *a1.points_mm.last().unwrap();
            assert!(
                a1_end.x.abs() < 3.0 && a1_end.y < term.y,
                "seed {seed}: A1 ends medially, anteriorly"
            );
        }
        // Point spacing within 0.5–1 mm (AComm may be finer, it is a few mm long).
        for b in &t.branches {
            for w in b.points_mm.windows(2) {
                let d = w[0].distance(w[1]);
                let lo = if b.label.artery == Artery::AComm {
                    0.2
                } else {
                    0.5
                };
                assert!(
                    (lo..=0.76).contains(&d),
                    "seed {seed} {}: spacing {d}",
                    b.name
                );
            }
        }
    }
}

/// Unit direction of the first (or last) segment of a branch.
fn end_dir(points: &[DVec3], at_end: bool) -> DVec3 {
    let n = points.len();
    if at_end {
        (points[n - 1] - points[n - 2]).normalize()
    } else {
        (points[1] - points[0]).normalize()
    }
}

fn check_junctions(t: &VesselTree, what: &str) {
    for j in &t.joints {
        let child = &t.branches[j.branch];
        let host = &t.branches[j.host];
        let (cp, cr, k) = match j.end {
            BranchEnd::Start => (child.points_mm[0], child.radii_mm[0], 0),
            BranchEnd::End => (
                *child.points_mm.last().unwrap(),
                *child.radii_mm.last().unwrap(),
                child.len() - 1,
            ),
        };
        let hp = host.points_mm[j.host_point];
        let hr = host.radii_mm[j.host_point];
        // The attached end lies on the host centerline (deep inside the host lumen) and its
        // tube fits inside the host's: no gap, no step out of the host.
        assert!(
            cp.distance(hp) < 1e-9,
            "{what}: {} end {k} is {} mm from {}",
            child.name,
            cp.distance(hp),
            host.name
        );
        assert!(
            cr <= hr * (1.0 + 1e-9),
            "{what}: {} radius {cr} > host {} {hr}",
            child.name,
            host.name
        );
        let continues = j.host_point + 1 == host.len()
            && matches!(
                (host.label.artery, child.label.artery),
                (Artery::A1, Artery::A2) | (Artery::PComm, Artery::Pca)
            );
        if continues {
            assert!(
                (cr - hr).abs() < 1e-9,
                "{what}: {} radius jumps {hr} → {cr}",
                child.name
            );
            let angle =
                end_dir(&host.points_mm, true).angle_between(end_dir(&child.points_mm, false));
            assert!(
                angle.to_degrees() < 10.0,
                "{what}: {} turns {}° off {}",
                child.name,
                angle.to_degrees(),
                host.name
            );
        } else if host.label.artery == Artery::Ica
            && !matches!(child.label.artery, Artery::A1 | Artery::M1)
        {
            // Side branches leave the supraclinoid ICA at a real take-off angle.
            let i = j.host_point;
            let ht = (host.points_mm[i + 1] - host.points_mm[i - 1]).normalize();
            let angle = ht
                .angle_between(end_dir(&child.points_mm, false))
                .to_degrees();
            assert!(
                (55.0..=115.0).contains(&angle),
                "{what}: {} leaves at {angle}°",
                child.name
            );
            assert_eq!(
                host.segment_at(i),
                Some(anatomy::IcaSegment::Supraclinoid),
                "{what}: {}",
                child.name
            );
        }
    }
}

#[test]
fn junctions_are_watertight_and_continuous() {
    for seed in 0..200 {
        check_junctions(&default_case(seed).tree, &format!("seed {seed}"));
    }
    for name in anatomy::BUILTIN_NAMES {
        check_junctions(&anatomy::builtin_case(name).unwrap().tree, name);
    }
}

/// Radius of the circle through three points, mm.
fn circumradius(a: DVec3, b: DVec3, c: DVec3) -> f64 {
    let area2 = (b - a).cross(c - a).length();
    if area2 < 1e-12 {
        f64::INFINITY
    } else {
        a.distance(b) * b.distance(c) * c.distance(a) / (2.0 * area2)
    }
}

/// No tube folds on itself: the centerline's bend radius stays above the lumen radius,
/// and parts of a branch far apart along it never touch.
fn check_no_folds(t: &VesselTree, what: &str) {
    for b in &t.branches {
        let p = &b.points_mm;
        for i in 1..p.len() - 1 {
            let rc = circumradius(p[i - 1], p[i], p[i + 1]);
            assert!(
                rc >= 1.05 * b.radii_mm[i],
                "{what}: {} bends with radius {rc} mm at point {i} (lumen {} mm)",
                b.name,
                b.radii_mm[i]
            );
        }
        let s = b.arc_lengths_mm();
        for i in 0..p.len() {
            for j in i + 1..p.len() {
                let rr = b.radii_mm[i] + b.radii_mm[j];
                if s[j] - s[i] > 2.0 * std::f64::consts::PI * rr {
                    assert!(
                        p[i].distance(p[j]) > rr,
                        "{what}: {} touches itself between points {i} and {j}",
                        b.name
                    );
                }
            }
        }
    }
}

#[test]
fn no_vessel_folds_or_touches_itself() {
    for seed in 0..100 {
        check_no_folds(&default_case(seed).tree, &format!("seed {seed}"));
    }
    for name in anatomy::BUILTIN_NAMES {
        check_no_folds(&anatomy::builtin_case(name).unwrap().tree, name);
    }
}

/// Vessels only meet at their junctions: away from every joint point of either branch,
/// two different tubes never overlap.
fn check_clearance(t: &VesselTree, what: &str) {
    let n = t.branches.len();
    let mut junctions: Vec<Vec<DVec3>> = vec![Vec::new(); n];
    for j in &t.joints {
        let p = t.branches[j.host].points_mm[j.host_point];
        junctions[j.branch].push(p);
        junctions[j.host].push(p);
    }
    for a in 0..n {
        for b in a + 1..n {
            let (ba, bb) = (&t.branches[a], &t.branches[b]);
            let near: Vec<DVec3> = junctions[a].iter().chain(&junctions[b]).copied().collect();
            for (p, r) in ba.points_mm.iter().zip(&ba.radii_mm) {
                for (q, s) in bb.points_mm.iter().zip(&bb.radii_mm) {
                    let skip = 3.0 * (r + s) + 4.0;
                    if near
                        .iter()
                        .any(|j| p.distance(*j) < skip || q.distance(*j) < skip)
                    {
                        continue;
                    }
                    assert!(
                        p.distance(*q) > r + s,
                        "{what}: {} and {} overlap at {p} / {q}",
                        ba.name,
                        bb.name
                    );
                }
            }
        }
    }
}

#[test]
fn vessels_meet_only_at_junctions() {
    for seed in 0..40 {
        check_clearance(&default_case(seed).tree, &format!("seed {seed}"));
    }
    for name in anatomy::BUILTIN_NAMES {
        check_clearance(&anatomy::builtin_case(name).unwrap().tree, name);
    }
}

/// Mean and SD of `values` (n ≥ 2).
fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len() as f64;
    let mean = values.iter().sum::<f64>() / n;
    let var = values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1.0);
    (mean, var.sqrt())
}

#[test]
fn terminus_takeoff_angles_match_the_literature() {
    // Literature (Acta Neurochir, doi 10.1007/s00701-005-0682-4): MCA 43.7 ± 9.4° off the
    // ICA axis, total bifurcation (MCA–ACA) 143.7 ± 10.7°, so the ACA ≈ 100°. Measured as a
    // wire tip meets them: the ICA's last 3 (5) mm against the branch's first 3 (5) mm.
    // The generator draws within ±2.5 SD, so no sample may leave mean ± 3 SD.
    let (mut mca3, mut mca5, mut aca3, mut aca5, mut bif) =
        (vec![], vec![], vec![], vec![], vec![]);
    for seed in 0..200 {
        let m = morphometry(&default_case(seed));
        for side in Side::BOTH {
            let s = m.side(side);
            mca3.push(s.mca_takeoff_3mm_deg.unwrap());
            mca5.push(s.mca_takeoff_5mm_deg.unwrap());
            aca3.push(s.aca_takeoff_3mm_deg.unwrap());
            aca5.push(s.aca_takeoff_5mm_deg.unwrap());
            bif.push(s.mca_aca_angle_deg.unwrap());
        }
    }
    for (what, values, mean, sd) in [
        ("MCA take-off 3 mm", &mca3, 43.7, 9.4),
        ("MCA take-off 5 mm", &mca5, 43.7, 9.4),
        ("ACA take-off 3 mm", &aca3, 100.0, 11.0),
        ("ACA take-off 5 mm", &aca5, 100.0, 11.0),
        ("total bifurcation", &bif, 143.7, 10.7),
    ] {
        let (m, s) = mean_sd(values);
        // Mean within 0.5 SD of the literature's (the bifurcation reads ≈ 4° below the sum
        // of the take-offs, the A1 running anteriorly), spread within 0.6–1.4 × its SD.
        assert!(
            (m - mean).abs() < 0.5 * sd,
            "{what}: mean {m:.1}° (literature {mean}°)"
        );
        assert!(
            (0.6 * sd..=1.4 * sd).contains(&s),
            "{what}: SD {s:.1}° (literature {sd}°)"
        );
        for v in values.iter() {
            assert!(
                (v - mean).abs() < 3.0 * sd,
                "{what}: {v:.1}° outside mean ± 3 SD"
            );
        }
    }
    // The branch leaves at its angle, it does not bend away later: the 3 mm and 5 mm
    // readings agree (on main before issue 11 the MCA read 16° on 3 mm, 27° on 5 mm).
    for (a, b) in mca3.iter().zip(&mca5) {
        assert!(
            (a - b).abs() < 3.0,
            "MCA take-off 3 mm {a:.1}° vs 5 mm {b:.1}°"
        );
    }
}

/// Seeds of the siphon distribution tests (400 sides).
const SIPHON_SEEDS: u64 = 200;

#[test]
fn drawn_siphon_bends_match_the_literature() {
    // CTA of 206 patients (Zhou, Chen & Duan 2015, doi 10.3969/j.issn.2095-4344.2015.15.015):
    // C4 bend 87.2 ± 16.7°, C5 bend 49.2 ± 16.0°, measured between the straight parts either
    // side (anatomy::morphometry's C4/C5 on the generator's clinoid marks).
    let params = GeneratorParams {
        siphon_model: anatomy::SiphonModel::Drawn,
        ..GeneratorParams::default()
    };
    let (mut c4, mut c5, mut turn) = (vec![], vec![], vec![]);
    for seed in 0..SIPHON_SEEDS {
        let m = morphometry(&generate(&params, seed).unwrap());
        for side in Side::BOTH {
            let s = m.side(side);
            c4.push(s.c4_bend_deg.unwrap());
            c5.push(s.c5_bend_deg.unwrap());
            turn.push(s.max_turn_10mm_deg.unwrap());
        }
    }
    for (what, values, mean, sd) in [("C4 bend", &c4, 87.2, 16.7), ("C5 bend", &c5, 49.2, 16.0)] {
        let (m, s) = mean_sd(values);
        assert!(
            (m - mean).abs() < sd,
            "{what}: mean {m:.1}° (literature {mean} ± {sd}°)"
        );
        assert!(
            (0.6 * sd..=1.4 * sd).contains(&s),
            "{what}: SD {s:.1}° (literature {sd}°)"
        );
    }
    // Tight loops (≥ 100° over 10 mm) stay rare with bends ≥ 1.1 lumen radii (measured ≈ 1 %
    // of sides; docs/anatomy.md: the realistic rate is not reached), and nothing turns past
    // the tightest CTA loops (95–110°) by more than a few degrees.
    let n = turn.len() as f64;
    let tight = turn.iter().filter(|t| **t >= 100.0).count() as f64 / n;
    assert!(
        tight > 0.0 && tight < 0.05,
        "tight loops on {:.1} % of sides",
        100.0 * tight
    );
    let max = turn.iter().cloned().fold(0.0, f64::max);
    assert!(max < 125.0, "largest 10 mm turn {max:.1}°");
    // The landmark siphon (the default, the built-ins') is unchanged: gentler.
    let (m_turn, _) = mean_sd(&turn);
    assert!(m_turn > 55.0, "{m_turn}");
}

/// The lumen never touches itself: points of one vessel more than 3 radii + 1 mm apart
/// along its centerline are farther apart than their two radii plus two vessel walls
/// (0.5 mm: an assumption, two intracranial arterial walls of ≈ 0.25 mm).
const WALLS_MM: f64 = 0.5;

#[test]
fn no_lumen_touches_itself_over_many_seeds() {
    let check = |c: &Case, what: &str| {
        for b in &c.tree.branches {
            if let Some(g) = anatomy::self_clearance(b) {
                assert!(
                    g.gap_mm > WALLS_MM,
                    "{what}: {} comes within {:.2} mm of itself (points {:?})",
                    b.name,
                    g.gap_mm,
                    g.points
                );
            }
        }
    };
    let drawn = GeneratorParams {
        siphon_model: anatomy::SiphonModel::Drawn,
        ..GeneratorParams::default()
    };
    for seed in 0..SIPHON_SEEDS {
        check(&default_case(seed), &format!("seed {seed}"));
        check(
            &generate(&drawn, seed).unwrap(),
            &format!("drawn siphon, seed {seed}"),
        );
    }
    for name in anatomy::BUILTIN_NAMES.iter().chain(&anatomy::HARD_NAMES) {
        check(&anatomy::builtin_case(name).unwrap(), name);
    }
}

#[test]
fn variant_frequencies_match_the_population() {
    let p = GeneratorParams::default();
    let n = 600;
    let mut shapes = [0usize; 4];
    let (mut fetal, mut hyp_cases) = (0usize, 0usize);
    for seed in 0..n {
        let g = generate_detailed(&p, 10_000 + seed).unwrap();
        for v in [g.right, g.left] {
            shapes[SiphonShape::ALL
                .iter()
                .position(|s| *s == v.siphon_shape)
                .unwrap()] += 1;
            fetal += v.fetal_pca as usize;
        }
        hyp_cases += (g.right.hypoplastic_a1 || g.left.hypoplastic_a1) as usize;
        // A hypoplastic A1 is thin: at most 0.65 mm radius in its middle.
        for (side, v) in Side::BOTH.into_iter().zip([g.right, g.left]) {
            let a1 = &g.case.tree.branches[g.case.tree.find_one(Artery::A1, side).unwrap()];
            let mid = a1.radii_mm[a1.len() / 2];
            assert_eq!(
                mid <= 0.65,
                v.hypoplastic_a1,
                "seed {seed} {side:?}: A1 radius {mid}"
            );
        }
    }
    let sides = (2 * n) as f64;
    let want = [0.36, 0.31, 0.27, 0.06];
    for k in 0..4 {
        let f = shapes[k] as f64 / sides;
        assert!(
            (f - want[k]).abs() < 0.045,
            "{:?}: {f} vs {}",
            SiphonShape::ALL[k],
            want[k]
        );
    }
    let f = fetal as f64 / sides;
    assert!((f - 0.15).abs() < 0.035, "fetal PCA per side {f}");
    let f = hyp_cases as f64 / n as f64;
    assert!((0.10..=0.22).contains(&f), "hypoplastic A1 per case {f}");
}

#[test]
fn targets_are_met_and_variants_can_be_forced() {
    let mut p = GeneratorParams::default();
    let asks = [(1.12, 2.7, 1.3), (1.31, 3.4, 0.9), (1.55, 4.1, 1.7)];
    for (k, (t, ri, rm)) in asks.iter().enumerate() {
        for side in Side::BOTH {
            let s = p.side_mut(side);
            s.ica_tortuosity = Some(*t);
            s.ica_radius_mm = Some(*ri);
            s.mca_radius_mm = Some(*rm);
            s.siphon_shape = Some(SiphonShape::S);
            s.fetal_pca = Some(side == Side::Left);
        }
        let g = generate_detailed(&p, 7 + k as u64).unwrap();
        let m = morphometry(&g.case);
        for side in Side::BOTH {
            assert!((m.ica_tortuosity(side).unwrap() - t).abs() < 1e-4);
            assert!((m.ica_radius_mm(side).unwrap() - ri).abs() < 1e-12);
            assert!((m.mca_radius_mm(side).unwrap() - rm).abs() < 1e-12);
            assert_eq!(g.side(side).siphon_shape, SiphonShape::S);
        }
        assert!(g.case.tree.find_one(Artery::Pca, Side::Left).is_some());
        assert!(g.case.tree.find_one(Artery::Pca, Side::Right).is_none());
    }
}

#[test]
fn unreachable_or_bad_requests_are_errors() {
    for t in [1.0, 1.01, 2.6, f64::NAN] {
        let mut p = GeneratorParams::default();
        p.left.ica_tortuosity = Some(t);
        let e = generate(&p, 1).unwrap_err();
        assert!(
            matches!(
                e,
                AnatomyError::Param {
                    name: "ica_tortuosity",
                    ..
                }
            ),
            "{t}: {e}"
        );
        assert!(e.to_string().contains("unreachable"), "{e}");
    }
    // Inside [1.02, 2.5] but beyond what this anatomy can reach: also a clear error.
    let mut p = GeneratorParams::default();
    p.right.ica_tortuosity = Some(2.45);
    let e = generate(&p, 1).unwrap_err();
    assert!(e.to_string().contains("reachable"), "{e}");
    let mut p = GeneratorParams::default();
    p.right.mca_radius_mm = Some(-1.0);
    assert!(matches!(
        generate(&p, 1),
        Err(AnatomyError::Param {
            name: "mca_radius_mm",
            ..
        })
    ));
    let p = GeneratorParams {
        point_spacing_mm: 0.1,
        ..GeneratorParams::default()
    };
    assert!(matches!(
        generate(&p, 1),
        Err(AnatomyError::Param {
            name: "point_spacing_mm",
            ..
        })
    ));
}

#[test]
fn json_round_trip_is_exact() {
    let dir = std::env::temp_dir().join(format!("endonav-gen-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for seed in [3, 4] {
        let case = default_case(seed);
        let path = dir.join(format!("case{seed}.json"));
        case.save(&path).unwrap();
        let back = Case::load(&path).unwrap();
        assert_eq!(back, case);
    }
    let params = GeneratorParams::default();
    let text = serde_json::to_string(&params).unwrap();
    let back: GeneratorParams = serde_json::from_str(&text).unwrap();
    assert_eq!(back, params);
    // Partial parameter files fill in defaults; unknown fields are refused.
    let partial: GeneratorParams =
        serde_json::from_str(r#"{"left": {"ica_tortuosity": 1.3}}"#).unwrap();
    assert_eq!(partial.left.ica_tortuosity, Some(1.3));
    assert_eq!(partial.point_spacing_mm, params.point_spacing_mm);
    assert!(serde_json::from_str::<GeneratorParams>(r#"{"tortuosity": 1.3}"#).is_err());
    std::fs::remove_dir_all(&dir).ok();
}
