//! Symmetric banded matrices and their Cholesky factorisation.
//!
//! **Why banded.** Each rod node has 3 unknowns and its bending element couples it with
//! the nodes one and two places away, so the Newton matrix of the rod is symmetric with
//! half-bandwidth 8. A banded Cholesky costs O(n·8²) — about 25 µs for 150 nodes — and
//! needs no allocation once the storage is sized, which keeps every solver iteration
//! linear in the number of nodes.
//!
//! **Indefinite matrices.** A compressed rod is unstable: its exact Newton matrix has
//! negative directions. [`Band::factor_modified`] turns a non-positive pivot positive
//! (a modified Cholesky in the spirit of Gill & Murray), so the factorisation always
//! succeeds and the Newton step follows negative curvature instead of stalling at the
//! unstable straight shape; the caller's step limit keeps that step bounded.

/// Half-bandwidth in scalars (3 dofs per node, coupling two nodes apart: 3·2 + 2).
pub(crate) const HALF_BAND: usize = 8;
const W: usize = HALF_BAND + 1;

/// A symmetric matrix of order `n` storing its lower band: row k holds columns
/// k−8 ..= k at `a[k·9 + (c + 8 − k)]`.
#[derive(Clone, Debug, Default)]
pub(crate) struct Band {
    n: usize,
    a: Vec<f64>,
}

impl Band {
    /// Resize to order `n` and zero every entry (keeps capacity: no allocation after the
    /// largest size has been seen).
    pub fn reset(&mut self, n: usize) {
        self.n = n;
        self.a.clear();
        self.a.resize(n * W, 0.0);
    }

    /// Order of the matrix.
    #[cfg(test)]
    pub fn order(&self) -> usize {
        self.n
    }

    #[inline(always)]
    fn idx(r: usize, c: usize) -> usize {
        debug_assert!(c <= r && r - c <= HALF_BAND);
        r * W + (c + HALF_BAND - r)
    }

    /// Entry (r, c) for |r − c| ≤ 8 (symmetric access).
    #[inline]
    pub fn get(&self, r: usize, c: usize) -> f64 {
        if c <= r {
            self.a[Self::idx(r, c)]
        } else {
            self.a[Self::idx(c, r)]
        }
    }

    /// Add `v` to entry (r, c) with c ≤ r (lower triangle only).
    #[inline(always)]
    pub fn add_lower(&mut self, r: usize, c: usize, v: f64) {
        let i = Self::idx(r, c);
        self.a[i] += v;
    }

    /// Set entry (r, c) with c ≤ r.
    #[inline(always)]
    pub fn set_lower(&mut self, r: usize, c: usize, v: f64) {
        let i = Self::idx(r, c);
        self.a[i] = v;
    }

    /// The 3×3 block of node rows `p` and node columns `q` (|p − q| ≤ 2), row-major.
    #[inline]
    pub fn block(&self, p: usize, q: usize) -> [[f64; 3]; 3] {
        let mut m = [[0.0; 3]; 3];
        for (i, row) in m.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                *v = self.get(3 * p + i, 3 * q + j);
            }
        }
        m
    }

    /// Add a 3×3 block to node rows `p`, node columns `q` with q ≤ p ≤ q + 2. For p = q
    /// only the lower triangle of `m` is read (the caller passes a symmetric block).
    #[inline]
    pub fn add_block(&mut self, p: usize, q: usize, m: &[[f64; 3]; 3]) {
        debug_assert!(q <= p && p - q <= 2);
        for (i, row) in m.iter().enumerate() {
            let r = 3 * p + i;
            for (j, v) in row.iter().enumerate() {
                let c = 3 * q + j;
                if c <= r {
                    self.add_lower(r, c, *v);
                }
            }
        }
    }

    /// Overwrite the 3×3 block (p, q), q ≤ p ≤ q + 2 (lower triangle only when p = q).
    #[inline]
    pub fn set_block(&mut self, p: usize, q: usize, m: &[[f64; 3]; 3]) {
        debug_assert!(q <= p && p - q <= 2);
        for (i, row) in m.iter().enumerate() {
            let r = 3 * p + i;
            for (j, v) in row.iter().enumerate() {
                let c = 3 * q + j;
                if c <= r {
                    self.set_lower(r, c, *v);
                }
            }
        }
    }

    /// y = A·x.
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        y[..n].iter_mut().for_each(|v| *v = 0.0);
        for r in 0..n {
            let c0 = r.saturating_sub(HALF_BAND);
            let mut acc = 0.0;
            for c in c0..r {
                let v = self.a[Self::idx(r, c)];
                acc += v * x[c];
                y[c] += v * x[r];
            }
            acc += self.a[Self::idx(r, r)] * x[r];
            y[r] += acc;
        }
    }

    /// Copy another matrix's entries (same order).
    pub fn copy_from(&mut self, other: &Band) {
        self.n = other.n;
        self.a.clear();
        self.a.extend_from_slice(&other.a);
    }

    /// In-place Cholesky factorisation A = L·Lᵀ, modified so that it never fails: a pivot
    /// below `rel_floor · A_kk` (or below `abs_floor`) is replaced by
    /// max(|pivot|, rel_floor·A_kk, abs_floor). Returns the number of modified pivots
    /// (0 when A was safely positive definite).
    pub fn factor_modified(&mut self, rel_floor: f64, abs_floor: f64) -> usize {
        let n = self.n;
        let mut modified = 0;
        for r in 0..n {
            let c0 = r.saturating_sub(HALF_BAND);
            for c in c0..=r {
                // sum over k in max(c0, c − 8) .. c of L[r][k]·L[c][k]
                let k0 = c0.max(c.saturating_sub(HALF_BAND));
                let mut s = self.a[Self::idx(r, c)];
                let br = r * W + HALF_BAND - r;
                let bc = c * W + HALF_BAND - c;
                for k in k0..c {
                    s -= self.a[br + k] * self.a[bc + k];
                }
                if c < r {
                    let d = self.a[Self::idx(c, c)];
                    self.a[Self::idx(r, c)] = s / d;
                } else {
                    let diag = self.a[Self::idx(r, r)];
                    let floor = (rel_floor * diag.abs()).max(abs_floor);
                    let p = if s < floor {
                        modified += 1;
                        s.abs().max(floor)
                    } else {
                        s
                    };
                    self.a[Self::idx(r, r)] = p.sqrt();
                }
            }
        }
        modified
    }

    /// Solve L·Lᵀ·x = b in place (after [`Band::factor_modified`]).
    pub fn solve_factored(&self, b: &mut [f64]) {
        let n = self.n;
        // forward: L y = b
        for r in 0..n {
            let c0 = r.saturating_sub(HALF_BAND);
            let br = r * W + HALF_BAND - r;
            let mut s = b[r];
            for c in c0..r {
                s -= self.a[br + c] * b[c];
            }
            b[r] = s / self.a[br + r];
        }
        // backward: Lᵀ x = y
        for r in (0..n).rev() {
            let d = self.a[Self::idx(r, r)];
            let xr = b[r] / d;
            b[r] = xr;
            let c0 = r.saturating_sub(HALF_BAND);
            let br = r * W + HALF_BAND - r;
            for c in c0..r {
                b[c] -= self.a[br + c] * xr;
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn random_spd(n: usize, seed: u64) -> (Band, Vec<Vec<f64>>) {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let mut dense = vec![vec![0.0; n]; n];
        // A = Σ of banded rank-one terms + diagonal: symmetric positive definite.
        for k in 0..n {
            let hi = (k + HALF_BAND).min(n - 1);
            let v: Vec<f64> = (k..=hi).map(|_| rng.random_range(-1.0..1.0)).collect();
            for (i, vi) in v.iter().enumerate() {
                for (j, vj) in v.iter().enumerate() {
                    dense[k + i][k + j] += vi * vj;
                }
            }
            dense[k][k] += 0.1;
        }
        let mut b = Band::default();
        b.reset(n);
        for r in 0..n {
            for c in r.saturating_sub(HALF_BAND)..=r {
                b.set_lower(r, c, dense[r][c]);
            }
        }
        (b, dense)
    }

    #[test]
    fn cholesky_solves_a_random_spd_band_system() {
        let n = 47;
        let (mut a, dense) = random_spd(n, 7);
        let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
        let b: Vec<f64> = (0..n)
            .map(|r| (0..n).map(|c| dense[r][c] * x_true[c]).sum())
            .collect();
        let mut y = vec![0.0; n];
        a.mul(&x_true, &mut y);
        for (u, v) in y.iter().zip(&b) {
            assert!((u - v).abs() < 1e-12);
        }
        assert_eq!(a.factor_modified(1e-12, 1e-300), 0);
        let mut x = b.clone();
        a.solve_factored(&mut x);
        for (u, v) in x.iter().zip(&x_true) {
            assert!((u - v).abs() < 1e-9, "{u} vs {v}");
        }
        assert_eq!(a.order(), n);
    }

    #[test]
    fn modified_cholesky_flips_negative_pivots_and_descends() {
        // diag(2, −1, 3): the modified factor is diag(2, 1, 3), so the step for a gradient
        // g is −(2, 1, 3)⁻¹ g: a descent direction along the negative mode too.
        let mut a = Band::default();
        a.reset(3);
        a.set_lower(0, 0, 2.0);
        a.set_lower(1, 1, -1.0);
        a.set_lower(2, 2, 3.0);
        assert_eq!(a.factor_modified(1e-8, 1e-300), 1);
        let mut x = vec![2.0, 1.0, 3.0];
        a.solve_factored(&mut x);
        for v in x {
            assert!((v - 1.0).abs() < 1e-12);
        }
    }
}
