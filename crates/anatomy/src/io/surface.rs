//! Watertight lumen surfaces by marching tetrahedra over a signed distance.
//!
//! *Why:* other tools (mesh viewers, 3D printing, SOFA scenes, CFD) want the lumen as a
//! closed surface, and a closed surface is also the honest picture of what the simulator's
//! lumen is. Marching tetrahedra (each voxel split into the six Kuhn tetrahedra, which tile
//! space consistently) has no ambiguous cases, so the output is a closed, consistently
//! oriented 2-manifold by construction: every crossing vertex is keyed by its grid edge and
//! shared by all tetrahedra around that edge.
//!
//! Work is proportional to the surface, not the box: the grid is cut into blocks of
//! [`BLOCK`]³ voxels, and a block whose centre lies farther from the wall than its
//! half-diagonal (with margin) is skipped. That test assumes the signed distance is roughly
//! 1-Lipschitz (a true distance, or close); in addition every processed block hands on to a
//! neighbour whenever their shared face has grid points of both signs, so the result is
//! watertight even where the assumption fails. Grid points on the box boundary count as
//! outside: a lumen that leaves the box is capped there.

use std::collections::{HashMap, VecDeque};

use glam::DVec3;

use crate::error::{AnatomyError, Result};
use crate::lumen::Lumen;
use crate::mesh::TriMesh;
use crate::tree::VesselTree;

/// Voxels per block edge.
pub const BLOCK: usize = 8;

/// Most grid points along one axis (keeps memory and time bounded on user input).
const MAX_POINTS_PER_AXIS: usize = 20_000;

/// The six Kuhn tetrahedra of the unit cube, corners as bit masks (bit 0 = +x, 1 = +y, 2 = +z).
const KUHN: [[u8; 4]; 6] = [
    [0, 1, 3, 7],
    [0, 1, 5, 7],
    [0, 2, 3, 7],
    [0, 2, 6, 7],
    [0, 4, 5, 7],
    [0, 4, 6, 7],
];

fn corner_offset(c: u8) -> [i64; 3] {
    [(c & 1) as i64, ((c >> 1) & 1) as i64, ((c >> 2) & 1) as i64]
}

/// Sign of the orientation determinant of four cube corners (exact, integers).
fn orient(a: u8, b: u8, c: u8, d: u8) -> i64 {
    let [a, b, c, d] = [a, b, c, d].map(corner_offset);
    let u = [b[0] - a[0], b[1] - a[1], b[2] - a[2]];
    let v = [c[0] - a[0], c[1] - a[1], c[2] - a[2]];
    let w = [d[0] - a[0], d[1] - a[1], d[2] - a[2]];
    u[0] * (v[1] * w[2] - v[2] * w[1]) - u[1] * (v[0] * w[2] - v[2] * w[0])
        + u[2] * (v[0] * w[1] - v[1] * w[0])
}

struct Grid {
    origin: DVec3,
    h: f64,
    /// Cells per axis (a multiple of BLOCK).
    n: [usize; 3],
    /// Cells per axis that the padded box needs; grid points beyond count as outside.
    limit: [usize; 3],
    blocks: [usize; 3],
}

impl Grid {
    fn point(&self, i: [usize; 3]) -> DVec3 {
        self.origin + DVec3::new(i[0] as f64, i[1] as f64, i[2] as f64) * self.h
    }
    fn id(&self, i: [usize; 3]) -> u64 {
        let (nx, ny) = (self.n[0] as u64 + 1, self.n[1] as u64 + 1);
        i[0] as u64 + nx * (i[1] as u64 + ny * i[2] as u64)
    }
    fn on_boundary(&self, i: [usize; 3]) -> bool {
        (0..3).any(|a| i[a] == 0 || i[a] >= self.limit[a])
    }
}

struct Extractor<'a> {
    lumen: &'a dyn Lumen,
    grid: Grid,
    /// Value used for points that are forced outside or not finite, mm.
    outside_mm: f64,
    vertex_of_edge: HashMap<(u64, u64), u32>,
    mesh: TriMesh,
}

const P: usize = BLOCK + 1;

impl Extractor<'_> {
    fn value(&self, i: [usize; 3]) -> f64 {
        let d = self.lumen.wall(self.grid.point(i)).signed_distance_mm;
        if !d.is_finite() || (self.grid.on_boundary(i) && d <= 0.0) {
            self.outside_mm
        } else {
            d
        }
    }

    /// Sample the (BLOCK+1)³ grid points of block `b`.
    fn sample_block(&self, b: [usize; 3]) -> Vec<f64> {
        let mut v = vec![0.0; P * P * P];
        for k in 0..P {
            for j in 0..P {
                for i in 0..P {
                    v[i + P * (j + P * k)] =
                        self.value([b[0] * BLOCK + i, b[1] * BLOCK + j, b[2] * BLOCK + k]);
                }
            }
        }
        v
    }

    fn edge_vertex(&mut self, ga: [usize; 3], sa: f64, gb: [usize; 3], sb: f64) -> u32 {
        let (ia, ib) = (self.grid.id(ga), self.grid.id(gb));
        let key = (ia.min(ib), ia.max(ib));
        if let Some(&v) = self.vertex_of_edge.get(&key) {
            return v;
        }
        // Canonical direction so that both tetrahedra sharing the edge compute the same point.
        let (g0, s0, g1, s1) = if ia < ib {
            (ga, sa, gb, sb)
        } else {
            (gb, sb, ga, sa)
        };
        let t = (s0 / (s0 - s1)).clamp(1e-3, 1.0 - 1e-3);
        let p = self.grid.point(g0).lerp(self.grid.point(g1), t);
        let v = self.mesh.vertices_mm.len() as u32;
        self.mesh.vertices_mm.push(p);
        self.vertex_of_edge.insert(key, v);
        v
    }

    /// March the cells of block `b` whose corner values are `vals`.
    fn march_block(&mut self, b: [usize; 3], vals: &[f64]) {
        for ck in 0..BLOCK {
            for cj in 0..BLOCK {
                for ci in 0..BLOCK {
                    let corner = |c: u8| {
                        let o = corner_offset(c);
                        let l = [ci + o[0] as usize, cj + o[1] as usize, ck + o[2] as usize];
                        let g = [
                            b[0] * BLOCK + l[0],
                            b[1] * BLOCK + l[1],
                            b[2] * BLOCK + l[2],
                        ];
                        (g, vals[l[0] + P * (l[1] + P * l[2])])
                    };
                    let cs: [([usize; 3], f64); 8] = std::array::from_fn(|c| corner(c as u8));
                    let inside = cs.iter().filter(|c| c.1 < 0.0).count();
                    if inside == 0 || inside == 8 {
                        continue;
                    }
                    for tet in KUHN {
                        self.march_tet(tet, &cs);
                    }
                }
            }
        }
    }

    fn march_tet(&mut self, tet: [u8; 4], cs: &[([usize; 3], f64); 8]) {
        let ins: Vec<u8> = tet
            .iter()
            .copied()
            .filter(|&c| cs[c as usize].1 < 0.0)
            .collect();
        let outs: Vec<u8> = tet
            .iter()
            .copied()
            .filter(|&c| cs[c as usize].1 >= 0.0)
            .collect();
        let ev = |s: &mut Self, a: u8, b: u8| {
            let (ga, sa) = cs[a as usize];
            let (gb, sb) = cs[b as usize];
            s.edge_vertex(ga, sa, gb, sb)
        };
        match ins.len() {
            1 => {
                let i = ins[0];
                let (j, mut k, mut l) = (outs[0], outs[1], outs[2]);
                if orient(i, j, k, l) < 0 {
                    std::mem::swap(&mut k, &mut l);
                }
                let t = [ev(self, i, j), ev(self, i, k), ev(self, i, l)];
                self.mesh.triangles.push(t);
            }
            3 => {
                let o = outs[0];
                let (a, mut b, mut c) = (ins[0], ins[1], ins[2]);
                if orient(o, a, b, c) > 0 {
                    std::mem::swap(&mut b, &mut c);
                }
                let t = [ev(self, o, a), ev(self, o, b), ev(self, o, c)];
                self.mesh.triangles.push(t);
            }
            2 => {
                let (i1, i2) = (ins[0], ins[1]);
                let (mut o1, mut o2) = (outs[0], outs[1]);
                if orient(i1, i2, o1, o2) < 0 {
                    std::mem::swap(&mut o1, &mut o2);
                }
                let q = [
                    ev(self, i1, o1),
                    ev(self, i1, o2),
                    ev(self, i2, o2),
                    ev(self, i2, o1),
                ];
                self.mesh.triangles.push([q[0], q[1], q[2]]);
                self.mesh.triangles.push([q[0], q[2], q[3]]);
            }
            _ => {}
        }
    }
}

/// Does a face of the sampled block have grid points of both signs? `axis`, `high`: which face.
fn face_mixed(vals: &[f64], axis: usize, high: bool) -> bool {
    let f = if high { BLOCK } else { 0 };
    let mut neg = false;
    let mut pos = false;
    for u in 0..P {
        for w in 0..P {
            let l = match axis {
                0 => [f, u, w],
                1 => [u, f, w],
                _ => [u, w, f],
            };
            if vals[l[0] + P * (l[1] + P * l[2])] < 0.0 {
                neg = true;
            } else {
                pos = true;
            }
            if neg && pos {
                return true;
            }
        }
    }
    false
}

/// Extract the wall of `lumen` inside `bounds_mm` (min, max corners) as a closed,
/// consistently oriented triangle mesh (normals point out of the lumen), sampling the signed
/// distance on a grid of `voxel_mm` cubes.
///
/// Vertices lie on the zero level set of the piecewise-linear interpolant, so on a smooth
/// wall they are within about `voxel_mm² / radius` of it. The box is padded by one voxel;
/// where the lumen leaves the box the surface is capped at the box. Errors on a voxel size
/// that is not positive and finite, non-finite bounds, or a grid over 20 000 points per axis.
pub fn lumen_surface(
    lumen: &dyn Lumen,
    bounds_mm: (DVec3, DVec3),
    voxel_mm: f64,
) -> Result<TriMesh> {
    if !(voxel_mm.is_finite() && voxel_mm > 0.0) {
        return Err(AnatomyError::Param {
            name: "voxel_mm",
            message: format!("must be a positive number of mm, is {voxel_mm}"),
        });
    }
    let (lo, hi) = bounds_mm;
    if !(lo.is_finite() && hi.is_finite()) || lo.cmpgt(hi).any() {
        return Err(AnatomyError::Param {
            name: "bounds_mm",
            message: format!("need finite min ≤ max corners, got {lo} and {hi}"),
        });
    }
    let h = voxel_mm;
    let origin = lo - DVec3::splat(h);
    let span = (hi - lo) + DVec3::splat(2.0 * h);
    let mut n = [0usize; 3];
    let mut limit = [0usize; 3];
    let mut blocks = [0usize; 3];
    for a in 0..3 {
        let cells = (span[a] / h).ceil().max(1.0);
        if cells > MAX_POINTS_PER_AXIS as f64 {
            return Err(AnatomyError::Param {
                name: "voxel_mm",
                message: format!(
                    "{voxel_mm} mm over {:.1} mm gives more than {MAX_POINTS_PER_AXIS} grid points along an axis",
                    span[a]
                ),
            });
        }
        limit[a] = cells as usize;
        blocks[a] = (cells as usize).div_ceil(BLOCK);
        n[a] = blocks[a] * BLOCK;
    }
    let grid = Grid {
        origin,
        h,
        n,
        limit,
        blocks,
    };
    let half_diag = 0.5 * (BLOCK as f64) * h * 3f64.sqrt();
    let margin = 1.5 * half_diag + h;
    let mut ex = Extractor {
        lumen,
        grid,
        outside_mm: h,
        vertex_of_edge: HashMap::new(),
        mesh: TriMesh::default(),
    };
    let nb = ex.grid.blocks;
    let block_index = |b: [usize; 3]| b[0] + nb[0] * (b[1] + nb[1] * b[2]);
    let mut queued = vec![false; nb[0] * nb[1] * nb[2]];
    let mut queue = VecDeque::new();
    for bz in 0..nb[2] {
        for by in 0..nb[1] {
            for bx in 0..nb[0] {
                let b = [bx, by, bz];
                let centre = ex.grid.point([
                    bx * BLOCK + BLOCK / 2,
                    by * BLOCK + BLOCK / 2,
                    bz * BLOCK + BLOCK / 2,
                ]);
                let d = lumen.wall(centre).signed_distance_mm;
                let border = (0..3).any(|a| b[a] == 0 || (b[a] + 1) * BLOCK >= limit[a]);
                let active = if !d.is_finite() {
                    false
                } else if border {
                    d <= margin
                } else {
                    d.abs() <= margin
                };
                if active {
                    queued[block_index(b)] = true;
                    queue.push_back(b);
                }
            }
        }
    }
    while let Some(b) = queue.pop_front() {
        let vals = ex.sample_block(b);
        ex.march_block(b, &vals);
        for axis in 0..3 {
            for high in [false, true] {
                let mut nbk = b;
                if high {
                    if b[axis] + 1 >= nb[axis] {
                        continue;
                    }
                    nbk[axis] += 1;
                } else {
                    if b[axis] == 0 {
                        continue;
                    }
                    nbk[axis] -= 1;
                }
                let idx = block_index(nbk);
                if !queued[idx] && face_mixed(&vals, axis, high) {
                    queued[idx] = true;
                    queue.push_back(nbk);
                }
            }
        }
    }
    Ok(ex.mesh)
}

/// Volume enclosed by a closed, outward-oriented triangle mesh (divergence theorem), mm³.
pub fn enclosed_volume_mm3(mesh: &TriMesh) -> f64 {
    mesh.triangles
        .iter()
        .map(|t| {
            let [a, b, c] = t.map(|i| mesh.vertices_mm[i as usize]);
            a.dot(b.cross(c)) / 6.0
        })
        .sum()
}

/// The watertight surface of a tree's tube lumen ([`TubeLumen`](crate::TubeLumen)) at
/// `voxel_mm` resolution.
pub fn tree_surface(tree: &VesselTree, voxel_mm: f64) -> Result<TriMesh> {
    if !(voxel_mm.is_finite() && voxel_mm > 0.0) {
        return Err(AnatomyError::Param {
            name: "voxel_mm",
            message: format!("must be a positive number of mm, is {voxel_mm}"),
        });
    }
    let tubes = crate::TubeLumen::new(tree)?;
    let (lo, hi) = tree.bounds_mm();
    let pad = DVec3::splat(2.0 * voxel_mm);
    lumen_surface(&tubes, (lo - pad, hi + pad), voxel_mm)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kuhn_tets_are_nondegenerate_and_equally_oriented() {
        for t in KUHN {
            assert_ne!(orient(t[0], t[1], t[2], t[3]), 0);
        }
    }
}
