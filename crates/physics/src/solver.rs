//! The quasi-static rod solver: one Newton iteration at a time on the composite rod's
//! energy, with hard wall contact and Coulomb friction.
//!
//! **Energy.** For nodes x₀ … xₙ (x₀ the fixed insertion point, and a fixed ghost node
//! behind it along the insertion direction, which clamps the base tangent):
//! - bending, per joint k: (K_k / 2ℓ̄_k)·|κ_k − κ̄_k|², with κ_k the discrete curvature
//!   binormal 2·e_{k−1}×e_k / (|e_{k−1}||e_k| + e_{k−1}·e_k) (magnitude 2·tan(φ/2)) in the
//!   Bishop frame of edge k−1, κ̄_k the blended rest curvature, K_k the summed E·I;
//! - stretch, per edge: (E·A / 2ℓ)(|e| − ℓ)²: the devices' real axial stiffness, so they
//!   are effectively inextensible (strain ≈ 10⁻⁴ at a millinewton);
//! - dead loads (tests only), and the work of friction.
//!
//! **Newton matrix.** Gauss–Newton for bending (Jᵀ·J with the frame held fixed over an
//! iteration: always positive semi-definite), the exact stretch Hessian (including the
//! negative geometric stiffness of compressed segments, so a pushed rod can find its
//! buckled shape), the friction stiffness, and a small proximal term. It is block
//! pentadiagonal (3×3 blocks), factorised as a band of half-width 8 in O(n).
//!
//! **Constraints.** Active contact nodes have their normal motion prescribed (onto the
//! linearised wall) by projection: A = S·H·S + (I − S), b = −S(∇E + H·z) + z, S = I − n·nᵀ
//! on those nodes, z the prescribed normal motion. Their multipliers are read from the
//! nonlinear residual at the next assembly (see [`crate::contact`]).
//!
//! All buffers live in [`Solver`]; nothing is allocated per iteration once the largest
//! rod has been seen.

use anatomy::Lumen;
use glam::DVec3;

use crate::band::Band;
use crate::contact::{activate, friction, gap_mm, NodeContact};
use crate::error::SimError;
use crate::params::SimParams;
use crate::rod::Rod;

/// What one assembly found.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Assembly {
    /// Largest unbalanced force on a free node (normal components of held nodes
    /// excluded: those are the multipliers), N.
    pub residual_n: f64,
    /// Deepest penetration of the rod surface into the wall, mm (≤ 0: none).
    pub penetration_mm: f64,
    /// The set of held nodes differs from the previous assembly's.
    pub active_changed: bool,
    /// Number of held nodes.
    pub active: usize,
    /// Largest relative stretch |ℓ − ℓ₀| / ℓ₀ of an edge.
    pub max_strain: f64,
}

/// Scratch buffers and per-node contact results of the solver.
#[derive(Clone, Debug, Default)]
pub(crate) struct Solver {
    h: Band,
    a: Band,
    grad: Vec<f64>,
    rhs: Vec<f64>,
    z: Vec<f64>,
    hz: Vec<f64>,
    /// Contact state per node (index 0, the fixed base, is never in contact).
    pub contacts: Vec<NodeContact>,
    prev_active: Vec<bool>,
    /// Force of the clamp (insertion base) on the rod, N, from the latest assembly.
    pub base_force_n: DVec3,
}

#[inline]
fn v3(g: &[f64], b: usize) -> DVec3 {
    DVec3::new(g[3 * b], g[3 * b + 1], g[3 * b + 2])
}

#[inline]
fn add3(g: &mut [f64], b: usize, v: DVec3) {
    g[3 * b] += v.x;
    g[3 * b + 1] += v.y;
    g[3 * b + 2] += v.z;
}

#[inline]
fn outer(a: DVec3, b: DVec3) -> [[f64; 3]; 3] {
    let (a, b) = (a.to_array(), b.to_array());
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = a[i] * b[j];
        }
    }
    m
}

#[inline]
fn madd(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3], sa: f64, sb: f64) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = sa * a[i][j] + sb * b[i][j];
        }
    }
    m
}

#[inline]
fn transpose(a: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
    let mut m = [[0.0; 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            m[i][j] = a[j][i];
        }
    }
    m
}

/// S·M·S' for projections S = I − n nᵀ (or I when `n` is None).
fn project_block(m: &[[f64; 3]; 3], np: Option<DVec3>, nq: Option<DVec3>) -> [[f64; 3]; 3] {
    let mut r = *m;
    if let Some(n) = np {
        // rows: r ← (I − n nᵀ) r
        let n = n.to_array();
        for j in 0..3 {
            let d = n[0] * r[0][j] + n[1] * r[1][j] + n[2] * r[2][j];
            for i in 0..3 {
                r[i][j] -= n[i] * d;
            }
        }
    }
    if let Some(n) = nq {
        // columns: r ← r (I − n nᵀ)
        let n = n.to_array();
        for row in r.iter_mut() {
            let d = row[0] * n[0] + row[1] * n[1] + row[2] * n[2];
            for j in 0..3 {
                row[j] -= d * n[j];
            }
        }
    }
    r
}

impl Solver {
    /// Size the per-node buffers for a rod of `nodes` nodes.
    fn size(&mut self, nodes: usize) {
        self.contacts.resize(nodes, NodeContact::default());
        self.prev_active.resize(nodes, false);
    }

    /// Forget all contact state (after a reset).
    pub fn clear(&mut self) {
        self.contacts.clear();
        self.prev_active.clear();
        self.base_force_n = DVec3::ZERO;
    }

    /// Query the wall at every free node: gaps and normals.
    pub fn query<L: Lumen + ?Sized>(&mut self, rod: &Rod, lumen: &L) {
        let nodes = rod.x.len();
        self.size(nodes);
        for k in 1..nodes {
            let w = lumen.wall(rod.x[k]);
            let c = &mut self.contacts[k];
            c.gap_mm = gap_mm(&w, rod.radius[k]);
            c.normal = w.normal;
        }
    }

    /// Assemble the gradient (and, with `hessian`, the Newton matrix) at the current
    /// positions, decide the held nodes and their multipliers and friction forces.
    pub fn assemble(&mut self, rod: &Rod, p: &SimParams, hessian: bool) -> Assembly {
        let n = rod.edges();
        let nd = 3 * n;
        self.size(n + 1);
        self.grad.clear();
        self.grad.resize(nd, 0.0);
        if hessian {
            self.h.reset(nd);
        }
        let mut base = DVec3::ZERO;
        let grad = &mut self.grad;
        // gradient contribution to node k (free: k ≥ 1; fixed base and ghost: the clamp)
        let mut add_node = |grad: &mut [f64], k: isize, v: DVec3| {
            if k >= 1 {
                add3(grad, k as usize - 1, v);
            } else {
                base += v;
            }
        };
        let mut max_strain: f64 = 0.0;

        // bending joints
        for i in 0..n {
            let xi = rod.x[i];
            let e1 = if i == 0 {
                rod.dir * rod.rest_len[0]
            } else {
                xi - rod.x[i - 1]
            };
            let e2 = rod.x[i + 1] - xi;
            let (m1, m2) = if i == 0 {
                (rod.u0, rod.v0)
            } else {
                (rod.m1[i - 1], rod.m2[i - 1])
            };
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
            let kk = rod.bend_k[i];
            let [rk1, rk2] = rod.rest_kappa[i];
            let (r1, r2) = (k1 - rk1, k2 - rk2);
            let g1 = (c1 * r1 + c2 * r2) * kk;
            let g2 = (d1 * r1 + d2 * r2) * kk;
            let ii = i as isize;
            add_node(grad, ii - 1, -g1);
            add_node(grad, ii, g1 - g2);
            add_node(grad, ii + 1, g2);
            if hessian {
                let h11 = madd(&outer(c1, c1), &outer(c2, c2), kk, kk);
                let h12 = madd(&outer(c1, d1), &outer(c2, d2), kk, kk);
                let h22 = madd(&outer(d1, d1), &outer(d2, d2), kk, kk);
                let h21 = transpose(&h12);
                let b_next = i; // block of node i+1
                if i >= 2 {
                    let b_prev = i - 2; // block of node i−1
                    self.h.add_block(b_prev, b_prev, &h11);
                    self.h
                        .add_block(b_prev + 1, b_prev, &madd(&h21, &h11, 1.0, -1.0));
                    self.h
                        .add_block(b_next, b_prev, &madd(&h21, &h21, -1.0, 0.0));
                }
                if i >= 1 {
                    let b_mid = i - 1;
                    let mid = madd(
                        &madd(&h11, &h12, 1.0, -1.0),
                        &madd(&h21, &h22, -1.0, 1.0),
                        1.0,
                        1.0,
                    );
                    self.h.add_block(b_mid, b_mid, &mid);
                    self.h
                        .add_block(b_next, b_mid, &madd(&h21, &h22, 1.0, -1.0));
                }
                self.h.add_block(b_next, b_next, &h22);
            }
        }

        // stretch of the edges
        for i in 0..n {
            let e = rod.x[i + 1] - rod.x[i];
            let l = e.length();
            let eh = e / l;
            let k = rod.axial_k[i];
            let l0 = rod.rest_len[i];
            max_strain = max_strain.max(((l - l0) / l0).abs());
            let f = k * (l - l0);
            let ii = i as isize;
            add_node(grad, ii + 1, eh * f);
            add_node(grad, ii, eh * -f);
            if hessian {
                let mut geo = f / l;
                if !p.solver.geometric_stiffness {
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
                self.h.add_block(i, i, &kmat);
                if i >= 1 {
                    self.h.add_block(i, i - 1, &madd(&kmat, &kmat, -1.0, 0.0));
                    self.h.add_block(i - 1, i - 1, &kmat);
                }
            }
        }

        // dead loads
        for k in 1..=n {
            add3(grad, k - 1, -rod.ext[k]);
        }
        self.base_force_n = base;

        // contact: held nodes, multipliers, friction
        let s = &p.solver;
        let mut asm = Assembly {
            max_strain,
            penetration_mm: f64::NEG_INFINITY,
            ..Assembly::default()
        };
        for k in 1..=n {
            let b = k - 1;
            let c = &mut self.contacts[k];
            asm.penetration_mm = asm.penetration_mm.max(c.gap_mm);
            let g = v3(grad, b);
            match activate(c.gap_mm, c.normal, g, s.contact_margin_mm) {
                Some(lambda) => {
                    c.active = true;
                    c.lambda_n = lambda.max(0.0);
                    let (f, kf) = friction(
                        rod.x[k] - rod.anchor[k],
                        c.normal,
                        c.lambda_n,
                        p.friction,
                        s.stick_stiffness_n_per_mm,
                    );
                    c.friction_n = f;
                    add3(grad, b, -f);
                    if hessian {
                        self.h.add_block(b, b, &kf);
                    }
                    asm.active += 1;
                }
                None => {
                    c.active = false;
                    c.lambda_n = 0.0;
                    c.friction_n = DVec3::ZERO;
                }
            }
            if c.active != self.prev_active[k] {
                asm.active_changed = true;
            }
            self.prev_active[k] = c.active;
            let mut r = v3(grad, b);
            if c.active {
                r -= c.normal * c.normal.dot(r);
            }
            asm.residual_n = asm.residual_n.max(r.length());
        }
        if n == 0 {
            asm.penetration_mm = 0.0;
        }
        if hessian && s.damping_n_per_mm > 0.0 {
            for r in 0..nd {
                self.h.add_lower(r, r, s.damping_n_per_mm);
            }
        }
        asm
    }

    /// Solve the projected Newton system of the latest assembly (which must have been
    /// made with `hessian = true`) and move the nodes (step limited to `max_step_mm`).
    /// Returns the largest node displacement of the step, mm.
    pub fn newton_step(&mut self, rod: &mut Rod, p: &SimParams) -> Result<f64, SimError> {
        let n = rod.edges();
        let nd = 3 * n;
        if n == 0 {
            return Ok(0.0);
        }
        // prescribed normal motion of held nodes: onto the linearised wall
        self.z.clear();
        self.z.resize(nd, 0.0);
        for k in 1..=n {
            let c = &self.contacts[k];
            if c.active {
                add3(&mut self.z, k - 1, c.normal * -c.gap_mm);
            }
        }
        self.hz.clear();
        self.hz.resize(nd, 0.0);
        self.h.mul(&self.z, &mut self.hz);
        self.rhs.clear();
        self.rhs.resize(nd, 0.0);
        for k in 1..=n {
            let b = k - 1;
            let c = &self.contacts[k];
            let mut r = -(v3(&self.grad, b) + v3(&self.hz, b));
            if c.active {
                r -= c.normal * c.normal.dot(r);
                r += v3(&self.z, b);
            }
            self.rhs[3 * b] = r.x;
            self.rhs[3 * b + 1] = r.y;
            self.rhs[3 * b + 2] = r.z;
        }
        // A = S H S + (I − S)
        self.a.copy_from(&self.h);
        let normal_of = |k: usize| {
            let c = &self.contacts[k];
            c.active.then_some(c.normal)
        };
        for pb in 0..n {
            let np = normal_of(pb + 1);
            for qb in pb.saturating_sub(2)..=pb {
                let nq = normal_of(qb + 1);
                if np.is_none() && nq.is_none() {
                    continue;
                }
                let m = project_block(&self.h.block(pb, qb), np, nq);
                self.a.set_block(pb, qb, &m);
            }
            if let Some(nn) = np {
                self.a.add_block(pb, pb, &outer(nn, nn));
            }
        }
        self.a.factor_modified(1e-12, 1e-300);
        self.a.solve_factored(&mut self.rhs);
        let mut max_d: f64 = 0.0;
        for b in 0..n {
            let d = v3(&self.rhs, b);
            if !d.is_finite() {
                return Err(SimError::NonFinite("Newton step"));
            }
            max_d = max_d.max(d.length());
        }
        let alpha = if max_d > p.solver.max_step_mm {
            p.solver.max_step_mm / max_d
        } else {
            1.0
        };
        // Rotation-aware update: each edge turns by the angle its transverse change implies
        // (exponential map) and changes length by its axial change; positions are rebuilt
        // from the base. To first order this is x += α·dx, but a large rotation stays a
        // rotation instead of stretching the edge along its tangent (which would stall
        // Newton on the stiff axial term).
        let mut prev_new = rod.x[0];
        let mut prev_old = rod.x[0];
        let mut prev_d = DVec3::ZERO;
        for k in 1..=n {
            let d = v3(&self.rhs, k - 1) * alpha;
            let e = rod.x[k] - prev_old;
            let l = e.length();
            let eh = e / l;
            let de = d - prev_d;
            let ax = de.dot(eh);
            let perp = de - eh * ax;
            let theta = perp.length() / l;
            let dir = if theta > 1e-12 {
                eh * theta.cos() + perp * (theta.sin() / (theta * l))
            } else {
                (e + perp).normalize()
            };
            prev_old = rod.x[k];
            prev_d = d;
            rod.x[k] = prev_new + dir * (l + ax);
            prev_new = rod.x[k];
        }
        Ok(max_d * alpha)
    }

    /// Residual force check helper for tests: the gradient at free node `k`, N.
    #[cfg(test)]
    pub fn gradient_at(&self, k: usize) -> DVec3 {
        v3(&self.grad, k - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::SimParams;
    use crate::rod::{DeviceState, Loads};
    use crate::tube::FreeSpace;

    /// A wire rod of 12 mm with a random-ish shape, its energy gradient checked against
    /// finite differences of the energy (bending with frames held fixed + stretch).
    #[test]
    fn gradient_matches_finite_differences_of_the_energy() {
        let p = SimParams::default();
        let wire = DeviceState {
            length_mm: 12.0,
            rotation_rad: 0.7,
        };
        let cath = DeviceState {
            length_mm: 5.0,
            rotation_rad: 0.0,
        };
        let mut rod = Rod::new(DVec3::ZERO, DVec3::Z);
        rod.lay_straight(12.0, &p.mesh);
        rod.update_properties(&p, &wire, &cath, &Loads::default());
        for (k, x) in rod.x.iter_mut().enumerate().skip(1) {
            let t = k as f64;
            *x += DVec3::new(
                0.05 * (t * 1.3).sin(),
                0.04 * (t * 0.7).cos(),
                0.01 * (t * 2.1).sin(),
            ) * t.sqrt();
        }
        rod.update_frames();
        let energy = |rod: &Rod| -> f64 {
            let mut e = 0.0;
            for i in 0..rod.edges() {
                let e1 = if i == 0 {
                    rod.dir * rod.rest_len[0]
                } else {
                    rod.x[i] - rod.x[i - 1]
                };
                let e2 = rod.x[i + 1] - rod.x[i];
                let (m1, m2) = if i == 0 {
                    (rod.u0, rod.v0)
                } else {
                    (rod.m1[i - 1], rod.m2[i - 1])
                };
                let kb = e1.cross(e2) * (2.0 / (e1.length() * e2.length() + e1.dot(e2)));
                let r1 = kb.dot(m1) - rod.rest_kappa[i][0];
                let r2 = kb.dot(m2) - rod.rest_kappa[i][1];
                e += 0.5 * rod.bend_k[i] * (r1 * r1 + r2 * r2);
                let l = e2.length() - rod.rest_len[i];
                e += 0.5 * rod.axial_k[i] * l * l;
            }
            e
        };
        let mut solver = Solver::default();
        solver.query(&rod, &FreeSpace);
        solver.assemble(&rod, &p, true);
        let h = 1e-6;
        for k in [1, 5, 9, rod.edges()] {
            let mut fd = [0.0; 3];
            for (a, v) in fd.iter_mut().enumerate() {
                let mut plus = rod.clone();
                let mut minus = rod.clone();
                let mut dv = DVec3::ZERO;
                dv[a] = h;
                plus.x[k] += dv;
                minus.x[k] -= dv;
                *v = (energy(&plus) - energy(&minus)) / (2.0 * h);
            }
            let g = solver.gradient_at(k);
            let fd = DVec3::from_array(fd);
            assert!(
                (g - fd).length() <= 1e-6 * fd.length().max(1e-6),
                "node {k}: {g} vs {fd}"
            );
        }
        // the Newton matrix is symmetric positive definite here (no compression): a Newton
        // step from a perturbed state reduces the energy
        // Newton steps from the perturbed state decrease the energy toward equilibrium
        // (here the rest shape: free space, no loads); the perturbation is large (strains
        // of several %), so allow the first steps to overshoot.
        let e0 = energy(&rod);
        for _ in 0..30 {
            solver.newton_step(&mut rod, &p).unwrap();
            rod.update_frames();
            solver.query(&rod, &FreeSpace);
            solver.assemble(&rod, &p, true);
        }
        let a = solver.assemble(&rod, &p, true);
        assert!(energy(&rod) < 1e-20 * e0, "{} vs {e0}", energy(&rod));
        assert!(a.residual_n < 1e-12, "{}", a.residual_n);
    }
}
