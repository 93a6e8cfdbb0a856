//! Assembling curves into a tree: joins, orientation, shared VMTK trunks, side file, errors.

use std::fs;
use std::path::{Path, PathBuf};

use anatomy::{
    assemble, import_folder, read_vtp_centerlines, write_csv_curves, write_slicer_curve,
    AnatomyError, Artery, BranchEnd, Curve, ImportSpec, JoinKind, Side, INSERTION_ARC_MM,
    TARGETS_PER_SIDE,
};
use glam::DVec3;

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-io-{name}-{}", std::process::id()));
    let _ = fs::remove_dir_all(&d);
    fs::create_dir_all(&d).unwrap();
    d
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data")
        .join(name)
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

fn line(a: DVec3, b: DVec3, n: usize) -> Vec<DVec3> {
    (0..n)
        .map(|i| a.lerp(b, i as f64 / (n - 1) as f64))
        .collect()
}

const TERMINUS: DVec3 = DVec3::new(-20.0, 0.0, 80.0);

/// A right ICA drawn from the terminus down (reversed), an M1 that starts 0.6 mm inside the
/// ICA's end, and an A1 drawn toward the terminus (reversed).
fn write_hand_drawn_case(dir: &Path) {
    let mut ica = curve("ica", line(DVec3::new(-20.0, 0.0, 0.0), TERMINUS, 41), 2.0);
    ica.points_mm.reverse();
    write_slicer_curve(&dir.join("ica.mrk.json"), &[ica]).unwrap();
    let m1 = curve(
        "m1",
        line(
            TERMINUS + DVec3::new(-0.6, 0.0, 0.0),
            DVec3::new(-45.0, 0.0, 85.0),
            14,
        ),
        1.4,
    );
    write_csv_curves(&dir.join("m1.csv"), &[m1]).unwrap();
    let mut a1 = curve(
        "a1",
        line(
            TERMINUS + DVec3::new(0.5, 0.0, 0.5),
            DVec3::new(-5.0, -3.0, 92.0),
            9,
        ),
        1.1,
    );
    a1.points_mm.reverse();
    write_slicer_curve(&dir.join("a1.mrk.json"), &[a1]).unwrap();
}

const HAND_SPEC: &str = r#"
[[curve]]
curve = "ica"
label = "R ICA"

[[curve]]
file = "m1.csv"
label = "R M1"

[[curve]]
near_mm = [-10.0, -1.5, 86.0]
label = "R A1"
"#;

#[test]
fn hand_drawn_folder_becomes_an_oriented_labelled_tree() {
    let dir = scratch("hand");
    write_hand_drawn_case(&dir);
    let spec = dir.join("case.toml");
    fs::write(&spec, HAND_SPEC).unwrap();
    let (case, report) = import_folder(&dir, Some(&spec)).unwrap();
    let tree = &case.tree;
    assert_eq!(tree.branches.len(), 3);
    let ica = &tree.branches[0];
    assert_eq!(ica.name, "R ICA", "the ICA comes first");
    assert_eq!(ica.label.artery, Artery::Ica);
    assert!(
        ica.points_mm[0].z < 1e-9,
        "ICA runs from its inferior origin"
    );
    let m1 = tree.find_one(Artery::M1, Side::Right).unwrap();
    let a1 = tree.find_one(Artery::A1, Side::Right).unwrap();
    assert_eq!(tree.joints.len(), 2);
    for j in &tree.joints {
        assert!(j.branch == m1 || j.branch == a1);
        assert_eq!(j.end, BranchEnd::Start, "children start at their joint");
        assert_eq!(j.host, 0);
        assert_eq!(j.host_point, ica.len() - 1, "both attach at the terminus");
    }
    // The A1 was drawn toward the terminus and has been reversed.
    assert!(tree.branches[a1].points_mm[0].distance(TERMINUS) < 1.0);
    // Standard insertion and targets.
    let ins = case.insertion(Side::Right).unwrap();
    assert!((ins.arc_mm - INSERTION_ARC_MM).abs() < 1e-9);
    assert!((ins.point_mm.z - INSERTION_ARC_MM).abs() < 1e-9);
    assert!(ins.direction.dot(DVec3::Z) > 0.999, "points distally");
    assert_eq!(case.targets_on(Side::Right).len(), TARGETS_PER_SIDE);
    assert_eq!(case.navigable_sides(), vec![Side::Right]);
    // The report: two end-in-lumen joins, three labels, free ends at inlet and outlets.
    assert_eq!(report.joins.len(), 2);
    assert!(report.joins.iter().all(|j| j.kind == JoinKind::EndInLumen));
    let m1_join = report.joins.iter().find(|j| j.child == "R M1").unwrap();
    assert!((m1_join.gap_mm - 0.6).abs() < 1e-9, "{m1_join:?}");
    assert_eq!(report.labels.len(), 3);
    assert_eq!(report.unjoined.len(), 3, "{:?}", report.unjoined);
    assert!(report.warnings.is_empty(), "{:?}", report.warnings);
    // The case is valid and survives a JSON round trip.
    let f = dir.join("out.json");
    case.save(&f).unwrap();
    assert_eq!(anatomy::Case::load(&f).unwrap(), case);
}

#[test]
fn vmtk_centerlines_with_a_shared_trunk_become_a_bifurcation() {
    let curves = read_vtp_centerlines(&data("vmtk_centerlines_default.vtp")).unwrap();
    let spec = ImportSpec::from_toml(
        r#"
[[curve]]
near_mm = [-20.0, 0.0, 30.0]
label = "R ICA"
[[curve]]
curve = "vmtk_centerlines_default#0"
label = "R M1"
[[curve]]
curve = "vmtk_centerlines_default#1"
label = "R A1"
"#,
        Path::new("spec.toml"),
    )
    .unwrap();
    let (tree, report) = assemble(curves, &spec).unwrap();
    assert_eq!(
        tree.branches.len(),
        3,
        "{:?}",
        tree.branches.iter().map(|b| &b.name).collect::<Vec<_>>()
    );
    let ica = &tree.branches[0];
    assert_eq!(ica.label.artery, Artery::Ica);
    // The trunk ends at the bifurcation (the fixture's terminus is at z = 60).
    let end = ica.points_mm[ica.len() - 1];
    assert!(
        end.distance(DVec3::new(-20.0, 0.0, 60.0)) < 2.0,
        "trunk ends at {end}"
    );
    assert!(ica.points_mm[0].z < 1e-9);
    // No duplicate tube: the A1 piece leaves the trunk, it does not run along it.
    let a1 = &tree.branches[tree.find_one(Artery::A1, Side::Right).unwrap()];
    assert!(
        a1.length_mm() < 25.0,
        "A1 piece is {} mm long",
        a1.length_mm()
    );
    for p in &a1.points_mm[1..] {
        let off_axis = DVec3::new(p.x + 20.0, p.y, 0.0).length();
        assert!(
            p.z > 55.0 || off_axis > 1.0,
            "A1 point {p} lies along the ICA"
        );
    }
    let m1 = tree.find_one(Artery::M1, Side::Right).unwrap();
    assert!(
        tree.branches[m1].points_mm[tree.branches[m1].len() - 1]
            .distance(DVec3::new(-45.0, 0.0, 65.0))
            < 1e-9
    );
    for j in &tree.joints {
        assert_eq!(j.host, 0);
        assert_eq!(j.end, BranchEnd::Start);
        assert_eq!(j.host_point, ica.len() - 1);
    }
    assert!(report.joins.iter().any(|j| j.kind == JoinKind::SharedTrunk));
    assert!(!report.trimmed.is_empty());
}

#[test]
fn vmtk_lines_in_any_direction() {
    // The same centerlines reversed (outlet → inlet) assemble the same way.
    let mut curves = read_vtp_centerlines(&data("vmtk_centerlines_ascii.vtp")).unwrap();
    for c in &mut curves {
        c.points_mm.reverse();
        c.radii_mm.reverse();
    }
    let spec = ImportSpec::from_toml(
        "[[curve]]\nnear_mm = [-20.0, 0.0, 20.0]\nlabel = \"R ICA\"\n",
        Path::new("s.toml"),
    )
    .unwrap();
    let (tree, _) = assemble(curves, &spec).unwrap();
    assert_eq!(tree.branches.len(), 3);
    assert!(tree.branches[0].points_mm[0].z < 1e-9);
    let names: Vec<_> = tree.branches.iter().map(|b| (&b.name, b.len())).collect();
    assert!(
        tree.joints
            .iter()
            .all(|j| j.end == BranchEnd::Start && j.host == 0),
        "{:?} {names:?}",
        tree.joints
    );
}

#[test]
fn side_branch_mid_segment_inserts_a_host_point() {
    let ica = curve("ica", line(DVec3::ZERO, DVec3::new(0.0, 0.0, 50.0), 6), 2.0);
    // Starts inside the ICA at z = 25, halfway between ICA points at 20 and 30.
    let oph = curve(
        "oph",
        line(DVec3::new(0.5, 0.0, 25.0), DVec3::new(10.0, -8.0, 30.0), 5),
        0.7,
    );
    let spec = ImportSpec::from_toml("[[curve]]\ncurve = \"ica\"\nlabel = \"R ICA\"\n[[curve]]\ncurve = \"oph\"\nlabel = \"R OphA\"\n", Path::new("s.toml")).unwrap();
    let (tree, report) = assemble(vec![ica, oph], &spec).unwrap();
    assert_eq!(tree.branches[0].len(), 7, "a point was inserted");
    let j = tree.joints[0];
    assert_eq!(
        tree.branches[0].points_mm[j.host_point],
        DVec3::new(0.0, 0.0, 25.0)
    );
    assert!((tree.branches[0].radii_mm[j.host_point] - 2.0).abs() < 1e-12);
    assert_eq!(report.joins[0].host, "R ICA");
    assert_eq!(tree.branches[1].name, "R OphA");
}

#[test]
fn disconnected_curves_are_an_error_naming_them() {
    let ica = curve("ica", line(DVec3::ZERO, DVec3::new(0.0, 0.0, 50.0), 6), 2.0);
    let stray = curve(
        "stray",
        line(DVec3::new(30.0, 0.0, 0.0), DVec3::new(30.0, 0.0, 20.0), 3),
        1.0,
    );
    let spec = ImportSpec::from_toml(
        "[[curve]]\ncurve = \"ica\"\nlabel = \"R ICA\"\n",
        Path::new("s.toml"),
    )
    .unwrap();
    let e = assemble(vec![ica.clone(), stray.clone()], &spec).unwrap_err();
    let text = e.to_string();
    assert!(
        matches!(&e, AnatomyError::Format { path, .. } if path == Path::new("stray.csv")),
        "{text}"
    );
    assert!(
        text.contains("'stray'") && text.contains("could not be joined"),
        "{text}"
    );
    assert!(
        text.contains("28.0 mm outside 'ica'"),
        "gap from (30,0,0) to the ICA wall: {text}"
    );
    // Allowed explicitly: the stray curve is dropped and reported.
    let spec = ImportSpec::from_toml(
        "allow_disconnected = true\n[[curve]]\ncurve = \"ica\"\nlabel = \"R ICA\"\n",
        Path::new("s.toml"),
    )
    .unwrap();
    let (tree, report) = assemble(vec![ica, stray], &spec).unwrap();
    assert_eq!(tree.branches.len(), 1);
    assert!(
        report.dropped.iter().any(|d| d.contains("'stray'")),
        "{:?}",
        report.dropped
    );
}

#[test]
fn a_larger_tolerance_joins_a_near_miss() {
    let ica = curve("ica", line(DVec3::ZERO, DVec3::new(0.0, 0.0, 50.0), 6), 2.0);
    // Starts 2.8 mm from the ICA axis: 0.8 mm outside its wall.
    let b = curve(
        "b",
        line(DVec3::new(2.8, 0.0, 50.0), DVec3::new(12.0, 0.0, 55.0), 4),
        1.0,
    );
    assert!(assemble(vec![ica.clone(), b.clone()], &ImportSpec::default()).is_err());
    let spec = ImportSpec {
        join_tolerance_mm: 1.0,
        ..Default::default()
    };
    let (tree, _) = assemble(vec![ica, b], &spec).unwrap();
    assert_eq!(tree.joints.len(), 1);
}

#[test]
fn explicit_insertion_and_targets() {
    let dir = scratch("explicit");
    write_hand_drawn_case(&dir);
    let spec = dir.join("case.toml");
    fs::write(
        &spec,
        format!(
            "{HAND_SPEC}\n[[insertion]]\nside = \"right\"\narc_mm = 35.0\n\n[[target]]\nside = \"right\"\npoint_mm = [-30.0, 1.0, 82.0]\n\n[[target]]\nside = \"right\"\nbranch = \"R A1\"\narc_mm = 5.0\n"
        ),
    )
    .unwrap();
    let (case, _) = import_folder(&dir, Some(&spec)).unwrap();
    let ins = case.insertion(Side::Right).unwrap();
    assert!((ins.point_mm.z - 35.0).abs() < 1e-9);
    let t = case.targets_on(Side::Right);
    assert_eq!(t.len(), 2, "explicit targets replace the standard ten");
    let m1 = &case.tree.branches[t[0].branch];
    assert_eq!(m1.name, "R M1");
    // The point is projected onto the M1 centerline (z from 80 to 85 along x).
    assert!(t[0].point_mm.distance(DVec3::new(-30.0, 1.0, 82.0)) < 1.5);
    assert_eq!(case.tree.branches[t[1].branch].name, "R A1");
    assert!((t[1].arc_mm - 5.0).abs() < 1e-12);
}

#[test]
fn side_file_errors_name_the_file_and_entry() {
    let dir = scratch("spec-errors");
    write_hand_drawn_case(&dir);
    let spec = dir.join("case.toml");
    let cases = [
        (
            "[[curve]]\ncurve = \"ica\"\nlabel = \"R ICB\"\n",
            "curve[0].label",
            "unknown artery",
        ),
        (
            "[[curve]]\ncurve = \"nope\"\nlabel = \"R ICA\"\n",
            "curve[0]",
            "matches no branch",
        ),
        ("[[curve]]\nlabel = \"R ICA\"\n", "curve[0]", "give one of"),
        (
            "[[curve]]\ncurve = \"ica\"\nfile = \"m1.csv\"\nlabel = \"R ICA\"\n",
            "curve[0]",
            "only one",
        ),
        ("colour = \"red\"\n", "line 1", "unknown field"),
        ("join_tolerance_mm = -1.0\n", "join_tolerance_mm", "≥ 0"),
        (
            "[[curve]]\nnear_mm = [100.0, 0.0, 0.0]\nlabel = \"R ICA\"\n",
            "curve[0].near_mm",
            "no branch passes near",
        ),
        (
            &format!("{HAND_SPEC}\n[[insertion]]\nside = \"right\"\narc_mm = 500.0\n"),
            "insertion[0]",
            "beyond the end",
        ),
        (
            &format!("{HAND_SPEC}\n[[target]]\nside = \"left\"\narc_mm = 5.0\n"),
            "target[0]",
            "no M1 labelled",
        ),
    ];
    for (text, loc, msg) in cases {
        fs::write(&spec, text).unwrap();
        let e = import_folder(&dir, Some(&spec)).unwrap_err();
        let s = e.to_string();
        assert!(
            matches!(&e, AnatomyError::Format { path, .. } if *path == spec),
            "{text}: {s}"
        );
        assert!(
            s.contains(loc) && s.contains(msg),
            "{text}: '{s}' lacks '{loc}' / '{msg}'"
        );
    }
}

#[test]
fn folder_errors() {
    let dir = scratch("empty-folder");
    fs::write(dir.join("notes.txt"), "nothing here").unwrap();
    let e = import_folder(&dir, None).unwrap_err();
    assert!(e.to_string().contains("no curve files"), "{e}");
    // A bad file in the folder stops the import and is named.
    write_hand_drawn_case(&dir);
    fs::write(dir.join("zz.csv"), "0,0,0,1\n0,0,1,-1\n").unwrap();
    let e = import_folder(&dir, None).unwrap_err();
    assert!(
        e.to_string().contains("zz.csv") && e.to_string().contains("line 2"),
        "{e}"
    );
}

#[test]
fn duplicate_curve_is_dropped_and_unlabelled_import_warns() {
    let ica = curve("ica", line(DVec3::ZERO, DVec3::new(0.0, 0.0, 50.0), 6), 2.0);
    let mut dup = curve(
        "ica_again",
        line(DVec3::new(0.2, 0.0, 5.0), DVec3::new(0.2, 0.0, 45.0), 9),
        2.0,
    );
    dup.source = PathBuf::from("dup.csv");
    let dir = scratch("dup");
    write_csv_curves(&dir.join("a.csv"), &[ica]).unwrap();
    write_csv_curves(&dir.join("b.csv"), &[dup]).unwrap();
    let (case, report) = import_folder(&dir, None).unwrap();
    assert_eq!(case.tree.branches.len(), 1);
    assert!(report
        .dropped
        .iter()
        .any(|d| d.contains("ica_again") && d.contains("duplicate")));
    assert!(case.insertions.is_empty() && case.targets.is_empty());
    assert!(report.warnings.iter().any(|w| w.contains("no insertion")));
}
