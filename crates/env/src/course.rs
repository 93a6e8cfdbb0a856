//! Where a point is on the centerlines, and how far it is from the target along them.
//!
//! Why the env needs this: R1's path length, the wrong-branch flag and the dead-end
//! truncation are all questions about the centerline graph, asked once per step for the
//! guidewire (and catheter) tip. [`Centerlines`] is built once per case; a [`Course`] is
//! built once per episode (shortest distances from every centerline node to the target,
//! and the route from the insertion point to it).
//!
//! The wall and nearest-centerline queries are anatomy's [`CaseLumen`] (grid-indexed, O(1));
//! the per-step path length is anatomy's [`DistanceField`]. The route, the off-route
//! distances behind the wrong-branch flag and the dead ends come from a second, independent
//! Dijkstra here (the tests check that both give the same distances).

use std::cmp::Ordering;
use std::collections::BinaryHeap;

use anatomy::{
    BranchEnd, BranchId, Case, CaseLumen, DistanceField, Insertion, Lumen, PathGraph, Target,
    WallSample,
};
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// A point's nearest place on the centerlines.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CenterlineLocation {
    /// The branch.
    pub branch: BranchId,
    /// Segment index within the branch (between points `segment` and `segment + 1`).
    pub segment: usize,
    /// Fraction along that segment, 0–1.
    pub t: f64,
    /// Arc length from the branch's first point, mm.
    pub arc_mm: f64,
    /// The nearest centerline point, mm.
    pub point_mm: DVec3,
    /// Distance from the query point to it, mm.
    pub distance_mm: f64,
    /// Interpolated lumen radius there, mm.
    pub radius_mm: f64,
}

#[derive(Clone, Debug)]
struct BranchGeom {
    points_mm: Vec<DVec3>,
    radii_mm: Vec<f64>,
    arcs_mm: Vec<f64>,
}

/// A case's lumen and centerline graph, indexed for wall, nearest-point and path queries.
#[derive(Clone, Debug)]
pub struct Centerlines {
    lumen: CaseLumen,
    graph: PathGraph,
    branches: Vec<BranchGeom>,
    node_offset: Vec<usize>,
    adjacency: Vec<Vec<(usize, f64)>>,
    free_ends: Vec<(BranchId, BranchEnd)>,
    /// Joints as (child branch, child end's point index, host branch, host point index).
    joints: Vec<(BranchId, usize, BranchId, usize)>,
}

#[derive(Clone, Copy, PartialEq)]
struct Queued(f64, usize);
impl Eq for Queued {}
impl Ord for Queued {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then(o.1.cmp(&self.1))
    }
}
impl PartialOrd for Queued {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}

fn to_anatomy(l: &CenterlineLocation) -> anatomy::CenterlineLocation {
    anatomy::CenterlineLocation {
        branch: l.branch,
        arc_mm: l.arc_mm,
        point_mm: l.point_mm,
        distance_mm: l.distance_mm,
    }
}

fn closest_on_segment(p: DVec3, a: DVec3, b: DVec3) -> (f64, DVec3) {
    let ab = b - a;
    let t = ((p - a).dot(ab) / ab.length_squared()).clamp(0.0, 1.0);
    (t, a + t * ab)
}

impl Centerlines {
    /// Index a (validated) case.
    pub fn new(case: &Case) -> crate::Result<Self> {
        let tree = &case.tree;
        let lumen = CaseLumen::new(case)?;
        let graph = PathGraph::new(tree)?;
        let mut branches = Vec::with_capacity(tree.branches.len());
        let mut node_offset = Vec::with_capacity(tree.branches.len());
        let mut n = 0;
        for b in &tree.branches {
            node_offset.push(n);
            n += b.points_mm.len();
            branches.push(BranchGeom {
                points_mm: b.points_mm.clone(),
                radii_mm: b.radii_mm.clone(),
                arcs_mm: b.arc_lengths_mm(),
            });
        }
        let mut adjacency = vec![Vec::new(); n];
        let mut link = |a: usize, b: usize, w: f64| {
            adjacency[a].push((b, w));
            adjacency[b].push((a, w));
        };
        for (bi, g) in branches.iter().enumerate() {
            for i in 1..g.points_mm.len() {
                let w = g.arcs_mm[i] - g.arcs_mm[i - 1];
                link(node_offset[bi] + i - 1, node_offset[bi] + i, w);
            }
        }
        let end_index = |bi: usize, e: BranchEnd| match e {
            BranchEnd::Start => 0,
            BranchEnd::End => branches[bi].points_mm.len() - 1,
        };
        let mut joints = Vec::with_capacity(tree.joints.len());
        for j in &tree.joints {
            let ci = end_index(j.branch, j.end);
            joints.push((j.branch, ci, j.host, j.host_point));
            let a = node_offset[j.branch] + ci;
            let b = node_offset[j.host] + j.host_point;
            let w =
                branches[j.branch].points_mm[ci].distance(branches[j.host].points_mm[j.host_point]);
            link(a, b, w);
        }
        let mut free_ends = Vec::new();
        for bi in 0..branches.len() {
            for e in [BranchEnd::Start, BranchEnd::End] {
                let idx = end_index(bi, e);
                let joined = tree.joints.iter().any(|j| {
                    (j.branch == bi && j.end == e) || (j.host == bi && j.host_point == idx)
                });
                if !joined {
                    free_ends.push((bi, e));
                }
            }
        }
        Ok(Centerlines {
            lumen,
            graph,
            branches,
            node_offset,
            adjacency,
            free_ends,
            joints,
        })
    }

    /// The lumen (wall queries for the simulator).
    pub fn lumen(&self) -> &CaseLumen {
        &self.lumen
    }

    fn node_count(&self) -> usize {
        self.adjacency.len()
    }

    fn length_mm(&self, b: BranchId) -> f64 {
        *self.branches[b].arcs_mm.last().unwrap_or(&0.0)
    }

    fn location_on(&self, b: BranchId, seg: usize, t: f64, p: DVec3) -> CenterlineLocation {
        let g = &self.branches[b];
        let point = g.points_mm[seg].lerp(g.points_mm[seg + 1], t);
        let arc = g.arcs_mm[seg] + t * (g.arcs_mm[seg + 1] - g.arcs_mm[seg]);
        let r = g.radii_mm[seg] + t * (g.radii_mm[seg + 1] - g.radii_mm[seg]);
        CenterlineLocation {
            branch: b,
            segment: seg,
            t,
            arc_mm: arc,
            point_mm: point,
            distance_mm: p.distance(point),
            radius_mm: r,
        }
    }

    /// The location at arc length `arc_mm` along branch `b` (clamped to the branch).
    pub fn at_arc(&self, b: BranchId, arc_mm: f64) -> CenterlineLocation {
        let g = &self.branches[b];
        let s = arc_mm.clamp(0.0, self.length_mm(b));
        let seg = (g.arcs_mm.partition_point(|&a| a < s).max(1) - 1).min(g.arcs_mm.len() - 2);
        let len = g.arcs_mm[seg + 1] - g.arcs_mm[seg];
        let t = ((s - g.arcs_mm[seg]) / len).clamp(0.0, 1.0);
        let p = g.points_mm[seg].lerp(g.points_mm[seg + 1], t);
        self.location_on(b, seg, t, p)
    }

    /// The nearest centerline location to `p_mm` (over all branches; grid-indexed).
    pub fn nearest(&self, p_mm: DVec3) -> CenterlineLocation {
        let l = self.lumen.nearest_centerline(p_mm);
        if !l.arc_mm.is_finite() {
            return self.nearest_brute_force(p_mm);
        }
        let mut loc = self.at_arc(l.branch, l.arc_mm);
        loc.distance_mm = p_mm.distance(loc.point_mm);
        loc
    }

    /// As [`Centerlines::nearest`], scanning every segment (the reference for tests).
    pub fn nearest_brute_force(&self, p_mm: DVec3) -> CenterlineLocation {
        let mut best = (f64::INFINITY, 0, 0, 0.0);
        for (bi, g) in self.branches.iter().enumerate() {
            for i in 0..g.points_mm.len() - 1 {
                let (t, q) = closest_on_segment(p_mm, g.points_mm[i], g.points_mm[i + 1]);
                let d2 = p_mm.distance_squared(q);
                if d2 < best.0 {
                    best = (d2, bi, i, t);
                }
            }
        }
        self.location_on(best.1, best.2, best.3, p_mm)
    }

    /// Shortest centerline distances from `sources` (node, initial distance) to every node.
    fn dijkstra(&self, sources: &[(usize, f64)]) -> (Vec<f64>, Vec<usize>) {
        let n = self.node_count();
        let mut dist = vec![f64::INFINITY; n];
        let mut pred = vec![usize::MAX; n];
        let mut heap = BinaryHeap::new();
        for &(s, d) in sources {
            if d < dist[s] {
                dist[s] = d;
                heap.push(Queued(d, s));
            }
        }
        while let Some(Queued(d, u)) = heap.pop() {
            if d > dist[u] {
                continue;
            }
            for &(v, w) in &self.adjacency[u] {
                let nd = d + w;
                if nd < dist[v] {
                    dist[v] = nd;
                    pred[v] = u;
                    heap.push(Queued(nd, v));
                }
            }
        }
        (dist, pred)
    }

    fn segment_nodes(&self, loc: &CenterlineLocation) -> (usize, usize, f64) {
        let a = self.node_offset[loc.branch] + loc.segment;
        let g = &self.branches[loc.branch];
        (
            a,
            a + 1,
            g.arcs_mm[loc.segment + 1] - g.arcs_mm[loc.segment],
        )
    }

    fn branch_of_node(&self, node: usize) -> BranchId {
        self.node_offset.partition_point(|&o| o <= node) - 1
    }

    fn node_point(&self, node: usize) -> DVec3 {
        let b = self.branch_of_node(node);
        self.branches[b].points_mm[node - self.node_offset[b]]
    }

    fn interpolate(&self, field: &[f64], loc: &CenterlineLocation) -> f64 {
        let (a, c, len) = self.segment_nodes(loc);
        (field[a] + loc.t * len).min(field[c] + (1.0 - loc.t) * len)
    }
}

impl Lumen for Centerlines {
    fn wall(&self, p_mm: DVec3) -> WallSample {
        self.lumen.wall(p_mm)
    }
}

/// A branch that leaves the route: where its ostium is and which way it leaves.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct SideBranch {
    /// The branch off the route.
    pub branch: BranchId,
    /// Its ostium (the route's centerline point it leaves from), mm.
    pub ostium_mm: DVec3,
    /// Unit direction from the ostium into the branch (over its first 2 mm).
    pub direction: DVec3,
    /// Arc length along the route (from the insertion point) of the ostium, mm.
    pub route_arc_mm: f64,
}

/// One episode's geometry: shortest centerline distances to the target, the route from the
/// insertion point, and which branches are off that route.
#[derive(Clone, Debug)]
pub struct Course {
    target: CenterlineLocation,
    field: DistanceField,
    to_target_mm: Vec<f64>,
    from_route_mm: Vec<f64>,
    on_route: Vec<bool>,
    route_mm: Vec<DVec3>,
    route_branches: Vec<BranchId>,
    dead_ends: Vec<(BranchId, BranchEnd)>,
    side_branches: Vec<SideBranch>,
}

impl Course {
    /// Build the course from `insertion` to `target` in `cl`.
    pub fn new(cl: &Centerlines, insertion: &Insertion, target: &Target) -> Self {
        let tl = cl.at_arc(target.branch, target.arc_mm);
        let field = DistanceField::to_target(&cl.graph, &to_anatomy(&tl))
            .expect("a location from at_arc is on the tree");
        let (a, c, len) = cl.segment_nodes(&tl);
        let (to_target, pred) = cl.dijkstra(&[(a, tl.t * len), (c, (1.0 - tl.t) * len)]);

        // The route: from the insertion location, down the predecessor chain to the target.
        let il = cl.at_arc(insertion.branch, insertion.arc_mm);
        let (ia, ic, ilen) = cl.segment_nodes(&il);
        let first = if to_target[ia] + il.t * ilen <= to_target[ic] + (1.0 - il.t) * ilen {
            ia
        } else {
            ic
        };
        let mut route_mm = vec![il.point_mm];
        let mut route_branches = vec![il.branch];
        let mut node = first;
        let mut guard = 0;
        while node != usize::MAX && guard <= cl.node_count() {
            route_mm.push(cl.node_point(node));
            let b = cl.branch_of_node(node);
            if route_branches.last() != Some(&b) {
                route_branches.push(b);
            }
            node = pred[node];
            guard += 1;
        }
        route_mm.push(tl.point_mm);
        if route_branches.last() != Some(&tl.branch) {
            route_branches.push(tl.branch);
        }
        route_mm.dedup_by(|x, y| x.distance(*y) < 1e-9);

        let mut on_route = vec![false; cl.branches.len()];
        for &b in &route_branches {
            on_route[b] = true;
        }
        let sources: Vec<(usize, f64)> = (0..cl.node_count())
            .filter(|&n| on_route[cl.branch_of_node(n)])
            .map(|n| (n, 0.0))
            .collect();
        let (from_route, _) = cl.dijkstra(&sources);

        // The end of the insertion branch behind the guide catheter is not a dead end.
        let g = &cl.branches[il.branch];
        let tangent = g.points_mm[il.segment + 1] - g.points_mm[il.segment];
        let behind = if tangent.dot(insertion.direction) >= 0.0 {
            BranchEnd::Start
        } else {
            BranchEnd::End
        };
        let dead_ends = cl
            .free_ends
            .iter()
            .copied()
            .filter(|&(b, e)| !(b == il.branch && e == behind))
            .collect();

        // Branches leaving the route at a joint (host on the route, child off it), ordered
        // along the route.
        let route_arcs: Vec<f64> = std::iter::once(0.0)
            .chain(route_mm.windows(2).scan(0.0, |acc, w| {
                *acc += w[0].distance(w[1]);
                Some(*acc)
            }))
            .collect();
        let mut side_branches: Vec<SideBranch> = cl
            .joints
            .iter()
            .filter(|&&(child, _, host, _)| on_route[host] && !on_route[child])
            .filter_map(|&(child, ci, host, hp)| {
                let g = &cl.branches[child];
                let ostium = cl.branches[host].points_mm[hp];
                let start = g.points_mm[ci];
                let away = if ci == 0 {
                    cl.at_arc(child, 2.0).point_mm
                } else {
                    cl.at_arc(child, cl.length_mm(child) - 2.0).point_mm
                };
                let direction = (away - start).try_normalize()?;
                let k = (0..route_mm.len())
                    .min_by(|&a, &b| {
                        route_mm[a]
                            .distance_squared(ostium)
                            .total_cmp(&route_mm[b].distance_squared(ostium))
                    })
                    .unwrap_or(0);
                Some(SideBranch {
                    branch: child,
                    ostium_mm: ostium,
                    direction,
                    route_arc_mm: route_arcs[k],
                })
            })
            .collect();
        side_branches.sort_by(|a, b| a.route_arc_mm.total_cmp(&b.route_arc_mm));

        Course {
            target: tl,
            field,
            to_target_mm: to_target,
            from_route_mm: from_route,
            on_route,
            route_mm,
            route_branches,
            dead_ends,
            side_branches,
        }
    }

    /// The branches that leave the route at a joint, ordered along the route (privileged:
    /// for the scripted expert).
    pub fn side_branches(&self) -> &[SideBranch] {
        &self.side_branches
    }

    /// Shortest distance along the centerlines from `loc` to the target, mm (anatomy's
    /// distance field: O(1)).
    pub fn path_length_mm(&self, loc: &CenterlineLocation) -> f64 {
        self.field.distance_mm(&to_anatomy(loc))
    }

    /// The same distance from this module's own Dijkstra (the cross-check for
    /// [`Course::path_length_mm`]).
    pub fn path_length_reference_mm(&self, cl: &Centerlines, loc: &CenterlineLocation) -> f64 {
        let via_nodes = cl.interpolate(&self.to_target_mm, loc);
        if loc.branch == self.target.branch && loc.segment == self.target.segment {
            via_nodes.min((loc.arc_mm - self.target.arc_mm).abs())
        } else {
            via_nodes
        }
    }

    /// True when `loc` is on a branch off the route, at least `margin_mm` (along the
    /// centerlines) from the route.
    pub fn in_wrong_branch(
        &self,
        cl: &Centerlines,
        loc: &CenterlineLocation,
        margin_mm: f64,
    ) -> bool {
        !self.on_route[loc.branch] && cl.interpolate(&self.from_route_mm, loc) >= margin_mm
    }

    /// True when `loc` is within `margin_mm` (arc length) of a vessel end with no
    /// continuation (excluding the end behind the guide catheter).
    pub fn at_dead_end(&self, cl: &Centerlines, loc: &CenterlineLocation, margin_mm: f64) -> bool {
        self.dead_ends.iter().any(|&(b, e)| {
            b == loc.branch
                && match e {
                    BranchEnd::Start => loc.arc_mm <= margin_mm,
                    BranchEnd::End => cl.length_mm(b) - loc.arc_mm <= margin_mm,
                }
        })
    }

    /// The route from the insertion point to the target along the centerlines, mm.
    pub fn route_mm(&self) -> &[DVec3] {
        &self.route_mm
    }

    /// The branches the route passes through, in order.
    pub fn route_branches(&self) -> &[BranchId] {
        &self.route_branches
    }

    /// The target's centerline location.
    pub fn target(&self) -> &CenterlineLocation {
        &self.target
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use anatomy::{Artery, Branch, Joint, Label, Provenance, Side, VesselTree};

    /// A hand-made T junction: a straight ICA up the z axis (0 → 100 mm), an M1 going +x
    /// (40 mm) and an A1 going −x (30 mm) from its top; an ophthalmic side branch leaves the
    /// ICA at z = 60 toward −y (10 mm). Radii 2 mm (ICA), 1.5 mm (others).
    pub(crate) fn t_tree() -> VesselTree {
        let line = |a: DVec3, b: DVec3, n: usize| -> Vec<DVec3> {
            (0..=n).map(|i| a.lerp(b, i as f64 / n as f64)).collect()
        };
        let branch = |name: &str, artery, pts: Vec<DVec3>, r: f64| Branch {
            name: name.into(),
            label: Label::new(artery, Side::Left),
            radii_mm: vec![r; pts.len()],
            points_mm: pts,
            segments: Vec::new(),
        };
        let top = DVec3::new(0.0, 0.0, 100.0);
        VesselTree {
            branches: vec![
                branch("L ICA", Artery::Ica, line(DVec3::ZERO, top, 50), 2.0),
                branch(
                    "L M1",
                    Artery::M1,
                    line(top, top + DVec3::new(40.0, 0.0, 0.0), 20),
                    1.5,
                ),
                branch(
                    "L A1",
                    Artery::A1,
                    line(top, top + DVec3::new(-30.0, 0.0, 0.0), 15),
                    1.5,
                ),
                branch(
                    "L OphA",
                    Artery::Ophthalmic,
                    line(DVec3::new(0.0, 0.0, 60.0), DVec3::new(0.0, -10.0, 60.0), 5),
                    1.0,
                ),
            ],
            joints: vec![
                Joint {
                    branch: 1,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: 50,
                },
                Joint {
                    branch: 2,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: 50,
                },
                Joint {
                    branch: 3,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: 30,
                },
            ],
        }
    }

    fn t_case() -> Case {
        Case {
            format_version: anatomy::CASE_FORMAT_VERSION,
            name: "t".into(),
            provenance: Provenance::default(),
            tree: t_tree(),
            insertions: vec![t_insertion()],
            targets: vec![t_target(25.0)],
            wall_mesh: None,
        }
    }

    pub(crate) fn t_insertion() -> Insertion {
        Insertion {
            side: Side::Left,
            point_mm: DVec3::new(0.0, 0.0, 20.0),
            direction: DVec3::Z,
            branch: 0,
            arc_mm: 20.0,
        }
    }

    pub(crate) fn t_target(arc_mm: f64) -> Target {
        Target {
            side: Side::Left,
            point_mm: DVec3::new(arc_mm, 0.0, 100.0),
            branch: 1,
            arc_mm,
        }
    }

    #[test]
    fn nearest_and_lumen_are_exact_on_straight_tubes() {
        let cl = Centerlines::new(&t_case()).unwrap();
        let loc = cl.nearest(DVec3::new(0.5, 0.3, 37.3));
        assert_eq!(loc.branch, 0);
        assert!((loc.arc_mm - 37.3).abs() < 1e-9);
        assert!((loc.distance_mm - (0.25f64 + 0.09).sqrt()).abs() < 1e-9);
        let w = cl.wall(DVec3::new(3.0, 0.0, 37.0));
        assert!((w.signed_distance_mm - 1.0).abs() < 1e-9);
        assert!((w.normal - DVec3::X).length() < 1e-9);
        assert!(cl.wall(DVec3::new(0.0, 0.0, 50.0)).signed_distance_mm < -1.9);
    }

    #[test]
    fn path_lengths_route_and_branch_flags_by_hand() {
        let cl = Centerlines::new(&t_case()).unwrap();
        let course = Course::new(&cl, &t_insertion(), &t_target(25.0));
        // From the insertion point: 80 mm up the ICA + 25 mm along the M1.
        let at = |p: DVec3| course.path_length_mm(&cl.nearest(p));
        assert!((at(DVec3::new(0.0, 0.0, 20.0)) - 105.0).abs() < 1e-9);
        assert!((at(DVec3::new(0.0, 0.0, 97.5)) - 27.5).abs() < 1e-9);
        assert!((at(DVec3::new(10.0, 0.0, 100.0)) - 15.0).abs() < 1e-9);
        assert!((at(DVec3::new(25.0, 0.0, 100.0))).abs() < 1e-9);
        assert!((at(DVec3::new(33.0, 0.0, 100.0)) - 8.0).abs() < 1e-9);
        // In the A1, 12 mm from the terminus: back 12 mm, then 25 mm.
        assert!((at(DVec3::new(-12.0, 0.0, 100.0)) - 37.0).abs() < 1e-9);
        // Same segment as the target (segment 12 of the M1, 24–26 mm).
        assert!((at(DVec3::new(25.5, 0.0, 100.0)) - 0.5).abs() < 1e-9);
        // The independent Dijkstra agrees.
        for p in [
            DVec3::new(0.0, 0.3, 41.0),
            DVec3::new(-7.0, 0.0, 100.2),
            DVec3::new(0.0, -6.0, 60.0),
        ] {
            let l = cl.nearest(p);
            assert!(
                (course.path_length_mm(&l) - course.path_length_reference_mm(&cl, &l)).abs() < 1e-9
            );
        }

        assert_eq!(course.route_branches(), &[0, 1]);
        // Off the route: the ophthalmic at 40 mm along the route (z = 60) toward −y, and the
        // A1 at the terminus (80 mm) toward −x.
        let sb = course.side_branches();
        assert_eq!(sb.len(), 2);
        assert_eq!((sb[0].branch, sb[1].branch), (3, 2));
        assert!(
            (sb[0].route_arc_mm - 40.0).abs() < 1e-9 && (sb[1].route_arc_mm - 80.0).abs() < 1e-9
        );
        assert!((sb[0].direction + DVec3::Y).length() < 1e-9);
        assert!((sb[1].direction + DVec3::X).length() < 1e-9);
        assert_eq!(sb[1].ostium_mm, DVec3::new(0.0, 0.0, 100.0));
        let r = course.route_mm();
        assert_eq!(r[0], DVec3::new(0.0, 0.0, 20.0));
        assert_eq!(*r.last().unwrap(), DVec3::new(25.0, 0.0, 100.0));
        let len: f64 = r.windows(2).map(|w| w[0].distance(w[1])).sum();
        assert!((len - 105.0).abs() < 1e-9);

        let wrong = |p: DVec3| course.in_wrong_branch(&cl, &cl.nearest(p), 3.0);
        assert!(!wrong(DVec3::new(0.0, 0.0, 99.0)));
        assert!(!wrong(DVec3::new(-2.0, 0.0, 100.0))); // in the A1 but within the margin
        assert!(wrong(DVec3::new(-4.0, 0.0, 100.0)));
        assert!(wrong(DVec3::new(0.0, -5.0, 60.0))); // ophthalmic
        assert!(!wrong(DVec3::new(30.0, 0.0, 100.0))); // M1 beyond the target is on-route

        let dead = |p: DVec3| course.at_dead_end(&cl, &cl.nearest(p), 1.0);
        assert!(dead(DVec3::new(-29.5, 0.0, 100.0)));
        assert!(dead(DVec3::new(-35.0, 0.0, 100.0)));
        assert!(!dead(DVec3::new(-28.0, 0.0, 100.0)));
        assert!(dead(DVec3::new(0.0, -9.5, 60.0)));
        assert!(dead(DVec3::new(39.5, 0.0, 100.0)));
        // The ICA origin is behind the guide catheter: not a dead end.
        assert!(!dead(DVec3::new(0.0, 0.0, 0.5)));
    }
}
