//! The quasi-static rod solver: Newton iterations on the composite rod's energy, with
//! unilateral wall contact and Coulomb friction.
//!
//! **Energy.** For nodes x₀ … xₙ (x₀ the fixed insertion point, and a fixed ghost node
//! behind it along the insertion direction, which clamps the base tangent):
//! - bending, per joint k: (K_k / 2ℓ̄_k)·|κ_k − κ̄_k|², with κ_k the discrete curvature
//!   binormal 2·e_{k−1}×e_k / (|e_{k−1}||e_k| + e_{k−1}·e_k) (magnitude 2·tan(φ/2)) in the
//!   Bishop frame of edge k−1, κ̄_k the blended rest curvature, K_k the summed E·I;
//! - stretch, per edge: (E·A / 2ℓ)(|e| − ℓ)²: the devices' real axial stiffness, so they
//!   are effectively inextensible (strain ≈ 10⁻⁴ at a millinewton) (both in
//!   [`crate::elastic`]);
//! - the wall: per node, a stiff compliant unilateral constraint ½·k_w·max(0, g)² on the
//!   gap g = sd(x) + r: its multiplier λ = k_w·g is the normal force in newtons (assembled
//!   with friction in [`crate::contact`]);
//! - dead loads (tests only), and the friction potential of the substep.
//!
//! **Newton matrix.** Gauss–Newton for bending (Jᵀ·J with the frame held fixed over an
//! iteration: always positive semi-definite), the stretch Hessian (its negative geometric
//! part optional), the wall (k_w·n·nᵀ plus λ times the wall's curvature across the rod),
//! the friction stiffness. It is block pentadiagonal (3×3 blocks), factorised as a band of
//! half-width 8 in O(n).
//!
//! **Globalisation.** A rotation-aware position update, a predictive contact pass (a node
//! that the step drives into the wall gets its wall term in the matrix and the step is
//! solved again) and a backtracking line search on the energy make every iteration a
//! descent step, whatever the active contacts do.
//!
//! All buffers live in [`Solver`]; nothing is allocated per iteration once the largest
//! rod has been seen.

use anatomy::Lumen;
use glam::DVec3;

use crate::band::Band;
use crate::block::{add3, madd, outer, v3, Gradient};
use crate::contact::{assemble_rod_vessel, friction_potential, gap_mm, NodeContact};
use crate::elastic;
use crate::error::SimError;
use crate::params::SimParams;
use crate::rod::Rod;

/// Free nodes closer than this to the wall enter the predictive contact set, mm.
const NEAR_WALL_MM: f64 = 0.1;

/// A trial node whose gap is certainly below minus this is not queried, mm: its gap is
/// kept as an upper bound (see [`GAP_BOUND_SLOPE`]). Twice [`NEAR_WALL_MM`], so a bounded
/// node is never a predictive-contact candidate.
const FAR_FROM_WALL_MM: f64 = 2.0 * NEAR_WALL_MM;

/// Lipschitz constant assumed for the lumen's signed distance when bounding a moved node's
/// gap (1 for an exact distance; the margin covers tapering tubes and blends).
const GAP_BOUND_SLOPE: f64 = 1.5;

/// Damping factor after an accepted step (divide) and a rejected one (multiply): gentle
/// decreases keep the damping near the level the contacts need, so few steps are rejected.
const DAMPING_DOWN: f64 = 2.0;
const DAMPING_UP: f64 = 4.0;

/// Most damping increases per Newton step before giving up.
const MAX_DAMPING_TRIES: u32 = 16;

/// Damping after a first rejected step, N/mm (about the bending stiffness of a long shaft
/// segment); it grows ×8 per rejection, up to ~10⁴ N/mm: a tiny gradient step.
const MIN_REJECT_DAMPING_N_PER_MM: f64 = 1e-3;

/// What one assembly found.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct Assembly {
    /// Largest unbalanced force on a free node, N.
    pub residual_n: f64,
    /// Deepest penetration of the rod surface into the wall, mm (≤ 0: none).
    pub penetration_mm: f64,
    /// The set of nodes in contact differs from the previous assembly's.
    pub active_changed: bool,
    /// Number of nodes in contact.
    pub active: usize,
    /// Largest relative stretch |ℓ − ℓ₀| / ℓ₀ of an edge.
    pub max_strain: f64,
}

/// Scratch buffers and per-node contact results of the solver.
#[derive(Clone, Debug, Default)]
pub(crate) struct Solver {
    h: Band,
    factor: Band,
    grad: Vec<f64>,
    rhs: Vec<f64>,
    /// Contact state per node (index 0, the fixed base, is never in contact).
    pub contacts: Vec<NodeContact>,
    prev_active: Vec<bool>,
    trial: Vec<DVec3>,
    trial_gap: Vec<f64>,
    trial_normal: Vec<DVec3>,
    predicted: Vec<bool>,
    released: Vec<bool>,
    pin_normal: Vec<DVec3>,
    pin_gap: Vec<f64>,
    /// The wall samples in `contacts` belong to the current positions.
    query_valid: bool,
    /// Force of the clamp (insertion base) on the rod, N, from the latest assembly.
    pub base_force_n: DVec3,
    /// Levenberg–Marquardt damping, N/mm (adapted step by step).
    damping: f64,
    /// Banded factorisations done so far (for statistics).
    pub factorizations: u64,
    /// `predicted` belongs to the current node layout.
    pins_valid: bool,
    /// Rejected damped steps so far (statistics).
    pub rejects: u64,
    /// Predictive contact passes so far (statistics).
    pub pass_count: u64,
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
        self.query_valid = false;
        self.base_force_n = DVec3::ZERO;
    }

    /// The nodes moved or were re-meshed: the wall samples no longer apply.
    pub fn positions_changed(&mut self) {
        self.query_valid = false;
        self.pins_valid = false;
    }

    /// Query the wall at every free node (gaps and normals), unless the latest Newton step
    /// already did so at these positions.
    pub fn query<L: Lumen + ?Sized>(&mut self, rod: &Rod, lumen: &L) {
        let nodes = rod.x.len();
        self.size(nodes);
        if self.query_valid {
            return;
        }
        self.query_valid = true;
        for k in 1..nodes {
            let w = lumen.wall(rod.x[k]);
            let c = &mut self.contacts[k];
            c.gap_mm = gap_mm(&w, rod.radius[k]);
            c.normal = w.normal;
        }
    }

    /// Assemble the gradient (and, with `hessian`, the Newton matrix) at the current
    /// positions, with the wall and friction forces of every node.
    pub fn assemble<L: Lumen + ?Sized>(
        &mut self,
        rod: &Rod,
        lumen: &L,
        p: &SimParams,
        hessian: bool,
    ) -> Assembly {
        let n = rod.edges();
        let nd = 3 * n;
        self.size(n + 1);
        self.grad.clear();
        self.grad.resize(nd, 0.0);
        if hessian {
            self.h.reset(nd);
        }
        let mut grad = Gradient {
            free: &mut self.grad,
            base: DVec3::ZERO,
        };
        // 1. elasticity: bending at every joint, then stretch of every edge
        let s = &p.solver;
        let exact = s.exact_bending_hessian;
        elastic::add_bending(rod, exact, &mut grad, hessian.then_some(&mut self.h));
        let h = hessian.then_some(&mut self.h);
        let max_strain = elastic::add_stretch(rod, s.geometric_stiffness, &mut grad, h);
        // 2. dead loads (what the elastic terms put on the clamp is the base force)
        for k in 1..=n {
            add3(grad.free, k - 1, -rod.ext[k]);
        }
        self.base_force_n = grad.base;
        // 3. wall contact and friction of every node
        let wall = assemble_rod_vessel(
            rod,
            lumen,
            p,
            &mut self.contacts,
            &mut self.prev_active,
            &mut self.grad,
            hessian.then_some(&mut self.h),
        );
        // 4. what is left unbalanced
        let mut residual_n: f64 = 0.0;
        for b in 0..n {
            residual_n = residual_n.max(v3(&self.grad, b).length());
        }
        Assembly {
            residual_n,
            penetration_mm: wall.penetration_mm,
            active_changed: wall.active_changed,
            active: wall.active,
            max_strain,
        }
    }

    /// The energy at positions `x` with wall gaps `gaps` (the line search's merit): bending
    /// with the Bishop frames of the latest assembly held fixed (the energy whose gradient
    /// was assembled), stretch, wall, minus the work of the dead loads, plus the friction
    /// potential of the contact nodes (with their λ_n held fixed), N·mm.
    fn merit(&self, rod: &Rod, x: &[DVec3], gaps: &[f64], p: &SimParams) -> f64 {
        let n = rod.edges();
        let mut e = elastic::energy(rod, x);
        let kw = p.solver.wall_stiffness_n_per_mm;
        for j in 1..=n {
            e -= rod.ext[j].dot(x[j]);
            let g = gaps[j].max(0.0);
            e += 0.5 * kw * g * g;
            let c = &self.contacts[j];
            if c.lambda_n > 0.0 {
                e += friction_potential(
                    x[j] - rod.anchor[j],
                    c.normal,
                    c.lambda_n,
                    p.friction,
                    p.solver.stick_stiffness_n_per_mm,
                );
            }
        }
        e
    }

    /// One damped Newton (Levenberg–Marquardt) step from the latest assembly (made with
    /// `hessian = true`); moves the nodes.
    ///
    /// For a damping c the step solves (H + c·I + pins)·dx = −∇E − pins, limited to
    /// `max_step_mm`. Pins (predictive contact, a primal–dual active set on the linearised
    /// wall): a free node that the step drives into the wall is pinned there with
    /// ½·k_w·(g₀ + n·Δx)², n and g₀ taken from the wall plane the trial met; a pinned node
    /// whose linearised gap ends inside (the pin would pull it) is released; repeated until
    /// the set settles. The step is kept if it lowers the energy (the merit); otherwise c
    /// grows and the step is solved again (the step shrinks and turns toward the
    /// gradient). c shrinks after each success, so free rods converge as Newton does. The
    /// wall samples at the accepted positions are kept for the next assembly. Returns the
    /// largest node displacement, mm, or None when no damping found a lower energy.
    pub fn newton_step<L: Lumen + ?Sized>(
        &mut self,
        rod: &mut Rod,
        lumen: &L,
        p: &SimParams,
    ) -> Result<Option<f64>, SimError> {
        let n = rod.edges();
        if n == 0 {
            return Ok(Some(0.0));
        }
        let s = &p.solver;
        self.trial_gap.clear();
        self.trial_gap.push(0.0);
        for k in 1..=n {
            self.trial_gap.push(self.contacts[k].gap_mm);
        }
        let gaps0 = std::mem::take(&mut self.trial_gap);
        let m0 = self.merit(rod, &rod.x, &gaps0, p);
        self.trial_gap = gaps0;
        // the pins of the previous iteration are the first guess of this one's (refreshed
        // to the current wall; dropped where the node is now in contact or far from it)
        if !self.pins_valid || self.predicted.len() != n + 1 {
            self.predicted.clear();
            self.predicted.resize(n + 1, false);
        }
        self.pin_normal.resize(n + 1, DVec3::ZERO);
        self.pin_gap.resize(n + 1, 0.0);
        for k in 1..=n {
            let c = &self.contacts[k];
            if self.predicted[k] {
                if c.active || c.gap_mm < -NEAR_WALL_MM {
                    self.predicted[k] = false;
                } else {
                    self.pin_normal[k] = c.normal;
                    self.pin_gap[k] = c.gap_mm;
                }
            }
        }
        self.pins_valid = true;
        let kw = s.wall_stiffness_n_per_mm;
        for _try in 0..MAX_DAMPING_TRIES {
            self.released.clear();
            self.released.resize(n + 1, false);
            let mut passes = 0;
            let (mut max_d, mut alpha);
            // first matrix row that differs from the last solve's (a new pass changes only
            // the pinned nodes' diagonal blocks, so the factor above them is kept)
            let mut from_row = 0;
            loop {
                // H + pins + damping is built straight into the factor (rows from
                // `from_row` on; `h` and `grad` stay the assembly's)
                max_d = self.solve_linear(n, from_row, kw)?;
                alpha = if max_d > s.max_step_mm {
                    s.max_step_mm / max_d
                } else {
                    1.0
                };
                if passes >= s.contact_passes {
                    break;
                }
                // the linearised wall of the free nodes near it (current normal and gap)
                let mut changed = false;
                let mut first_changed = n + 1;
                for k in 1..=n {
                    let c = &self.contacts[k];
                    if c.active || c.gap_mm < -NEAR_WALL_MM {
                        continue;
                    }
                    let lin = c.gap_mm + c.normal.dot(v3(&self.rhs, k - 1));
                    if self.predicted[k] {
                        if lin < 0.0 {
                            self.predicted[k] = false;
                            self.released[k] = true;
                            changed = true;
                            first_changed = first_changed.min(k);
                        }
                    } else if !self.released[k] && lin > 0.0 {
                        self.predicted[k] = true;
                        self.pin_normal[k] = c.normal;
                        self.pin_gap[k] = c.gap_mm;
                        changed = true;
                        first_changed = first_changed.min(k);
                    }
                }
                if !changed {
                    break;
                }
                from_row = 3 * (first_changed - 1);
                passes += 1;
                self.pass_count += 1;
            }
            self.trial_positions(rod, alpha);
            self.trial_gap.resize(n + 1, 0.0);
            self.trial_normal.resize(n + 1, DVec3::ZERO);
            for k in 1..=n {
                // a node far inside the lumen that moved little is still far inside: its
                // gap grows at most by GAP_BOUND_SLOPE·|move|, which is all the merit (no
                // wall energy below zero gap) and the contact logic (no candidate below
                // −NEAR_WALL_MM) need; the lumen is queried again once the bound nears it
                let c = &self.contacts[k];
                let bound = c.gap_mm + GAP_BOUND_SLOPE * (self.trial[k] - rod.x[k]).length();
                if bound < -FAR_FROM_WALL_MM {
                    self.trial_gap[k] = bound;
                    self.trial_normal[k] = c.normal;
                } else {
                    let w = lumen.wall(self.trial[k]);
                    self.trial_gap[k] = gap_mm(&w, rod.radius[k]);
                    self.trial_normal[k] = w.normal;
                }
            }
            // Second-order correction: a node in contact that slides along a curved wall
            // leaves the wall's tangent plane (by δ²/2R); the Newton model assumed the plane.
            // Put it back at the gap the model predicted, along the trial's normal, so the
            // step follows the wall.
            for k in 1..=n {
                let c = &self.contacts[k];
                let model = if c.active {
                    c.gap_mm + alpha * c.normal.dot(v3(&self.rhs, k - 1))
                } else if self.predicted[k] {
                    self.pin_gap[k] + alpha * self.pin_normal[k].dot(v3(&self.rhs, k - 1))
                } else {
                    continue;
                };
                let excess = self.trial_gap[k] - model.max(0.0);
                if excess > 0.0 {
                    self.trial[k] -= self.trial_normal[k] * excess;
                    let w = lumen.wall(self.trial[k]);
                    self.trial_gap[k] = gap_mm(&w, rod.radius[k]);
                    self.trial_normal[k] = w.normal;
                }
            }
            let m_trial = self.merit(rod, &self.trial, &self.trial_gap, p);
            let accept = max_d * alpha <= 1e-9 || m_trial <= m0 + 1e-14 * (1.0 + m0.abs());
            if accept {
                self.damping = (self.damping / DAMPING_DOWN).max(s.damping_n_per_mm);
                if self.damping < 1e-9 {
                    self.damping = s.damping_n_per_mm;
                }
                std::mem::swap(&mut rod.x, &mut self.trial);
                for k in 1..=n {
                    let c = &mut self.contacts[k];
                    c.gap_mm = self.trial_gap[k];
                    c.normal = self.trial_normal[k];
                }
                self.query_valid = true;
                return Ok(Some(max_d * alpha));
            }
            self.rejects += 1;
            self.damping = (self.damping * DAMPING_UP).max(MIN_REJECT_DAMPING_N_PER_MM);
        }
        // no damping found a lower energy: keep the positions
        Ok(None)
    }

    /// Solve (H + pins + damping)·dx = −(∇E + pin forces); dx is left in `rhs`. Returns the
    /// largest node displacement, mm. With `from_row` > 0 the factor's rows before it are
    /// those of the previous solve (whose matrix agreed with this one there).
    fn solve_linear(&mut self, n: usize, from_row: usize, kw: f64) -> Result<f64, SimError> {
        let nd = 3 * n;
        self.rhs.clear();
        self.rhs.extend(self.grad[..nd].iter().map(|g| -g));
        for k in 1..=n {
            if self.predicted[k] {
                let f = self.pin_normal[k] * (kw * self.pin_gap[k]);
                let b = 3 * (k - 1);
                self.rhs[b] -= f.x;
                self.rhs[b + 1] -= f.y;
                self.rhs[b + 2] -= f.z;
            }
        }
        self.factorizations += 1;
        let mut a = std::mem::take(&mut self.factor);
        let from_row = if a.order() == self.h.order() {
            from_row
        } else {
            0
        };
        if from_row == 0 {
            a.copy_from(&self.h);
        } else {
            a.copy_rows_from(&self.h, from_row);
        }
        for k in 1..=n {
            if self.predicted[k] && 3 * (k - 1) >= from_row {
                let nrm = self.pin_normal[k];
                let nn = outer(nrm, nrm);
                a.add_block(k - 1, k - 1, &madd(&nn, &nn, kw, 0.0));
            }
        }
        if self.damping > 0.0 {
            for r in from_row..nd {
                a.add_lower(r, r, self.damping);
            }
        }
        if from_row == 0 {
            a.factor_modified(1e-12, 1e-300, 1.0);
        } else {
            a.factor_modified_from(from_row, 1e-12, 1e-300, 1.0);
        }
        a.solve_factored(&mut self.rhs);
        self.factor = a;
        let mut max_d: f64 = 0.0;
        for b in 0..n {
            let d = v3(&self.rhs, b);
            if !d.is_finite() {
                return Err(SimError::NonFinite("Newton step"));
            }
            max_d = max_d.max(d.length());
        }
        Ok(max_d)
    }

    /// Rotation-aware update into `trial`: each edge turns by the angle its transverse
    /// change implies (exponential map) and changes length by its axial change; positions
    /// are rebuilt from the base. To first order this is x + α·dx, but a large rotation
    /// stays a rotation instead of stretching the edge along its tangent (which would
    /// stall Newton on the stiff axial term).
    fn trial_positions(&mut self, rod: &Rod, alpha: f64) {
        let n = rod.edges();
        self.trial.clear();
        self.trial.push(rod.x[0]);
        let mut prev_d = DVec3::ZERO;
        for k in 1..=n {
            let d = v3(&self.rhs, k - 1) * alpha;
            let e = rod.x[k] - rod.x[k - 1];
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
            prev_d = d;
            let prev = self.trial[k - 1];
            self.trial.push(prev + dir * (l + ax));
        }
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
        // perturb the edge directions (lengths kept: a bent, unloaded wire)
        for k in 1..rod.x.len() {
            let t = k as f64;
            let d = DVec3::new(0.15 * (t * 1.3).sin(), 0.12 * (t * 0.7).cos(), 1.0).normalize();
            rod.x[k] = rod.x[k - 1] + d * rod.rest_len[k - 1];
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
        solver.assemble(&rod, &FreeSpace, &p, true);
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
        // Newton steps from the perturbed state reach equilibrium (here the rest shape: free
        // space, no loads).
        let e0 = energy(&rod);
        for _ in 0..30 {
            solver
                .newton_step(&mut rod, &FreeSpace, &p)
                .unwrap()
                .unwrap();
            rod.update_frames();
            solver.query(&rod, &FreeSpace);
            solver.assemble(&rod, &FreeSpace, &p, true);
        }
        let a = solver.assemble(&rod, &FreeSpace, &p, true);
        assert!(energy(&rod) < 1e-20 * e0, "{} vs {e0}", energy(&rod));
        assert!(a.residual_n < 1e-12, "{}", a.residual_n);
    }
}
