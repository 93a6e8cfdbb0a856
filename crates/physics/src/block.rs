//! Small dense helpers for the solver's assembly: 3-vectors in the flat gradient array
//! (node k ≥ 1 at entries 3(k−1) … 3(k−1)+2) and 3×3 blocks of the banded Newton matrix.

use glam::DVec3;

/// A 3×3 block, row-major.
pub(crate) type Mat3 = [[f64; 3]; 3];

/// The 3-vector of block `b` of a flat array.
#[inline]
pub(crate) fn v3(g: &[f64], b: usize) -> DVec3 {
    DVec3::new(g[3 * b], g[3 * b + 1], g[3 * b + 2])
}

/// Add `v` to block `b` of a flat array.
#[inline]
pub(crate) fn add3(g: &mut [f64], b: usize, v: DVec3) {
    g[3 * b] += v.x;
    g[3 * b + 1] += v.y;
    g[3 * b + 2] += v.z;
}

/// The outer product a·bᵀ.
#[inline]
pub(crate) fn outer(a: DVec3, b: DVec3) -> Mat3 {
    let (a, b) = (a.to_array(), b.to_array());
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = a[i] * b[j];
        }
    }
    m
}

/// sa·a + sb·b.
#[inline]
pub(crate) fn madd(a: &Mat3, b: &Mat3, sa: f64, sb: f64) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = sa * a[i][j] + sb * b[i][j];
        }
    }
    m
}

/// aᵀ.
#[inline]
pub(crate) fn transpose(a: &Mat3) -> Mat3 {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = a[j][i];
        }
    }
    m
}

/// The gradient being assembled: free nodes into the flat array, the fixed base node and
/// the ghost node behind it (indices 0 and −1) into the force on the clamp.
pub(crate) struct Gradient<'a> {
    /// ∂E/∂x of the free nodes, N (node k ≥ 1 at block k − 1).
    pub free: &'a mut [f64],
    /// Sum of the contributions to the base and ghost nodes, N.
    pub base: DVec3,
}

impl Gradient<'_> {
    /// Add `v` to node `k` (k ≥ 1 free; k ≤ 0 the clamp).
    #[inline]
    pub fn add_node(&mut self, k: isize, v: DVec3) {
        if k >= 1 {
            add3(self.free, k as usize - 1, v);
        } else {
            self.base += v;
        }
    }
}
