//! The composite rod's elastic energy: bending at every joint and stretch of every edge,
//! with their gradients and Newton-matrix blocks (the energy is stated in
//! [`crate::solver`]).
//!
//! **Why the frames are held.** Curvature is measured in the Bishop frames of the latest
//! assembly; holding them over a Newton iteration makes the bending term a sum of squares
//! whose Gauss–Newton matrix JᵀJ is positive semi-definite. The dropped part r·∇²κ can be
//! added ([`crate::SolverParams::exact_bending_hessian`]).

use glam::DVec3;

use crate::band::Band;
use crate::block::{madd, outer, transpose, Gradient, Mat3};
use crate::rod::Rod;

/// The two edges meeting at joint `i` (for i = 0 the clamp's ghost edge along the insertion
/// direction, then edge 0) and the Bishop frame (m1, m2) of the first, at positions `x`.
#[inline]
fn joint(rod: &Rod, x: &[DVec3], i: usize) -> (DVec3, DVec3, DVec3, DVec3) {
    let e1 = if i == 0 {
        rod.dir * rod.rest_len[0]
    } else {
        x[i] - x[i - 1]
    };
    let e2 = x[i + 1] - x[i];
    let (m1, m2) = if i == 0 {
        (rod.u0, rod.v0)
    } else {
        (rod.m1[i - 1], rod.m2[i - 1])
    };
    (e1, e2, m1, m2)
}

/// Curvature components (κ1, κ2) = κb·(m1, m2) of a joint between edges e1 and e2, with
/// κb = 2·e1×e2 / (|e1||e2| + e1·e2).
#[inline]
fn curvature(e1: DVec3, e2: DVec3, m1: DVec3, m2: DVec3) -> (f64, f64) {
    let (l1, l2) = (e1.length(), e2.length());
    let d = (l1 * l2 + e1.dot(e2)).max(1e-9 * l1 * l2);
    let kb = e1.cross(e2) * (2.0 / d);
    (kb.dot(m1), kb.dot(m2))
}

/// Curvature components (κ1, κ2) of a joint (see [`curvature`]) with their gradients with
/// respect to e1 (c1, c2) and e2 (d1, d2), frames held fixed.
#[inline]
fn curvature_grads(
    e1: DVec3,
    e2: DVec3,
    m1: DVec3,
    m2: DVec3,
) -> (f64, f64, DVec3, DVec3, DVec3, DVec3) {
    let (l1, l2) = (e1.length(), e2.length());
    let d = (l1 * l2 + e1.dot(e2)).max(1e-9 * l1 * l2);
    let kb = e1.cross(e2) * (2.0 / d);
    let (k1, k2) = (kb.dot(m1), kb.dot(m2));
    let w = e1 * (l2 / l1) + e2;
    let v = e2 * (l1 / l2) + e1;
    let c1 = (e2.cross(m1) * 2.0 - w * k1) / d;
    let c2 = (e2.cross(m2) * 2.0 - w * k2) / d;
    let d1 = (e1.cross(m1) * -2.0 - v * k1) / d;
    let d2 = (e1.cross(m2) * -2.0 - v * k2) / d;
    (k1, k2, c1, c2, d1, d2)
}

/// Bending and stretch energy of the rod at positions `x` (frames and properties of
/// `rod`), N·mm.
pub(crate) fn energy(rod: &Rod, x: &[DVec3]) -> f64 {
    let mut e = 0.0;
    for i in 0..rod.edges() {
        let (e1, e2, m1, m2) = joint(rod, x, i);
        let (k1, k2) = curvature(e1, e2, m1, m2);
        let r1 = k1 - rod.rest_kappa[i][0];
        let r2 = k2 - rod.rest_kappa[i][1];
        e += 0.5 * rod.bend_k[i] * (r1 * r1 + r2 * r2);
        let dl = e2.length() - rod.rest_len[i];
        e += 0.5 * rod.axial_k[i] * dl * dl;
    }
    e
}

/// Add the bending gradient of every joint to `grad` and, with `h`, its Gauss–Newton
/// blocks (plus r·∇²κ when `exact_hessian`).
pub(crate) fn add_bending(
    rod: &Rod,
    exact_hessian: bool,
    grad: &mut Gradient,
    mut h: Option<&mut Band>,
) {
    for i in 0..rod.edges() {
        let (e1, e2, m1, m2) = joint(rod, &rod.x, i);
        let (k1, k2, c1, c2, d1, d2) = curvature_grads(e1, e2, m1, m2);
        let kk = rod.bend_k[i];
        let [rk1, rk2] = rod.rest_kappa[i];
        let (r1, r2) = (k1 - rk1, k2 - rk2);
        let g1 = (c1 * r1 + c2 * r2) * kk;
        let g2 = (d1 * r1 + d2 * r2) * kk;
        let ii = i as isize;
        grad.add_node(ii - 1, -g1);
        grad.add_node(ii, g1 - g2);
        grad.add_node(ii + 1, g2);
        if let Some(h) = h.as_deref_mut() {
            let mut h11 = madd(&outer(c1, c1), &outer(c2, c2), kk, kk);
            let mut h12 = madd(&outer(c1, d1), &outer(c2, d2), kk, kk);
            let mut h22 = madd(&outer(d1, d1), &outer(d2, d2), kk, kk);
            if exact_hessian && (r1 != 0.0 || r2 != 0.0) {
                add_curvature_hessian(
                    [e1, e2, m1, m2],
                    [c1, c2, d1, d2],
                    [r1, r2],
                    kk,
                    [&mut h11, &mut h12, &mut h22],
                );
            }
            add_joint_blocks(h, i, &h11, &h12, &h22);
        }
    }
}

/// r·∇²κ of one joint by forward differences of the analytic curvature gradients, added to
/// its edge blocks (Gauss–Newton drops it; it matters when the rod is held far from its rest
/// shape, e.g. a shaped tip pressed on a wall).
fn add_curvature_hessian(
    [e1, e2, m1, m2]: [DVec3; 4],
    [c1, c2, d1, d2]: [DVec3; 4],
    [r1, r2]: [f64; 2],
    kk: f64,
    [h11, h12, h22]: [&mut Mat3; 3],
) {
    let base_g = [c1 * r1 + c2 * r2, d1 * r1 + d2 * r2];
    let mut m = [[0.0; 6]; 6];
    for j in 0..6 {
        let (mut f1, mut f2) = (e1, e2);
        let h = 1e-7 * if j < 3 { e1.length() } else { e2.length() };
        if j < 3 {
            f1[j] += h;
        } else {
            f2[j - 3] += h;
        }
        let (_, _, pc1, pc2, pd1, pd2) = curvature_grads(f1, f2, m1, m2);
        let ga = (pc1 * r1 + pc2 * r2 - base_g[0]) / h;
        let gb = (pd1 * r1 + pd2 * r2 - base_g[1]) / h;
        for a in 0..3 {
            m[a][j] = ga[a];
            m[a + 3][j] = gb[a];
        }
    }
    for a in 0..3 {
        for b in 0..3 {
            h11[a][b] += 0.5 * kk * (m[a][b] + m[b][a]);
            h12[a][b] += 0.5 * kk * (m[a][b + 3] + m[b + 3][a]);
            h22[a][b] += 0.5 * kk * (m[a + 3][b + 3] + m[b + 3][a + 3]);
        }
    }
}

/// Scatter the edge blocks of joint `i` (h11 = ∂²/∂e1², h12 = ∂²/∂e1∂e2, h22 = ∂²/∂e2²)
/// onto the node blocks of nodes i−1, i, i+1 (e1 = x_i − x_{i−1}, e2 = x_{i+1} − x_i; the
/// base and ghost nodes are fixed and have no block).
fn add_joint_blocks(h: &mut Band, i: usize, h11: &Mat3, h12: &Mat3, h22: &Mat3) {
    let h21 = transpose(h12);
    let b_next = i; // block of node i+1
    if i >= 2 {
        let b_prev = i - 2; // block of node i−1
        h.add_block(b_prev, b_prev, h11);
        h.add_block(b_prev + 1, b_prev, &madd(&h21, h11, 1.0, -1.0));
        h.add_block(b_next, b_prev, &madd(&h21, &h21, -1.0, 0.0));
    }
    if i >= 1 {
        let b_mid = i - 1;
        let mid = madd(
            &madd(h11, h12, 1.0, -1.0),
            &madd(&h21, h22, -1.0, 1.0),
            1.0,
            1.0,
        );
        h.add_block(b_mid, b_mid, &mid);
        h.add_block(b_next, b_mid, &madd(&h21, h22, 1.0, -1.0));
    }
    h.add_block(b_next, b_next, h22);
}

/// Add the stretch gradient of every edge to `grad` and, with `h`, its blocks (the
/// geometric part k·(ℓ − ℓ₀)/ℓ across the edge only where it is tensile, unless
/// `geometric`). Returns the largest relative stretch |ℓ − ℓ₀| / ℓ₀.
pub(crate) fn add_stretch(
    rod: &Rod,
    geometric: bool,
    grad: &mut Gradient,
    mut h: Option<&mut Band>,
) -> f64 {
    let mut max_strain: f64 = 0.0;
    for i in 0..rod.edges() {
        let e = rod.x[i + 1] - rod.x[i];
        let l = e.length();
        let eh = e / l;
        let k = rod.axial_k[i];
        let l0 = rod.rest_len[i];
        max_strain = max_strain.max(((l - l0) / l0).abs());
        let f = k * (l - l0);
        let ii = i as isize;
        grad.add_node(ii + 1, eh * f);
        grad.add_node(ii, eh * -f);
        if let Some(h) = h.as_deref_mut() {
            let mut geo = f / l;
            if !geometric {
                geo = geo.max(0.0);
            }
            let ee = outer(eh, eh);
            let mut kmat = [[0.0; 3]; 3];
            for (a, row) in kmat.iter_mut().enumerate() {
                for (b, val) in row.iter_mut().enumerate() {
                    let id = if a == b { 1.0 } else { 0.0 };
                    *val = k * ee[a][b] + geo * (id - ee[a][b]);
                }
            }
            h.add_block(i, i, &kmat);
            if i >= 1 {
                h.add_block(i, i - 1, &madd(&kmat, &kmat, -1.0, 0.0));
                h.add_block(i - 1, i - 1, &kmat);
            }
        }
    }
    max_strain
}
