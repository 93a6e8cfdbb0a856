//! The lumen of a centerline tree: a union of "round cones", indexed by a sparse grid.
//!
//! Why round cones: the tube swept by a sphere whose radius varies linearly along one
//! centerline segment is the convex hull of the two end spheres. Consecutive segments share
//! their end sphere, so the union is watertight at every polyline vertex and at bifurcations
//! (branches overlap), with no caps or gaps to patch. Each primitive has a closed-form exact
//! signed distance, so the union's signed distance is a minimum over a few primitives.
//!
//! **What the minimum means.** Outside the lumen, `min_i f_i` is the exact euclidean distance
//! to the union. Inside, `−min_i f_i` is the largest depth inside any single primitive: a
//! lower bound on the depth inside the union, equal to it except near places where tubes
//! overlap (joints, sharp inner bends), where a wall hidden inside another tube can be the
//! one measured. Near the visible wall (what contact needs) it is exact.
//!
//! **Ties.** The winner is the primitive with the smallest distance, the lowest index among
//! exact ties, so the normal is a deterministic function of the point, and the grid answer
//! equals the brute-force answer bit for bit.

use glam::DVec3;

use super::centerline::{CenterlineIndex, CenterlineLocation};
use super::grid::{Candidate, GridSpec, GridStats, SparseGrid};
use super::{Lumen, WallSample};
use crate::error::{AnatomyError, Result};
use crate::tree::{BranchEnd, VesselTree};

/// Tuning of a [`TubeLumen`] index.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TubeLumenParams {
    /// Grid cell edge, mm. Default 1.0.
    pub cell_mm: f64,
    /// How far outside the wall the fast path reaches, mm: every point with signed distance
    /// ≤ `margin_mm` is answered from the fine grid; points up to about 12 mm outside from a
    /// coarse one (slower), farther points by an exact scan of all primitives. Default 2.0.
    pub margin_mm: f64,
}

impl Default for TubeLumenParams {
    fn default() -> Self {
        TubeLumenParams {
            cell_mm: 1.0,
            margin_mm: 2.0,
        }
    }
}

/// The convex hull of two spheres (centre `a`, radius `ra`) and (centre `a + axis·len`,
/// radius `rb`), with precomputed values for its exact signed distance.
///
/// In the plane through the axis, with `y` the axial and `x` the radial coordinate of the
/// query from `a`, the side of the hull is the common tangent line of the two circles. Its
/// outward normal is `(sin θ, cos θ)` with `sin θ = (ra − rb) / len`; its tangent direction
/// `(cos θ, −sin θ)`. Projecting the query onto the tangent direction gives
/// `s = y cos θ − x sin θ`: `s < 0` means the closest wall point is on sphere `a`,
/// `s > len·cos θ` on sphere `b`, otherwise on the side line, at signed distance
/// `y sin θ + x cos θ − ra`. The region tests are done on squares without a root
/// (`t ↦ t·|t|` is increasing), as in Inigo Quilez's round-cone formula, so that each query
/// takes one square root and no unpredictable branch. One sphere inside the other
/// degenerates to the larger sphere, stored as a 1e-9 mm cylinder on it.
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub(crate) struct RoundCone {
    a: DVec3,
    ra: f64,
    axis: DVec3,
    len: f64,
    sin: f64,
    cos: f64,
    rb: f64,
    /// `cos² θ`.
    cos2: f64,
    /// `sin θ · |sin θ|`.
    ssin2: f64,
}

impl RoundCone {
    /// The hull of sphere (`a`, `ra`) and sphere (`b`, `rb`); radii > 0.
    pub(crate) fn new(a: DVec3, ra: f64, b: DVec3, rb: f64) -> RoundCone {
        let d = b - a;
        let len = d.length();
        if len <= (ra - rb).abs() + 1e-9 {
            // One sphere (nearly) contains the other: the hull is the larger sphere.
            let (c, r) = if ra >= rb { (a, ra) } else { (b, rb) };
            return RoundCone {
                a: c,
                ra: r,
                axis: DVec3::X,
                len: 1e-9,
                sin: 0.0,
                cos: 1.0,
                rb: r,
                cos2: 1.0,
                ssin2: 0.0,
            };
        }
        let sin = (ra - rb) / len;
        let cos = (1.0 - sin * sin).sqrt();
        RoundCone {
            a,
            ra,
            axis: d / len,
            len,
            sin,
            cos,
            rb,
            cos2: cos * cos,
            ssin2: sin * sin.abs(),
        }
    }

    /// Exact signed distance from `p`, mm.
    #[inline(always)]
    pub(crate) fn distance(&self, p: DVec3) -> f64 {
        let pa = p - self.a;
        let y = pa.dot(self.axis);
        let pa2 = pa.length_squared();
        let x2 = (pa2 - y * y).max(0.0);
        let z = y - self.len;
        // s < 0  ⇔  y cos < x sin  ⇔  y|y| cos² < sin|sin| x²; likewise for s > len cos θ.
        let k = self.ssin2 * x2;
        let in_b = z * z.abs() * self.cos2 > k;
        let in_a = y * y.abs() * self.cos2 < k;
        // Region choice by bit masks, not branches: which region wins is unpredictable, and
        // the baseline x86-64 target has no blend instruction for `select` to use.
        let mb = (in_b as u64).wrapping_neg();
        let ma = ((in_a & !in_b) as u64).wrapping_neg();
        let ms = !(mb | ma);
        let arg = f64::from_bits(
            ((x2 + z * z).to_bits() & mb)
                | (pa2.to_bits() & ma)
                | ((x2 * self.cos2).to_bits() & ms),
        );
        let add = f64::from_bits((y * self.sin).to_bits() & ms);
        let r = f64::from_bits((self.rb.to_bits() & mb) | (self.ra.to_bits() & !mb));
        arg.sqrt() + add - r
    }

    /// Exact signed distance and outward unit normal (the gradient) at `p`.
    pub(crate) fn sample(&self, p: DVec3) -> WallSample {
        self.sample_with(p, self.distance(p))
    }

    /// The same, given `distance(p)` already computed.
    #[inline(always)]
    pub(crate) fn sample_with(&self, p: DVec3, distance_mm: f64) -> WallSample {
        let pa = p - self.a;
        let y = pa.dot(self.axis);
        let radial = pa - self.axis * y;
        let x = radial.length();
        let s = y * self.cos - x * self.sin;
        let normal = if s < 0.0 {
            pa.try_normalize().unwrap_or(-self.axis)
        } else if s > self.len * self.cos {
            (pa - self.axis * self.len)
                .try_normalize()
                .unwrap_or(self.axis)
        } else {
            // Radial unit vector; any perpendicular when on the axis (still a subgradient).
            let q = if x > 1e-12 {
                radial / x
            } else {
                self.axis.any_orthonormal_vector()
            };
            (self.axis * self.sin + q * self.cos).normalize()
        };
        WallSample {
            signed_distance_mm: distance_mm,
            normal,
        }
    }

    /// Axis-aligned bounds (min, max), mm.
    pub(crate) fn bounds(&self) -> (DVec3, DVec3) {
        let b = self.a + self.axis * self.len;
        (
            (self.a - DVec3::splat(self.ra)).min(b - DVec3::splat(self.rb)),
            (self.a + DVec3::splat(self.ra)).max(b + DVec3::splat(self.rb)),
        )
    }
}

/// The round cones of a tree: one per centerline segment, in branch then point order, then
/// one connector per joint whose child end does not coincide with its host point (from the
/// host point, with the smaller of the two radii there, to the child end, with the child's
/// radius), so that an offset child still joins its host watertight.
pub(crate) fn tree_cones(tree: &VesselTree) -> Result<Vec<RoundCone>> {
    check_tree(tree)?;
    let mut cones = Vec::new();
    for b in &tree.branches {
        for k in 1..b.points_mm.len() {
            cones.push(RoundCone::new(
                b.points_mm[k - 1],
                b.radii_mm[k - 1],
                b.points_mm[k],
                b.radii_mm[k],
            ));
        }
    }
    for j in &tree.joints {
        let child = &tree.branches[j.branch];
        let host = &tree.branches[j.host];
        let k = match j.end {
            BranchEnd::Start => 0,
            BranchEnd::End => child.points_mm.len() - 1,
        };
        let (pc, rc) = (child.points_mm[k], child.radii_mm[k]);
        let (ph, rh) = (host.points_mm[j.host_point], host.radii_mm[j.host_point]);
        if pc.distance(ph) > 1e-9 {
            cones.push(RoundCone::new(ph, rc.min(rh), pc, rc));
        }
    }
    Ok(cones)
}

/// The checks the lumen indexes rely on (a subset of [`VesselTree::validate`] that allows
/// disconnected trees): branches exist, each with ≥ 2 finite points and as many positive
/// finite radii, and joints refer to existing points.
pub(crate) fn check_tree(tree: &VesselTree) -> Result<()> {
    if tree.branches.is_empty() {
        return Err(AnatomyError::Invalid("the tree has no branches".into()));
    }
    for (bi, b) in tree.branches.iter().enumerate() {
        let who = format!("branch {bi} '{}'", b.name);
        if b.points_mm.len() < 2 {
            return Err(AnatomyError::Invalid(format!(
                "{who}: needs at least 2 centerline points, has {}",
                b.points_mm.len()
            )));
        }
        if b.radii_mm.len() != b.points_mm.len() {
            return Err(AnatomyError::Invalid(format!(
                "{who}: {} points but {} radii",
                b.points_mm.len(),
                b.radii_mm.len()
            )));
        }
        for (i, (p, r)) in b.points_mm.iter().zip(&b.radii_mm).enumerate() {
            if !p.is_finite() {
                return Err(AnatomyError::Invalid(format!(
                    "{who}: point {i} is not finite ({p})"
                )));
            }
            if !(r.is_finite() && *r > 0.0) {
                return Err(AnatomyError::Invalid(format!(
                    "{who}: radius at point {i} must be > 0 mm, is {r}"
                )));
            }
        }
    }
    for (ji, j) in tree.joints.iter().enumerate() {
        let n = tree.branches.len();
        if j.branch >= n || j.host >= n {
            return Err(AnatomyError::Invalid(format!(
                "joint {ji}: branch {} or host {} does not exist ({n} branches)",
                j.branch, j.host
            )));
        }
        if j.host_point >= tree.branches[j.host].len() {
            return Err(AnatomyError::Invalid(format!(
                "joint {ji}: host point {} beyond host '{}' ({} points)",
                j.host_point,
                tree.branches[j.host].name,
                tree.branches[j.host].len()
            )));
        }
    }
    Ok(())
}

/// The winning cone over all cones (smallest distance, lowest index on ties) and its distance.
fn argmin_all(cones: &[RoundCone], p: DVec3) -> Option<(usize, f64)> {
    let mut best = f64::INFINITY;
    let mut win = None;
    for (i, c) in cones.iter().enumerate() {
        let d = c.distance(p);
        if d < best {
            best = d;
            win = Some(i);
        }
    }
    win.map(|i| (i, best))
}

/// The same over a cell's candidates, which are sorted by their cell-wide lower bound: stop
/// at the first bound above the best distance (no later candidate can win or tie), and skip
/// a candidate whose bound at this point is above it.
///
/// (Measured: plain branches beat branch-free updates here; the exit test then does not
/// wait for each square root, the CPU runs ahead on the predicted path.)
#[inline(always)]
fn argmin_cell(
    cones: &[RoundCone],
    (list, offset): (&[Candidate], DVec3),
    p: DVec3,
) -> Option<(usize, f64)> {
    let mut best = f64::INFINITY;
    let mut win = u32::MAX;
    for c in list {
        if c.lower_mm as f64 > best {
            break;
        }
        // The point's own lower bound (supporting plane): skips most candidates cheaply.
        if c.bound(offset) > best {
            continue;
        }
        let d = cones[c.index as usize].distance(p);
        if d < best || (d == best && c.index < win) {
            best = d;
            win = c.index;
        }
    }
    (win != u32::MAX).then_some((win as usize, best))
}

/// The sample for a non-finite query point.
const NAN_SAMPLE: WallSample = WallSample {
    signed_distance_mm: f64::NAN,
    normal: DVec3::ZERO,
};

/// Slow reference: signed distance and normal of the tree's lumen at `p_mm` by scanning every
/// primitive (building them first). Same definition as [`TubeLumen::wall`]; use it in tests,
/// never in a loop. Returns `Err` for a structurally broken tree; a non-finite point gives a
/// NaN distance and a zero normal.
pub fn brute_force_wall(tree: &VesselTree, p_mm: DVec3) -> Result<WallSample> {
    let cones = tree_cones(tree)?;
    Ok(match argmin_all(&cones, p_mm) {
        Some((i, d)) => cones[i].sample_with(p_mm, d),
        None => NAN_SAMPLE,
    })
}

/// Fast signed distance to the lumen of a centerline tree (see the module doc).
///
/// ```
/// use anatomy::{Artery, Branch, Label, Lumen, Side, TubeLumen, VesselTree};
/// use glam::DVec3;
/// // A straight 20 mm vessel of radius 1.5 mm along +z.
/// let tree = VesselTree {
///     branches: vec![Branch {
///         name: "R ICA".into(),
///         label: Label::new(Artery::Ica, Side::Right),
///         points_mm: (0..=20).map(|k| DVec3::new(0.0, 0.0, k as f64)).collect(),
///         radii_mm: vec![1.5; 21],
///         segments: vec![],
///     }],
///     joints: vec![],
/// };
/// let lumen = TubeLumen::new(&tree).unwrap();
/// let w = lumen.wall(DVec3::new(1.0, 0.0, 10.0));
/// assert!((w.signed_distance_mm - (1.0 - 1.5)).abs() < 1e-12);
/// assert!((w.normal - DVec3::X).length() < 1e-12);
/// let c = lumen.nearest_centerline(DVec3::new(1.0, 0.0, 10.3));
/// assert!((c.arc_mm - 10.3).abs() < 1e-12);
/// ```
#[derive(Clone, Debug)]
pub struct TubeLumen {
    cones: Vec<RoundCone>,
    /// The fast path, near the wall.
    grid: SparseGrid,
    /// A coarse grid for points up to [`FAR_COVER_MM`] outside (same guarantee, longer
    /// lists), so that a rod node a few mm out does not fall to the full scan.
    far: SparseGrid,
    centerline: CenterlineIndex,
}

/// Cell edge of the coarse grid, mm.
const FAR_CELL_MM: f64 = 4.0;
/// Cover threshold of the coarse grid, mm: points up to about this far outside the wall
/// (minus half a coarse cell diagonal) avoid the full scan.
const FAR_COVER_MM: f64 = 16.0;

impl TubeLumen {
    /// Index the lumen of `tree` with default parameters.
    pub fn new(tree: &VesselTree) -> Result<TubeLumen> {
        TubeLumen::with_params(tree, TubeLumenParams::default())
    }

    /// Index the lumen of `tree` with the given cell size and margin.
    pub fn with_params(tree: &VesselTree, params: TubeLumenParams) -> Result<TubeLumen> {
        if !(params.margin_mm.is_finite() && params.margin_mm >= 0.0) {
            return Err(AnatomyError::Param {
                name: "margin_mm",
                message: format!("must be ≥ 0 mm, is {}", params.margin_mm),
            });
        }
        let cones = tree_cones(tree)?;
        let bounds: Vec<_> = cones.iter().map(RoundCone::bounds).collect();
        let h = 0.5 * 3f64.sqrt() * params.cell_mm;
        let grid = SparseGrid::build(
            &GridSpec {
                cell_mm: params.cell_mm,
                cover_mm: params.margin_mm + h,
                bounds: &bounds,
            },
            |i, c| cones[i].distance(c),
            |i, c| cones[i].sample(c).normal,
        )?;
        let far = SparseGrid::build(
            &GridSpec {
                cell_mm: FAR_CELL_MM.max(params.cell_mm),
                cover_mm: FAR_COVER_MM,
                bounds: &bounds,
            },
            |i, c| cones[i].distance(c),
            |i, c| cones[i].sample(c).normal,
        )?;
        let r_max = tree
            .branches
            .iter()
            .flat_map(|b| b.radii_mm.iter().copied())
            .fold(0.0, f64::max);
        let centerline =
            CenterlineIndex::with_cell(tree, params.cell_mm, r_max + params.margin_mm)?;
        Ok(TubeLumen {
            cones,
            grid,
            far,
            centerline,
        })
    }

    /// The nearest point on any branch centerline to `p_mm` (see [`CenterlineLocation`]).
    pub fn nearest_centerline(&self, p_mm: DVec3) -> CenterlineLocation {
        self.centerline.nearest(p_mm)
    }

    /// Number of round-cone primitives (segments plus joint connectors).
    pub fn primitive_count(&self) -> usize {
        self.cones.len()
    }

    /// Size of the wall index.
    pub fn grid_stats(&self) -> GridStats {
        self.grid.stats()
    }

    /// The centerline index used by [`TubeLumen::nearest_centerline`].
    pub fn centerline_index(&self) -> &CenterlineIndex {
        &self.centerline
    }

    /// Cell edge used by the index, mm (the requested one unless the tree is huge).
    pub fn cell_mm(&self) -> f64 {
        self.grid.cell_mm()
    }
}

impl Lumen for TubeLumen {
    #[inline]
    fn wall(&self, p_mm: DVec3) -> WallSample {
        let win = match self.grid.candidates(p_mm) {
            Some(list) => argmin_cell(&self.cones, list, p_mm),
            None => match self.far.candidates(p_mm) {
                Some(list) => argmin_cell(&self.cones, list, p_mm),
                None => argmin_all(&self.cones, p_mm),
            },
        };
        match win {
            Some((i, d)) => self.cones[i].sample_with(p_mm, d),
            None => NAN_SAMPLE,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// Inigo Quilez's one-square-root formula for the same solid, as an independent check.
    fn iq_round_cone(p: DVec3, a: DVec3, b: DVec3, r1: f64, r2: f64) -> f64 {
        let ba = b - a;
        let l2 = ba.dot(ba);
        let rr = r1 - r2;
        let a2 = l2 - rr * rr;
        let il2 = 1.0 / l2;
        let pa = p - a;
        let y = pa.dot(ba);
        let z = y - l2;
        let x2 = (pa * l2 - ba * y).length_squared();
        let y2 = y * y * l2;
        let z2 = z * z * l2;
        let k = rr.signum() * rr * rr * x2;
        if z.signum() * a2 * z2 > k {
            return (x2 + z2).sqrt() * il2 - r2;
        }
        if y.signum() * a2 * y2 < k {
            return (x2 + y2).sqrt() * il2 - r1;
        }
        ((x2 * a2 * il2).sqrt() + y * rr) * il2 - r1
    }

    /// Samples of the surfaces of the spheres swept along the segment. Their union is the
    /// hull, so every sample lies in the solid and the hull's boundary is covered by them:
    /// for a point outside, the nearest sample is at least the exact distance away and at
    /// most the exact distance plus the sampling error.
    fn swept_sphere_samples(a: DVec3, ra: f64, b: DVec3, rb: f64) -> Vec<DVec3> {
        let mut out = Vec::new();
        let (n_t, n_theta, n_phi) = (60, 48, 96);
        for k in 0..=n_t {
            let t = k as f64 / n_t as f64;
            let c = a.lerp(b, t);
            let r = ra + t * (rb - ra);
            for i in 0..=n_theta {
                let th = std::f64::consts::PI * i as f64 / n_theta as f64;
                for j in 0..n_phi {
                    let ph = 2.0 * std::f64::consts::PI * j as f64 / n_phi as f64;
                    out.push(
                        c + r * DVec3::new(th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()),
                    );
                }
            }
        }
        out
    }

    #[test]
    fn round_cone_matches_independent_formula() {
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        for _ in 0..200 {
            let a = DVec3::new(
                rng.random_range(-3.0..3.0),
                rng.random_range(-3.0..3.0),
                0.0,
            );
            let b = a + DVec3::new(
                rng.random_range(-4.0..4.0),
                rng.random_range(-4.0..4.0),
                rng.random_range(0.5..4.0),
            );
            let ra: f64 = rng.random_range(0.3..2.0);
            let rb = rng.random_range(0.3..2.0);
            if (b - a).length() <= (ra - rb).abs() + 1e-3 {
                continue;
            }
            let cone = RoundCone::new(a, ra, b, rb);
            for _ in 0..50 {
                let p = DVec3::new(
                    rng.random_range(-8.0..8.0),
                    rng.random_range(-8.0..8.0),
                    rng.random_range(-5.0..9.0),
                );
                let d = cone.distance(p);
                let e = iq_round_cone(p, a, b, ra, rb);
                assert!((d - e).abs() < 1e-9, "{d} vs {e} at {p}");
                // Gradient matches finite differences away from the region boundaries.
                let g = cone.sample(p).normal;
                let eps = 1e-6;
                let fd = DVec3::new(
                    cone.distance(p + DVec3::X * eps) - cone.distance(p - DVec3::X * eps),
                    cone.distance(p + DVec3::Y * eps) - cone.distance(p - DVec3::Y * eps),
                    cone.distance(p + DVec3::Z * eps) - cone.distance(p - DVec3::Z * eps),
                ) / (2.0 * eps);
                assert!((fd - g).length() < 1e-4, "normal {g} vs fd {fd} at {p}");
            }
        }
    }

    #[test]
    fn round_cone_outside_distance_equals_distance_to_sampled_surface() {
        let (a, ra, b, rb) = (DVec3::ZERO, 1.6, DVec3::new(0.5, 0.3, 4.0), 0.6);
        let cone = RoundCone::new(a, ra, b, rb);
        let samples = swept_sphere_samples(a, ra, b, rb);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mut checked = 0;
        while checked < 30 {
            let p = DVec3::new(
                rng.random_range(-5.0..5.0),
                rng.random_range(-5.0..5.0),
                rng.random_range(-4.0..8.0),
            );
            let d = cone.distance(p);
            if d <= 0.3 {
                continue;
            }
            checked += 1;
            let s = samples
                .iter()
                .map(|q| q.distance(p))
                .fold(f64::INFINITY, f64::min);
            assert!(
                s >= d - 1e-9 && s <= d + 0.03,
                "sampled {s} vs exact {d} at {p}"
            );
        }
    }

    #[test]
    fn degenerate_cone_is_the_larger_sphere() {
        let cone = RoundCone::new(DVec3::ZERO, 2.0, DVec3::new(0.5, 0.0, 0.0), 1.0);
        let p = DVec3::new(0.0, 3.0, 0.0);
        assert!((cone.distance(p) - 1.0).abs() < 1e-8);
        assert!((cone.sample(p).normal - DVec3::Y).length() < 1e-8);
        let q = DVec3::new(-2.0, -2.0, 1.0);
        assert!((cone.distance(q) - (3.0 - 2.0)).abs() < 1e-8);
        let cone = RoundCone::new(DVec3::ZERO, 1.0, DVec3::new(0.5, 0.0, 0.0), 2.0);
        assert!((cone.distance(DVec3::new(0.5, 3.0, 0.0)) - 1.0).abs() < 1e-8);
    }
}
