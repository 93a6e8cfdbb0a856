//! Fuzzing every anatomy reader with structure-aware mutants of valid files (fuzzkit): Slicer
//! `.mrk.json`, VTP (ASCII, binary, raw, appended, zlib-compressed, UInt64 offsets), CSV
//! curves, OBJ, STL (ASCII and binary), case JSON, the import side file (TOML) and the whole
//! import of a folder (reader + assembly). Properties per input: no panic, bounded time,
//! bounded heap, an error that names the file. Counts per target are printed (run with
//! `--nocapture`); `ENDONAV_FUZZ_CASES=N` runs N cases per target (scripts/fuzz.sh).

use std::fs;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use anatomy::{
    build_case, builtin_case, import_folder, read_csv_curve, read_mesh, read_slicer_curve,
    read_vtp_centerlines, write_obj, write_slicer_curve, write_stl, write_tree_csv,
    write_vtp_centerlines, Case, ImportSpec, TriMesh,
};
use fuzzkit::{run, Target};

#[global_allocator]
static ALLOC: fuzzkit::CountingAlloc = fuzzkit::CountingAlloc;

fn data(name: &str) -> Vec<u8> {
    fs::read(
        Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("tests/data")
            .join(name),
    )
    .unwrap()
}

const SUITE: fuzzkit::Suite = fuzzkit::Suite {
    crate_name: "anatomy",
    manifest_dir: env!("CARGO_MANIFEST_DIR"),
    tmp_dir: env!("CARGO_TARGET_TMPDIR"),
};

fn target(name: &'static str, seeds: Vec<Vec<u8>>, cases: usize, file: &Path) -> Target {
    SUITE.target(
        name,
        seeds,
        cases,
        &file.file_name().unwrap().to_string_lossy(),
        Duration::from_secs(10),
    )
}

/// UTF-8 whose lines all have the first line's number of commas (a CSV that parses).
fn is_csv(b: &[u8]) -> bool {
    let Ok(s) = std::str::from_utf8(b) else {
        return false;
    };
    let mut lines = s.lines().filter(|l| !l.trim().is_empty());
    let Some(first) = lines.next() else {
        return false;
    };
    let n = first.matches(',').count();
    lines.all(|l| l.matches(',').count() == n)
}

/// Tags balance, ignoring the appended binary block (a well-formed XML skeleton).
fn is_xml(b: &[u8]) -> bool {
    let end = b
        .windows(b"<AppendedData".len())
        .position(|w| w == b"<AppendedData")
        .unwrap_or(b.len());
    let Ok(s) = std::str::from_utf8(&b[..end]) else {
        return false;
    };
    let mut depth = 0i64;
    let mut rest = s;
    while let Some(i) = rest.find('<') {
        rest = &rest[i + 1..];
        let Some(j) = rest.find('>') else {
            return false;
        };
        let tag = &rest[..j];
        if tag.starts_with('?') || tag.starts_with('!') || tag.ends_with('/') {
        } else if tag.starts_with('/') {
            depth -= 1;
        } else {
            depth += 1;
        }
        if depth < 0 {
            return false;
        }
        rest = &rest[j + 1..];
    }
    end < b.len() || depth == 0
}

fn vasc01() -> Case {
    builtin_case("vasc01").unwrap()
}

/// The first few curves of vasc01, as written by our own writers.
fn curves() -> Vec<anatomy::Curve> {
    let case = vasc01();
    let dir = SUITE.scratch("seed-curves");
    let p = dir.join("tree.csv");
    write_tree_csv(&p, &case.tree).unwrap();
    read_csv_curve(&p).unwrap()
}

fn octahedron() -> TriMesh {
    let v = |x: f64, y: f64, z: f64| glam::DVec3::new(x, y, z);
    TriMesh {
        vertices_mm: vec![
            v(1.0, 0.0, 0.0),
            v(-1.0, 0.0, 0.0),
            v(0.0, 1.0, 0.0),
            v(0.0, -1.0, 0.0),
            v(0.0, 0.0, 1.0),
            v(0.0, 0.0, -1.0),
        ],
        triangles: vec![
            [0, 2, 4],
            [2, 1, 4],
            [1, 3, 4],
            [3, 0, 4],
            [2, 0, 5],
            [1, 2, 5],
            [3, 1, 5],
            [0, 3, 5],
        ],
    }
}

#[test]
fn slicer_markups_survive_mutation() {
    let dir = SUITE.scratch("slicer");
    let seed = dir.join("seed.mrk.json");
    let cs = curves();
    write_slicer_curve(&seed, &cs[..2]).unwrap();
    let path = dir.join("input.mrk.json");
    let t = target("slicer", vec![fs::read(&seed).unwrap()], 1500, &path);
    let r = run(
        &t,
        move |b| {
            fs::write(&path, b).map_err(|e| e.to_string())?;
            read_slicer_curve(&path)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        fuzzkit::is_json,
    );
    SUITE.check(&r, "slicer");
}

fn vtp_target(dir: &Path) -> Target {
    let seed = dir.join("seed.vtp");
    write_vtp_centerlines(&seed, &curves()[..2]).unwrap();
    let mut seeds = vec![fs::read(&seed).unwrap()];
    for f in [
        "vmtk_centerlines_ascii.vtp",
        "vmtk_centerlines_default.vtp",
        "vmtk_centerlines_inline.vtp",
        "vmtk_centerlines_raw.vtp",
        "vmtk_centerlines_u64.vtp",
    ] {
        seeds.push(data(f));
    }
    target("vtp", seeds, 2500, &dir.join("input.vtp"))
}

#[test]
fn vtp_centerlines_survive_mutation() {
    let dir = SUITE.scratch("vtp");
    let path = dir.join("input.vtp");
    let t = vtp_target(&dir);
    let r = run(
        &t,
        move |b| {
            fs::write(&path, b).map_err(|e| e.to_string())?;
            read_vtp_centerlines(&path)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        is_xml,
    );
    SUITE.check(&r, "vtp");
}

#[test]
fn csv_curves_survive_mutation() {
    let dir = SUITE.scratch("csv");
    let seed = dir.join("seed.csv");
    anatomy::write_csv_curves(&seed, &curves()[..2]).unwrap();
    let path = dir.join("input.csv");
    let t = target("csv", vec![fs::read(&seed).unwrap()], 1500, &path);
    let r = run(
        &t,
        move |b| {
            fs::write(&path, b).map_err(|e| e.to_string())?;
            read_csv_curve(&path).map(drop).map_err(|e| e.to_string())
        },
        is_csv,
    );
    SUITE.check(&r, "csv");
}

#[test]
fn meshes_survive_mutation() {
    let dir = SUITE.scratch("mesh");
    let (obj, stl) = (dir.join("seed.obj"), dir.join("seed.stl"));
    write_obj(&obj, &octahedron()).unwrap();
    write_stl(&stl, &octahedron()).unwrap();
    for (name, seeds, ext) in [
        ("obj", vec![fs::read(&obj).unwrap()], "obj"),
        (
            "stl",
            vec![fs::read(&stl).unwrap(), data("sphere_mesh.stl")],
            "stl",
        ),
    ] {
        let path = dir.join(format!("input.{ext}"));
        let t = target(name, seeds, 1000, &path);
        let r = run(
            &t,
            move |b| {
                fs::write(&path, b).map_err(|e| e.to_string())?;
                read_mesh(&path).map(drop).map_err(|e| e.to_string())
            },
            // OBJ is line-oriented text; binary STL has no syntax layer to pass beyond its
            // 84-byte header, so count inputs whose declared triangle table is all there.
            move |b: &[u8]| match ext {
                "obj" => std::str::from_utf8(b).is_ok(),
                _ => {
                    b.starts_with(b"solid")
                        || (b.len() >= 84
                            && u32::from_le_bytes([b[80], b[81], b[82], b[83]]) as usize * 50 + 84
                                <= b.len())
                }
            },
        );
        SUITE.check(&r, name);
    }
}

#[test]
fn case_json_survives_mutation() {
    let dir = SUITE.scratch("case");
    let path = dir.join("input.json");
    let seed = vasc01().to_json().into_bytes();
    let origin = path.clone();
    let t = target("case-json", vec![seed], 800, &path);
    let r = run(
        &t,
        move |b| {
            let text = std::str::from_utf8(b).map_err(|e| format!("{}: {e}", origin.display()))?;
            Case::from_json(text, &origin)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        fuzzkit::is_json,
    );
    SUITE.check(&r, "case-json");
}

/// A side file using every kind of key, with points taken from vasc01's own curves (a
/// seed must be valid, or the harness tests only the error path).
fn side_file(curves: &[anatomy::Curve]) -> String {
    let find = |label: &str| {
        curves
            .iter()
            .find(|c| c.name == label)
            .unwrap_or_else(|| panic!("vasc01 has no curve named {label}"))
    };
    let mid = |c: &anatomy::Curve| {
        let p = c.points_mm[c.points_mm.len() / 2];
        format!("[{:.3}, {:.3}, {:.3}]", p.x, p.y, p.z)
    };
    format!(
        r#"
join_tolerance_mm = 0.5
overlap_fraction = 0.5
allow_disconnected = false

[[curve]]
curve = "R ICA"
label = "R ICA"

[[curve]]
curve = "R M1"
label = "R M1"

[[curve]]
near_mm = {a1}
label = "R A1"

[[insertion]]
side = "right"
branch = "R ICA"
arc_mm = 30.0

[[target]]
side = "right"
arc_mm = 12.0

[[target]]
side = "right"
point_mm = {m1}
"#,
        a1 = mid(find("R A1")),
        m1 = mid(find("R M1")),
    )
}

#[test]
fn import_side_file_survives_mutation() {
    let dir = SUITE.scratch("spec");
    let path = dir.join("case.toml");
    let cs = Arc::new(curves());
    let seed = side_file(&cs).into_bytes();
    let t = target("import-spec", vec![seed], 1000, &path);
    let r = run(
        &t,
        move |b| {
            let text = std::str::from_utf8(b).map_err(|e| format!("{}: {e}", path.display()))?;
            let spec = ImportSpec::from_toml(text, &path).map_err(|e| e.to_string())?;
            build_case("fuzz", cs.as_ref().clone(), &spec, &path)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        fuzzkit::is_toml,
    );
    SUITE.check(&r, "import-spec");
}

#[test]
fn folder_import_survives_mutated_curves() {
    // The whole pipeline: a mutated CSV of vasc01's centerlines read and assembled.
    let dir = SUITE.scratch("import");
    let seed = dir.join("seed.csv");
    write_tree_csv(&seed, &vasc01().tree).unwrap();
    let folder = dir.join("case");
    fs::create_dir_all(&folder).unwrap();
    let path = folder.join("tree.csv");
    let t = target("import-folder", vec![fs::read(&seed).unwrap()], 400, &path);
    let r = run(
        &t,
        move |b| {
            fs::write(&path, b).map_err(|e| e.to_string())?;
            import_folder(&folder, None)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        is_csv,
    );
    // Assembly errors are about the tree, not a place in the file; require only no panic,
    // time and memory here.
    let failures: Vec<_> = r
        .failures
        .iter()
        .filter(|f| !f.what.starts_with("error does not name the file"))
        .collect();
    println!("fuzz import-folder: {r}");
    for f in &failures {
        println!(
            "  case {}: {} (input: {})",
            f.case,
            f.what,
            f.input.display()
        );
    }
    assert!(
        failures.is_empty(),
        "import-folder: {} failures (above)",
        failures.len()
    );
}

/// Writes case `ENDONAV_FUZZ_SAVE=<case>` of the vtp target to the failure folder (how the
/// regression fixtures in tests/data/fuzz were made). Ignored: a tool, not a test.
#[test]
#[ignore]
fn save_vtp_case() {
    let Some(case) = std::env::var("ENDONAV_FUZZ_SAVE")
        .ok()
        .and_then(|v| v.parse().ok())
    else {
        return;
    };
    let t = vtp_target(&SUITE.scratch("vtp-save"));
    let out = t.failure_dir.join(format!("vtp-{case}.vtp"));
    fs::create_dir_all(&t.failure_dir).unwrap();
    fs::write(&out, fuzzkit::input(&t, case)).unwrap();
    println!("wrote {}", out.display());
}

/// Found by the fuzzer (vtp case 641): a zlib-compressed block whose header declares
/// 1 GiB made the reader reserve 1 GiB before inflating anything.
#[test]
fn vtp_regression_zlib_block_declaring_1gib_is_refused() {
    let file = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("tests/data/fuzz/vtp_zlib_block_declares_1gib.vtp");
    let e = read_vtp_centerlines(&file).unwrap_err().to_string();
    assert!(e.contains("vtp_zlib_block_declares_1gib.vtp"), "{e}");
    // Also under the harness's 512 MiB allocation cap (a refused request aborts the test).
    let path = file.clone();
    let mut t2 = vtp_target(&SUITE.scratch("vtp-regression"));
    t2.cases = 0;
    t2.error_must_name.clear();
    let r2 = run(
        &t2,
        move |_| {
            read_vtp_centerlines(&path)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        |_| true,
    );
    assert!(r2.failures.is_empty(), "{:?}", r2.failures);
    assert_eq!(r2.rejected, t2.corpus.len());
}
