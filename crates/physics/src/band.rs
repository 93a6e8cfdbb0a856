//! Symmetric banded matrices and their Cholesky factorisation.
//!
//! **Why banded.** Each rod node has 3 unknowns and its bending element couples it with
//! the nodes one and two places away, so the Newton matrix of the rod is symmetric with
//! half-bandwidth 8. A banded Cholesky costs O(n·8²/2) — a few microseconds for 150 nodes
//! — and needs no allocation once the storage is sized, which keeps every solver
//! iteration linear in the number of nodes. Rows are fixed-size arrays so the inner
//! loops unroll.
//!
//! **Indefinite matrices.** [`Band::factor_modified`] turns a non-positive pivot positive
//! (a modified Cholesky in the spirit of Gill & Murray), so the factorisation always
//! succeeds and the step it gives is a descent direction.

/// Half-bandwidth in scalars (3 dofs per node, coupling two nodes apart: 3·2 + 2).
pub(crate) const HALF_BAND: usize = 8;
const W: usize = HALF_BAND + 1;

/// A symmetric matrix of order `n` storing its lower band: row k holds columns
/// k−8 ..= k at `rows[k][c + 8 − k]` (entries left of column 0 stay zero).
#[derive(Clone, Debug, Default)]
pub(crate) struct Band {
    n: usize,
    rows: Vec<[f64; W]>,
    /// Scratch for the solve: 8 leading zeros then the vector.
    pad: Vec<f64>,
}

impl Band {
    /// Resize to order `n` and zero every entry (keeps capacity: no allocation after the
    /// largest size has been seen).
    pub fn reset(&mut self, n: usize) {
        self.n = n;
        self.rows.clear();
        self.rows.resize(n, [0.0; W]);
    }

    /// Order of the matrix.
    pub fn order(&self) -> usize {
        self.n
    }

    /// Add `v` to entry (r, c) with c ≤ r ≤ c + 8 (lower triangle only).
    #[inline(always)]
    pub fn add_lower(&mut self, r: usize, c: usize, v: f64) {
        debug_assert!(c <= r && r - c <= HALF_BAND);
        self.rows[r][c + HALF_BAND - r] += v;
    }

    /// Set entry (r, c) with c ≤ r.
    #[cfg(test)]
    pub fn set_lower(&mut self, r: usize, c: usize, v: f64) {
        self.rows[r][c + HALF_BAND - r] = v;
    }

    /// Add a 3×3 block to node rows `p`, node columns `q` with q ≤ p ≤ q + 2. For p = q
    /// only the lower triangle of `m` is read (the caller passes a symmetric block).
    #[inline]
    pub fn add_block(&mut self, p: usize, q: usize, m: &[[f64; 3]; 3]) {
        debug_assert!(q <= p && p - q <= 2);
        // entry (3p + i, 3q + j) sits at position 3q + j + 8 − 3p − i of row 3p + i
        let off = HALF_BAND + 3 * q - 3 * p;
        let rows: &mut [[f64; W]; 3] = (&mut self.rows[3 * p..3 * p + 3])
            .try_into()
            .expect("3 rows");
        if p == q {
            for i in 0..3 {
                for j in 0..=i {
                    rows[i][off + j - i] += m[i][j];
                }
            }
        } else {
            for i in 0..3 {
                for j in 0..3 {
                    rows[i][off + j - i] += m[i][j];
                }
            }
        }
    }

    /// y = A·x.
    #[cfg(test)]
    pub fn mul(&self, x: &[f64], y: &mut [f64]) {
        let n = self.n;
        y[..n].iter_mut().for_each(|v| *v = 0.0);
        for r in 0..n {
            let c0 = r.saturating_sub(HALF_BAND);
            let mut acc = 0.0;
            for c in c0..r {
                let v = self.rows[r][c + HALF_BAND - r];
                acc += v * x[c];
                y[c] += v * x[r];
            }
            acc += self.rows[r][HALF_BAND] * x[r];
            y[r] += acc;
        }
    }

    /// Copy another matrix's entries (same order).
    pub fn copy_from(&mut self, other: &Band) {
        self.n = other.n;
        self.rows.clear();
        self.rows.extend_from_slice(&other.rows);
    }

    /// Copy rows `from..n` of `other` (same size) into this matrix.
    pub fn copy_rows_from(&mut self, other: &Band, from: usize) {
        debug_assert_eq!(self.n, other.n);
        let from = from.min(other.n);
        self.rows[from..other.n].copy_from_slice(&other.rows[from..other.n]);
    }

    /// In-place Cholesky factorisation A = L·Lᵀ, modified so that it never fails: a pivot
    /// below `rel_floor · A_kk` (or below `abs_floor`) is replaced by
    /// max(|pivot|, flip_floor·A_kk, rel_floor·A_kk, abs_floor) — with `flip_floor` ≈ 1 a
    /// step along an unstable direction is damped like a diagonally scaled gradient step
    /// instead of being blown up by a near-zero pivot. Returns the number of modified
    /// pivots (0 when A was safely positive definite). The diagonal of the factor holds
    /// the reciprocals of L's diagonal.
    pub fn factor_modified(&mut self, rel_floor: f64, abs_floor: f64, flip_floor: f64) -> usize {
        self.factor_modified_from(0, rel_floor, abs_floor, flip_floor)
    }

    /// As [`Band::factor_modified`], for rows `from..n` only: rows before `from` must already
    /// hold the factor of a matrix that agrees with this one there (row r of L depends only
    /// on rows ≤ r of A), so refactoring after a change confined to rows ≥ `from` gives
    /// the same factor, bit for bit, as refactoring it all.
    pub fn factor_modified_from(
        &mut self,
        from: usize,
        rel_floor: f64,
        abs_floor: f64,
        flip_floor: f64,
    ) -> usize {
        let n = self.n;
        let mut modified = 0;
        for r in from.min(n)..n {
            let mut row = self.rows[r];
            let j0 = HALF_BAND.saturating_sub(r);
            if j0 == 0 {
                // a full row (all but the first 8): constant loop bounds, which the compiler
                // unrolls (the same operations in the same order as the general loop)
                let prev: &[[f64; W]; HALF_BAND] =
                    (&self.rows[r - HALF_BAND..r]).try_into().expect("8 rows");
                for j in 0..HALF_BAND {
                    let rc = &prev[j];
                    let mut s = row[j];
                    for t in 0..j {
                        s -= row[t] * rc[t + HALF_BAND - j];
                    }
                    row[j] = s * rc[HALF_BAND];
                }
            } else {
                for j in j0..HALF_BAND {
                    // column c = r − 8 + j; L[r][k]·L[c][k] over k < c, with row c's entry
                    // for k at position t + 8 − j when row r's is at t
                    let c = r + j - HALF_BAND;
                    let rc = &self.rows[c];
                    let mut s = row[j];
                    for t in j0..j {
                        s -= row[t] * rc[t + HALF_BAND - j];
                    }
                    row[j] = s * rc[HALF_BAND];
                }
            }
            let diag = row[HALF_BAND];
            let mut s = diag;
            for t in j0..HALF_BAND {
                s -= row[t] * row[t];
            }
            let floor = (rel_floor * diag.abs()).max(abs_floor);
            let p = if s < floor {
                modified += 1;
                s.abs().max(flip_floor * diag.abs()).max(floor)
            } else {
                s
            };
            row[HALF_BAND] = 1.0 / p.sqrt();
            self.rows[r] = row;
        }
        modified
    }

    /// Solve L·Lᵀ·x = b in place (after [`Band::factor_modified`]).
    pub fn solve_factored(&mut self, b: &mut [f64]) {
        let n = self.n;
        self.pad.clear();
        self.pad.resize(n + HALF_BAND, 0.0);
        let y = &mut self.pad;
        // forward: L y = b (y[r + 8] holds y_r)
        // (fixed-size windows of y: no bounds checks in the inner loops)
        for (r, row) in self.rows[..n].iter().enumerate() {
            let win: &mut [f64; W] = (&mut y[r..r + W]).try_into().expect("9 entries");
            let mut s = b[r];
            for t in 0..HALF_BAND {
                s -= row[t] * win[t];
            }
            win[HALF_BAND] = s * row[HALF_BAND];
        }
        // backward: Lᵀ x = y
        for (r, row) in self.rows[..n].iter().enumerate().rev() {
            let win: &mut [f64; W] = (&mut y[r..r + W]).try_into().expect("9 entries");
            let xr = win[HALF_BAND] * row[HALF_BAND];
            win[HALF_BAND] = xr;
            for t in 0..HALF_BAND {
                win[t] -= row[t] * xr;
            }
        }
        b[..n].copy_from_slice(&y[HALF_BAND..HALF_BAND + n]);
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
        for n in [3, 8, 9, 47] {
            let (mut a, dense) = random_spd(n, 7 + n as u64);
            let x_true: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let b: Vec<f64> = (0..n)
                .map(|r| (0..n).map(|c| dense[r][c] * x_true[c]).sum())
                .collect();
            let mut y = vec![0.0; n];
            a.mul(&x_true, &mut y);
            for (u, v) in y.iter().zip(&b) {
                assert!((u - v).abs() < 1e-12);
            }
            assert_eq!(a.factor_modified(1e-12, 1e-300, 0.0), 0);
            let mut x = b.clone();
            a.solve_factored(&mut x);
            for (u, v) in x.iter().zip(&x_true) {
                assert!((u - v).abs() < 1e-9, "n = {n}: {u} vs {v}");
            }
            assert_eq!(a.order(), n);
        }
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
        assert_eq!(a.factor_modified(1e-8, 1e-300, 0.0), 1);
        let mut x = vec![2.0, 1.0, 3.0];
        a.solve_factored(&mut x);
        for v in x {
            assert!((v - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn refactoring_from_a_row_equals_refactoring_it_all() {
        let n = 47;
        let (a, _) = random_spd(n, 3);
        let mut old = Band::default();
        old.copy_from(&a);
        old.factor_modified(1e-12, 1e-300, 1.0);
        // a change confined to rows ≥ 21 (a diagonal block, as a contact pin adds)
        let mut changed = Band::default();
        changed.copy_from(&a);
        changed.add_block(7, 7, &[[5.0, 1.0, 0.0], [1.0, 4.0, 0.5], [0.0, 0.5, 3.0]]);
        let mut full = Band::default();
        full.copy_from(&changed);
        full.factor_modified(1e-12, 1e-300, 1.0);
        old.copy_rows_from(&changed, 21);
        old.factor_modified_from(21, 1e-12, 1e-300, 1.0);
        assert_eq!(old.rows, full.rows);
    }
}
