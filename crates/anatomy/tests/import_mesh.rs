//! Mesh reading (OBJ, STL, VTP), welding, manifold checks, and OBJ/STL round trips.

use std::fs;
use std::path::{Path, PathBuf};

use anatomy::{
    check_manifold, read_mesh, read_mesh_report, write_obj, write_stl, AnatomyError, TriMesh,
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

/// A closed octahedron, outward-oriented, with awkward coordinates.
fn octahedron() -> TriMesh {
    let s = 2.345678;
    let v = vec![
        DVec3::new(s, 0.1, 0.2),
        DVec3::new(-s, 0.1, 0.2),
        DVec3::new(0.0, s + 0.1, 0.2),
        DVec3::new(0.0, -s + 0.1, 0.2),
        DVec3::new(0.0, 0.1, s + 0.2),
        DVec3::new(0.0, 0.1, -s + 0.2),
    ];
    let t = vec![
        [0, 2, 4],
        [2, 1, 4],
        [1, 3, 4],
        [3, 0, 4],
        [2, 0, 5],
        [1, 2, 5],
        [3, 1, 5],
        [0, 3, 5],
    ];
    TriMesh {
        vertices_mm: v,
        triangles: t,
    }
}

fn same_triangles(a: &TriMesh, b: &TriMesh, tol: f64) {
    assert_eq!(a.triangles.len(), b.triangles.len());
    for (ta, tb) in a.triangles.iter().zip(&b.triangles) {
        for k in 0..3 {
            let (p, q) = (a.vertices_mm[ta[k] as usize], b.vertices_mm[tb[k] as usize]);
            assert!(p.distance(q) <= tol, "{p} vs {q}");
        }
    }
}

fn assert_format_error(err: AnatomyError, file: &Path, needles: &[&str]) {
    let text = err.to_string();
    assert!(
        matches!(&err, AnatomyError::Format { path, .. } if path == file),
        "{text}"
    );
    for n in needles {
        assert!(text.contains(n), "error '{text}' does not mention '{n}'");
    }
}

#[test]
fn octahedron_is_closed_and_consistent() {
    let stats = check_manifold(&octahedron()).unwrap();
    assert_eq!(stats.edges, 12);
    assert_eq!(stats.boundary_edges, 0);
    assert_eq!(stats.boundary_loops, 0);
}

#[test]
fn obj_round_trip_is_exact() {
    let dir = scratch("obj-rt");
    let f = dir.join("m.obj");
    let m = octahedron();
    write_obj(&f, &m).unwrap();
    let back = read_mesh(&f).unwrap();
    same_triangles(&m, &back, 0.0);
}

#[test]
fn stl_round_trip_welds_shared_vertices() {
    let dir = scratch("stl-rt");
    let f = dir.join("m.stl");
    let m = octahedron();
    write_stl(&f, &m).unwrap();
    let (back, report) = read_mesh_report(&f).unwrap();
    // f32 storage: within 1e-6 relative.
    same_triangles(&m, &back, 1e-5);
    assert_eq!(report.vertices_welded, 6);
    assert_eq!(report.edges.boundary_edges, 0);
    // STL facets store their own corners; after welding the topology is the octahedron's.
    assert_eq!(report.edges.edges, 12);
}

#[test]
fn vtk_written_sphere_reads_as_closed_mesh() {
    for name in ["sphere_mesh.vtp", "sphere_mesh.stl"] {
        let f = data(name);
        let (m, report) = read_mesh_report(&f).unwrap_or_else(|e| panic!("{name}: {e}"));
        // vtkSphereSource 12 × 8: 12·(8−2) + 2 = 74 vertices, 2·12·(8−2) = 144 triangles.
        assert_eq!(m.vertices_mm.len(), 74, "{name}");
        assert_eq!(m.triangles.len(), 144, "{name}");
        assert_eq!(report.edges.boundary_edges, 0, "{name}");
        for v in &m.vertices_mm {
            assert!(
                (v.length() - 3.0).abs() < 1e-5,
                "{name}: vertex {v} not on the sphere"
            );
        }
        // Outward orientation: positive enclosed volume below the sphere's 113.1 mm³.
        let vol = anatomy::enclosed_volume_mm3(&m);
        assert!(vol > 80.0 && vol < 113.1, "{name}: volume {vol}");
    }
}

#[test]
fn open_tube_reports_its_boundary_loops() {
    let dir = scratch("obj-open");
    let f = dir.join("tube.obj");
    // A hexagonal open tube: two rings, six quads, two open ends.
    let mut s = String::new();
    for z in [0.0, 10.0] {
        for k in 0..6 {
            let a = k as f64 * std::f64::consts::TAU / 6.0;
            s += &format!("v {} {} {}\n", 2.0 * a.cos(), 2.0 * a.sin(), z);
        }
    }
    for k in 0..6 {
        let (a, b) = (k + 1, (k + 1) % 6 + 1);
        s += &format!("f {a} {b} {}\nf {a} {} {}\n", b + 6, b + 6, a + 6);
    }
    fs::write(&f, s).unwrap();
    let (_, report) = read_mesh_report(&f).unwrap();
    assert_eq!(report.edges.boundary_edges, 12);
    assert_eq!(report.edges.boundary_loops, 2);
}

#[test]
fn non_manifold_edge_is_named() {
    let dir = scratch("obj-nonmanifold");
    let f = dir.join("fin.obj");
    // Three triangles on the edge (1, 2): a fin.
    fs::write(
        &f,
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nv 0 0 -1\nf 1 2 3\nf 2 1 4\nf 1 2 5\n",
    )
    .unwrap();
    let e = read_mesh(&f).unwrap_err();
    assert_format_error(e, &f, &["fin.obj", "edge (0, 1)", "non-manifold"]);
}

#[test]
fn inconsistent_orientation_is_named() {
    let dir = scratch("obj-flip");
    let f = dir.join("flip.obj");
    // Two triangles sharing edge (2, 3) in the same direction.
    fs::write(&f, "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 4 2 3\n").unwrap();
    let e = read_mesh(&f).unwrap_err();
    assert_format_error(e, &f, &["edge (1, 2)", "inconsistent orientation"]);
}

#[test]
fn bad_mesh_files() {
    let dir = scratch("mesh-bad");
    let f = dir.join("bad.obj");
    fs::write(&f, "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n").unwrap();
    let e = read_mesh(&f).unwrap_err();
    assert!(e.to_string().contains("bad.obj"), "{e}");
    fs::write(&f, "v 0 0 0\nv 1 x 0\n").unwrap();
    assert!(read_mesh(&f).unwrap_err().to_string().contains("bad.obj"));
    fs::write(&f, "v 0 0 0\nv 1 0 0\n").unwrap();
    assert_format_error(read_mesh(&f).unwrap_err(), &f, &["no triangles"]);
    let f = dir.join("bad.stl");
    fs::write(&f, [0u8; 90]).unwrap();
    assert!(read_mesh(&f).unwrap_err().to_string().contains("bad.stl"));
    let f = dir.join("bad.ply");
    fs::write(&f, "ply").unwrap();
    assert_format_error(read_mesh(&f).unwrap_err(), &f, &["not a mesh file"]);
    let e = read_mesh(&data("vmtk_centerlines_ascii.vtp")).unwrap_err();
    assert!(e.to_string().contains("no polygons"), "{e}");
}
