//! A bounding-volume hierarchy of axis-aligned boxes, for nearest-triangle queries.
//!
//! Why: a wall mesh from a segmentation has 10⁵–10⁶ small triangles, so per-cell candidate
//! lists (as the tubes use) become huge (each cell of a thin vessel sees most of the nearby
//! wall within its slack); a hierarchy costs O(n) memory and answers in O(log n) box tests.
//! Median splits on the longest axis keep the depth ≤ ⌈log₂ n⌉.

use glam::DVec3;

/// Triangles (or any primitives) per leaf, at most.
const LEAF: usize = 4;
/// Room on the query stack: the depth never exceeds ⌈log₂ n⌉ + 1 ≤ 33 for u32 counts.
pub(crate) const STACK: usize = 64;

/// One node: its box and either two children (`count == 0`: `first` and `first + 1`) or a
/// leaf of `count` primitives `first..first + count` (in [`Bvh::order`] order).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Node {
    pub lo: DVec3,
    pub hi: DVec3,
    pub first: u32,
    pub count: u32,
}

/// The hierarchy; `order[k]` is the input index of the `k`-th primitive in leaf order.
/// Node 0 is the root; every inner node's children are nodes `first` and `first + 1`, with
/// `first` odd, so children come in pairs (see [`Packed`]).
#[derive(Clone, Debug)]
pub(crate) struct Bvh {
    pub nodes: Vec<Node>,
    pub order: Vec<u32>,
}

/// A node in 32 bytes: its box in `f32`, rounded outward (so distances to it stay lower
/// bounds), and `first`/`count` as in [`Node`]; an inner node's `first` is the index of its
/// children's [`Pair`].
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub(crate) struct Node32 {
    lo: [f32; 3],
    pub first: u32,
    hi: [f32; 3],
    pub count: u32,
}

impl Node32 {
    fn new(n: &Node, first: u32) -> Node32 {
        let down = |x: f64| {
            let y = x as f32;
            if y as f64 > x {
                y.next_down()
            } else {
                y
            }
        };
        let up = |x: f64| {
            let y = x as f32;
            if (y as f64) < x {
                y.next_up()
            } else {
                y
            }
        };
        Node32 {
            lo: [down(n.lo.x), down(n.lo.y), down(n.lo.z)],
            first,
            hi: [up(n.hi.x), up(n.hi.y), up(n.hi.z)],
            count: n.count,
        }
    }

    /// Squared distance from `p` to the box (0 inside), a lower bound of the distance to
    /// anything in it.
    #[inline(always)]
    pub(crate) fn distance_squared(&self, p: DVec3) -> f64 {
        let lo = DVec3::new(self.lo[0] as f64, self.lo[1] as f64, self.lo[2] as f64);
        let hi = DVec3::new(self.hi[0] as f64, self.hi[1] as f64, self.hi[2] as f64);
        (lo - p).max(p - hi).max(DVec3::ZERO).length_squared()
    }
}

/// Two sibling nodes in one cache line.
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub(crate) struct Pair(pub [Node32; 2]);

/// The hierarchy packed for queries: the root and the sibling pairs.
#[derive(Clone, Debug)]
pub(crate) struct Packed {
    pub root: Node32,
    pub pairs: Vec<Pair>,
}

impl Packed {
    pub(crate) fn new(bvh: &Bvh) -> Packed {
        let pack = |n: &Node| {
            if n.count > 0 {
                Node32::new(n, n.first)
            } else {
                Node32::new(n, (n.first - 1) / 2)
            }
        };
        let pairs = (0..(bvh.nodes.len() - 1) / 2)
            .map(|k| Pair([pack(&bvh.nodes[2 * k + 1]), pack(&bvh.nodes[2 * k + 2])]))
            .collect();
        Packed {
            root: pack(&bvh.nodes[0]),
            pairs,
        }
    }
}

impl Bvh {
    /// Build over primitive boxes (min, max); deterministic (ties split by index).
    pub(crate) fn build(boxes: &[(DVec3, DVec3)]) -> Bvh {
        let centre: Vec<DVec3> = boxes.iter().map(|(a, b)| (*a + *b) * 0.5).collect();
        let mut order: Vec<u32> = (0..boxes.len() as u32).collect();
        let mut nodes = vec![Node {
            lo: DVec3::ZERO,
            hi: DVec3::ZERO,
            first: 0,
            count: 0,
        }];
        // (node, range start, range end)
        let mut todo = vec![(0usize, 0usize, boxes.len())];
        while let Some((node, s, e)) = todo.pop() {
            let mut lo = DVec3::splat(f64::INFINITY);
            let mut hi = DVec3::splat(f64::NEG_INFINITY);
            let mut clo = lo;
            let mut chi = hi;
            for &i in &order[s..e] {
                lo = lo.min(boxes[i as usize].0);
                hi = hi.max(boxes[i as usize].1);
                clo = clo.min(centre[i as usize]);
                chi = chi.max(centre[i as usize]);
            }
            if e - s <= LEAF {
                nodes[node] = Node {
                    lo,
                    hi,
                    first: s as u32,
                    count: (e - s) as u32,
                };
                continue;
            }
            let ext = chi - clo;
            let axis = if ext.x >= ext.y && ext.x >= ext.z {
                0
            } else if ext.y >= ext.z {
                1
            } else {
                2
            };
            let mid = s + (e - s) / 2;
            order[s..e].select_nth_unstable_by(mid - s, |a, b| {
                centre[*a as usize][axis]
                    .total_cmp(&centre[*b as usize][axis])
                    .then(a.cmp(b))
            });
            let child = nodes.len();
            nodes.push(nodes[0]);
            nodes.push(nodes[0]);
            nodes[node] = Node {
                lo,
                hi,
                first: child as u32,
                count: 0,
            };
            todo.push((child + 1, mid, e));
            todo.push((child, s, mid));
        }
        Bvh { nodes, order }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn leaves_cover_every_primitive_once_and_boxes_nest() {
        let boxes: Vec<(DVec3, DVec3)> = (0..1000)
            .map(|k| {
                let c = DVec3::new(
                    (k as f64 * 0.618).fract() * 50.0,
                    (k as f64 * 0.754).fract() * 20.0,
                    (k as f64 * 0.569).fract() * 80.0,
                );
                (c - DVec3::splat(0.3), c + DVec3::splat(0.5))
            })
            .collect();
        let bvh = Bvh::build(&boxes);
        let mut seen = vec![0; boxes.len()];
        let mut depth = vec![0usize; bvh.nodes.len()];
        for (n, node) in bvh.nodes.iter().enumerate() {
            if node.count > 0 {
                for k in node.first..node.first + node.count {
                    let i = bvh.order[k as usize] as usize;
                    seen[i] += 1;
                    assert!(node.lo.cmple(boxes[i].0).all() && node.hi.cmpge(boxes[i].1).all());
                }
            } else {
                for c in [node.first, node.first + 1] {
                    let child = &bvh.nodes[c as usize];
                    assert!(node.lo.cmple(child.lo).all() && node.hi.cmpge(child.hi).all());
                    depth[c as usize] = depth[n] + 1;
                }
            }
        }
        assert!(seen.iter().all(|&s| s == 1));
        assert!(depth.iter().max().unwrap() + 1 < STACK);
    }
}
