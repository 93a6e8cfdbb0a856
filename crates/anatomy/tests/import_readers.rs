//! Curve readers: Slicer .mrk.json, VMTK .vtp, CSV — good files, round trips, bad input.

use std::fs;
use std::path::{Path, PathBuf};

use anatomy::{
    read_csv_curve, read_curves, read_slicer_curve, read_vtp_centerlines, write_csv_curves,
    write_slicer_curve, write_vtp_centerlines, AnatomyError, Curve,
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

fn sample_curve(name: &str, source: &Path) -> Curve {
    // A helix-like curve with tapering radius and awkward (non-round) numbers.
    let points_mm: Vec<DVec3> = (0..25)
        .map(|i| {
            let t = i as f64 * 0.37;
            DVec3::new(3.1 * t.cos() - 20.0, 2.7 * t.sin() + 0.123456789, 4.0 * t)
        })
        .collect();
    let radii_mm = (0..25).map(|i| 2.0 - 0.031 * i as f64).collect();
    Curve {
        name: name.into(),
        points_mm,
        radii_mm,
        source: source.to_path_buf(),
    }
}

/// The error is a format error naming `file`, and its text contains every `needle`.
fn assert_format_error(err: AnatomyError, file: &Path, needles: &[&str]) {
    let text = err.to_string();
    match &err {
        AnatomyError::Format { path, .. } => assert_eq!(path, file, "{text}"),
        other => panic!("expected a format error, got {other:?}"),
    }
    assert!(
        text.contains(&file.display().to_string()),
        "error does not name the file: {text}"
    );
    for n in needles {
        assert!(text.contains(n), "error '{text}' does not mention '{n}'");
    }
}

fn slicer_json(coord_system: &str, points: &str, radii: &str) -> String {
    format!(
        r#"{{
  "@schema": "https://raw.githubusercontent.com/slicer/slicer/master/Modules/Loadable/Markups/Resources/Schema/markups-schema-v1.0.3.json#",
  "markups": [{{
    "type": "Curve",
    "coordinateSystem": "{coord_system}",
    "coordinateUnits": "mm",
    "controlPoints": [{points}],
    "measurements": [
      {{ "name": "length", "enabled": false, "value": 12.0, "units": "mm" }},
      {{ "name": "Radius", "enabled": false, "units": "mm", "controlPointValues": [{radii}] }}
    ]
  }}]
}}"#
    )
}

fn cps(points: &[[f64; 3]]) -> String {
    points
        .iter()
        .enumerate()
        .map(|(i, p)| {
            format!(
                r#"{{ "id": "{}", "label": "C-{}", "position": [{}, {}, {}], "positionStatus": "defined" }}"#,
                i + 1,
                i + 1,
                p[0],
                p[1],
                p[2]
            )
        })
        .collect::<Vec<_>>()
        .join(",")
}

#[test]
fn slicer_lps_curve_is_read_as_is() {
    let dir = scratch("slicer-lps");
    let f = dir.join("R_ICA.mrk.json");
    let pts = [[1.0, 2.0, 3.0], [1.5, 2.0, 8.0], [2.0, 2.5, 13.0]];
    fs::write(&f, slicer_json("LPS", &cps(&pts), "2.0, 1.9, 1.8")).unwrap();
    let curves = read_slicer_curve(&f).unwrap();
    assert_eq!(curves.len(), 1);
    let c = &curves[0];
    assert_eq!(c.name, "R_ICA", "name from the file stem without .mrk.json");
    assert_eq!(c.points_mm[1], DVec3::new(1.5, 2.0, 8.0));
    assert_eq!(c.radii_mm, vec![2.0, 1.9, 1.8]);
    assert_eq!(c.source, f);
}

#[test]
fn slicer_ras_curve_is_converted_to_lps() {
    let dir = scratch("slicer-ras");
    let f = dir.join("c.mrk.json");
    let pts = [[1.0, 2.0, 3.0], [-4.0, 5.0, 6.0]];
    fs::write(&f, slicer_json("RAS", &cps(&pts), "1, 1")).unwrap();
    let c = &read_slicer_curve(&f).unwrap()[0];
    assert_eq!(c.points_mm[0], DVec3::new(-1.0, -2.0, 3.0));
    assert_eq!(c.points_mm[1], DVec3::new(4.0, -5.0, 6.0));
}

#[test]
fn slicer_units_scale_to_mm() {
    let dir = scratch("slicer-units");
    let f = dir.join("c.mrk.json");
    let text = slicer_json("LPS", &cps(&[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0]]), "0.2, 0.1")
        .replace(r#""coordinateUnits": "mm""#, r#""coordinateUnits": "cm""#)
        .replace(
            r#""units": "mm", "controlPointValues""#,
            r#""controlPointValues""#,
        );
    fs::write(&f, text).unwrap();
    let c = &read_slicer_curve(&f).unwrap()[0];
    assert_eq!(c.points_mm[1], DVec3::new(0.0, 0.0, 10.0));
    assert!(
        (c.radii_mm[0] - 2.0).abs() < 1e-12,
        "radius follows coordinate units without its own"
    );
}

#[test]
fn slicer_round_trip_with_several_markups() {
    let dir = scratch("slicer-rt");
    let f = dir.join("two.mrk.json");
    let a = sample_curve("R ICA", &f);
    let mut b = sample_curve("R M1", &f);
    b.points_mm.truncate(7);
    b.radii_mm.truncate(7);
    write_slicer_curve(&f, &[a.clone(), b.clone()]).unwrap();
    let back = read_slicer_curve(&f).unwrap();
    assert_eq!(
        back,
        vec![a, b],
        "serde_json writes f64 exactly, so the round trip is exact"
    );
}

#[test]
fn slicer_malformed_json_names_file_and_line() {
    let dir = scratch("slicer-malformed");
    let f = dir.join("bad.mrk.json");
    fs::write(&f, "{\n  \"markups\": [\n    { \"type\": \"Curve\", \n").unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["malformed JSON", "line"]);
    // NaN is not JSON either (some writers emit it).
    fs::write(
        &f,
        slicer_json(
            "LPS",
            r#"{ "position": [NaN, 0, 0] }, { "position": [0, 0, 1] }"#,
            "1, 1",
        ),
    )
    .unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["malformed JSON"]);
}

#[test]
fn slicer_missing_or_non_numeric_coordinates_are_located() {
    let dir = scratch("slicer-missing");
    let f = dir.join("c.mrk.json");
    let pts = r#"{ "position": [0, 0, 0] }, { "position": [0, 0, 1] }, { "position": [0, 0, 2] }, { "label": "no position" }"#;
    fs::write(&f, slicer_json("LPS", pts, "1, 1, 1, 1")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(
        e,
        &f,
        &[
            "markups[0].controlPoints[3].position",
            "missing coordinates",
        ],
    );

    let pts = r#"{ "position": [0, 0, 0] }, { "position": [0, null, 1] }"#;
    fs::write(&f, slicer_json("LPS", pts, "1, 1")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(
        e,
        &f,
        &[
            "markups[0].controlPoints[1].position[1]",
            "expected a number",
        ],
    );

    let pts = r#"{ "position": [0, 0, 0] }, { "position": [0, 1] }"#;
    fs::write(&f, slicer_json("LPS", pts, "1, 1")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["controlPoints[1].position", "3 coordinates"]);

    let pts =
        r#"{ "position": [0, 0, 0] }, { "position": [0, 0, 1], "positionStatus": "missing" }"#;
    fs::write(&f, slicer_json("LPS", pts, "1, 1")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["controlPoints[1].positionStatus", "no position"]);
}

#[test]
fn slicer_bad_radius_is_located() {
    let dir = scratch("slicer-radius");
    let f = dir.join("c.mrk.json");
    let pts = cps(&[[0.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 2.0]]);
    fs::write(&f, slicer_json("LPS", &pts, "1.0, 0.0, 1.0")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(
        e,
        &f,
        &[
            "markups[0].measurements[1].controlPointValues[1]",
            "radius must be > 0",
        ],
    );
    fs::write(&f, slicer_json("LPS", &pts, "1.0, -2.0, 1.0")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["controlPointValues[1]", "> 0", "-2"]);
    fs::write(&f, slicer_json("LPS", &pts, "1.0, 1.0")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(
        e,
        &f,
        &["controlPointValues", "2 radius values for 3 control points"],
    );
    let no_radius = slicer_json("LPS", &pts, "1, 1, 1").replace("\"Radius\"", "\"Curvature\"");
    fs::write(&f, no_radius).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["markups[0].measurements", "Radius"]);
}

#[test]
fn slicer_empty_curve_and_wrong_types() {
    let dir = scratch("slicer-empty");
    let f = dir.join("c.mrk.json");
    fs::write(&f, slicer_json("LPS", "", "")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["markups[0].controlPoints", "empty"]);
    fs::write(&f, slicer_json("LPS", &cps(&[[0.0, 0.0, 0.0]]), "1")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["at least 2"]);
    fs::write(&f, slicer_json("XYZ", &cps(&[[0.0, 0.0, 0.0]]), "1")).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["coordinateSystem", "LPS"]);
    let fid =
        slicer_json("LPS", &cps(&[[0.0, 0.0, 0.0]]), "1").replace("\"Curve\"", "\"Fiducial\"");
    fs::write(&f, fid).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["markups[0].type", "Fiducial"]);
    fs::write(&f, r#"{"markups": []}"#).unwrap();
    let e = read_slicer_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["markups", "no markups"]);
}

#[test]
fn csv_with_and_without_header() {
    let dir = scratch("csv");
    let f = dir.join("m1.csv");
    fs::write(&f, "# a comment\n1,2,3,1.5\n1,2,4,1.4\n\n1,2,5.5,1.3\n").unwrap();
    let c = read_csv_curve(&f).unwrap();
    assert_eq!(c.len(), 1);
    assert_eq!(c[0].name, "m1");
    assert_eq!(c[0].points_mm[2], DVec3::new(1.0, 2.0, 5.5));
    assert_eq!(c[0].radii_mm, vec![1.5, 1.4, 1.3]);

    // A header may reorder the columns.
    fs::write(&f, "radius_mm, z, y, x\n1.5,3,2,1\n1.4,4,2,1\n").unwrap();
    let c = read_csv_curve(&f).unwrap();
    assert_eq!(c[0].points_mm[1], DVec3::new(1.0, 2.0, 4.0));
    assert_eq!(c[0].radii_mm[1], 1.4);
}

#[test]
fn csv_round_trip_several_curves() {
    let dir = scratch("csv-rt");
    let f = dir.join("all.csv");
    let a = sample_curve("R ICA", &f);
    let b = sample_curve("L ICA", &f);
    write_csv_curves(&f, &[a.clone(), b.clone()]).unwrap();
    let back = read_csv_curve(&f).unwrap();
    assert_eq!(
        back,
        vec![a, b],
        "shortest round-trip float printing is exact"
    );
}

#[test]
fn csv_bad_lines_are_named() {
    let dir = scratch("csv-bad");
    let f = dir.join("c.csv");
    fs::write(&f, "x,y,z,r\n0,0,0,1\n0,0,nan,1\n").unwrap();
    let e = read_csv_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["line 3", "not finite"]);
    fs::write(&f, "0,0,0,1\n0,0,1\n").unwrap();
    let e = read_csv_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["line 2", "missing coordinates or radius"]);
    fs::write(&f, "0,0,0,1\n0,,1,1\n").unwrap();
    let e = read_csv_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["line 2, column 2", "y is missing"]);
    fs::write(&f, "0,0,0,1\n0,0,1,abc\n").unwrap();
    let e = read_csv_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["line 2, column 4", "'abc' is not a number"]);
    fs::write(&f, "0,0,0,1\n0,0,1,0\n").unwrap();
    let e = read_csv_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["line 2", "radius must be > 0"]);
    fs::write(&f, "x,y,z,r\n# nothing\n").unwrap();
    let e = read_csv_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["empty"]);
    fs::write(&f, "a,b,c,d\n0,0,0,1\n").unwrap();
    let e = read_csv_curve(&f).unwrap_err();
    assert_format_error(e, &f, &["line 1", "header"]);
}

#[test]
fn vtp_round_trip() {
    let dir = scratch("vtp-rt");
    let f = dir.join("centerlines.vtp");
    let a = sample_curve("x", &f);
    let mut b = sample_curve("y", &f);
    b.points_mm.iter_mut().for_each(|p| p.x += 5.0);
    write_vtp_centerlines(&f, &[a.clone(), b.clone()]).unwrap();
    let back = read_vtp_centerlines(&f).unwrap();
    assert_eq!(back.len(), 2);
    assert_eq!(back[0].name, "centerlines#0");
    assert_eq!(back[1].name, "centerlines#1");
    for (got, want) in back.iter().zip([&a, &b]) {
        assert_eq!(got.points_mm.len(), want.points_mm.len());
        for (p, q) in got.points_mm.iter().zip(&want.points_mm) {
            assert!(p.distance(*q) < 1e-9, "{p} vs {q}");
        }
        for (r, s) in got.radii_mm.iter().zip(&want.radii_mm) {
            assert!((r - s).abs() < 1e-12);
        }
    }
}

/// Files written by VTK 9's vtkXMLPolyDataWriter (see tests/data/make_vtk_fixtures.py):
/// two centerlines from one inlet, 31 + 15 and 41 + 10 points.
#[test]
fn vtp_files_written_by_vtk_in_every_encoding() {
    for name in [
        "vmtk_centerlines_default.vtp",
        "vmtk_centerlines_raw.vtp",
        "vmtk_centerlines_ascii.vtp",
        "vmtk_centerlines_inline.vtp",
        "vmtk_centerlines_u64.vtp",
    ] {
        let f = data(name);
        let curves = read_vtp_centerlines(&f).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(curves.len(), 2, "{name}");
        assert_eq!(curves[0].points_mm.len(), 46, "{name}");
        assert_eq!(curves[1].points_mm.len(), 51, "{name}");
        // First point is the inlet at (-20, 0, 0) with radius 2.0; the M1 ends at (-45, 0, 65).
        assert!(curves[0].points_mm[0].distance(DVec3::new(-20.0, 0.0, 0.0)) < 1e-9);
        assert!((curves[0].radii_mm[0] - 2.0).abs() < 1e-12);
        assert!(curves[0].points_mm[45].distance(DVec3::new(-45.0, 0.0, 65.0)) < 1e-9);
        assert!((curves[1].radii_mm[50] - 1.1).abs() < 1e-12);
        // read_curves dispatches on the extension.
        assert_eq!(read_curves(&f).unwrap(), curves);
    }
}

#[test]
fn vtp_bad_input() {
    let dir = scratch("vtp-bad");
    let f = dir.join("bad.vtp");
    fs::write(
        &f,
        "<VTKFile type=\"PolyData\"><PolyData><Piece NumberOfPoints=",
    )
    .unwrap();
    let e = read_vtp_centerlines(&f).unwrap_err();
    assert_format_error(e, &f, &["not closed"]);
    // Strip the radius array from a good ASCII file.
    let text = fs::read_to_string(data("vmtk_centerlines_ascii.vtp")).unwrap();
    fs::write(
        &f,
        text.replace("MaximumInscribedSphereRadius", "SomethingElse"),
    )
    .unwrap();
    let e = read_vtp_centerlines(&f).unwrap_err();
    assert_format_error(e, &f, &["PointData", "MaximumInscribedSphereRadius"]);
    // A negative radius in the ASCII data: the first value "2" of the radius array.
    let bad = text.replacen("\n          2 1.98666", "\n          -2 1.98666", 1);
    assert_ne!(bad, text, "fixture layout changed");
    fs::write(&f, bad).unwrap();
    let e = read_vtp_centerlines(&f).unwrap_err();
    assert_format_error(
        e,
        &f,
        &["MaximumInscribedSphereRadius'[0]", "radius must be > 0"],
    );
    // A surface file has no lines.
    let e = read_vtp_centerlines(&data("sphere_mesh.vtp")).unwrap_err();
    assert_format_error(e, &data("sphere_mesh.vtp"), &["no line cells"]);
}

#[test]
fn unknown_extension_and_missing_file() {
    let e = read_curves(Path::new("/nonexistent/curve.txt")).unwrap_err();
    assert!(e.to_string().contains("curve.txt") && e.to_string().contains("not a curve file"));
    let e = read_curves(Path::new("/nonexistent/curve.csv")).unwrap_err();
    assert!(matches!(e, AnatomyError::Io { .. }), "{e}");
    assert!(e.to_string().contains("/nonexistent/curve.csv"));
}
