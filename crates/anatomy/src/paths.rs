//! Metrically shortest paths along the centerlines.
//!
//! Why: the path-length reward and the path ratio need the distance a device would travel
//! along the vessels, not the straight-line distance and not the number of branches crossed.
//! The graph's nodes are all centerline points; its edges join consecutive points of a branch
//! (weight: the arc length between them, i.e. their euclidean distance) and each joint's child
//! end point to its host point (weight: their distance, usually 0). Locations may lie anywhere
//! on a segment: they enter the graph through both ends of their segment, and two locations
//! on the same segment may also take the straight piece between them.
//!
//! [`PathGraph::shortest_path`] runs Dijkstra per query; [`DistanceField`] runs it once from a
//! target (or from a set of branches, such as a route) and then answers "how far is this
//! location from it" in O(1), which is what a per-step reward and a wrong-branch flag need.
//! [`PathGraph::location`], [`PathGraph::direction`] and [`PathGraph::free_ends`] answer the
//! other questions a task asks of the graph (where an arc length is, which way the branch runs
//! there, which vessel ends continue nowhere), so that no caller rebuilds the graph.

use std::cmp::Reverse;
use std::collections::BinaryHeap;
use std::sync::Arc;

use glam::DVec3;

use crate::error::{AnatomyError, Result};
use crate::lumen::CenterlineLocation;
use crate::tree::{BranchEnd, BranchId, VesselTree};

/// A path along the centerlines.
#[derive(Clone, Debug, PartialEq)]
pub struct CenterlinePath {
    /// Length along the path, mm (the sum of the distances between consecutive points).
    pub length_mm: f64,
    /// The path's corners, mm: the start location, the centerline points passed, the end.
    pub points_mm: Vec<DVec3>,
    /// The branches the path runs through, in order (the start's branch, the branch of each
    /// centerline point passed, the end's branch; a branch repeats only when the path leaves
    /// it and comes back).
    pub branches: Vec<BranchId>,
}

/// Where a location sits in the graph: between nodes `lo` and `hi` of one segment.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Place {
    /// Global node index of the segment start.
    lo: usize,
    /// Global node index of the segment end.
    hi: usize,
    /// The location's arc length on its branch, clamped, mm.
    arc: f64,
    /// Arc length at `lo` and `hi`, mm.
    arc_lo: f64,
    arc_hi: f64,
}

/// Per-branch arc lengths and an O(1) arc → segment lookup.
#[derive(Clone, Debug)]
struct ArcIndex {
    /// Global index of each branch's first node; one extra entry at the end.
    offsets: Vec<usize>,
    /// Arc length of every node along its own branch, mm.
    arcs: Vec<f64>,
    /// Per branch: bucket width, mm (branch length / number of segments).
    bucket_mm: Vec<f64>,
    /// Per branch: for each bucket, the segment holding the bucket's start.
    buckets: Vec<Vec<u32>>,
}

impl ArcIndex {
    fn new(tree: &VesselTree) -> ArcIndex {
        let mut offsets = Vec::with_capacity(tree.branches.len() + 1);
        let mut arcs = Vec::new();
        let mut bucket_mm = Vec::new();
        let mut buckets = Vec::new();
        for b in &tree.branches {
            offsets.push(arcs.len());
            let s = b.arc_lengths_mm();
            let nseg = s.len() - 1;
            let len = s[nseg];
            let w = if len > 0.0 { len / nseg as f64 } else { 1.0 };
            let mut list = Vec::with_capacity(nseg);
            let mut k = 0;
            for j in 0..nseg {
                let start = j as f64 * w;
                while k + 1 < nseg && s[k + 1] <= start {
                    k += 1;
                }
                list.push(k as u32);
            }
            arcs.extend_from_slice(&s);
            bucket_mm.push(w);
            buckets.push(list);
        }
        offsets.push(arcs.len());
        ArcIndex {
            offsets,
            arcs,
            bucket_mm,
            buckets,
        }
    }

    /// The segment holding arc length `arc_mm` (clamped) on `branch`.
    #[inline]
    fn place(&self, branch: BranchId, arc_mm: f64) -> Option<Place> {
        if branch + 1 >= self.offsets.len() || !arc_mm.is_finite() {
            return None;
        }
        let first = self.offsets[branch];
        let s = &self.arcs[first..self.offsets[branch + 1]];
        let nseg = s.len() - 1;
        let arc = arc_mm.clamp(0.0, s[nseg]);
        let j = ((arc / self.bucket_mm[branch]) as usize).min(nseg - 1);
        let mut k = self.buckets[branch][j] as usize;
        while k + 1 < nseg && s[k + 1] < arc {
            k += 1;
        }
        Some(Place {
            lo: first + k,
            hi: first + k + 1,
            arc,
            arc_lo: s[k],
            arc_hi: s[k + 1],
        })
    }

    /// The branch holding global node `node`.
    fn branch_of(&self, node: usize) -> BranchId {
        self.offsets.partition_point(|&o| o <= node) - 1
    }

    /// Branch length, mm (`None` for a missing branch).
    fn length_mm(&self, branch: BranchId) -> Option<f64> {
        let end = *self.offsets.get(branch + 1)?;
        Some(self.arcs[end - 1])
    }

    /// Both ways into the graph from `p`: (node, distance along the segment).
    fn seeds(p: &Place) -> [(usize, f64); 2] {
        [(p.lo, p.arc - p.arc_lo), (p.hi, p.arc_hi - p.arc)]
    }
}

/// A heap entry: distance (total order) and node.
#[derive(Clone, Copy, Debug, PartialEq)]
struct Entry(f64, usize);
impl Eq for Entry {}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(other))
    }
}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> std::cmp::Ordering {
        self.0.total_cmp(&other.0).then(self.1.cmp(&other.1))
    }
}

/// No predecessor (a seed, or not reached).
const NONE: u32 = u32::MAX;

/// The centerline graph of a tree (see the module doc).
#[derive(Clone, Debug)]
pub struct PathGraph {
    index: Arc<ArcIndex>,
    /// Node positions, mm.
    points: Vec<DVec3>,
    /// CSR adjacency: neighbours of node `n` are `adj[adj_start[n]..adj_start[n + 1]]`.
    adj_start: Vec<u32>,
    adj: Vec<(u32, f64)>,
}

impl PathGraph {
    /// Build the graph. Errors on a tree the graph cannot represent (no branches, a branch
    /// with < 2 points or non-finite points, a joint referring to a missing branch or point).
    /// A disconnected tree is fine: paths between its pieces are `None`.
    pub fn new(tree: &VesselTree) -> Result<PathGraph> {
        if tree.branches.is_empty() {
            return Err(AnatomyError::Invalid("the tree has no branches".into()));
        }
        for (bi, b) in tree.branches.iter().enumerate() {
            if b.points_mm.len() < 2 {
                return Err(AnatomyError::Invalid(format!(
                    "branch {bi} '{}': needs at least 2 centerline points, has {}",
                    b.name,
                    b.points_mm.len()
                )));
            }
            if let Some(i) = b.points_mm.iter().position(|p| !p.is_finite()) {
                return Err(AnatomyError::Invalid(format!(
                    "branch {bi} '{}': point {i} is not finite",
                    b.name
                )));
            }
        }
        let index = ArcIndex::new(tree);
        let n = index.arcs.len();
        if n >= NONE as usize {
            return Err(AnatomyError::Invalid("the tree has too many points".into()));
        }
        let points: Vec<DVec3> = tree
            .branches
            .iter()
            .flat_map(|b| b.points_mm.iter().copied())
            .collect();
        let mut edges: Vec<(usize, usize, f64)> = Vec::new();
        for bi in 0..tree.branches.len() {
            for k in index.offsets[bi]..index.offsets[bi + 1] - 1 {
                edges.push((k, k + 1, index.arcs[k + 1] - index.arcs[k]));
            }
        }
        for (ji, j) in tree.joints.iter().enumerate() {
            let nb = tree.branches.len();
            if j.branch >= nb || j.host >= nb || j.host_point >= tree.branches[j.host].len() {
                return Err(AnatomyError::Invalid(format!(
                    "joint {ji}: refers to a missing branch or host point"
                )));
            }
            let end = match j.end {
                BranchEnd::Start => index.offsets[j.branch],
                BranchEnd::End => index.offsets[j.branch + 1] - 1,
            };
            let host = index.offsets[j.host] + j.host_point;
            edges.push((end, host, points[end].distance(points[host])));
        }
        // CSR, neighbours in edge order (deterministic).
        let mut degree = vec![0u32; n + 1];
        for &(a, b, _) in &edges {
            degree[a] += 1;
            degree[b] += 1;
        }
        let mut adj_start = vec![0u32; n + 1];
        for i in 0..n {
            adj_start[i + 1] = adj_start[i] + degree[i];
        }
        let mut fill = adj_start.clone();
        let mut adj = vec![(0u32, 0.0); adj_start[n] as usize];
        for &(a, b, w) in &edges {
            adj[fill[a] as usize] = (b as u32, w);
            fill[a] += 1;
            adj[fill[b] as usize] = (a as u32, w);
            fill[b] += 1;
        }
        Ok(PathGraph {
            index: Arc::new(index),
            points,
            adj_start,
            adj,
        })
    }

    /// Number of graph nodes (all centerline points).
    pub fn node_count(&self) -> usize {
        self.points.len()
    }

    /// Number of branches.
    pub fn branch_count(&self) -> usize {
        self.index.offsets.len() - 1
    }

    /// Centerline length of `branch`, mm (as [`crate::Branch::length_mm`] up to rounding);
    /// `None` for a missing branch.
    pub fn branch_length_mm(&self, branch: BranchId) -> Option<f64> {
        self.index.length_mm(branch)
    }

    /// The location `arc_mm` along `branch` (clamped to the branch), with `distance_mm = 0`:
    /// an O(1) [`CenterlineLocation::on_branch`]. `None` when the branch does not exist or
    /// `arc_mm` is not finite.
    pub fn location(&self, branch: BranchId, arc_mm: f64) -> Option<CenterlineLocation> {
        let p = self.index.place(branch, arc_mm)?;
        Some(CenterlineLocation {
            branch,
            arc_mm: p.arc,
            point_mm: self.point(&p),
            distance_mm: 0.0,
        })
    }

    /// Unit direction of the centerline at `at` (its `branch` and `arc_mm`), toward growing
    /// arc length: the direction of the segment holding it. `None` when `at` is not on the
    /// tree or that segment has zero length.
    pub fn direction(&self, at: &CenterlineLocation) -> Option<DVec3> {
        let p = self.index.place(at.branch, at.arc_mm)?;
        (self.points[p.hi] - self.points[p.lo]).try_normalize()
    }

    /// The branch ends that continue nowhere (no joint at them, whether as a child's end or
    /// as a host point): the terminal vessels, and the proximal end of the root. Ordered by
    /// branch, start before end.
    pub fn free_ends(&self) -> Vec<(BranchId, BranchEnd)> {
        let degree = |n: usize| self.adj_start[n + 1] - self.adj_start[n];
        let mut out = Vec::new();
        for b in 0..self.branch_count() {
            let (first, last) = (self.index.offsets[b], self.index.offsets[b + 1] - 1);
            // An end node has one edge along its own branch; any other is a joint.
            if degree(first) <= 1 {
                out.push((b, BranchEnd::Start));
            }
            if degree(last) <= 1 {
                out.push((b, BranchEnd::End));
            }
        }
        out
    }

    /// Dijkstra from the seeds. With a `goal`, stops as soon as the frontier is farther than
    /// the best route found to it (or than `bound_mm`); without one, settles every node.
    /// Returns node distances (∞ if unreached; exact for settled nodes) and predecessors.
    fn dijkstra(
        &self,
        seeds: &[(usize, f64)],
        goal: Option<&Place>,
        bound_mm: f64,
    ) -> (Vec<f64>, Vec<u32>) {
        let n = self.points.len();
        let mut dist = vec![f64::INFINITY; n];
        let mut pred = vec![NONE; n];
        let mut heap = BinaryHeap::new();
        for &(node, d) in seeds {
            if d < dist[node] {
                dist[node] = d;
                heap.push(Reverse(Entry(d, node)));
            }
        }
        while let Some(Reverse(Entry(d, u))) = heap.pop() {
            if d > dist[u] {
                continue;
            }
            if let Some(g) = goal {
                let reached =
                    (dist[g.lo] + (g.arc - g.arc_lo)).min(dist[g.hi] + (g.arc_hi - g.arc));
                if d > bound_mm.min(reached) {
                    break;
                }
            }
            for &(v, w) in &self.adj[self.adj_start[u] as usize..self.adj_start[u + 1] as usize] {
                let nd = d + w;
                let v = v as usize;
                if nd < dist[v] {
                    dist[v] = nd;
                    pred[v] = u as u32;
                    heap.push(Reverse(Entry(nd, v)));
                }
            }
        }
        (dist, pred)
    }

    /// Point of a place, mm.
    fn point(&self, p: &Place) -> DVec3 {
        let span = p.arc_hi - p.arc_lo;
        let t = if span > 0.0 {
            (p.arc - p.arc_lo) / span
        } else {
            0.0
        };
        self.points[p.lo].lerp(self.points[p.hi], t)
    }

    /// The metrically shortest centerline path from `from` to `to` (only their `branch` and
    /// `arc_mm` are read; arc lengths are clamped to the branch). `None` when a location's
    /// branch does not exist, its arc length is not finite, or the two are not connected.
    pub fn shortest_path(
        &self,
        from: &CenterlineLocation,
        to: &CenterlineLocation,
    ) -> Option<CenterlinePath> {
        let a = self.index.place(from.branch, from.arc_mm)?;
        let b = self.index.place(to.branch, to.arc_mm)?;
        let (pa, pb) = (self.point(&a), self.point(&b));
        let direct = if a.lo == b.lo {
            (a.arc - b.arc).abs()
        } else {
            f64::INFINITY
        };
        // Settle only as far as needed (never beyond `direct`).
        let (dist, pred) = self.dijkstra(&ArcIndex::seeds(&a), Some(&b), direct);
        let via_lo = dist[b.lo] + (b.arc - b.arc_lo);
        let via_hi = dist[b.hi] + (b.arc_hi - b.arc);
        let best = direct.min(via_lo).min(via_hi);
        if !best.is_finite() {
            return None;
        }
        let mut points = vec![pa];
        let mut branches = vec![from.branch];
        if direct > via_lo.min(via_hi) {
            let mut node = if via_lo <= via_hi { b.lo } else { b.hi };
            let mut back = vec![node];
            while pred[node] != NONE {
                node = pred[node] as usize;
                back.push(node);
            }
            points.extend(back.iter().rev().map(|&k| self.points[k]));
            branches.extend(back.iter().rev().map(|&k| self.index.branch_of(k)));
        }
        points.push(pb);
        points.dedup_by(|x, y| x.distance(*y) < 1e-12);
        branches.push(to.branch);
        branches.dedup();
        Some(CenterlinePath {
            length_mm: best,
            points_mm: points,
            branches,
        })
    }
}

/// What a [`DistanceField`] measures the distance to.
#[derive(Clone, Debug)]
enum Source {
    /// One location.
    Location(Place),
    /// Every point of these branches (`true` per branch id).
    Branches(Vec<bool>),
}

/// Centerline distance to one fixed target (or set of branches) from anywhere, precomputed
/// (see the module doc).
#[derive(Clone, Debug)]
pub struct DistanceField {
    index: Arc<ArcIndex>,
    /// Distance from each node to the source, mm (∞ if unreachable).
    node_mm: Vec<f64>,
    source: Source,
}

impl DistanceField {
    /// Run Dijkstra once from `target`. `None` when its branch does not exist or its arc
    /// length is not finite.
    pub fn to_target(graph: &PathGraph, target: &CenterlineLocation) -> Option<DistanceField> {
        let t = graph.index.place(target.branch, target.arc_mm)?;
        let (node_mm, _) = graph.dijkstra(&ArcIndex::seeds(&t), None, f64::INFINITY);
        Some(DistanceField {
            index: graph.index.clone(),
            node_mm,
            source: Source::Location(t),
        })
    }

    /// Run Dijkstra once from every point of `branches` (e.g. the branches of a route):
    /// the field is then the centerline distance to the nearest of them, 0 on them. `None`
    /// when a branch does not exist or the list is empty.
    pub fn to_branches(graph: &PathGraph, branches: &[BranchId]) -> Option<DistanceField> {
        if branches.is_empty() {
            return None;
        }
        let mut member = vec![false; graph.branch_count()];
        for &b in branches {
            *member.get_mut(b)? = true;
        }
        let seeds: Vec<(usize, f64)> = (0..graph.node_count())
            .filter(|&n| member[graph.index.branch_of(n)])
            .map(|n| (n, 0.0))
            .collect();
        let (node_mm, _) = graph.dijkstra(&seeds, None, f64::INFINITY);
        Some(DistanceField {
            index: graph.index.clone(),
            node_mm,
            source: Source::Branches(member),
        })
    }

    /// Shortest centerline distance from `at` (its `branch` and `arc_mm`) to the source, mm.
    /// ∞ when `at` is not on the tree (missing branch, non-finite arc) or not connected to
    /// the source. For a target, equals `shortest_path(at, target).length_mm`.
    #[inline]
    pub fn distance_mm(&self, at: &CenterlineLocation) -> f64 {
        let Some(p) = self.index.place(at.branch, at.arc_mm) else {
            return f64::INFINITY;
        };
        let via =
            (self.node_mm[p.lo] + (p.arc - p.arc_lo)).min(self.node_mm[p.hi] + (p.arc_hi - p.arc));
        match &self.source {
            Source::Location(t) if p.lo == t.lo => via.min((p.arc - t.arc).abs()),
            Source::Location(_) => via,
            Source::Branches(member) if member[at.branch] => 0.0,
            Source::Branches(_) => via,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tree::{Artery, Branch, Joint, Label, Side};

    /// A Y: trunk (0,0,0) → (0,0,10) in 5 segments, left (0,0,10) → (-6,0,18) and right
    /// (0,0,10) → (8,0,16) (both 10 mm, 2 segments), joined at the trunk's last point; a
    /// twig leaves the left limb's midpoint.
    fn y_tree() -> VesselTree {
        let line = |a: DVec3, b: DVec3, n: usize| -> Vec<DVec3> {
            (0..=n).map(|i| a.lerp(b, i as f64 / n as f64)).collect()
        };
        let branch = |name: &str, points_mm: Vec<DVec3>| Branch {
            name: name.into(),
            label: Label::new(Artery::Other, Side::Left),
            radii_mm: vec![1.0; points_mm.len()],
            points_mm,
            segments: Vec::new(),
        };
        let top = DVec3::new(0.0, 0.0, 10.0);
        let left_mid = DVec3::new(-3.0, 0.0, 14.0);
        VesselTree {
            branches: vec![
                branch("trunk", line(DVec3::ZERO, top, 5)),
                branch("left", line(top, DVec3::new(-6.0, 0.0, 18.0), 2)),
                branch("right", line(top, DVec3::new(8.0, 0.0, 16.0), 2)),
                branch(
                    "twig",
                    line(left_mid, left_mid + DVec3::new(0.0, 4.0, 0.0), 2),
                ),
            ],
            joints: vec![
                Joint {
                    branch: 1,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: 5,
                },
                Joint {
                    branch: 2,
                    end: BranchEnd::Start,
                    host: 0,
                    host_point: 5,
                },
                Joint {
                    branch: 3,
                    end: BranchEnd::Start,
                    host: 1,
                    host_point: 1,
                },
            ],
        }
    }

    #[test]
    fn locations_directions_and_free_ends_by_hand() {
        let g = PathGraph::new(&y_tree()).unwrap();
        assert_eq!(g.branch_count(), 4);
        assert!((g.branch_length_mm(1).unwrap() - 10.0).abs() < 1e-12);
        assert_eq!(g.branch_length_mm(4), None);
        let l = g.location(1, 7.5).unwrap();
        assert!((l.point_mm - DVec3::new(-4.5, 0.0, 16.0)).length() < 1e-12);
        assert_eq!((l.branch, l.arc_mm, l.distance_mm), (1, 7.5, 0.0));
        // Clamped to the branch; a missing branch or a NaN arc is no location.
        assert_eq!(g.location(0, 99.0).unwrap().arc_mm, 10.0);
        assert!(g.location(7, 1.0).is_none() && g.location(0, f64::NAN).is_none());
        let d = g.direction(&l).unwrap();
        assert!((d - DVec3::new(-0.6, 0.0, 0.8)).length() < 1e-12);
        assert!((g.direction(&g.location(0, 3.0).unwrap()).unwrap() - DVec3::Z).length() < 1e-12);
        // Joined: the trunk's top (host of two), the limbs' starts, the left midpoint is
        // interior anyway, the twig's start. Free: the trunk's origin and the three tips.
        assert_eq!(
            g.free_ends(),
            vec![
                (0, BranchEnd::Start),
                (1, BranchEnd::End),
                (2, BranchEnd::End),
                (3, BranchEnd::End)
            ]
        );
    }

    #[test]
    fn paths_name_their_branches_and_branch_fields_measure_off_them() {
        let tree = y_tree();
        let g = PathGraph::new(&tree).unwrap();
        let on = |b, arc| CenterlineLocation::on_branch(&tree, b, arc).unwrap();
        // Twig tip → right limb tip: twig, left (back to its start), trunk's top, right.
        let p = g.shortest_path(&on(3, 4.0), &on(2, 10.0)).unwrap();
        assert!((p.length_mm - (4.0 + 5.0 + 10.0)).abs() < 1e-12);
        assert_eq!(p.branches, vec![3, 1, 0, 2]);
        // Within one segment: one branch.
        assert_eq!(
            g.shortest_path(&on(0, 1.0), &on(0, 1.5)).unwrap().branches,
            vec![0]
        );

        let f = DistanceField::to_branches(&g, &[0, 2]).unwrap();
        assert_eq!(f.distance_mm(&on(2, 7.3)), 0.0);
        assert_eq!(f.distance_mm(&on(0, 4.1)), 0.0);
        assert!((f.distance_mm(&on(1, 7.5)) - 7.5).abs() < 1e-12);
        assert!((f.distance_mm(&on(3, 3.0)) - 8.0).abs() < 1e-12);
        assert!(DistanceField::to_branches(&g, &[]).is_none());
        assert!(DistanceField::to_branches(&g, &[9]).is_none());
        // A location field equals shortest paths to it.
        let t = on(2, 6.0);
        let f = DistanceField::to_target(&g, &t).unwrap();
        for (b, arc) in [(3, 4.0), (1, 2.0), (0, 0.0), (2, 6.5), (2, 1.0)] {
            let want = g.shortest_path(&on(b, arc), &t).unwrap().length_mm;
            assert!((f.distance_mm(&on(b, arc)) - want).abs() < 1e-12);
        }
    }
}
