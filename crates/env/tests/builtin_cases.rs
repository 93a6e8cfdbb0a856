//! The task on the built-in cases: every case and side can host it, the route runs ICA → M1
//! (or on into an M2 trunk where the M1 is short),
//! observations are not clipped even under the largest augmentation, and augmentation moves
//! the insertion point and targets with the case.

use std::sync::Arc;

use anatomy::{builtin_case, scale, Artery, Side, BUILTIN_NAMES};
use env::{
    CaseSet, Centerlines, Course, Env, EnvParams, ObsFrame, ProjectionParams, StubParams, StubSim,
    OBS_TARGET,
};

#[test]
fn every_builtin_case_and_side_routes_from_its_ica_to_its_mca() {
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
                // The MCA set: along the M1, continuing into an M2 trunk where the M1 is too
                // short for ten targets clear of other lumens (anatomy::targets).
                assert!(
                    matches!(end.artery, Artery::M1 | Artery::M2) && end.side == Some(side),
                    "{name} {side:?}: route ends in {:?}",
                    (end.artery, end.side)
                );
                let l = c.path_length_mm(&cl.nearest(ins.point_mm));
                // Longer than the straight line, and not shrinking along the set (two targets
                // in the two M2 trunks may share a path distance).
                assert!(l > ins.point_mm.distance(t.point_mm), "{name} {side:?}");
                assert!(
                    l >= last,
                    "{name} {side:?}: targets are ordered by path distance ({l} after {last})"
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

/// An independent, brute-force reading of a tree's centerline graph for the cross-check:
/// every centerline point a node, edges along each branch and at each joint, distances by
/// Bellman–Ford (relax every edge until nothing changes), nearest points by scanning every
/// segment. Shares no code with anatomy's `PathGraph`/`DistanceField`/grid index.
struct Reference {
    /// Per branch: its nodes' global index offset, points and arc lengths.
    offsets: Vec<usize>,
    points: Vec<Vec<glam::DVec3>>,
    arcs: Vec<Vec<f64>>,
    edges: Vec<(usize, usize, f64)>,
}

impl Reference {
    fn new(tree: &anatomy::VesselTree) -> Self {
        let (mut offsets, mut points, mut arcs, mut edges) = (vec![], vec![], vec![], vec![]);
        let mut n = 0;
        for b in &tree.branches {
            offsets.push(n);
            let mut s = vec![0.0];
            for w in b.points_mm.windows(2) {
                let d = w[0].distance(w[1]);
                edges.push((n + s.len() - 1, n + s.len(), d));
                s.push(s.last().unwrap() + d);
            }
            n += b.points_mm.len();
            points.push(b.points_mm.clone());
            arcs.push(s);
        }
        for j in &tree.joints {
            let end = match j.end {
                anatomy::BranchEnd::Start => 0,
                anatomy::BranchEnd::End => points[j.branch].len() - 1,
            };
            let d = points[j.branch][end].distance(points[j.host][j.host_point]);
            edges.push((offsets[j.branch] + end, offsets[j.host] + j.host_point, d));
        }
        Reference {
            offsets,
            points,
            arcs,
            edges,
        }
    }

    fn node_count(&self) -> usize {
        self.offsets.last().unwrap() + self.points.last().unwrap().len()
    }

    /// Bellman–Ford from `sources` (node, initial distance).
    fn distances(&self, sources: &[(usize, f64)]) -> Vec<f64> {
        let mut d = vec![f64::INFINITY; self.node_count()];
        for &(s, d0) in sources {
            d[s] = d[s].min(d0);
        }
        loop {
            let mut changed = false;
            for &(a, b, w) in &self.edges {
                for (u, v) in [(a, b), (b, a)] {
                    if d[u] + w < d[v] - 1e-12 {
                        d[v] = d[u] + w;
                        changed = true;
                    }
                }
            }
            if !changed {
                return d;
            }
        }
    }

    /// Both ways into the graph from arc `arc` of `branch`: (node, distance), and the segment.
    fn seeds(&self, branch: usize, arc: f64) -> ([(usize, f64); 2], usize) {
        let s = &self.arcs[branch];
        let k = (0..s.len() - 1)
            .find(|&k| arc <= s[k + 1])
            .unwrap_or(s.len() - 2);
        let o = self.offsets[branch];
        ([(o + k, arc - s[k]), (o + k + 1, s[k + 1] - arc)], k)
    }

    /// The distance from a location to the sources of `field`.
    fn at(&self, field: &[f64], branch: usize, arc: f64) -> f64 {
        let (seeds, _) = self.seeds(branch, arc);
        seeds
            .iter()
            .map(|&(n, d)| field[n] + d)
            .fold(f64::INFINITY, f64::min)
    }

    /// Nearest centerline point by scanning every segment: (branch, arc, distance).
    fn nearest(&self, p: glam::DVec3) -> (usize, f64, f64) {
        let mut best = (0, 0.0, f64::INFINITY);
        for (b, pts) in self.points.iter().enumerate() {
            for k in 0..pts.len() - 1 {
                let (a, ab) = (pts[k], pts[k + 1] - pts[k]);
                let t = if ab.length_squared() > 0.0 {
                    ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0)
                } else {
                    0.0
                };
                let d = p.distance(a + t * ab);
                if d < best.2 {
                    best = (b, self.arcs[b][k] + t * ab.length(), d);
                }
            }
        }
        best
    }
}

#[test]
fn grid_queries_and_distance_fields_agree_with_a_brute_force_reference() {
    use rand::{RngExt, SeedableRng};
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
    for name in ["vasc01", "vasc07", "vasc12"] {
        let case = builtin_case(name).unwrap();
        let cl = Centerlines::new(&case).unwrap();
        let reference = Reference::new(&case.tree);
        for side in Side::BOTH {
            let ins = case.insertion(side).unwrap();
            let t = case.targets_on(side)[rng.random_range(0..10)];
            let course = Course::new(&cl, ins, t);
            let (seeds, seg) = reference.seeds(t.branch, t.arc_mm);
            let to_target = reference.distances(&seeds);
            let route_nodes: Vec<(usize, f64)> = course
                .route_branches()
                .iter()
                .flat_map(|&b| {
                    let o = reference.offsets[b];
                    (o..o + reference.points[b].len()).map(|n| (n, 0.0))
                })
                .collect();
            let off_route = reference.distances(&route_nodes);
            // The route is as long as the shortest path from the insertion point.
            let route_len: f64 = course
                .route_mm()
                .windows(2)
                .map(|w| w[0].distance(w[1]))
                .sum();
            let r = reference.at(&to_target, ins.branch, ins.arc_mm);
            assert!(
                (route_len - r).abs() < 1e-6,
                "{name}: route {route_len} vs {r}"
            );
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
                let (_, _, slow_mm) = reference.nearest(p);
                assert!((fast.distance_mm - slow_mm).abs() < 1e-9, "{name}");
                let a = course.path_length_mm(&fast);
                let mut r = reference.at(&to_target, fast.branch, fast.arc_mm);
                if fast.branch == t.branch && reference.seeds(fast.branch, fast.arc_mm).1 == seg {
                    r = r.min((fast.arc_mm - t.arc_mm).abs());
                }
                assert!((a - r).abs() < 1e-6, "{name}: field {a} vs reference {r}");
                let on_route = course.route_branches().contains(&fast.branch);
                let off = course.distance_off_route_mm(&fast);
                let r = if on_route {
                    0.0
                } else {
                    reference.at(&off_route, fast.branch, fast.arc_mm)
                };
                assert!(
                    (off - r).abs() < 1e-6,
                    "{name}: off route {off} vs reference {r}"
                );
            }
        }
    }
}
