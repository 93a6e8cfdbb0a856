//! Watertight lumen surfaces: closed, on the wall, right volume — against analytic shapes.

use std::f64::consts::PI;

use anatomy::{
    check_manifold, enclosed_volume_mm3, lumen_surface, read_mesh, tree_surface, write_obj,
    write_stl, Artery, Branch, BranchEnd, Joint, Label, Lumen, Side, TriMesh, TubeLumen,
    VesselTree, WallSample,
};
use glam::DVec3;

struct Sphere {
    c: DVec3,
    r: f64,
}
impl Lumen for Sphere {
    fn wall(&self, p: DVec3) -> WallSample {
        let d = p - self.c;
        WallSample {
            signed_distance_mm: d.length() - self.r,
            normal: d.normalize_or_zero(),
        }
    }
}

struct Capsule {
    a: DVec3,
    b: DVec3,
    r: f64,
}
impl Capsule {
    fn sd(&self, p: DVec3) -> f64 {
        let ab = self.b - self.a;
        let t = ((p - self.a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
        p.distance(self.a + t * ab) - self.r
    }
}
impl Lumen for Capsule {
    fn wall(&self, p: DVec3) -> WallSample {
        WallSample {
            signed_distance_mm: self.sd(p),
            normal: DVec3::Z,
        }
    }
}

struct Union(Capsule, Capsule);
impl Lumen for Union {
    fn wall(&self, p: DVec3) -> WallSample {
        WallSample {
            signed_distance_mm: self.0.sd(p).min(self.1.sd(p)),
            normal: DVec3::Z,
        }
    }
}

fn assert_closed(m: &TriMesh) {
    m.validate().unwrap();
    let stats = check_manifold(m).unwrap_or_else(|e| panic!("not manifold: {e}"));
    assert_eq!(stats.boundary_edges, 0, "surface has holes");
}

#[test]
fn sphere_is_closed_on_the_wall_with_the_right_volume() {
    let s = Sphere {
        c: DVec3::new(0.3, -0.2, 0.1),
        r: 3.0,
    };
    let h = 0.2;
    let m = lumen_surface(&s, (s.c - DVec3::splat(3.5), s.c + DVec3::splat(3.5)), h).unwrap();
    assert_closed(&m);
    for v in &m.vertices_mm {
        let d = s.wall(*v).signed_distance_mm.abs();
        assert!(d < 0.1 * h, "vertex {v} is {d} mm off the wall");
    }
    let want = 4.0 / 3.0 * PI * s.r.powi(3);
    let got = enclosed_volume_mm3(&m);
    assert!((got - want).abs() / want < 0.02, "volume {got} vs {want}");
}

#[test]
fn capsule_volume_and_coarse_grid() {
    let c = Capsule {
        a: DVec3::new(-5.0, 0.0, 0.0),
        b: DVec3::new(4.0, 3.0, 2.0),
        r: 1.5,
    };
    let len = c.a.distance(c.b);
    let want = PI * c.r * c.r * len + 4.0 / 3.0 * PI * c.r.powi(3);
    let lo = c.a.min(c.b) - DVec3::splat(2.0);
    let hi = c.a.max(c.b) + DVec3::splat(2.0);
    for (h, tol) in [(0.15, 0.02), (0.5, 0.08)] {
        let m = lumen_surface(&c, (lo, hi), h).unwrap();
        assert_closed(&m);
        let got = enclosed_volume_mm3(&m);
        assert!(
            (got - want).abs() / want < tol,
            "h {h}: volume {got} vs {want}"
        );
    }
}

#[test]
fn crossing_capsules_make_one_closed_surface() {
    let u = Union(
        Capsule {
            a: DVec3::new(-6.0, 0.0, 0.0),
            b: DVec3::new(6.0, 0.0, 0.0),
            r: 1.2,
        },
        Capsule {
            a: DVec3::new(0.0, -6.0, 0.3),
            b: DVec3::new(0.0, 6.0, 0.3),
            r: 1.0,
        },
    );
    let m = lumen_surface(&u, (DVec3::splat(-8.0), DVec3::splat(8.0)), 0.2).unwrap();
    assert_closed(&m);
    // Volume between the sum and the larger capsule alone (they overlap at the crossing).
    let cap = |r: f64, l: f64| PI * r * r * l + 4.0 / 3.0 * PI * r.powi(3);
    let (v1, v2) = (cap(1.2, 12.0), cap(1.0, 12.0));
    let got = enclosed_volume_mm3(&m);
    assert!(got > v1 && got < v1 + v2, "volume {got}");
    // Euler characteristic 2: one sphere-like component.
    let stats = check_manifold(&m).unwrap();
    let chi = m.vertices_mm.len() as i64 - stats.edges as i64 + m.triangles.len() as i64;
    assert_eq!(chi, 2);
}

#[test]
fn lumen_leaving_the_box_is_capped() {
    let c = Capsule {
        a: DVec3::new(-20.0, 0.0, 0.0),
        b: DVec3::new(20.0, 0.0, 0.0),
        r: 1.0,
    };
    // The box cuts the capsule at x = ±3 (plus the one-voxel pad).
    let h = 0.25;
    let m = lumen_surface(
        &c,
        (DVec3::new(-3.0, -2.0, -2.0), DVec3::new(3.0, 2.0, 2.0)),
        h,
    )
    .unwrap();
    assert_closed(&m);
    let max_x = m.vertices_mm.iter().map(|v| v.x.abs()).fold(0.0, f64::max);
    assert!(max_x <= 3.0 + 2.0 * h, "cap at {max_x}");
}

#[test]
fn bad_parameters_are_errors() {
    let s = Sphere {
        c: DVec3::ZERO,
        r: 1.0,
    };
    let b = (DVec3::splat(-2.0), DVec3::splat(2.0));
    assert!(lumen_surface(&s, b, 0.0).is_err());
    assert!(lumen_surface(&s, b, f64::NAN).is_err());
    assert!(lumen_surface(&s, (b.1, b.0), 0.1).is_err());
    assert!(lumen_surface(&s, b, 1e-5).is_err(), "too many grid points");
}

fn y_tree() -> VesselTree {
    let ica = Branch {
        name: "R ICA".into(),
        label: Label::new(Artery::Ica, Side::Right),
        points_mm: (0..=10)
            .map(|i| DVec3::new(-20.0, 0.0, 3.0 * i as f64))
            .collect(),
        radii_mm: vec![2.0; 11],
        segments: vec![],
    };
    let m1 = Branch {
        name: "R M1".into(),
        label: Label::new(Artery::M1, Side::Right),
        points_mm: (0..=6)
            .map(|i| DVec3::new(-20.0 - 3.0 * i as f64, 0.0, 30.0 + i as f64))
            .collect(),
        radii_mm: vec![1.4; 7],
        segments: vec![],
    };
    let a1 = Branch {
        name: "R A1".into(),
        label: Label::new(Artery::A1, Side::Right),
        points_mm: (0..=5)
            .map(|i| {
                DVec3::new(
                    -20.0 + 2.5 * i as f64,
                    -0.5 * i as f64,
                    30.0 + 2.0 * i as f64,
                )
            })
            .collect(),
        radii_mm: vec![1.1; 6],
        segments: vec![],
    };
    let tree = VesselTree {
        branches: vec![ica, m1, a1],
        joints: vec![
            Joint {
                branch: 1,
                end: BranchEnd::Start,
                host: 0,
                host_point: 10,
            },
            Joint {
                branch: 2,
                end: BranchEnd::Start,
                host: 0,
                host_point: 10,
            },
        ],
    };
    tree.validate().unwrap();
    tree
}

#[test]
fn tree_surface_is_closed_and_matches_its_tubes() {
    let tree = y_tree();
    let h = 0.25;
    let m = tree_surface(&tree, h).unwrap();
    assert_closed(&m);
    // Every vertex lies on the union-of-tubes wall (checked with a brute-force minimum).
    let tubes = TubeLumen::new(&tree).unwrap();
    for v in &m.vertices_mm {
        let mut best = f64::INFINITY;
        for b in &tree.branches {
            for w in b.points_mm.windows(2).zip(b.radii_mm.windows(2)) {
                let (p, r) = w;
                let ab = p[1] - p[0];
                let t = ((*v - p[0]).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
                best = best.min(v.distance(p[0] + t * ab) - (r[0] + t * (r[1] - r[0])));
            }
        }
        // Where tubes meet, the wall has creases; linear interpolation across one is off by
        // more than on a smooth wall, but still a fraction of a voxel.
        assert!(best.abs() < 0.5 * h, "vertex {v}: {best}");
        // The index (round cones) agrees with this lerped-radius reference to well within
        // a voxel on these gently tapering tubes.
        assert!((tubes.wall(*v).signed_distance_mm - best).abs() < 0.05 * h);
    }
    // Volume: roughly the three tubes (cylinder sum; overlaps and caps within 10 %).
    let cyl: f64 = tree
        .branches
        .iter()
        .map(|b| PI * b.radii_mm[0].powi(2) * b.length_mm())
        .sum();
    let got = enclosed_volume_mm3(&m);
    assert!((got - cyl).abs() / cyl < 0.1, "volume {got} vs tubes {cyl}");
}

#[test]
fn surface_round_trips_through_obj_and_stl() {
    let m = tree_surface(&y_tree(), 0.4).unwrap();
    let dir = std::env::temp_dir().join(format!("endonav-io-surface-rt-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for name in ["lumen.obj", "lumen.stl"] {
        let f = dir.join(name);
        if name.ends_with("obj") {
            write_obj(&f, &m).unwrap();
        } else {
            write_stl(&f, &m).unwrap();
        }
        let back = read_mesh(&f).unwrap();
        assert_eq!(back.triangles.len(), m.triangles.len(), "{name}");
        assert_eq!(
            back.vertices_mm.len(),
            m.vertices_mm.len(),
            "{name}: welding keeps every vertex"
        );
        assert_closed(&back);
        let (v0, v1) = (enclosed_volume_mm3(&m), enclosed_volume_mm3(&back));
        assert!((v0 - v1).abs() / v0 < 1e-5, "{name}: {v0} vs {v1}");
    }
}

#[test]
fn extraction_is_deterministic() {
    let t = y_tree();
    assert_eq!(
        tree_surface(&t, 0.3).unwrap(),
        tree_surface(&t, 0.3).unwrap()
    );
}
