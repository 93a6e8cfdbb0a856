//! Shortest centerline paths and distance fields on hand-built trees.

mod lumen_fixtures;

use anatomy::{
    Artery, BranchEnd, CenterlineLocation, DistanceField, Joint, PathGraph, TubeLumen, VesselTree,
};
use glam::DVec3;
use lumen_fixtures::{branch, near_wall_points, realistic_tree};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

fn loc(tree: &VesselTree, b: usize, arc: f64) -> CenterlineLocation {
    CenterlineLocation::on_branch(tree, b, arc).unwrap()
}

fn joint(branch: usize, end: BranchEnd, host: usize, host_point: usize) -> Joint {
    Joint {
        branch,
        end,
        host,
        host_point,
    }
}

/// A loop like the Circle of Willis between two hubs A = (0,0,0) and B = (10,0,0):
/// - branch 0 "trunk": (0,0,-20) → A, 2 points;
/// - branch 1 "short way, many hops": A → B through 9 points on a shallow arc (length ≈ 10.2);
/// - branch 2 "long way, few hops": A → (5,0,12) → B, 3 points (length 2·13 = 26);
/// - branch 3 "exit": B → (10,0,20) (2 points), attached at B to branch 2's end.
///
/// The fewest-hops route from the trunk to the exit uses branch 2 (3 points); the metrically
/// shortest uses branch 1.
fn loop_tree() -> VesselTree {
    let arc: Vec<DVec3> = (0..9)
        .map(|k| {
            let t = k as f64 / 8.0;
            DVec3::new(10.0 * t, 0.0, 2.0 * (std::f64::consts::PI * t).sin())
        })
        .collect();
    VesselTree {
        branches: vec![
            branch(
                "trunk",
                Artery::Ica,
                vec![DVec3::new(0.0, 0.0, -20.0), DVec3::ZERO],
                vec![2.0; 2],
            ),
            branch("short", Artery::PComm, arc, vec![1.0; 9]),
            branch(
                "long",
                Artery::A1,
                vec![
                    DVec3::ZERO,
                    DVec3::new(5.0, 0.0, 12.0),
                    DVec3::new(10.0, 0.0, 0.0),
                ],
                vec![1.0; 3],
            ),
            branch(
                "exit",
                Artery::M1,
                vec![DVec3::new(10.0, 0.0, 0.0), DVec3::new(10.0, 0.0, 20.0)],
                vec![1.5; 2],
            ),
        ],
        joints: vec![
            joint(1, BranchEnd::Start, 0, 1),
            joint(2, BranchEnd::Start, 0, 1),
            joint(1, BranchEnd::End, 2, 2),
            joint(3, BranchEnd::Start, 2, 2),
        ],
    }
}

fn polyline_length(p: &[DVec3]) -> f64 {
    p.windows(2).map(|w| w[0].distance(w[1])).sum()
}

#[test]
fn metric_shortest_path_takes_the_many_hop_short_way() {
    let tree = loop_tree();
    let g = PathGraph::new(&tree).unwrap();
    let from = loc(&tree, 0, 5.0); // 15 mm below A
    let to = loc(&tree, 3, 7.0); // 7 mm above B
    let path = g.shortest_path(&from, &to).unwrap();
    let short_len = tree.branches[1].length_mm();
    // Hand sum: 15 (trunk) + the arc's chords + 7 (exit).
    let chords: f64 = tree.branches[1]
        .points_mm
        .windows(2)
        .map(|w| w[0].distance(w[1]))
        .sum();
    assert!((chords - short_len).abs() < 1e-12);
    assert!(short_len > 10.0 && short_len < 11.5);
    let expected = 15.0 + chords + 7.0;
    assert!(
        (path.length_mm - expected).abs() < 1e-9,
        "{} vs {expected}",
        path.length_mm
    );
    // The long way would be 15 + 26 + 7 = 48 mm.
    assert!(path.length_mm < 48.0 - 10.0);
    // The path passes through the arc's middle point, not the long way's apex.
    assert!(path
        .points_mm
        .iter()
        .any(|p| p.distance(tree.branches[1].points_mm[4]) < 1e-12));
    assert!(path
        .points_mm
        .iter()
        .all(|p| p.distance(DVec3::new(5.0, 0.0, 12.0)) > 1.0));
    assert!((polyline_length(&path.points_mm) - path.length_mm).abs() < 1e-9);
    assert_eq!(path.points_mm[0], from.point_mm);
    assert_eq!(*path.points_mm.last().unwrap(), to.point_mm);
    // Symmetric.
    let back = g.shortest_path(&to, &from).unwrap();
    assert!((back.length_mm - path.length_mm).abs() < 1e-9);
}

#[test]
fn a_point_on_the_long_way_uses_it() {
    let tree = loop_tree();
    let g = PathGraph::new(&tree).unwrap();
    // 3 mm past the apex of the long way, towards B: the nearer hub is B via the rest of the
    // long way (13 − 3 = 10 mm), then 7 mm up the exit.
    let at = loc(&tree, 2, 13.0 + 3.0);
    let to = loc(&tree, 3, 7.0);
    let p = g.shortest_path(&at, &to).unwrap();
    assert!((p.length_mm - (10.0 + 7.0)).abs() < 1e-9, "{}", p.length_mm);
    // From 3 mm before the apex (10 from A): A is 10 away, B is 16 away; to reach the trunk
    // it goes back through A.
    let at = loc(&tree, 2, 10.0);
    let trunk = loc(&tree, 0, 0.0);
    let p = g.shortest_path(&at, &trunk).unwrap();
    assert!((p.length_mm - (10.0 + 20.0)).abs() < 1e-9);
}

#[test]
fn same_segment_needs_no_detour() {
    let tree = loop_tree();
    let g = PathGraph::new(&tree).unwrap();
    let (a, b) = (loc(&tree, 3, 4.0), loc(&tree, 3, 11.5));
    let p = g.shortest_path(&a, &b).unwrap();
    assert!((p.length_mm - 7.5).abs() < 1e-12);
    assert_eq!(p.points_mm, vec![a.point_mm, b.point_mm]);
    let p = g.shortest_path(&a, &a).unwrap();
    assert_eq!(p.length_mm, 0.0);
    assert_eq!(p.points_mm.len(), 1);
    // Same branch, different segments: along the branch.
    let (a, b) = (loc(&tree, 1, 0.5), loc(&tree, 1, 7.0));
    let p = g.shortest_path(&a, &b).unwrap();
    assert!((p.length_mm - 6.5).abs() < 1e-9);
}

#[test]
fn a_short_cut_through_another_branch_beats_the_same_branch() {
    // A hairpin branch whose ends are joined by a 1 mm bridge: going around is 40 mm,
    // across the bridge 1 mm (+ the pieces to its ends).
    let hair: Vec<DVec3> = vec![
        DVec3::ZERO,
        DVec3::new(0.0, 0.0, 10.0),
        DVec3::new(0.0, 10.0, 10.0),
        DVec3::new(0.0, 10.0, 0.0),
        DVec3::new(0.0, 1.0, 0.0),
    ];
    let tree = VesselTree {
        branches: vec![
            branch("hair", Artery::Ica, hair, vec![1.0; 5]),
            branch(
                "bridge",
                Artery::AComm,
                vec![DVec3::ZERO, DVec3::new(0.0, 1.0, 0.0)],
                vec![0.5; 2],
            ),
        ],
        joints: vec![
            joint(1, BranchEnd::Start, 0, 0),
            joint(1, BranchEnd::End, 0, 4),
        ],
    };
    let g = PathGraph::new(&tree).unwrap();
    let (a, b) = (loc(&tree, 0, 2.0), loc(&tree, 0, 37.0));
    let p = g.shortest_path(&a, &b).unwrap();
    // 2 back to the start, 1 across, 2 up the last segment (39 − 37).
    assert!((p.length_mm - 5.0).abs() < 1e-9, "{}", p.length_mm);
    let f = DistanceField::to_target(&g, &b).unwrap();
    assert!((f.distance_mm(&a) - 5.0).abs() < 1e-9);
}

#[test]
fn distance_field_agrees_with_shortest_path() {
    for tree in [loop_tree(), realistic_tree()] {
        let g = PathGraph::new(&tree).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let lengths: Vec<f64> = tree.branches.iter().map(|b| b.length_mm()).collect();
        let random_loc = |rng: &mut ChaCha8Rng| {
            let b = rng.random_range(0..tree.branches.len());
            loc(&tree, b, rng.random_range(0.0..=lengths[b]))
        };
        for _ in 0..20 {
            let target = random_loc(&mut rng);
            let field = DistanceField::to_target(&g, &target).unwrap();
            assert!(field.distance_mm(&target).abs() < 1e-12);
            for _ in 0..50 {
                let at = random_loc(&mut rng);
                let path = g.shortest_path(&at, &target).unwrap();
                assert!(
                    (field.distance_mm(&at) - path.length_mm).abs() < 1e-9,
                    "field {} vs path {}",
                    field.distance_mm(&at),
                    path.length_mm
                );
                assert!((polyline_length(&path.points_mm) - path.length_mm).abs() < 1e-9);
                // Never shorter than the straight line.
                assert!(path.length_mm >= at.point_mm.distance(target.point_mm) - 1e-9);
            }
            // Locations on the target's own segment, both sides.
            let t = target.arc_mm;
            for d in [-0.2, -0.01, 0.0, 0.01, 0.2] {
                let at = loc(&tree, target.branch, t + d);
                let path = g.shortest_path(&at, &target).unwrap();
                assert!((field.distance_mm(&at) - path.length_mm).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn field_from_nearest_centerline_of_points() {
    // The reward's use: a tip position → its centerline location → the distance to target.
    let tree = realistic_tree();
    let lumen = TubeLumen::new(&tree).unwrap();
    let g = PathGraph::new(&tree).unwrap();
    let target = loc(&tree, 1, 0.8 * tree.branches[1].length_mm());
    let field = DistanceField::to_target(&g, &target).unwrap();
    for p in near_wall_points(&tree, 300, 0.5, 5) {
        let at = lumen.nearest_centerline(p);
        let d = field.distance_mm(&at);
        let path = g.shortest_path(&at, &target).unwrap();
        assert!((d - path.length_mm).abs() < 1e-9);
    }
}

#[test]
fn disconnected_and_bad_input() {
    let mut tree = loop_tree();
    tree.joints.retain(|j| j.branch != 3);
    let g = PathGraph::new(&tree).unwrap();
    let (a, b) = (loc(&tree, 0, 1.0), loc(&tree, 3, 1.0));
    assert!(g.shortest_path(&a, &b).is_none());
    let f = DistanceField::to_target(&g, &b).unwrap();
    assert_eq!(f.distance_mm(&a), f64::INFINITY);
    // Bad locations.
    let mut bad = a;
    bad.branch = 99;
    assert!(g.shortest_path(&bad, &a).is_none());
    assert!(DistanceField::to_target(&g, &bad).is_none());
    assert_eq!(f.distance_mm(&bad), f64::INFINITY);
    let mut nan = a;
    nan.arc_mm = f64::NAN;
    assert!(g.shortest_path(&a, &nan).is_none());
    // Arc lengths beyond the branch are clamped.
    let mut beyond = a;
    beyond.arc_mm = 1e6;
    let end = loc(&tree, 0, 20.0);
    assert_eq!(
        g.shortest_path(&a, &beyond).unwrap().length_mm,
        g.shortest_path(&a, &end).unwrap().length_mm
    );
    // Bad trees.
    assert!(PathGraph::new(&VesselTree::default()).is_err());
    let mut t = loop_tree();
    t.branches[0].points_mm.truncate(1);
    assert!(PathGraph::new(&t).is_err());
    let mut t = loop_tree();
    t.joints[0].host_point = 50;
    assert!(PathGraph::new(&t).is_err());
    assert!(CenterlineLocation::on_branch(&t, 9, 0.0).is_none());
}

#[test]
fn deterministic() {
    let tree = realistic_tree();
    let (g1, g2) = (
        PathGraph::new(&tree).unwrap(),
        PathGraph::new(&tree).unwrap(),
    );
    let (a, b) = (loc(&tree, 3, 5.0), loc(&tree, 2, 9.0));
    assert_eq!(g1.shortest_path(&a, &b), g2.shortest_path(&a, &b));
    assert_eq!(
        g1.node_count(),
        tree.branches.iter().map(|b| b.len()).sum::<usize>()
    );
}

#[test]
fn builtin_case_insertion_to_targets() {
    let case = anatomy::builtin_case("vasc01").unwrap();
    let tree = &case.tree;
    let g = PathGraph::new(tree).unwrap();
    for side in case.navigable_sides() {
        let ins = case.insertion(side).unwrap();
        let from = loc(tree, ins.branch, ins.arc_mm);
        let mut last = 0.0;
        for t in case.targets_on(side) {
            let to = loc(tree, t.branch, t.arc_mm);
            let path = g.shortest_path(&from, &to).unwrap();
            // At least the straight line; and the targets lie in order along the M1, so
            // their path lengths from the insertion grow.
            assert!(path.length_mm >= from.point_mm.distance(to.point_mm) - 1e-9);
            assert!(path.length_mm > last);
            last = path.length_mm;
            let field = DistanceField::to_target(&g, &to).unwrap();
            assert!((field.distance_mm(&from) - path.length_mm).abs() < 1e-9);
            // The path runs up the ICA of that side: it passes its last point (the terminus).
            let ica = &tree.branches[ins.branch];
            let terminus = *ica.points_mm.last().unwrap();
            assert!(path.points_mm.iter().any(|p| p.distance(terminus) < 1e-9));
        }
    }
}
