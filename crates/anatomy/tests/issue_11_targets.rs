//! Issue 11, item 3: targets that need the MCA. Every target's 5 mm success sphere touches
//! no lumen but its set's own vessels, on the built-ins, generated cases and under the
//! 0.7–1.3 height/width augmentation; ten MCA targets per side, in increasing path
//! distance; imported cases may have fewer, with a warning; a case file keeps its targets.

use std::path::{Path, PathBuf};

use anatomy::{
    build_case, builtin_case, check_targets, generate, place_targets, scale, standard_insertion,
    standard_targets, Artery, Branch, BranchEnd, Case, Curve, GeneratorParams, ImportSpec, Joint,
    Label, Provenance, Side, Target, TargetRule, TargetSet, VesselTree, BUILTIN_NAMES,
    CASE_FORMAT_VERSION, SUCCESS_RADIUS_MM, TARGETS_PER_SIDE, TARGET_SPACING_MM,
};
use glam::DVec3;

fn line(a: DVec3, b: DVec3, n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| a.lerp(b, i as f64 / (n - 1) as f64))
        .collect()
}

fn branch(name: &str, artery: Artery, points_mm: Vec<DVec3>, r: f64) -> Branch {
    let n = points_mm.len();
    Branch {
        name: name.into(),
        label: Label::new(artery, Side::Left),
        points_mm,
        radii_mm: vec![r; n],
        segments: Vec::new(),
    }
}

/// A left ICA up the z axis to a terminus at (0, 0, 100), an M1 along +x (50 mm, r 1.5),
/// an A1 leaving the terminus medially (−x, tilted up), and, when `intruder` is given, an
/// anterior choroidal artery (r 0.8 mm) running parallel to the M1 at that offset (mm, +y)
/// from x = 15 to x = 25 mm.
fn t_case(intruder: Option<f64>) -> Case {
    let top = DVec3::new(0.0, 0.0, 100.0);
    let mut branches = vec![
        branch("L ICA", Artery::Ica, line(DVec3::ZERO, top, 101), 2.0),
        branch(
            "L M1",
            Artery::M1,
            line(top, top + DVec3::new(50.0, 0.0, 0.0), 101),
            1.5,
        ),
        branch(
            "L A1",
            Artery::A1,
            line(top, top + DVec3::new(-14.0, 0.0, 6.0), 31),
            1.2,
        ),
    ];
    let mut joints = vec![
        Joint {
            branch: 1,
            end: BranchEnd::Start,
            host: 0,
            host_point: 100,
        },
        Joint {
            branch: 2,
            end: BranchEnd::Start,
            host: 0,
            host_point: 100,
        },
    ];
    if let Some(dy) = intruder {
        // Fed from the ICA below the terminus, then alongside the M1.
        let mut pts = line(DVec3::new(0.0, dy, 95.0), DVec3::new(15.0, dy, 100.0), 16);
        pts.extend(
            line(DVec3::new(15.0, dy, 100.0), DVec3::new(25.0, dy, 100.0), 21)
                .into_iter()
                .skip(1),
        );
        pts[0] = DVec3::new(0.0, 0.0, 95.0);
        branches.push(branch("L AChA", Artery::AntChoroidal, pts, 0.8));
        joints.push(Joint {
            branch: 3,
            end: BranchEnd::Start,
            host: 0,
            host_point: 95,
        });
    }
    let tree = VesselTree { branches, joints };
    tree.validate().unwrap();
    Case {
        format_version: CASE_FORMAT_VERSION,
        name: "t".into(),
        provenance: Provenance::default(),
        insertions: standard_insertion(&tree, Side::Left).into_iter().collect(),
        targets: Vec::new(),
        tree,
        wall_mesh: None,
    }
}

fn on_m1(case: &Case, x_mm: f64) -> Target {
    let b = case.tree.find_one(Artery::M1, Side::Left).unwrap();
    Target {
        side: Side::Left,
        set: TargetSet::Mca,
        point_mm: case.tree.branches[b].sample(x_mm).0,
        branch: b,
        arc_mm: x_mm,
    }
}

#[test]
fn a_vessel_beside_the_m1_breaks_the_rule_and_placement_avoids_it() {
    // The AChA runs 4 mm from the M1's centerline (its wall 3.2 mm away): M1 points along it
    // are within 5 mm of its lumen.
    let mut case = t_case(Some(4.0));
    case.targets = vec![on_m1(&case, 20.0), on_m1(&case, 35.0), on_m1(&case, 1.0)];
    let v = check_targets(&case, &TargetRule::unaugmented());
    let acha = case.tree.branch_by_name("L AChA").unwrap();
    let ica = case.tree.branch_by_name("L ICA").unwrap();
    assert_eq!(v.len(), 2, "{v:?}");
    assert_eq!((v[0].index, v[0].branch), (0, acha));
    assert!((v[0].wall_distance_mm - (4.0 - 0.8)).abs() < 1e-9, "{v:?}");
    // 1 mm along the M1 lies inside the ICA's lumen.
    assert_eq!((v[1].index, v[1].branch), (2, ica));
    assert!(v[1].wall_distance_mm < 0.0);

    // Placement keeps 5 mm (at the 0.7 corner) from the AChA's lumen, the ICA and the A1.
    let placed = place_targets(&case.tree, Side::Left, TargetSet::Mca);
    assert_eq!(placed.len(), TARGETS_PER_SIDE);
    let acha_pts = &case.tree.branches[acha].points_mm;
    for t in &placed {
        let d = acha_pts
            .iter()
            .map(|p| (*p - t.point_mm) * DVec3::new(0.7, 1.0, 0.7))
            .map(|d| d.length())
            .fold(f64::INFINITY, f64::min);
        assert!(
            d >= SUCCESS_RADIUS_MM + 0.8,
            "{t:?} is {d} mm from the AChA"
        );
    }
    case.targets = placed;
    assert!(check_targets(&case, &TargetRule::default()).is_empty());

    // Without the intruder, the same M1 points are admissible.
    let mut clean = t_case(None);
    clean.targets = vec![on_m1(&clean, 20.0), on_m1(&clean, 35.0)];
    assert!(check_targets(&clean, &TargetRule::default()).is_empty());
}

#[test]
fn the_rule_holds_under_the_augmentation_at_its_smallest_factors() {
    // x = 30 mm on the M1 is 5 mm past the AChA's end (x 25, y 4, r 0.8): its wall is
    // √(25 + 16) − 0.8 = 5.60 mm away as it is, but at width 0.7 (x shrinks, y stays)
    // √(3.5² + 16) − 0.8 = 4.52 mm: admissible unaugmented, not under the augmentation.
    let mut case = t_case(Some(4.0));
    case.targets = vec![on_m1(&case, 30.0)];
    assert!(check_targets(&case, &TargetRule::unaugmented()).is_empty());
    let worst = check_targets(&case, &TargetRule::default());
    assert_eq!(worst.len(), 1, "{worst:?}");
    assert!((worst[0].wall_distance_mm - (12.25f64 + 16.0).sqrt() + 0.8).abs() < 1e-9);
    // The corners, on the scaled case: the width factor decides here.
    for (h, w, violates) in [
        (0.7, 0.7, true),
        (1.3, 0.7, true),
        (0.7, 1.0, false),
        (1.3, 1.3, false),
    ] {
        let scaled = scale(&case, h, w).unwrap();
        let v = check_targets(&scaled, &TargetRule::unaugmented());
        assert_eq!(!v.is_empty(), violates, "height {h} width {w}: {v:?}");
    }
}

/// Path distance of a target from the start of its set's first branch, mm.
fn path_mm(case: &Case, t: &Target) -> f64 {
    let first = match t.set {
        TargetSet::Mca => case.tree.find_one(Artery::M1, t.side),
        TargetSet::Aca => case.tree.find_one(Artery::A1, t.side),
        _ => Some(t.branch),
    }
    .unwrap();
    if t.branch == first {
        t.arc_mm
    } else {
        case.tree.branches[first].length_mm() + t.arc_mm
    }
}

/// Everything item 3 promises of a built-in or generated case.
fn check_case(case: &Case) {
    let who = &case.name;
    assert!(
        check_targets(case, &TargetRule::default()).is_empty(),
        "{who}: {:?}",
        check_targets(case, &TargetRule::default())
    );
    for side in Side::BOTH {
        let mca = case.targets_in(side, TargetSet::Mca);
        assert_eq!(mca.len(), TARGETS_PER_SIDE, "{who} {side:?}");
        assert_eq!(case.targets_on(side).len(), TARGETS_PER_SIDE);
        for set in TargetSet::ALL {
            let ts = case.targets_in(side, set);
            assert!(ts.len() <= TARGETS_PER_SIDE);
            let own = set.own_branches(&case.tree, side);
            for (i, t) in ts.iter().enumerate() {
                assert!(own.contains(&t.branch), "{who} {side:?} {set}: {t:?}");
                if i > 0 {
                    let a = path_mm(case, ts[i - 1]);
                    let b = path_mm(case, t);
                    assert!(
                        a <= b,
                        "{who} {side:?} {set}: target {i} at {b} mm before {a} mm"
                    );
                    // At least the spacing apart: along the branch on one branch, in
                    // space across branches.
                    for o in &ts[..i] {
                        let apart = if o.branch == t.branch {
                            (o.arc_mm - t.arc_mm).abs()
                        } else {
                            o.point_mm.distance(t.point_mm)
                        };
                        assert!(
                            apart >= TARGET_SPACING_MM - 1e-6,
                            "{who} {side:?} {set}: {o:?} {t:?}"
                        );
                    }
                }
            }
        }
        // The MCA targets lie in the MCA: on the M1 first, then the M2s.
        for t in mca {
            assert!(case.tree.branches[t.branch].label.artery.is_mca());
        }
    }
    // The augmentation's corners, checked on the scaled case as it is.
    for (h, w) in [
        (0.7, 0.7),
        (0.7, 1.3),
        (1.3, 0.7),
        (1.3, 1.3),
        (1.0, 0.7),
        (0.7, 1.0),
    ] {
        let s = scale(case, h, w).unwrap();
        let v = check_targets(&s, &TargetRule::unaugmented());
        assert!(v.is_empty(), "{who} at height {h} width {w}: {v:?}");
    }
}

#[test]
fn every_builtin_case_satisfies_the_rule_with_ten_mca_targets_per_side() {
    for name in BUILTIN_NAMES {
        let case = builtin_case(name).unwrap();
        check_case(&case);
        // The paper's split: both halves have five per side.
        for side in Side::BOTH {
            let n = case.targets_on(side).len();
            assert_eq!((0..n).step_by(2).count(), 5);
            assert_eq!((1..n).step_by(2).count(), 5);
        }
    }
}

#[test]
fn fifty_generated_cases_satisfy_the_rule_with_ten_mca_targets_per_side() {
    let params = GeneratorParams::default();
    for seed in 0..50 {
        let case = generate(&params, 1000 + seed).unwrap();
        check_case(&case);
        // Deterministic: the same seed places the same targets.
        if seed < 3 {
            assert_eq!(
                generate(&params, 1000 + seed).unwrap().targets,
                case.targets
            );
        }
    }
}

#[test]
fn the_beyond_paper_sets_lie_on_their_vessels() {
    let case = builtin_case("vasc01").unwrap();
    for side in Side::BOTH {
        let trunks = anatomy::m2_trunks(&case.tree, side);
        assert_eq!(trunks.len(), 2);
        assert!(case.tree.branches[trunks[0]].name.ends_with("M2 sup"));
        assert!(case.tree.branches[trunks[1]].name.ends_with("M2 inf"));
        for t in case.targets_in(side, TargetSet::M2Superior) {
            assert_eq!(t.branch, trunks[0]);
        }
        for t in case.targets_in(side, TargetSet::M2Inferior) {
            assert_eq!(t.branch, trunks[1]);
        }
        let aca = case.targets_in(side, TargetSet::Aca);
        assert_eq!(aca.len(), TARGETS_PER_SIDE);
        for t in aca {
            let l = case.tree.branches[t.branch].label;
            assert!(matches!(l.artery, Artery::A1 | Artery::A2) && l.side == Some(side));
        }
    }
    // Standard targets are the placed sets, the paper's first.
    let all = standard_targets(&case.tree, Side::Right);
    assert_eq!(all[0].set, TargetSet::Mca);
    assert_eq!(
        all.iter().filter(|t| t.set == TargetSet::Mca).count(),
        TARGETS_PER_SIDE
    );
}

#[test]
fn a_short_m1_continues_into_the_m2_trunks() {
    // A 12 mm M1 with two 30 mm M2 trunks: the M1 holds only a few admissible points.
    let mut case = t_case(None);
    let m1_end = DVec3::new(12.0, 0.0, 100.0);
    case.tree.branches[1].points_mm = line(DVec3::new(0.0, 0.0, 100.0), m1_end, 25);
    case.tree.branches[1].radii_mm = vec![1.5; 25];
    for (k, (name, dz)) in [("L M2 sup", 1.0), ("L M2 inf", -1.0)]
        .into_iter()
        .enumerate()
    {
        let end = m1_end + DVec3::new(25.0, 0.0, 15.0 * dz);
        case.tree
            .branches
            .push(branch(name, Artery::M2, line(m1_end, end, 60), 1.1));
        case.tree.joints.push(Joint {
            branch: 3 + k,
            end: BranchEnd::Start,
            host: 1,
            host_point: 24,
        });
    }
    case.tree.validate().unwrap();
    let ts = place_targets(&case.tree, Side::Left, TargetSet::Mca);
    assert_eq!(ts.len(), TARGETS_PER_SIDE);
    let m1 = ts.iter().filter(|t| t.branch == 1).count();
    assert!((1..TARGETS_PER_SIDE).contains(&m1), "{m1} on the M1");
    assert!(
        ts[..m1].iter().all(|t| t.branch == 1),
        "M1 targets come first"
    );
    assert!(ts[m1..].iter().any(|t| t.branch == 3) && ts[m1..].iter().any(|t| t.branch == 4));
    case.targets = ts;
    assert!(check_targets(&case, &TargetRule::default()).is_empty());
}

fn curve(name: &str, pts: Vec<DVec3>, r: f64) -> Curve {
    let n = pts.len();
    Curve {
        name: name.into(),
        points_mm: pts,
        radii_mm: vec![r; n],
        source: PathBuf::from(format!("{name}.csv")),
    }
}

#[test]
fn an_imported_short_m1_gets_fewer_targets_and_a_warning() {
    let top = DVec3::new(-20.0, 0.0, 80.0);
    let curves = vec![
        curve("ica", line(DVec3::new(-20.0, 0.0, 0.0), top, 41), 2.0),
        // 14 mm: only its distal ≈ 4 mm clear the ICA's lumen by 5 mm at the 0.7 corner.
        curve("m1", line(top, top + DVec3::new(-14.0, 0.0, 0.0), 15), 1.4),
    ];
    let spec = ImportSpec::from_toml(
        "[[curve]]\ncurve = \"ica\"\nlabel = \"R ICA\"\n[[curve]]\ncurve = \"m1\"\nlabel = \"R M1\"\n",
        Path::new("spec.toml"),
    )
    .unwrap();
    let (case, report) = build_case("short", curves, &spec, Path::new("spec.toml")).unwrap();
    let n = case.targets_on(Side::Right).len();
    assert!(n > 0 && n < TARGETS_PER_SIDE, "{n}");
    assert!(
        report
            .warnings
            .iter()
            .any(|w| w.contains(&format!("only {n} of {TARGETS_PER_SIDE} MCA targets"))),
        "{:?}",
        report.warnings
    );
    assert!(check_targets(&case, &TargetRule::default()).is_empty());

    // An explicit target near the terminus is kept but warned about.
    let spec = ImportSpec::from_toml(
        "[[curve]]\ncurve = \"ica\"\nlabel = \"R ICA\"\n[[curve]]\ncurve = \"m1\"\nlabel = \"R M1\"\n[[target]]\nside = \"right\"\narc_mm = 2.0\n",
        Path::new("spec.toml"),
    )
    .unwrap();
    let curves = vec![
        curve("ica", line(DVec3::new(-20.0, 0.0, 0.0), top, 41), 2.0),
        curve("m1", line(top, top + DVec3::new(-14.0, 0.0, 0.0), 15), 1.4),
    ];
    let (case, report) = build_case("short", curves, &spec, Path::new("spec.toml")).unwrap();
    assert_eq!(case.targets_on(Side::Right).len(), 1);
    assert!(
        report.warnings.iter().any(|w| w.contains("R ICA")),
        "{:?}",
        report.warnings
    );
}

#[test]
fn a_case_file_reimports_with_identical_targets() {
    for case in [
        builtin_case("vasc03").unwrap(),
        generate(&GeneratorParams::default(), 7).unwrap(),
    ] {
        let dir = std::env::temp_dir().join(format!("endonav-issue11-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join(format!("{}.case.json", case.name));
        case.save(&path).unwrap();
        let back = Case::load(&path).unwrap();
        assert_eq!(back.targets, case.targets);
        assert_eq!(back.insertions, case.insertions);
        assert_eq!(back, case);
        let _ = std::fs::remove_dir_all(&dir);
    }
    // A target without a set (files written before sets existed) is an MCA target.
    let case = builtin_case("vasc01").unwrap();
    let text = case.to_json().replace("\"set\": \"mca\",", "");
    assert!(!text.contains("\"set\": \"mca\""));
    let back = Case::from_json(&text, Path::new("old.json")).unwrap();
    assert_eq!(back.targets, case.targets);
}
