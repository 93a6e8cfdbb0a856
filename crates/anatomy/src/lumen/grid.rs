//! A sparse uniform grid of candidate lists, shared by the tube and centerline indexes.
//!
//! Why: a lumen query must look at a handful of primitives, not all of them. Each covered
//! cell holds the indices of every primitive that can be the nearest one for *some* point
//! of the cell; a query finds its cell in O(1) and takes the minimum over that short list.
//!
//! **The conservative bound.** Let `f_i` be the distance function of primitive `i` (signed
//! distance of a convex solid, or unsigned distance to a segment). Each is
//! 1-Lipschitz and *convex* (the signed distance of a convex body is the supremum over unit
//! `n` of the affine `n·p − h(n)`, `h` its support function). Take a cell with centre `c`,
//! edge `e` and half-diagonal `h = e·√3/2`. For every point `p` of the cell:
//! - *upper bound*: a convex function takes its maximum over a box at a corner, so
//!   `min_j f_j(p) ≤ U := min_j max_corners f_j`;
//! - *lower bound*: with `g_i` a subgradient of `f_i` at `c` (the builder gets the normal),
//!   `f_i(p) ≥ f_i(c) + g_i·(p − c) ≥ L_i := f_i(c) − (e/2)·‖g_i‖₁`.
//!
//! So primitive `i` can attain the minimum somewhere in the cell only if `L_i ≤ U`. The
//! builder keeps exactly those primitives (plus a rounding slack), so the minimum over a
//! cell's list equals the minimum over all primitives, for every point in the cell, bit for
//! bit. (Both bounds are within `h` of `f(c)`, so this is never looser than the plain
//! Lipschitz rule `f_i(c) ≤ min_j f_j(c) + 2h`, which is what limits the builder's search.)
//!
//! **Early exit.** Each candidate also stores `L_i` (as `f32`, rounded down) and the list
//! is sorted by it: a query scanning the list can stop at the first `L_i` above the best
//! distance found so far, since no later candidate can do better or tie. It also stores
//! `f_i(c)` and `g_i` (8 bits per component, the quantisation error taken off), so that a
//! query at `p` can skip a candidate whose supporting-plane bound `f_i(c) + g_i·(p − c)` is
//! already above the best: most are skipped for the price of a dot product.
//!
//! **Coverage.** A cell is stored when `min_j f_j(c) ≤ τ` (the cover threshold). Any point
//! with `min_j f_j(p) ≤ τ − h` lies in a stored cell. Points in unstored cells (far outside)
//! are answered by the caller's fallback (a coarser grid or a scan of all primitives).
//!
//! **Build.** Primitives are assigned to blocks by bounding box alone (grown by `τ + 2h` plus
//! the block's radius), then filtered at the block centre and again at each 2×2×2 sub-block
//! centre: with `m` the minimum at a region centre and every cell centre within `R` of it, a
//! primitive can only be within `2h` of the minimum at some cell centre if its value at the
//! region centre is ≤ `m + 2R + 2h`, and no cell of the region can be stored if `m − R > τ`
//! (both by the Lipschitz bound). Each region's list is kept sorted by value at its centre,
//! so the next level's scan can stop at the first entry too far away to matter.
//!
//! **Layout.** Cells are grouped into 4×4×4 blocks. A dense table over the blocks holds, for
//! occupied blocks only, an offset into `cell_start` (64 entries per occupied block); cell
//! `k`'s candidates (index and lower bound) are `items[cell_start[k]..cell_start[k + 1]]`.
//! An empty range means the cell is not stored. A candidate takes 16 bytes; a built-in
//! case's wall index is about 7 MB at 1 mm cells.

use glam::DVec3;

use crate::error::{AnatomyError, Result};

/// Primitives whose corner maxima are tried for a cell's upper bound U.
const UPPER_TRIES: usize = 4;
/// Marks an unoccupied block.
const EMPTY: u32 = u32::MAX;
/// log2 of the block edge in cells.
const BLOCK_SHIFT: u32 = 2;
/// Block edge in cells.
const BLOCK: u32 = 1 << BLOCK_SHIFT;
/// Cells per block.
const BLOCK_CELLS: usize = (BLOCK * BLOCK * BLOCK) as usize;
/// Most block-table entries we allow (64 MiB of table); beyond this the cell grows.
const MAX_BLOCKS: u64 = 1 << 24;
/// Most (block, primitive) assignments during a build before the cell is grown.
const MAX_ASSIGNED: u64 = 50_000_000;

/// The sparse grid (see the module doc).
#[derive(Clone, Debug)]
pub(crate) struct SparseGrid {
    /// Minimum corner of cell (0, 0, 0), mm.
    origin: DVec3,
    /// 1 / cell edge, 1/mm.
    inv_cell: f64,
    /// Cell edge, mm.
    cell_mm: f64,
    /// Cells per axis.
    dims: [u32; 3],
    /// Blocks along x and y.
    bdims: [u32; 2],
    /// Per block: index of its first cell in `cell_start`, or [`EMPTY`].
    blocks: Vec<u32>,
    /// Per cell of each occupied block (64 per block), start into `items`; one sentinel at the end.
    cell_start: Vec<u32>,
    /// Candidates, sorted by lower bound (then index) within a cell.
    items: Vec<Candidate>,
}

/// One candidate of a cell (16 bytes).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(16))]
pub(crate) struct Candidate {
    /// Lower bound of the primitive's distance function over the whole cell, mm.
    pub lower_mm: f32,
    /// Primitive index.
    pub index: u32,
    /// `f(c)` less the quantisation error of `grad` (and rounding), mm: see [`Self::bound`].
    base_mm: f32,
    /// Subgradient at the cell centre, components × 127, rounded.
    grad: [i8; 3],
}

impl Candidate {
    /// From the cell-wide lower bound, the value and subgradient at the centre, the cell's
    /// half-edge and the rounding slack (all mm).
    fn new(lower: f64, index: u32, d: f64, g: DVec3, half: f64, slack: f64) -> Candidate {
        let q = |x: f64| (x.clamp(-1.0, 1.0) * 127.0).round() as i8;
        let grad = [q(g.x), q(g.y), q(g.z)];
        // |(g − g')·(p − c)| ≤ Σ|g_k − g'_k| · half over the cell.
        let err = ((g.x - grad[0] as f64 / 127.0).abs()
            + (g.y - grad[1] as f64 / 127.0).abs()
            + (g.z - grad[2] as f64 / 127.0).abs())
            * half;
        Candidate {
            lower_mm: round_down(lower - slack),
            index,
            base_mm: round_down(d - err - slack - 1e-7 * (1.0 + half)),
            grad,
        }
    }

    /// A lower bound of `f(p)` for the point `p = centre + offset_mm` of the cell: the
    /// supporting plane at the centre, `f(c) + g·(p − c)` (convexity), with `g` quantised
    /// to 8 bits and the quantisation error over the cell taken off `base_mm`.
    #[inline(always)]
    pub(crate) fn bound(&self, offset_mm: DVec3) -> f64 {
        let g = DVec3::new(
            self.grad[0] as f64,
            self.grad[1] as f64,
            self.grad[2] as f64,
        );
        self.base_mm as f64 + g.dot(offset_mm) * (1.0 / 127.0)
    }
}

/// What the builder needs to know about the primitives.
pub(crate) struct GridSpec<'a> {
    /// Requested cell edge, mm (the builder may grow it for huge extents).
    pub cell_mm: f64,
    /// Cover threshold τ, mm: cells with `min_j f_j(centre) ≤ τ` are stored.
    pub cover_mm: f64,
    /// Axis-aligned bounds of each primitive's zero set (min, max), mm.
    pub bounds: &'a [(DVec3, DVec3)],
}

impl SparseGrid {
    /// Build the grid; `eval(i, p)` is primitive `i`'s distance function at `p`, and
    /// `grad(i, p)` a subgradient there (a vector of length ≤ 1: the outward normal, or zero
    /// on a kink).
    pub(crate) fn build(
        spec: &GridSpec,
        eval: impl Fn(usize, DVec3) -> f64,
        grad: impl Fn(usize, DVec3) -> DVec3,
    ) -> Result<SparseGrid> {
        if spec.bounds.is_empty() {
            return Err(AnatomyError::Invalid(
                "lumen index: nothing to index (no primitives)".into(),
            ));
        }
        if !(spec.cell_mm.is_finite() && spec.cell_mm > 0.0) {
            return Err(AnatomyError::Param {
                name: "cell_mm",
                message: format!("must be a positive number of mm, is {}", spec.cell_mm),
            });
        }
        if !(spec.cover_mm.is_finite() && spec.cover_mm >= 0.0) {
            return Err(AnatomyError::Param {
                name: "cover_mm",
                message: format!("must be ≥ 0 mm, is {}", spec.cover_mm),
            });
        }
        let mut lo = DVec3::splat(f64::INFINITY);
        let mut hi = DVec3::splat(f64::NEG_INFINITY);
        for (a, b) in spec.bounds {
            lo = lo.min(*a);
            hi = hi.max(*b);
        }
        if !(lo.is_finite() && hi.is_finite()) {
            return Err(AnatomyError::Invalid(
                "lumen index: primitive bounds are not finite".into(),
            ));
        }

        // Choose the cell: the requested one unless the block table or the build work would
        // be absurd (e.g. a tree in metres read as mm); then grow it. The index stays exact,
        // only slower per query.
        let mut cell = spec.cell_mm;
        loop {
            let h = half_diagonal(cell);
            let reach = spec.cover_mm + 2.0 * h;
            let ext = (hi - lo) + DVec3::splat(2.0 * (reach + cell));
            let n = (ext / cell).ceil();
            let blocks = (n.x / BLOCK as f64).ceil()
                * (n.y / BLOCK as f64).ceil()
                * (n.z / BLOCK as f64).ceil();
            // Same margin as the block assignment below.
            let margin = reach + 0.5 * 3f64.sqrt() * (BLOCK - 1) as f64 * cell;
            let block_mm = cell * BLOCK as f64;
            let assigned: f64 = spec
                .bounds
                .iter()
                .map(|(a, b)| {
                    let e = (*b - *a + DVec3::splat(2.0 * margin)) / block_mm + DVec3::splat(2.0);
                    e.x * e.y * e.z
                })
                .sum();
            if blocks <= MAX_BLOCKS as f64
                && assigned <= MAX_ASSIGNED as f64
                && n.max_element() < 1e9
            {
                break;
            }
            cell *= 2.0;
        }
        let h = half_diagonal(cell);
        let reach = spec.cover_mm + 2.0 * h;
        let origin = lo - DVec3::splat(reach + cell);
        let ext = (hi + DVec3::splat(reach + cell)) - origin;
        let dims = [
            (ext.x / cell).ceil() as u32 + 1,
            (ext.y / cell).ceil() as u32 + 1,
            (ext.z / cell).ceil() as u32 + 1,
        ];
        let bdims = [
            dims[0].div_ceil(BLOCK),
            dims[1].div_ceil(BLOCK),
            dims[2].div_ceil(BLOCK),
        ];

        let slack = 1e-9 * (1.0 + cell);
        let half = 0.5 * cell;
        let centre_of = |ix: u32, iy: u32, iz: u32| {
            origin
                + DVec3::new(
                    (ix as f64 + 0.5) * cell,
                    (iy as f64 + 0.5) * cell,
                    (iz as f64 + 0.5) * cell,
                )
        };
        let corners: [DVec3; 8] = std::array::from_fn(|k| {
            DVec3::new(
                if k & 1 == 0 { -half } else { half },
                if k & 2 == 0 { -half } else { half },
                if k & 4 == 0 { -half } else { half },
            )
        });

        // 1. Assign primitives to blocks by bounding box alone, grown by τ + 2h + R_B (R_B:
        //    from a block's centre to its farthest cell centre). Every primitive that can be a
        //    candidate in a stored cell, or the minimum at a block centre that is not skipped
        //    below, is assigned (see the module doc).
        let block_mm = cell * BLOCK as f64;
        let r_block = 0.5 * 3f64.sqrt() * (BLOCK - 1) as f64 * cell * (1.0 + 1e-9);
        let r_sub = 0.5 * 3f64.sqrt() * cell * (1.0 + 1e-9);
        let margin = spec.cover_mm + 2.0 * h + r_block;
        let mut block_prims: Vec<(u32, u32)> = Vec::new();
        for (i, (a, b)) in spec.bounds.iter().enumerate() {
            let b0 = ((*a - DVec3::splat(margin) - origin) / block_mm).floor();
            let b1 = ((*b + DVec3::splat(margin) - origin) / block_mm).floor();
            let r0 = [
                b0.x.max(0.0) as u32,
                b0.y.max(0.0) as u32,
                b0.z.max(0.0) as u32,
            ];
            let r1 = [
                (b1.x.max(0.0) as u32).min(bdims[0] - 1),
                (b1.y.max(0.0) as u32).min(bdims[1] - 1),
                (b1.z.max(0.0) as u32).min(bdims[2] - 1),
            ];
            for bz in r0[2]..=r1[2] {
                for by in r0[1]..=r1[1] {
                    for bx in r0[0]..=r1[0] {
                        block_prims.push((bx + bdims[0] * (by + bdims[1] * bz), i as u32));
                    }
                }
            }
        }
        // Stable: primitives stay in ascending order within a block.
        block_prims.sort_by_key(|x| x.0);

        // 2. Per block, then per 2×2×2 sub-block, keep the primitives that can matter there:
        //    at a region centre c_R with minimum m_R, where every cell centre is within R of
        //    c_R, a primitive is needed only if f(c_R) ≤ m_R + 2R + 2h (it is then within 2h
        //    of the minimum at some cell centre), and the region has no stored cell if
        //    m_R − R > τ. Then per cell: its minimum, the upper bound U and the candidates.
        let nblocks = bdims[0] as usize * bdims[1] as usize * bdims[2] as usize;
        let mut blocks = vec![EMPTY; nblocks];
        let mut cell_start: Vec<u32> = Vec::new();
        let mut items: Vec<Candidate> = Vec::new();
        let mut list: Vec<(f64, u32, f64, DVec3)> = Vec::new();
        let mut block_cells: Vec<Vec<Candidate>> = vec![Vec::new(); BLOCK_CELLS];
        // Scan `from`, a list of (value at the parent region's centre, primitive) sorted
        // ascending, at `c`, which is `dist` from that centre. By the Lipschitz bound an entry
        // whose parent value exceeds the running minimum + `dist` + `band` is more than `band`
        // above the minimum here, and so is every later entry: the scan stops. Leaves the
        // visited (value here, primitive) pairs within `band` of the minimum in `out`
        // (ascending, or only the first few sorted); returns the minimum.
        let scan = |from: &[(f64, u32)],
                    c: DVec3,
                    dist: f64,
                    band: f64,
                    sorted: bool,
                    out: &mut Vec<(f64, u32)>|
         -> f64 {
            out.clear();
            let mut min = f64::INFINITY;
            for &(parent, i) in from {
                if parent - dist > min + band + slack {
                    break;
                }
                let v = eval(i as usize, c);
                min = min.min(v);
                out.push((v, i));
            }
            out.retain(|x| x.0 <= min + band + slack);
            let by_value = |x: &(f64, u32), y: &(f64, u32)| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1));
            if sorted {
                out.sort_unstable_by(by_value);
            } else if out.len() > UPPER_TRIES {
                // Only the nearest few need to come first (for U).
                out.select_nth_unstable_by(UPPER_TRIES, by_value);
                out[..UPPER_TRIES].sort_unstable_by(by_value);
            }
            min
        };
        let mut assigned: Vec<(f64, u32)> = Vec::new();
        let mut block_list: Vec<(f64, u32)> = Vec::new();
        let mut sub_list: Vec<(f64, u32)> = Vec::new();
        let mut here: Vec<(f64, u32)> = Vec::new();
        let mut k = 0;
        while k < block_prims.len() {
            let id = block_prims[k].0;
            let mut e = k;
            while e < block_prims.len() && block_prims[e].0 == id {
                e += 1;
            }
            assigned.clear();
            assigned.extend(block_prims[k..e].iter().map(|x| (f64::NEG_INFINITY, x.1)));
            k = e;
            let bx = id % bdims[0];
            let by = (id / bdims[0]) % bdims[1];
            let bz = id / (bdims[0] * bdims[1]);
            let base = [bx * BLOCK, by * BLOCK, bz * BLOCK];
            let block_centre =
                origin + (DVec3::new(bx as f64, by as f64, bz as f64) + 0.5) * block_mm;
            let min = scan(
                &assigned,
                block_centre,
                0.0,
                2.0 * r_block + 2.0 * h,
                true,
                &mut block_list,
            );
            if min - r_block > spec.cover_mm {
                continue;
            }
            for out in block_cells.iter_mut() {
                out.clear();
            }
            let mut any = false;
            for sub in 0..8u32 {
                let s0 = [
                    base[0] + 2 * (sub & 1),
                    base[1] + 2 * ((sub >> 1) & 1),
                    base[2] + 2 * (sub >> 2),
                ];
                let sub_centre = origin
                    + DVec3::new(s0[0] as f64 + 1.0, s0[1] as f64 + 1.0, s0[2] as f64 + 1.0) * cell;
                let min = scan(
                    &block_list,
                    sub_centre,
                    sub_centre.distance(block_centre) * (1.0 + 1e-12),
                    2.0 * r_sub + 2.0 * h,
                    true,
                    &mut sub_list,
                );
                if min - r_sub > spec.cover_mm {
                    continue;
                }
                for local_sub in 0..8u32 {
                    let (ix, iy, iz) = (
                        s0[0] + (local_sub & 1),
                        s0[1] + ((local_sub >> 1) & 1),
                        s0[2] + (local_sub >> 2),
                    );
                    if ix >= dims[0] || iy >= dims[1] || iz >= dims[2] {
                        continue;
                    }
                    let c = centre_of(ix, iy, iz);
                    // Candidates have f(c) ≤ U + h ≤ min + 2h.
                    let min = scan(
                        &sub_list,
                        c,
                        c.distance(sub_centre) * (1.0 + 1e-12),
                        2.0 * h,
                        false,
                        &mut here,
                    );
                    if min > spec.cover_mm {
                        continue;
                    }
                    // U = min over primitives of their maximum over the corners. A corner
                    // maximum is ≥ the centre value, so visit primitives by increasing f(c)
                    // (the first few of `here` are sorted) and stop at the first f(c) ≥ U.
                    // Looking at only the nearest few still gives an upper bound (a slightly
                    // larger U only adds candidates) and saves most corner evaluations on
                    // fine meshes.
                    let mut upper = f64::INFINITY;
                    for &(d, i) in here.iter().take(UPPER_TRIES) {
                        if d >= upper {
                            break;
                        }
                        let worst = corners
                            .iter()
                            .map(|o| eval(i as usize, c + *o))
                            .fold(f64::NEG_INFINITY, f64::max);
                        upper = upper.min(worst);
                    }
                    list.clear();
                    for &(d, i) in &here {
                        // L ≥ f(c) − h, so only these can pass; then the exact bound.
                        if d - h > upper + slack {
                            continue;
                        }
                        let g = grad(i as usize, c);
                        let lower = d - half * (g.x.abs() + g.y.abs() + g.z.abs()).min(3f64.sqrt());
                        if lower <= upper + slack {
                            list.push((lower, i, d, g));
                        }
                    }
                    list.sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                    let local = (ix - base[0]) as usize
                        | ((iy - base[1]) as usize) << BLOCK_SHIFT
                        | ((iz - base[2]) as usize) << (2 * BLOCK_SHIFT);
                    block_cells[local].extend(list.iter().map(|&(lower, index, d, g)| {
                        Candidate::new(lower, index, d, g, half, slack)
                    }));
                    any = true;
                }
            }
            if !any {
                continue;
            }
            if cell_start.len() + BLOCK_CELLS >= u32::MAX as usize {
                return Err(AnatomyError::Invalid(
                    "lumen index: too many occupied cells".into(),
                ));
            }
            blocks[id as usize] = cell_start.len() as u32;
            for out in &block_cells {
                cell_start.push(items.len() as u32);
                items.extend_from_slice(out);
            }
            if items.len() >= u32::MAX as usize {
                return Err(AnatomyError::Invalid(
                    "lumen index: too many candidates".into(),
                ));
            }
        }
        cell_start.push(items.len() as u32);

        Ok(SparseGrid {
            origin,
            inv_cell: 1.0 / cell,
            cell_mm: cell,
            dims,
            bdims: [bdims[0], bdims[1]],
            blocks,
            cell_start,
            items,
        })
    }

    /// The candidate list of the cell holding `p` and `p` minus the cell centre (for
    /// [`Candidate::bound`]), or `None` when that cell is not stored (far from every
    /// primitive, outside the grid, or `p` not finite).
    #[inline(always)]
    pub(crate) fn candidates(&self, p: DVec3) -> Option<(&[Candidate], DVec3)> {
        let q = (p - self.origin) * self.inv_cell;
        // Also rejects NaN.
        if !(q.x >= 0.0 && q.y >= 0.0 && q.z >= 0.0) {
            return None;
        }
        // `as` saturates, so huge values fail the range test below.
        let (ix, iy, iz) = (q.x as u32, q.y as u32, q.z as u32);
        if ix >= self.dims[0] || iy >= self.dims[1] || iz >= self.dims[2] {
            return None;
        }
        let b = (ix >> BLOCK_SHIFT) as usize
            + self.bdims[0] as usize
                * ((iy >> BLOCK_SHIFT) as usize
                    + self.bdims[1] as usize * (iz >> BLOCK_SHIFT) as usize);
        let base = self.blocks[b];
        if base == EMPTY {
            return None;
        }
        let c = base as usize
            + ((ix & (BLOCK - 1)) as usize
                | ((iy & (BLOCK - 1)) as usize) << BLOCK_SHIFT
                | ((iz & (BLOCK - 1)) as usize) << (2 * BLOCK_SHIFT));
        let s = self.cell_start[c] as usize;
        let e = self.cell_start[c + 1] as usize;
        if s == e {
            None
        } else {
            let offset = (q - DVec3::new(ix as f64, iy as f64, iz as f64) - 0.5) * self.cell_mm;
            Some((&self.items[s..e], offset))
        }
    }

    /// Cell edge actually used, mm.
    pub(crate) fn cell_mm(&self) -> f64 {
        self.cell_mm
    }

    /// Summary numbers: (stored cells, total candidates, bytes of index).
    pub(crate) fn stats(&self) -> GridStats {
        let stored = self.cell_start.windows(2).filter(|w| w[1] > w[0]).count();
        GridStats {
            cell_mm: self.cell_mm,
            stored_cells: stored,
            mean_candidates: self.items.len() as f64 / stored.max(1) as f64,
            bytes: 4 * (self.blocks.len() + self.cell_start.len())
                + std::mem::size_of::<Candidate>() * self.items.len(),
        }
    }
}

/// Size figures of a lumen index, for reports and tuning.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GridStats {
    /// Cell edge, mm.
    pub cell_mm: f64,
    /// Number of stored (covered) cells.
    pub stored_cells: usize,
    /// Mean candidate-list length over stored cells.
    pub mean_candidates: f64,
    /// Memory held by the grid tables, bytes.
    pub bytes: usize,
}

/// The largest `f32` not above `x`.
fn round_down(x: f64) -> f32 {
    let y = x as f32;
    if y as f64 > x {
        y.next_down()
    } else {
        y
    }
}

/// Half the diagonal of a cube of edge `cell`, inflated a hair for rounding at cell faces.
fn half_diagonal(cell: f64) -> f64 {
    0.5 * 3f64.sqrt() * cell * (1.0 + 1e-9) + 1e-12
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Points on a few spheres: the grid's minimum must equal the brute-force minimum.
    #[test]
    fn candidate_lists_are_conservative() {
        let centres = [
            DVec3::new(0.0, 0.0, 0.0),
            DVec3::new(3.0, 0.5, 0.0),
            DVec3::new(1.0, 4.0, -2.0),
        ];
        let radii = [1.0, 0.7, 1.5];
        let bounds: Vec<_> = centres
            .iter()
            .zip(radii)
            .map(|(c, r)| (*c - DVec3::splat(r), *c + DVec3::splat(r)))
            .collect();
        let f = |i: usize, p: DVec3| p.distance(centres[i]) - radii[i];
        let g = |i: usize, p: DVec3| (p - centres[i]).normalize_or_zero();
        let grid = SparseGrid::build(
            &GridSpec {
                cell_mm: 0.7,
                cover_mm: 1.0,
                bounds: &bounds,
            },
            f,
            g,
        )
        .unwrap();
        let mut covered = 0;
        for k in 0..20_000 {
            // A deterministic low-discrepancy walk over the bounds.
            let t = k as f64;
            let p = DVec3::new(
                -3.0 + 9.0 * (t * 0.618_034).fract(),
                -3.0 + 10.0 * (t * 0.754_878).fract(),
                -5.0 + 8.0 * (t * 0.569_840).fract(),
            );
            let brute = (0..3).map(|i| f(i, p)).fold(f64::INFINITY, f64::min);
            match grid.candidates(p) {
                Some(list) => {
                    covered += 1;
                    let (list, offset) = list;
                    let fast = list
                        .iter()
                        .map(|c| f(c.index as usize, p))
                        .fold(f64::INFINITY, f64::min);
                    assert_eq!(fast, brute, "at {p}");
                    for c in list {
                        assert!(c.lower_mm as f64 <= f(c.index as usize, p));
                        assert!(c.bound(offset) <= f(c.index as usize, p));
                    }
                }
                None => assert!(brute > 1.0 - half_diagonal(0.7), "uncovered near point {p}"),
            }
        }
        assert!(covered > 1000);
    }

    #[test]
    fn rejects_bad_input() {
        assert!(SparseGrid::build(
            &GridSpec {
                cell_mm: 1.0,
                cover_mm: 1.0,
                bounds: &[]
            },
            |_, _| 0.0,
            |_, _| DVec3::ZERO
        )
        .is_err());
        let b = [(DVec3::ZERO, DVec3::ONE)];
        for cell in [0.0, -1.0, f64::NAN] {
            assert!(SparseGrid::build(
                &GridSpec {
                    cell_mm: cell,
                    cover_mm: 1.0,
                    bounds: &b
                },
                |_, _| 0.0,
                |_, _| DVec3::ZERO
            )
            .is_err());
        }
        let grid = SparseGrid::build(
            &GridSpec {
                cell_mm: 1.0,
                cover_mm: 1.0,
                bounds: &b,
            },
            |_, p| p.distance(DVec3::splat(0.5)) - 0.5,
            |_, p| (p - DVec3::splat(0.5)).normalize_or_zero(),
        )
        .unwrap();
        assert!(grid.candidates(DVec3::NAN).is_none());
        assert!(grid.candidates(DVec3::splat(1e300)).is_none());
        assert!(grid.candidates(DVec3::splat(-1e300)).is_none());
        assert!(grid.candidates(DVec3::splat(0.5)).is_some());
    }
}
