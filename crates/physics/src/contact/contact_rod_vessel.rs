//! Rod node against a rigid vessel wall: unilateral contact and Coulomb friction.
//!
//! **Normal contact is a hard constraint.** A node of contact radius r must satisfy
//! g = sd(x) + r ≤ 0. An active node has its normal displacement *prescribed* in the Newton
//! step (onto the linearised wall), so its normal equation leaves the system and its
//! multiplier is the normal component of the unbalanced elastic force there:
//! λ_n = −n·∇E ≥ 0 (N). A node whose multiplier turns negative (the wall would have to
//! pull) is released; a node that penetrates is activated. At convergence these are the
//! exact Lagrange multipliers of the constrained minimum — forces in newtons, not
//! penalties.
//!
//! **Friction is a return mapping onto the Coulomb cone.** The tangential slip u is the
//! material's motion over the substep (node minus anchor, projected on the wall). The
//! trial stick force −k·u (a stiff compliant stick constraint) is kept if it lies inside
//! the cone |f_t| ≤ μ·λ_n; otherwise it is projected onto the cone, f_t = −μ·λ_n·û: the
//! tangential multiplier clipped to μ·λ_n, opposing the sliding direction.

use anatomy::WallSample;
use glam::DVec3;

/// Contact state of one node after the latest assembly.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct NodeContact {
    /// Node held on the wall in this iteration.
    pub active: bool,
    /// g = signed distance + contact radius, mm (> 0: the rod surface is in the wall).
    pub gap_mm: f64,
    /// Outward wall normal at the node.
    pub normal: DVec3,
    /// Normal multiplier λ_n ≥ 0, N (0 when inactive).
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

/// Decide whether a node is held on the wall, given its gap, the wall normal and the
/// gradient of the elastic energy at the node (N). Returns the multiplier estimate
/// λ_n = −n·∇E when active.
#[inline]
pub(crate) fn activate(gap_mm: f64, normal: DVec3, grad_n: DVec3, margin_mm: f64) -> Option<f64> {
    if gap_mm <= -margin_mm {
        return None;
    }
    let lambda = -normal.dot(grad_n);
    if gap_mm > 0.0 || lambda > 0.0 {
        Some(lambda)
    } else {
        None
    }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn activation_follows_gap_and_multiplier_sign() {
        let n = DVec3::X;
        // pressed outward (gradient points inward: the elastic force pushes out)
        assert_eq!(
            activate(0.0, n, DVec3::new(-2e-3, 0.0, 0.0), 0.01),
            Some(2e-3)
        );
        // pulled away from the wall and not penetrating: released
        assert_eq!(activate(-0.001, n, DVec3::new(1e-3, 0.0, 0.0), 0.01), None);
        // penetrating: always held, even if pulled inward
        assert!(activate(0.02, n, DVec3::new(1e-3, 0.0, 0.0), 0.01).is_some());
        // far from the wall
        assert_eq!(activate(-0.5, n, DVec3::new(-1.0, 0.0, 0.0), 0.01), None);
    }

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
}
