//! Signed distance to an imported wall mesh.
//!
//! Why: cases imported from segmentations carry the real lumen surface, which the tube model
//! only approximates. The distance is exact: the closest point over the triangles, found
//! through a bounding-box hierarchy with pruning (the grid of candidate lists that the tubes
//! use does not scale to segmentation meshes: on the 228 000-triangle wall of `vasc01` its
//! lists averaged 2 000 triangles per 1 mm cell, 376 MB, 15 s to build). The sign comes from
//! angle-weighted pseudo-normals (Bærentzen & Aanæs, "Signed distance computation
//! using the angle weighted pseudonormal", IEEE TVCG 2005): the sign of `(p − q) · n` where
//! `q` is the closest surface point and `n` the pseudo-normal of the feature (face, edge or
//! vertex) that holds `q`. For a closed, consistently oriented mesh this is provably the
//! inside/outside sign.
//!
//! **Open boundaries.** Boundary edges get the normal of their one face and boundary vertices
//! the angle-weighted normal of the faces they have. Near the surface (closer to it than to
//! the boundary) the sign is then still correct. Beyond an open end, points whose closest
//! feature is a boundary edge or vertex are signed by which side of that feature's
//! pseudo-normal plane they lie on: as if the boundary faces continued tangentially. A point
//! exactly in that plane counts as outside (positive).
//!
//! **Degenerate triangles** (zero area, no normal) are left out of the index; non-manifold
//! edges sum the normals of all their faces.

use std::collections::HashMap;

use glam::DVec3;

use super::bvh::{Bvh, Node32, Packed, STACK};
use super::{Lumen, WallSample};
use crate::error::{AnatomyError, Result};
use crate::mesh::TriMesh;

/// Which part of a triangle holds the closest point.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Feature {
    /// Vertex 0, 1 or 2.
    Vertex(u8),
    /// Edge 0 (v0–v1), 1 (v1–v2) or 2 (v2–v0).
    Edge(u8),
    /// The interior.
    Face,
}

/// One triangle, precomputed.
#[derive(Clone, Copy, Debug)]
struct Tri {
    a: DVec3,
    ab: DVec3,
    ac: DVec3,
}

impl Tri {
    /// Closest point on the triangle to `p` and the feature holding it (Ericson,
    /// Real-Time Collision Detection, 5.1.5).
    #[inline(always)]
    fn closest(&self, p: DVec3) -> (DVec3, Feature) {
        let (a, ab, ac) = (self.a, self.ab, self.ac);
        let ap = p - a;
        let d1 = ab.dot(ap);
        let d2 = ac.dot(ap);
        if d1 <= 0.0 && d2 <= 0.0 {
            return (a, Feature::Vertex(0));
        }
        let bp = ap - ab;
        let d3 = ab.dot(bp);
        let d4 = ac.dot(bp);
        if d3 >= 0.0 && d4 <= d3 {
            return (a + ab, Feature::Vertex(1));
        }
        let vc = d1 * d4 - d3 * d2;
        if vc <= 0.0 && d1 >= 0.0 && d3 <= 0.0 {
            let v = d1 / (d1 - d3);
            return (a + ab * v, Feature::Edge(0));
        }
        let cp = ap - ac;
        let d5 = ab.dot(cp);
        let d6 = ac.dot(cp);
        if d6 >= 0.0 && d5 <= d6 {
            return (a + ac, Feature::Vertex(2));
        }
        let vb = d5 * d2 - d1 * d6;
        if vb <= 0.0 && d2 >= 0.0 && d6 <= 0.0 {
            let w = d2 / (d2 - d6);
            return (a + ac * w, Feature::Edge(2));
        }
        let va = d3 * d6 - d5 * d4;
        if va <= 0.0 && (d4 - d3) >= 0.0 && (d5 - d6) >= 0.0 {
            let w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
            return (a + ab + (ac - ab) * w, Feature::Edge(1));
        }
        let denom = 1.0 / (va + vb + vc);
        (a + ab * (vb * denom) + ac * (vc * denom), Feature::Face)
    }

    #[inline(always)]
    fn distance_squared(&self, p: DVec3) -> f64 {
        (p - self.closest(p).0).length_squared()
    }

    fn bounds(&self) -> (DVec3, DVec3) {
        let (b, c) = (self.a + self.ab, self.a + self.ac);
        (self.a.min(b).min(c), self.a.max(b).max(c))
    }
}

/// Fast signed distance to a closed triangle mesh (see the module doc).
#[derive(Clone, Debug)]
pub struct MeshLumen {
    tris: Vec<Tri>,
    /// Per kept triangle: its vertex indices.
    tri_vertices: Vec<[u32; 3]>,
    /// Per kept triangle: its edge indices (v0–v1, v1–v2, v2–v0).
    tri_edges: Vec<[u32; 3]>,
    /// Unit face normals.
    face_normals: Vec<DVec3>,
    /// Edge pseudo-normals (sum of incident unit face normals), unit.
    edge_normals: Vec<DVec3>,
    /// Vertex pseudo-normals (angle-weighted), unit.
    vertex_normals: Vec<DVec3>,
    /// Hierarchy over the kept triangles, which are stored in its leaf order.
    bvh: Packed,
}

impl MeshLumen {
    /// Index `mesh` (validated first: errors on an empty mesh, non-finite vertices, bad
    /// indices, or when every triangle is degenerate).
    pub fn new(mesh: &TriMesh) -> Result<MeshLumen> {
        mesh.validate()?;
        let v = &mesh.vertices_mm;
        // Weld vertices at identical positions (unindexed STL repeats them), so that edges
        // and vertices shared by several faces get one pseudo-normal.
        let mut canon: HashMap<[u64; 3], u32> = HashMap::new();
        let weld: Vec<u32> = v
            .iter()
            .enumerate()
            .map(|(i, p)| {
                // +0.0 for -0.0 so that both weld.
                let key = [
                    (p.x + 0.0).to_bits(),
                    (p.y + 0.0).to_bits(),
                    (p.z + 0.0).to_bits(),
                ];
                *canon.entry(key).or_insert(i as u32)
            })
            .collect();
        let mut tris = Vec::new();
        let mut tri_vertices = Vec::new();
        let mut face_normals = Vec::new();
        for t in &mesh.triangles {
            let t = &[
                weld[t[0] as usize],
                weld[t[1] as usize],
                weld[t[2] as usize],
            ];
            if t[0] == t[1] || t[1] == t[2] || t[0] == t[2] {
                continue;
            }
            let (a, b, c) = (v[t[0] as usize], v[t[1] as usize], v[t[2] as usize]);
            let (ab, ac) = (b - a, c - a);
            let n = ab.cross(ac);
            let scale = ab.length() * ac.length();
            if !(n.length() > 1e-12 * scale && scale > 0.0) {
                continue;
            }
            tris.push(Tri { a, ab, ac });
            tri_vertices.push(*t);
            face_normals.push(n.normalize());
        }
        if tris.is_empty() {
            return Err(AnatomyError::Invalid(
                "wall mesh: every triangle is degenerate (zero area)".into(),
            ));
        }

        // Edges in order of first appearance (deterministic), with summed face normals.
        let mut edge_id: HashMap<(u32, u32), u32> = HashMap::new();
        let mut edge_sum: Vec<DVec3> = Vec::new();
        let mut tri_edges = Vec::with_capacity(tris.len());
        let mut vertex_sum = vec![DVec3::ZERO; v.len()];
        for (k, t) in tri_vertices.iter().enumerate() {
            let n = face_normals[k];
            let mut ids = [0u32; 3];
            for e in 0..3 {
                let (i, j) = (t[e], t[(e + 1) % 3]);
                let key = (i.min(j), i.max(j));
                let id = *edge_id.entry(key).or_insert_with(|| {
                    edge_sum.push(DVec3::ZERO);
                    (edge_sum.len() - 1) as u32
                });
                edge_sum[id as usize] += n;
                ids[e] = id;
            }
            tri_edges.push(ids);
            for c in 0..3 {
                let p = v[t[c] as usize];
                let e1 = (v[t[(c + 1) % 3] as usize] - p).normalize();
                let e2 = (v[t[(c + 2) % 3] as usize] - p).normalize();
                let angle = e1.dot(e2).clamp(-1.0, 1.0).acos();
                vertex_sum[t[c] as usize] += n * angle;
            }
        }
        // A pseudo-normal that cancels (a fold) falls back to +0, giving "outside".
        let edge_normals = edge_sum.iter().map(|n| n.normalize_or_zero()).collect();
        let vertex_normals = vertex_sum.iter().map(|n| n.normalize_or_zero()).collect();

        // Store the triangles in the hierarchy's leaf order (deterministic), so that a leaf's
        // triangles are adjacent in memory; "triangle index" below means this order.
        let boxes: Vec<_> = tris.iter().map(Tri::bounds).collect();
        let bvh = Bvh::build(&boxes);
        let order = &bvh.order;
        let permute = |k: &u32| *k as usize;
        let tris: Vec<Tri> = order.iter().map(|k| tris[permute(k)]).collect();
        let tri_vertices = order.iter().map(|k| tri_vertices[permute(k)]).collect();
        let tri_edges = order.iter().map(|k| tri_edges[permute(k)]).collect();
        let face_normals: Vec<DVec3> = order.iter().map(|k| face_normals[permute(k)]).collect();
        Ok(MeshLumen {
            tris,
            tri_vertices,
            tri_edges,
            face_normals,
            edge_normals,
            vertex_normals,
            bvh: Packed::new(&bvh),
        })
    }

    /// Number of indexed (non-degenerate) triangles.
    pub fn triangle_count(&self) -> usize {
        self.tris.len()
    }

    /// Number of nodes of the hierarchy.
    pub fn node_count(&self) -> usize {
        1 + 2 * self.bvh.pairs.len()
    }

    /// The nearest triangle (lowest index among exact ties) by a depth-first walk of the
    /// hierarchy, nearer child first, pruning boxes farther than the best so far (strictly:
    /// a box at the best distance may still hold a tie). Same answer as the full scan.
    #[inline]
    fn nearest(&self, p: DVec3) -> Option<usize> {
        let mut best = f64::INFINITY;
        let mut win = u32::MAX;
        let mut stack = [(0.0f64, &self.bvh.root); STACK];
        stack[0] = (self.bvh.root.distance_squared(p), &self.bvh.root);
        let mut top = 1;
        while top > 0 {
            top -= 1;
            let (d2, node) = stack[top];
            if d2 > best {
                continue;
            }
            if node.count > 0 {
                for i in node.first..node.first + node.count {
                    let d = self.tris[i as usize].distance_squared(p);
                    if d < best || (d == best && i < win) {
                        best = d;
                        win = i;
                    }
                }
            } else {
                let [l, r] = &self.bvh.pairs[node.first as usize].0;
                let (dl, dr) = (l.distance_squared(p), r.distance_squared(p));
                // Push the farther first so that the nearer is walked first.
                let (near, far): ((f64, &Node32), (f64, &Node32)) = if dl <= dr {
                    ((dl, l), (dr, r))
                } else {
                    ((dr, r), (dl, l))
                };
                if far.0 <= best && top < STACK {
                    stack[top] = far;
                    top += 1;
                }
                if near.0 <= best && top < STACK {
                    stack[top] = near;
                    top += 1;
                }
            }
        }
        (win != u32::MAX).then_some(win as usize)
    }

    /// Slow reference for [`Lumen::wall`]: scans every triangle. Same definition, same answer.
    pub fn wall_brute_force(&self, p_mm: DVec3) -> WallSample {
        self.finish(p_mm, argmin_all(&self.tris, p_mm))
    }

    /// Signed distance and normal from the winning triangle.
    #[inline]
    fn finish(&self, p: DVec3, win: Option<usize>) -> WallSample {
        let Some(t) = win else {
            return WallSample {
                signed_distance_mm: f64::NAN,
                normal: DVec3::ZERO,
            };
        };
        let (q, feature) = self.tris[t].closest(p);
        let pseudo = match feature {
            Feature::Face => self.face_normals[t],
            Feature::Edge(e) => self.edge_normals[self.tri_edges[t][e as usize] as usize],
            Feature::Vertex(c) => self.vertex_normals[self.tri_vertices[t][c as usize] as usize],
        };
        let d = p - q;
        let len = d.length();
        if len < 1e-12 {
            let n = if pseudo == DVec3::ZERO {
                self.face_normals[t]
            } else {
                pseudo
            };
            return WallSample {
                signed_distance_mm: 0.0,
                normal: n,
            };
        }
        let sign = if d.dot(pseudo) < 0.0 { -1.0 } else { 1.0 };
        WallSample {
            signed_distance_mm: sign * len,
            normal: d * (sign / len),
        }
    }
}

/// Index of the nearest triangle (lowest index on ties), scanning all.
fn argmin_all(tris: &[Tri], p: DVec3) -> Option<usize> {
    let mut best = f64::INFINITY;
    let mut win = None;
    for (i, t) in tris.iter().enumerate() {
        let d = t.distance_squared(p);
        if d < best {
            best = d;
            win = Some(i);
        }
    }
    win
}

impl Lumen for MeshLumen {
    #[inline]
    fn wall(&self, p_mm: DVec3) -> WallSample {
        if !p_mm.is_finite() {
            return self.finish(p_mm, None);
        }
        self.finish(p_mm, self.nearest(p_mm))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Closest point by brute force over a fine barycentric sampling.
    fn sampled_closest(t: &Tri, p: DVec3) -> f64 {
        let n = 200;
        let mut best = f64::INFINITY;
        for i in 0..=n {
            for j in 0..=(n - i) {
                let q = t.a + t.ab * (i as f64 / n as f64) + t.ac * (j as f64 / n as f64);
                best = best.min(q.distance(p));
            }
        }
        best
    }

    #[test]
    fn closest_point_on_triangle_matches_sampling() {
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        for _ in 0..30 {
            let a = DVec3::new(
                rng.random_range(-1.0..1.0),
                rng.random_range(-1.0..1.0),
                0.0,
            );
            let t = Tri {
                a,
                ab: DVec3::new(rng.random_range(0.5..2.0), rng.random_range(-0.5..0.5), 0.3),
                ac: DVec3::new(
                    rng.random_range(-0.5..0.5),
                    rng.random_range(0.5..2.0),
                    -0.2,
                ),
            };
            let p = DVec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                rng.random_range(-2.0..2.0),
            );
            let exact = t.distance_squared(p).sqrt();
            let sampled = sampled_closest(&t, p);
            assert!(
                sampled >= exact - 1e-9 && sampled <= exact + 0.02,
                "{sampled} vs {exact}"
            );
        }
    }
}
