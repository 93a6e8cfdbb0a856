//! Rod node against a rigid vessel wall: unilateral contact and Coulomb friction.
//!
//! **Normal contact is a stiff compliant constraint** (XPBD's view of a constraint with
//! compliance α = 1/k_w): a node of contact radius r has the gap g = sd(x) + r, and while
//! g > 0 the wall pushes it back with λ_n = k_w·g along the inward normal. λ_n is the
//! constraint's multiplier and the contact force in newtons; with the default k_w =
//! 100 N/mm the rod surface sits 10⁻⁵ mm in the wall per millinewton, far inside the
//! issue's 0.05 mm. The compliant form keeps the energy smooth enough for Newton with a
//! line search, which an active set of hard constraints did not (it cycled at creases and
//! stalled at corners of the lumen).
//!
//! **Friction is a return mapping onto the Coulomb cone.** The tangential slip u is the
//! material's motion over the substep (node minus anchor, projected on the wall). The
//! trial stick force −k·u (a stiff compliant stick constraint) is kept if it lies inside
//! the cone |f_t| ≤ μ·λ_n; otherwise it is projected onto the cone, f_t = −μ·λ_n·û: the
//! tangential multiplier clipped to μ·λ_n, opposing the sliding direction. Its potential
//! (for the line search) is the Huber function of |u|.

use anatomy::{Lumen, WallSample};
use glam::DVec3;

use crate::band::Band;
use crate::block::{add3, madd, outer};
use crate::params::SimParams;
use crate::rod::Rod;

/// Probe distance for the wall curvature across the rod at contact nodes, mm.
const WALL_CURVATURE_PROBE_MM: f64 = 0.05;

/// Contact state of one node after the latest assembly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct NodeContact {
    /// In contact (gap > 0).
    pub active: bool,
    /// g = signed distance + contact radius, mm (> 0: the rod surface is in the wall). Below
    /// −0.2 mm it may be an upper bound carried over Newton steps instead of a fresh query.
    pub gap_mm: f64,
    /// Outward wall normal at the node.
    pub normal: DVec3,
    /// Normal multiplier λ_n = k_w·max(0, g), N.
    pub lambda_n: f64,
    /// Friction force of the wall on the node, N (tangential).
    pub friction_n: DVec3,
}

impl NodeContact {
    /// Total force of the wall on the node, N: −λ_n·n + friction.
    #[inline]
    pub fn force_n(&self) -> DVec3 {
        self.friction_n - self.normal * self.lambda_n
    }
}

/// Gap of a node of `radius_mm` against a wall sample, mm.
#[inline]
pub(crate) fn gap_mm(w: &WallSample, radius_mm: f64) -> f64 {
    w.signed_distance_mm + radius_mm
}

/// Coulomb friction on a contact node by return mapping. `slip_mm` is the material's
/// displacement over the substep (node − anchor), `lambda_n` ≥ 0 the normal force (N),
/// `mu` the friction coefficient, `k_stick` the stick stiffness (N/mm). Returns the
/// friction force on the node (N, tangential) and its stiffness −∂f/∂x (N/mm, symmetric
/// positive semi-definite, in the tangent plane).
pub(crate) fn friction(
    slip_mm: DVec3,
    normal: DVec3,
    lambda_n: f64,
    mu: f64,
    k_stick: f64,
) -> (DVec3, [[f64; 3]; 3]) {
    let limit = mu * lambda_n.max(0.0);
    if limit <= 0.0 || k_stick <= 0.0 {
        return (DVec3::ZERO, [[0.0; 3]; 3]);
    }
    let u = slip_mm - normal * normal.dot(slip_mm);
    let trial = u * -k_stick;
    let n = normal.to_array();
    let mut k = [[0.0; 3]; 3];
    if trial.length() <= limit {
        // stick: a stiff spring back to the anchor in the tangent plane
        for (i, row) in k.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                let pt = if i == j { 1.0 } else { 0.0 } - n[i] * n[j];
                *v = k_stick * pt;
            }
        }
        (trial, k)
    } else {
        // slip: on the cone, opposing the slip; stiff only across the slip direction
        let len = u.length();
        let uh = (u / len).to_array();
        let c = (limit / len).min(k_stick);
        for (i, row) in k.iter_mut().enumerate() {
            for (j, v) in row.iter_mut().enumerate() {
                let pt = if i == j { 1.0 } else { 0.0 } - n[i] * n[j];
                *v = c * (pt - uh[i] * uh[j]);
            }
        }
        (DVec3::from_array(uh) * -limit, k)
    }
}

/// The potential of [`friction`] at slip `slip_mm` (λ_n held fixed), N·mm: ½·k·|u|² inside
/// the cone, μλ·|u| − (μλ)²/(2k) on it.
pub(crate) fn friction_potential(
    slip_mm: DVec3,
    normal: DVec3,
    lambda_n: f64,
    mu: f64,
    k_stick: f64,
) -> f64 {
    let limit = mu * lambda_n.max(0.0);
    if limit <= 0.0 || k_stick <= 0.0 {
        return 0.0;
    }
    let u = (slip_mm - normal * normal.dot(slip_mm)).length();
    if k_stick * u <= limit {
        0.5 * k_stick * u * u
    } else {
        limit * u - 0.5 * limit * limit / k_stick
    }
}

/// What [`assemble_rod_vessel`] found.
#[derive(Clone, Copy, Debug)]
pub(crate) struct WallContacts {
    /// Deepest penetration of the rod surface into the wall, mm (≤ 0: none; 0 without
    /// free nodes).
    pub penetration_mm: f64,
    /// Nodes in contact.
    pub active: usize,
    /// The set of nodes in contact differs from the previous assembly's.
    pub active_changed: bool,
}

/// The wall's share of the assembly at every free node k (wall samples already in
/// `contacts[k]`): its normal multiplier λ_n = k_w·max(0, g) and its friction force by
/// return mapping from the material's slip since the substep began (node − anchor), both
/// added to the gradient `grad` (block k − 1) and, with `h`, their stiffness — k_w·n·nᵀ,
/// the friction stiffness, and λ_n times the wall's curvature across the rod (without it a
/// node on a tube's concave wall creeps along it over many iterations).
pub(crate) fn assemble_rod_vessel<L: Lumen + ?Sized>(
    rod: &Rod,
    lumen: &L,
    p: &SimParams,
    contacts: &mut [NodeContact],
    prev_active: &mut [bool],
    grad: &mut [f64],
    mut h: Option<&mut Band>,
) -> WallContacts {
    let n = rod.edges();
    let solver = &p.solver;
    let kw = solver.wall_stiffness_n_per_mm;
    let mut out = WallContacts {
        penetration_mm: if n == 0 { 0.0 } else { f64::NEG_INFINITY },
        active: 0,
        active_changed: false,
    };
    for k in 1..=n {
        let b = k - 1;
        let c = &mut contacts[k];
        out.penetration_mm = out.penetration_mm.max(c.gap_mm);
        c.active = c.gap_mm > 0.0;
        if c.active {
            c.lambda_n = kw * c.gap_mm;
            add3(grad, b, c.normal * c.lambda_n);
            let (f, kf) = friction(
                rod.x[k] - rod.anchor[k],
                c.normal,
                c.lambda_n,
                p.friction,
                solver.stick_stiffness_n_per_mm,
            );
            c.friction_n = f;
            add3(grad, b, -f);
            if let Some(h) = h.as_deref_mut() {
                let nn = outer(c.normal, c.normal);
                h.add_block(b, b, &madd(&nn, &kf, kw, 1.0));
                let t = (rod.x[k] - rod.x[k - 1]).normalize_or(rod.dir);
                let across = c.normal.cross(t);
                if across.length_squared() > 1e-12 {
                    let across = across.normalize();
                    let probe = WALL_CURVATURE_PROBE_MM;
                    let n2 = lumen.wall(rod.x[k] + across * probe).normal;
                    let curv = across.dot(n2 - c.normal) / probe;
                    if curv > 0.0 {
                        let m = outer(across, across);
                        h.add_block(b, b, &madd(&m, &m, c.lambda_n * curv, 0.0));
                    }
                }
            }
            out.active += 1;
        } else {
            c.lambda_n = 0.0;
            c.friction_n = DVec3::ZERO;
        }
        if c.active != prev_active[k] {
            out.active_changed = true;
        }
        prev_active[k] = c.active;
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn friction_sticks_inside_the_cone_and_slides_on_it() {
        let n = DVec3::Z;
        // small slip: stick force −k·u, tangential only
        let (f, k) = friction(DVec3::new(1e-5, 0.0, 3.0), n, 1e-3, 0.1, 10.0);
        assert!((f - DVec3::new(-1e-4, 0.0, 0.0)).length() < 1e-15);
        assert_eq!(k[2][2], 0.0);
        assert_eq!(k[0][0], 10.0);
        // large slip: clipped to μ·λ_n opposite the slip
        let (f, k) = friction(DVec3::new(0.3, 0.4, 0.0), n, 1e-3, 0.1, 10.0);
        assert!((f.length() - 1e-4).abs() < 1e-15);
        assert!((f.normalize() + DVec3::new(0.6, 0.8, 0.0)).length() < 1e-12);
        // no stiffness along the slip direction
        let along = [0.6, 0.8, 0.0];
        let ka: f64 = (0..3)
            .map(|i| (0..3).map(|j| along[i] * k[i][j] * along[j]).sum::<f64>())
            .sum();
        assert!(ka.abs() < 1e-15);
        // no normal force, no friction
        assert_eq!(friction(DVec3::X, n, 0.0, 0.1, 10.0).0, DVec3::ZERO);
    }

    #[test]
    fn friction_force_is_minus_the_gradient_of_its_potential() {
        let n = DVec3::Z;
        for slip in [DVec3::new(2e-6, -1e-6, 0.3), DVec3::new(0.2, -0.1, 0.0)] {
            let (f, _) = friction(slip, n, 1e-3, 0.1, 10.0);
            let h = 1e-9;
            for a in 0..2 {
                let mut d = DVec3::ZERO;
                d[a] = h;
                let fd = (friction_potential(slip + d, n, 1e-3, 0.1, 10.0)
                    - friction_potential(slip - d, n, 1e-3, 0.1, 10.0))
                    / (2.0 * h);
                assert!((fd + f[a]).abs() < 1e-9, "{fd} vs {}", f[a]);
            }
        }
    }
}
