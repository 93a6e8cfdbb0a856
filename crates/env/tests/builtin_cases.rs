//! The task on the built-in cases: every case and side can host it, the route runs ICA → M1,
//! observations are not clipped even under the largest augmentation, and augmentation moves
//! the insertion point and targets with the case.

use std::sync::Arc;

use anatomy::{builtin_case, scale, Artery, Side, BUILTIN_NAMES};
use env::{
    CaseSet, Centerlines, Course, Env, EnvParams, ObsFrame, ProjectionParams, StubParams, StubSim,
    OBS_TARGET,
};

#[test]
fn every_builtin_case_and_side_routes_from_its_ica_to_its_m1() {
    for name in BUILTIN_NAMES {
        let case = builtin_case(name).unwrap();
        let cl = Centerlines::new(&case).unwrap();
        for side in Side::BOTH {
            let ins = case.insertion(side).unwrap();
            let targets = case.targets_on(side);
            assert_eq!(targets.len(), 10, "{name} {side:?}");
            let mut last = 0.0;
            for t in &targets {
                let c = Course::new(&cl, ins, t);
                let rb = c.route_branches();
                let first = &case.tree.branches[rb[0]].label;
                let end = &case.tree.branches[*rb.last().unwrap()].label;
                assert_eq!(
                    (first.artery, first.side),
                    (Artery::Ica, Some(side)),
                    "{name}"
                );
                assert_eq!((end.artery, end.side), (Artery::M1, Some(side)), "{name}");
                let l = c.path_length_mm(&cl.nearest(ins.point_mm));
                // Longer than the straight line, and growing along the M1.
                assert!(l > ins.point_mm.distance(t.point_mm), "{name} {side:?}");
                assert!(
                    l > last,
                    "{name} {side:?}: targets are ordered along the M1"
                );
                last = l;
                // The A1 leaves the route at the terminus, the last side branch before the M1.
                let a1 = c
                    .side_branches()
                    .iter()
                    .filter(|sb| case.tree.branches[sb.branch].label.artery == Artery::A1)
                    .count();
                assert_eq!(a1, 1, "{name} {side:?}");
                let route_len: f64 = c.route_mm().windows(2).map(|w| w[0].distance(w[1])).sum();
                assert!(
                    (route_len - l).abs() < 1e-6,
                    "{name}: route {route_len} vs {l}"
                );
            }
        }
    }
}

#[test]
fn targets_stay_inside_the_observation_range_under_the_largest_augmentation() {
    let p = EnvParams::default();
    let proj = ProjectionParams::anterior_posterior();
    for name in BUILTIN_NAMES {
        let base = builtin_case(name).unwrap();
        for (h, w) in [(1.0, 1.0), (1.3, 1.3), (0.7, 0.7)] {
            let case = scale(&base, h, w).unwrap();
            for side in Side::BOTH {
                let ins = case.insertion(side).unwrap();
                let frame = ObsFrame::new(ins.point_mm, &proj, p.position_scale_mm);
                for t in case.targets_on(side) {
                    let q = frame.normalise(proj.project(t.point_mm));
                    assert!(
                        q[0].abs() < 0.9 && q[1].abs() < 0.9,
                        "{name} {h}/{w}: {q:?}"
                    );
                }
            }
        }
    }
}

#[test]
fn augmented_resets_scale_the_case_and_stay_reproducible() {
    let p = EnvParams {
        cases: vec!["vasc03".into()],
        ..EnvParams::experiment2_train()
    };
    let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
    let mut env = Env::new(
        p.clone(),
        cases.clone(),
        StubSim::new(StubParams::default()),
    )
    .unwrap();
    let base = builtin_case("vasc03").unwrap();
    let mut seen = Vec::new();
    for seed in 0..3 {
        let (obs, info) = env.reset(Some(seed)).unwrap();
        let s = info.spec;
        assert!((0.7..=1.3).contains(&s.height_scale) && (0.7..=1.3).contains(&s.width_scale));
        let scaled = scale(&base, s.height_scale, s.width_scale).unwrap();
        let t = scaled.targets_on(s.side)[s.target_index];
        assert_eq!(info.target_mm, t.point_mm);
        assert_eq!(
            info.insertion_mm,
            scaled.insertion(s.side).unwrap().point_mm
        );
        let cd = env.case_data().unwrap();
        assert_eq!(cd.case.tree, scaled.tree);
        // The same seed in a fresh env gives the same episode.
        let mut again = Env::new(
            p.clone(),
            cases.clone(),
            StubSim::new(StubParams::default()),
        )
        .unwrap();
        let (obs2, info2) = again.reset(Some(seed)).unwrap();
        assert_eq!((obs, &info), (obs2, &info2));
        assert!(
            obs[OBS_TARGET + 1] > 0.2,
            "the target is well above the insertion point"
        );
        seen.push((s.height_scale * 1e6) as i64);
    }
    seen.sort_unstable();
    seen.dedup();
    assert_eq!(seen.len(), 3, "different seeds, different scales");
}

#[test]
fn grid_queries_and_distance_field_agree_with_the_reference_implementations() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for name in ["vasc01", "vasc07", "vasc12"] {
        let case = builtin_case(name).unwrap();
        let cl = Centerlines::new(&case).unwrap();
        for side in Side::BOTH {
            let ins = case.insertion(side).unwrap();
            let t = case.targets_on(side)[rng.random_range(0..10)];
            let course = Course::new(&cl, ins, t);
            for _ in 0..200 {
                // A random point within 3 mm of a random centerline point.
                let b = &case.tree.branches[rng.random_range(0..case.tree.branches.len())];
                let c = b.points_mm[rng.random_range(0..b.points_mm.len())];
                let off = glam::DVec3::new(
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                    rng.random_range(-3.0..3.0),
                );
                let p = c + off;
                let fast = cl.nearest(p);
                let slow = cl.nearest_brute_force(p);
                assert!((fast.distance_mm - slow.distance_mm).abs() < 1e-9, "{name}");
                let a = course.path_length_mm(&fast);
                let r = course.path_length_reference_mm(&cl, &fast);
                assert!((a - r).abs() < 1e-6, "{name}: field {a} vs reference {r}");
            }
        }
    }
}
