//! TubeLumen: grid answers against brute force and against analytic tubes.

mod lumen_fixtures;

use anatomy::{
    brute_force_wall, Artery, BranchEnd, CenterlineIndex, Joint, Lumen, TubeLumen, TubeLumenParams,
    VesselTree,
};
use glam::DVec3;
use lumen_fixtures::{branch, near_wall_points, random_unit, realistic_tree};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Central-difference gradient of the signed distance.
fn fd_gradient(l: &impl Lumen, p: DVec3, eps: f64) -> DVec3 {
    let f = |q: DVec3| l.wall(q).signed_distance_mm;
    DVec3::new(
        f(p + DVec3::X * eps) - f(p - DVec3::X * eps),
        f(p + DVec3::Y * eps) - f(p - DVec3::Y * eps),
        f(p + DVec3::Z * eps) - f(p - DVec3::Z * eps),
    ) / (2.0 * eps)
}

#[test]
fn grid_matches_brute_force_near_walls_of_a_realistic_tree() {
    let tree = realistic_tree();
    for params in [
        TubeLumenParams::default(),
        TubeLumenParams {
            cell_mm: 0.45,
            margin_mm: 0.5,
        },
        TubeLumenParams {
            cell_mm: 2.5,
            margin_mm: 1.0,
        },
    ] {
        let lumen = TubeLumen::with_params(&tree, params).unwrap();
        let points = near_wall_points(&tree, 3000, 1.0, 42);
        let (mut inside, mut outside, mut smooth) = (0, 0, 0);
        for p in &points {
            let fast = lumen.wall(*p);
            let slow = brute_force_wall(&tree, *p).unwrap();
            assert!(
                (fast.signed_distance_mm - slow.signed_distance_mm).abs() <= 0.01,
                "{params:?}: {fast:?} vs {slow:?} at {p}"
            );
            // Same definition, same tie rule: the normals agree exactly in fact.
            assert!(
                fast.normal.angle_between(slow.normal) < 1e-6,
                "{params:?}: normal {fast:?} vs {slow:?} at {p}"
            );
            assert!((fast.normal.length() - 1.0).abs() < 1e-9);
            if fast.signed_distance_mm < 0.0 {
                inside += 1;
            } else {
                outside += 1;
            }
            // Where the distance is differentiable (the finite-difference gradient has unit
            // length), the normal is that gradient.
            let g = fd_gradient(&lumen, *p, 1e-5);
            if (g.length() - 1.0).abs() < 1e-4 {
                smooth += 1;
                assert!(
                    fast.normal.angle_between(g) < 0.5f64.to_radians(),
                    "normal {} vs gradient {g} at {p}",
                    fast.normal
                );
            }
        }
        assert!(
            inside > 500 && outside > 500,
            "{inside} inside, {outside} outside"
        );
        assert!(
            smooth > 2800,
            "only {smooth} of 3000 points had a smooth gradient"
        );
    }
}

#[test]
fn far_points_fall_back_to_an_exact_scan() {
    let tree = realistic_tree();
    let lumen = TubeLumen::new(&tree).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(5);
    for _ in 0..200 {
        let p = random_unit(&mut rng) * rng.random_range(10.0..400.0) + DVec3::new(0.0, 0.0, 60.0);
        let fast = lumen.wall(p);
        let slow = brute_force_wall(&tree, p).unwrap();
        assert_eq!(fast, slow);
        assert!(fast.signed_distance_mm > 0.0);
    }
}

#[test]
fn straight_cylinder_is_radial_distance_minus_radius() {
    let r = 1.5;
    let tree = VesselTree {
        branches: vec![branch(
            "R ICA",
            Artery::Ica,
            (0..=50).map(|k| DVec3::new(0.0, 0.0, k as f64)).collect(),
            vec![r; 51],
        )],
        joints: vec![],
    };
    let lumen = TubeLumen::new(&tree).unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(1);
    for _ in 0..2000 {
        let rho: f64 = rng.random_range(0.0..4.0);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let z = rng.random_range(5.0..45.0);
        let p = DVec3::new(rho * phi.cos(), rho * phi.sin(), z);
        let w = lumen.wall(p);
        assert!(
            (w.signed_distance_mm - (rho - r)).abs() < 1e-9,
            "{w:?} at {p}"
        );
        if rho > 1e-6 {
            let radial = DVec3::new(phi.cos(), phi.sin(), 0.0);
            assert!(w.normal.angle_between(radial) < 1e-6);
        }
    }
    // Beyond the end: distance to the end hemisphere.
    let p = DVec3::new(0.3, 0.0, 53.0);
    let w = lumen.wall(p);
    assert!((w.signed_distance_mm - (p.distance(DVec3::new(0.0, 0.0, 50.0)) - r)).abs() < 1e-9);
}

#[test]
fn tapered_straight_tube_is_a_cone_about_its_apex() {
    // Radius 2.0 → 1.0 over 40 mm: the envelope of the swept spheres is the cone with its
    // apex where the radius reaches 0 (z = 80) and half-angle asin(1/40).
    let tree = VesselTree {
        branches: vec![branch(
            "R M1",
            Artery::M1,
            (0..=40).map(|k| DVec3::new(0.0, 0.0, k as f64)).collect(),
            (0..=40).map(|k| 2.0 - k as f64 / 40.0).collect(),
        )],
        joints: vec![],
    };
    let lumen = TubeLumen::new(&tree).unwrap();
    let alpha = (1.0f64 / 40.0).asin();
    let mut rng = ChaCha8Rng::seed_from_u64(2);
    for _ in 0..2000 {
        let rho: f64 = rng.random_range(0.5..4.0);
        let phi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let z: f64 = rng.random_range(5.0..35.0);
        let p = DVec3::new(rho * phi.cos(), rho * phi.sin(), z);
        // Meridian plane: axial z, radial rho; cone line through (80, 0), normal (sin, cos).
        let exact = (z - 80.0) * alpha.sin() + rho * alpha.cos();
        let w = lumen.wall(p);
        assert!(
            (w.signed_distance_mm - exact).abs() < 1e-9,
            "{w:?} vs {exact} at {p}"
        );
        let n = DVec3::new(
            phi.cos() * alpha.cos(),
            phi.sin() * alpha.cos(),
            alpha.sin(),
        );
        assert!(w.normal.angle_between(n) < 1e-6);
    }
}

#[test]
fn curved_tube_is_a_torus_within_the_chord_error() {
    // A quarter torus: centerline a circle of radius 20 mm sampled every 1°, tube radius 2.
    let (big, r) = (20.0, 2.0);
    let pts: Vec<DVec3> = (0..=90)
        .map(|k| {
            let a = (k as f64).to_radians();
            DVec3::new(big * a.cos(), big * a.sin(), 0.0)
        })
        .collect();
    let tree = VesselTree {
        branches: vec![branch("R ICA", Artery::Ica, pts, vec![r; 91])],
        joints: vec![],
    };
    let lumen = TubeLumen::new(&tree).unwrap();
    // The polyline lies inside the circle by at most the sagitta of a 1° chord.
    let sagitta = big * (1.0 - (0.5f64).to_radians().cos());
    let mut rng = ChaCha8Rng::seed_from_u64(3);
    for _ in 0..2000 {
        let a: f64 = rng.random_range(5.0f64..85.0).to_radians();
        let rho: f64 = rng.random_range(0.2..3.5);
        let psi: f64 = rng.random_range(0.0..std::f64::consts::TAU);
        let radial = DVec3::new(a.cos(), a.sin(), 0.0);
        let p = radial * (big + rho * psi.cos()) + DVec3::Z * rho * psi.sin();
        let exact = rho - r;
        let w = lumen.wall(p);
        assert!(
            (w.signed_distance_mm - exact).abs() <= sagitta + 1e-9,
            "{} vs torus {exact} at {p} (sagitta {sagitta})",
            w.signed_distance_mm
        );
    }
}

#[test]
fn bifurcation_is_the_union_of_branches() {
    let tree = realistic_tree();
    let lumen = TubeLumen::new(&tree).unwrap();
    let top = *tree.branches[0].points_mm.last().unwrap();
    // The joint itself is deep inside; points along each child near the joint are inside.
    assert!(lumen.wall(top).signed_distance_mm < -1.5);
    for b in 1..3 {
        for k in [1, 3, 6] {
            let p = tree.branches[b].points_mm[k];
            assert!(lumen.wall(p).signed_distance_mm < -0.9);
        }
    }
    // A point between the two daughters, just outside both: positive, and equal to the
    // distance to whichever is nearer.
    let m1 = TubeLumen::new(&VesselTree {
        branches: vec![tree.branches[1].clone()],
        joints: vec![],
    })
    .unwrap();
    let a1 = TubeLumen::new(&VesselTree {
        branches: vec![tree.branches[2].clone()],
        joints: vec![],
    })
    .unwrap();
    let ica = TubeLumen::new(&VesselTree {
        branches: vec![tree.branches[0].clone()],
        joints: vec![],
    })
    .unwrap();
    let mut rng = ChaCha8Rng::seed_from_u64(9);
    for _ in 0..500 {
        let p = top + random_unit(&mut rng) * rng.random_range(0.0..8.0);
        let u = lumen.wall(p).signed_distance_mm;
        let parts = [
            m1.wall(p).signed_distance_mm,
            a1.wall(p).signed_distance_mm,
            ica.wall(p).signed_distance_mm,
        ];
        let min = parts.iter().copied().fold(f64::INFINITY, f64::min);
        // The PComm is far from the top; the union is the min of the parts.
        assert!((u - min).abs() < 1e-12, "{u} vs parts {parts:?}");
    }
}

#[test]
fn offset_joint_gets_a_connector() {
    // A child whose first point is 3 mm outside its host's axis (beyond the 1 mm host wall):
    // the connector bridges the gap, so the midpoint between the axes is inside.
    let host = branch(
        "R ICA",
        Artery::Ica,
        (0..=20).map(|k| DVec3::new(0.0, 0.0, k as f64)).collect(),
        vec![1.0; 21],
    );
    let child = branch(
        "R M1",
        Artery::M1,
        (0..=10)
            .map(|k| DVec3::new(3.0 + k as f64, 0.0, 10.0))
            .collect(),
        vec![0.8; 11],
    );
    let joined = VesselTree {
        branches: vec![host.clone(), child.clone()],
        joints: vec![Joint {
            branch: 1,
            end: BranchEnd::Start,
            host: 0,
            host_point: 10,
        }],
    };
    let apart = VesselTree {
        branches: vec![host, child],
        joints: vec![],
    };
    let gap = DVec3::new(1.5, 0.0, 10.0);
    assert!(
        TubeLumen::new(&joined)
            .unwrap()
            .wall(gap)
            .signed_distance_mm
            < -0.7
    );
    assert!(TubeLumen::new(&apart).unwrap().wall(gap).signed_distance_mm > 0.0);
}

#[test]
fn nearest_centerline_matches_brute_force() {
    let tree = realistic_tree();
    let lumen = TubeLumen::new(&tree).unwrap();
    let index: &CenterlineIndex = lumen.centerline_index();
    let arcs: Vec<Vec<f64>> = tree.branches.iter().map(|b| b.arc_lengths_mm()).collect();
    let mut points = near_wall_points(&tree, 3000, 1.0, 8);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    points.extend((0..100).map(|_| random_unit(&mut rng) * 200.0));
    for p in points {
        let fast = lumen.nearest_centerline(p);
        let slow = index.nearest_brute_force(p);
        assert_eq!(fast, slow, "at {p}");
        // Independent: the distance is the minimum over all segments, computed here.
        let mut best = f64::INFINITY;
        for b in &tree.branches {
            for w in b.points_mm.windows(2) {
                let d = w[1] - w[0];
                let t = ((p - w[0]).dot(d) / d.length_squared()).clamp(0.0, 1.0);
                best = best.min(p.distance(w[0] + d * t));
            }
        }
        assert!((fast.distance_mm - best).abs() < 1e-9);
        assert!((fast.point_mm.distance(p) - fast.distance_mm).abs() < 1e-9);
        // The arc length points at the same place on the branch.
        let b = &tree.branches[fast.branch];
        assert!(fast.arc_mm >= 0.0 && fast.arc_mm <= arcs[fast.branch].last().unwrap() + 1e-9);
        assert!(b.sample(fast.arc_mm).0.distance(fast.point_mm) < 1e-9);
    }
}

#[test]
fn bad_trees_are_errors_and_bad_points_are_nan() {
    assert!(TubeLumen::new(&VesselTree::default()).is_err());
    let one_point = VesselTree {
        branches: vec![branch("a", Artery::Ica, vec![DVec3::ZERO], vec![1.0])],
        joints: vec![],
    };
    assert!(TubeLumen::new(&one_point).is_err());
    let zero_radius = VesselTree {
        branches: vec![branch(
            "a",
            Artery::Ica,
            vec![DVec3::ZERO, DVec3::Z],
            vec![1.0, 0.0],
        )],
        joints: vec![],
    };
    assert!(TubeLumen::new(&zero_radius).is_err());
    let nan_point = VesselTree {
        branches: vec![branch(
            "a",
            Artery::Ica,
            vec![DVec3::ZERO, DVec3::NAN],
            vec![1.0, 1.0],
        )],
        joints: vec![],
    };
    assert!(TubeLumen::new(&nan_point).is_err());
    let mut bad_joint = realistic_tree();
    bad_joint.joints[0].host_point = 10_000;
    assert!(TubeLumen::new(&bad_joint).is_err());
    assert!(brute_force_wall(&bad_joint, DVec3::ZERO).is_err());
    let tree = realistic_tree();
    assert!(TubeLumen::with_params(
        &tree,
        TubeLumenParams {
            cell_mm: 0.0,
            margin_mm: 1.0
        }
    )
    .is_err());
    assert!(TubeLumen::with_params(
        &tree,
        TubeLumenParams {
            cell_mm: 1.0,
            margin_mm: f64::NAN
        }
    )
    .is_err());
    let lumen = TubeLumen::new(&tree).unwrap();
    let w = lumen.wall(DVec3::new(f64::NAN, 0.0, 0.0));
    assert!(w.signed_distance_mm.is_nan());
    assert!(lumen.nearest_centerline(DVec3::NAN).distance_mm.is_nan());
    // A huge tree (metres mistaken for mm) still builds, with bigger cells, and is exact.
    let mut huge = realistic_tree();
    for b in &mut huge.branches {
        for p in &mut b.points_mm {
            *p *= 1000.0;
        }
    }
    let lumen = TubeLumen::new(&huge).unwrap();
    assert!(lumen.cell_mm() > 1.0);
    let p = huge.branches[0].points_mm[100] + DVec3::X * 2.0;
    assert_eq!(lumen.wall(p), brute_force_wall(&huge, p).unwrap());
}

#[test]
fn same_tree_same_answers() {
    let tree = realistic_tree();
    let a = TubeLumen::new(&tree).unwrap();
    let b = TubeLumen::new(&tree).unwrap();
    for p in near_wall_points(&tree, 500, 1.0, 77) {
        assert_eq!(a.wall(p), b.wall(p));
        assert_eq!(a.nearest_centerline(p), b.nearest_centerline(p));
    }
    assert_eq!(a.grid_stats(), b.grid_stats());
}

#[test]
fn builtin_case_matches_brute_force() {
    let case = anatomy::builtin_case("vasc01").unwrap();
    let tree = &case.tree;
    let lumen = TubeLumen::new(tree).unwrap();
    let index = lumen.centerline_index();
    for p in near_wall_points(tree, 1500, 1.0, 21) {
        let fast = lumen.wall(p);
        let slow = brute_force_wall(tree, p).unwrap();
        assert!((fast.signed_distance_mm - slow.signed_distance_mm).abs() <= 0.01);
        assert_eq!(fast, slow, "at {p}");
        assert_eq!(lumen.nearest_centerline(p), index.nearest_brute_force(p));
    }
    // The insertion points and targets lie on centerlines, well inside the lumen.
    for ins in &case.insertions {
        let w = lumen.wall(ins.point_mm);
        assert!(
            w.signed_distance_mm < -0.3,
            "insertion {:?}: {w:?}",
            ins.side
        );
        let c = lumen.nearest_centerline(ins.point_mm);
        assert!(c.distance_mm < 1e-6 && c.branch == ins.branch);
        assert!((c.arc_mm - ins.arc_mm).abs() < 1e-6);
    }
    for t in &case.targets {
        assert!(lumen.wall(t.point_mm).signed_distance_mm < -0.2);
    }
}
