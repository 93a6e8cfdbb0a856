//! MeshLumen and CaseLumen: exact distances, pseudo-normal signs, grid vs brute force.

mod lumen_fixtures;

use anatomy::{
    Case, CaseLumen, Lumen, MeshLumen, Provenance, TriMesh, TubeLumen, VesselTree,
    CASE_FORMAT_VERSION,
};
use glam::DVec3;
use lumen_fixtures::{icosphere, near_wall_points, random_unit, realistic_tree, tube_mesh};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Smallest distance from `c` to the mesh surface (a plain scan, with its own closest point).
fn min_radius(mesh: &TriMesh, c: DVec3) -> f64 {
    let mut best = f64::INFINITY;
    for t in &mesh.triangles {
        let [a, b, d] = t.map(|i| mesh.vertices_mm[i as usize] - c);
        // The mesh is star-shaped about c and every face's closest point to c is inside the
        // face for an icosphere (faces are nearly equilateral): use the plane distance.
        let n = (b - a).cross(d - a).normalize();
        best = best.min(a.dot(n).abs());
    }
    best
}

#[test]
fn icosphere_is_a_sphere_within_its_faceting() {
    let (c, r) = (DVec3::new(1.0, -2.0, 3.0), 4.0);
    let mesh = icosphere(c, r, 3);
    let rho = min_radius(&mesh, c);
    assert!(r - rho < 0.03 && r - rho > 0.0);
    let lumen = MeshLumen::new(&mesh).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..3000 {
        let q = c + random_unit(&mut rng) * rng.random_range(0.0..8.0);
        let w = lumen.wall(q);
        let radial = q.distance(c);
        // Every mesh point lies between the spheres of radius rho and r, so along the ray the
        // signed distance is bounded by the two spheres' distances.
        assert!(
            w.signed_distance_mm >= radial - r - 1e-9
                && w.signed_distance_mm <= radial - rho + 1e-9,
            "{} outside [{}, {}] at |q - c| = {radial}",
            w.signed_distance_mm,
            radial - r,
            radial - rho
        );
        // The sign is right away from the faceting shell.
        if radial < rho - 1e-6 {
            assert!(w.signed_distance_mm < 0.0);
        }
        if radial > r + 1e-6 {
            assert!(w.signed_distance_mm > 0.0);
        }
        // The normal points out of the sphere, within the faceting angle.
        if (radial - r).abs() > 0.2 && radial > 0.5 {
            let out = (q - c) / radial;
            assert!(
                w.normal.angle_between(out) < 0.2,
                "normal {} at {q}",
                w.normal
            );
        }
        assert!((w.normal.length() - 1.0).abs() < 1e-9);
    }
}

#[test]
fn hierarchy_matches_brute_force_on_a_vessel_mesh() {
    let tree = realistic_tree();
    let ica = &tree.branches[0];
    let mesh = tube_mesh(ica, 16, false);
    let only_ica = VesselTree {
        branches: vec![ica.clone()],
        joints: vec![],
    };
    let lumen = MeshLumen::new(&mesh).unwrap();
    let mut pts = near_wall_points(&only_ica, 1500, 1.0, 3);
    // Around the closed ends (caps, rims), and far away, too.
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    for end in [ica.points_mm[0], *ica.points_mm.last().unwrap()] {
        pts.extend((0..200).map(|_| end + random_unit(&mut rng) * rng.random_range(0.0..4.0)));
    }
    pts.extend((0..100).map(|_| random_unit(&mut rng) * rng.random_range(50.0..500.0)));
    for p in &pts {
        let fast = lumen.wall(*p);
        let slow = lumen.wall_brute_force(*p);
        // Same definition, same tie rule: equal in fact.
        assert!(
            (fast.signed_distance_mm - slow.signed_distance_mm).abs() <= 0.01,
            "{fast:?} vs {slow:?} at {p}"
        );
        assert!(fast.normal.angle_between(slow.normal) < 1e-6);
        assert_eq!(fast, slow);
    }
}

#[test]
fn vessel_mesh_agrees_with_the_tube_it_was_made_from() {
    // The tube mesh's vertices lie on the tube; the faceting (32-gon rings) is inside the
    // tube by at most r (1 − cos(π/32)) < 0.015 mm, the axial chords add less.
    let tree = realistic_tree();
    let ica = &tree.branches[0];
    let only_ica = VesselTree {
        branches: vec![ica.clone()],
        joints: vec![],
    };
    let tube = TubeLumen::new(&only_ica).unwrap();
    let mesh = MeshLumen::new(&tube_mesh(ica, 32, false)).unwrap();
    let arcs = ica.arc_lengths_mm();
    let len = *arcs.last().unwrap();
    let mut checked = 0;
    for p in near_wall_points(&only_ica, 3000, 1.0, 6) {
        // Away from the caps (mesh ends are flat, the tube's are round).
        let loc = tube.nearest_centerline(p);
        if loc.arc_mm < 3.0 || loc.arc_mm > len - 3.0 {
            continue;
        }
        checked += 1;
        let (m, t) = (mesh.wall(p), tube.wall(p));
        assert!(
            (m.signed_distance_mm - t.signed_distance_mm).abs() < 0.03,
            "mesh {} vs tube {} at {p}",
            m.signed_distance_mm,
            t.signed_distance_mm
        );
        if t.signed_distance_mm.abs() > 0.1 {
            assert_eq!(m.signed_distance_mm < 0.0, t.signed_distance_mm < 0.0);
            assert!(m.normal.angle_between(t.normal) < 0.15);
        }
    }
    assert!(checked > 2000);
}

#[test]
fn open_tube_signs_are_right_near_its_wall() {
    // No caps: documented behaviour is a correct sign near the wall away from the open ends.
    let tree = realistic_tree();
    let ica = &tree.branches[0];
    let only_ica = VesselTree {
        branches: vec![ica.clone()],
        joints: vec![],
    };
    let tube = TubeLumen::new(&only_ica).unwrap();
    let mesh = MeshLumen::new(&tube_mesh(ica, 16, true)).unwrap();
    let len = ica.length_mm();
    for p in near_wall_points(&only_ica, 2000, 0.8, 7) {
        let loc = tube.nearest_centerline(p);
        if loc.arc_mm < 2.0 || loc.arc_mm > len - 2.0 {
            continue;
        }
        let t = tube.wall(p).signed_distance_mm;
        if t.abs() > 0.05 {
            assert_eq!(mesh.wall(p).signed_distance_mm < 0.0, t < 0.0, "at {p}");
        }
    }
}

#[test]
fn unwelded_mesh_gets_the_same_answers() {
    // An STL-like copy: every triangle has its own three vertices.
    let mesh = icosphere(DVec3::ZERO, 3.0, 2);
    let mut soup = TriMesh::default();
    for t in &mesh.triangles {
        let base = soup.vertices_mm.len() as u32;
        soup.vertices_mm
            .extend(t.iter().map(|&i| mesh.vertices_mm[i as usize]));
        soup.triangles.push([base, base + 1, base + 2]);
    }
    let (a, b) = (
        MeshLumen::new(&mesh).unwrap(),
        MeshLumen::new(&soup).unwrap(),
    );
    let mut rng = ChaCha8Rng::seed_from_u64(8);
    for _ in 0..1000 {
        let p = random_unit(&mut rng) * rng.random_range(0.0..5.0);
        assert_eq!(a.wall(p), b.wall(p));
    }
}

#[test]
fn bad_meshes_are_errors() {
    assert!(MeshLumen::new(&TriMesh::default()).is_err());
    let flat = TriMesh {
        vertices_mm: vec![DVec3::ZERO, DVec3::X, DVec3::X * 2.0],
        triangles: vec![[0, 1, 2]],
    };
    assert!(MeshLumen::new(&flat).is_err());
    let nan = TriMesh {
        vertices_mm: vec![DVec3::ZERO, DVec3::X, DVec3::NAN],
        triangles: vec![[0, 1, 2]],
    };
    assert!(MeshLumen::new(&nan).is_err());
    let out_of_range = TriMesh {
        vertices_mm: vec![DVec3::ZERO, DVec3::X, DVec3::Y],
        triangles: vec![[0, 1, 3]],
    };
    assert!(MeshLumen::new(&out_of_range).is_err());
    let ok = icosphere(DVec3::ZERO, 1.0, 1);
    let lumen = MeshLumen::new(&ok).unwrap();
    assert!(lumen.wall(DVec3::NAN).signed_distance_mm.is_nan());
    // Far away: the exact scan, positive.
    let w = lumen.wall(DVec3::new(100.0, 0.0, 0.0));
    assert!((w.signed_distance_mm - 99.0).abs() < 1e-9);
}

fn case_of(tree: VesselTree, wall_mesh: Option<TriMesh>) -> Case {
    Case {
        format_version: CASE_FORMAT_VERSION,
        name: "test".into(),
        provenance: Provenance::default(),
        tree,
        insertions: vec![],
        targets: vec![],
        wall_mesh,
    }
}

#[test]
fn case_lumen_picks_the_mesh_when_there_is_one() {
    let tree = realistic_tree();
    let tube_case = case_of(tree.clone(), None);
    // A wall mesh that is deliberately not the tree's tube: a sphere at the ICA start.
    let c = tree.branches[0].points_mm[0];
    let mesh_case = case_of(tree.clone(), Some(icosphere(c, 6.0, 2)));
    let (t, m) = (
        CaseLumen::new(&tube_case).unwrap(),
        CaseLumen::new(&mesh_case).unwrap(),
    );
    assert!(!t.uses_mesh() && m.uses_mesh());
    let tube = TubeLumen::new(&tree).unwrap();
    let sphere = MeshLumen::new(mesh_case.wall_mesh.as_ref().unwrap()).unwrap();
    for p in near_wall_points(&tree, 500, 1.0, 9) {
        assert_eq!(t.wall(p), tube.wall(p));
        assert_eq!(
            m.wall(p).signed_distance_mm,
            sphere.wall(p).signed_distance_mm
        );
        // Centerline queries come from the tree in both cases.
        assert_eq!(t.nearest_centerline(p), tube.nearest_centerline(p));
        let (a, b) = (m.nearest_centerline(p), tube.nearest_centerline(p));
        assert_eq!((a.branch, a.distance_mm), (b.branch, b.distance_mm));
    }
    let mut broken = tube_case.clone();
    broken.tree.branches.clear();
    assert!(CaseLumen::new(&broken).is_err());
}

#[test]
fn bifurcation_mesh_matches_brute_force_and_the_tubes() {
    // A wall mesh of the Y split, extracted from the tube lumen by the exporter's marching
    // tetrahedra (vertices within ~voxel²/radius of the wall), capped at a 16 mm box.
    let tree = realistic_tree();
    let tube = TubeLumen::new(&tree).unwrap();
    let top = *tree.branches[0].points_mm.last().unwrap();
    let half = DVec3::splat(7.0);
    let voxel = 0.35;
    // Marching tetrahedra put vertices within ~voxel²/r of the wall (r ≥ 1 mm here), and
    // flat faces cut inside convex walls by about as much again.
    let tol = 2.0 * voxel * voxel;
    let mesh = anatomy::lumen_surface(&tube, (top - half, top + half), voxel).unwrap();
    let lumen = MeshLumen::new(&mesh).unwrap();
    let inner = |p: DVec3| (p - top).abs().max_element() < 5.0;
    let mut pts: Vec<DVec3> = near_wall_points(&tree, 20_000, 1.0, 10)
        .into_iter()
        .filter(|p| inner(*p))
        .collect();
    pts.truncate(1500);
    assert!(pts.len() > 1000);
    let mut worst: f64 = 0.0;
    for p in &pts {
        let fast = lumen.wall(*p);
        let slow = lumen.wall_brute_force(*p);
        assert!((fast.signed_distance_mm - slow.signed_distance_mm).abs() <= 0.01);
        assert!(fast.normal.angle_between(slow.normal) < 1e-6);
        assert_eq!(fast, slow);
        let t = tube.wall(*p);
        let (m, t) = (fast.signed_distance_mm, t.signed_distance_mm);
        if t >= 0.0 {
            // Outside, both are the distance to the same union: equal up to the meshing.
            worst = worst.max((m - t).abs());
        } else {
            // Inside, the tubes' depth is the deepest single primitive, a lower bound on the
            // depth in the union (which the mesh measures): deeper near the joint, never less.
            assert!(m <= t + tol, "mesh {m} vs tube {t} at {p}");
        }
        if t.abs() > 0.2 {
            assert_eq!(m < 0.0, t < 0.0, "at {p}");
        }
    }
    assert!(worst < tol, "outside, mesh and tubes differ by {worst} mm");
}
