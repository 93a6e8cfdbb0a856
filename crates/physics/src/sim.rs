//! The simulator: actuation of both devices at the base, then a quasi-static solve of the
//! composite rod against the vessel wall, a few substeps per control step.
//!
//! **Why quasi-static.** Inertia of these devices is below a micronewton at 40 mm/s, so
//! each substep looks for the equilibrium of the rod under the new base motion, contact
//! and friction, warm-started from the previous substep. When a substep's iterations do
//! not reach equilibrium, the next substep continues from there, which behaves like one
//! implicit step of a heavily damped dynamics (SOFA's BeamAdapter takes one linear solve per
//! 6 ms step; here a substep is 33 ms with up to three).

use std::time::Instant;

use anatomy::Lumen;
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::error::SimError;
use crate::output::{StageTimings, StepOutput, StepStats};
use crate::params::SimParams;
use crate::rod::{Device, DeviceState, Loads, Rod, MIN_FREE_LENGTH_MM};
use crate::solver::{Assembly, Solver};

/// Where and in which direction the devices leave the guide catheter.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Insertion {
    /// The guide catheter tip (the rod's fixed base), mm, world frame.
    pub point_mm: DVec3,
    /// Unit direction in which the devices leave it (the clamped base tangent).
    pub direction: DVec3,
}

impl From<&anatomy::Insertion> for Insertion {
    fn from(i: &anatomy::Insertion) -> Self {
        Insertion {
            point_mm: i.point_mm,
            direction: i.direction,
        }
    }
}

/// Base motion of one device.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DeviceAction {
    /// Translation speed at the base, mm/s (> 0 advances). Clamped to
    /// ±[`SimParams::max_translation_mm_s`].
    pub translation_mm_s: f64,
    /// Rotation speed about the device axis at the base, rad/s (right-handed about the
    /// insertion direction). Clamped to ±[`SimParams::max_rotation_rad_s`].
    pub rotation_rad_s: f64,
}

/// One control command for both devices, held for one control step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Action {
    /// The micro-catheter's base motion.
    pub catheter: DeviceAction,
    /// The micro-guidewire's base motion.
    pub guidewire: DeviceAction,
}

/// Statistics of [`Sim::relax`].
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RelaxStats {
    /// Newton iterations used.
    pub iterations: u32,
    /// Largest unbalanced nodal force at the end, N.
    pub residual_n: f64,
    /// Deepest penetration at the end, mm.
    pub penetration_mm: f64,
}

/// A guidewire inside a catheter, inserted from a fixed point, in a rigid lumen.
///
/// ```
/// use glam::DVec3;
/// use physics::{tube::Tubes, Action, DeviceAction, Insertion, Sim, SimParams};
///
/// let tube = Tubes::straight(DVec3::ZERO, DVec3::Z, 2.0, 10.0, 200.0);
/// let mut sim = Sim::new(SimParams::default(), Insertion { point_mm: DVec3::ZERO, direction: DVec3::Z }).unwrap();
/// sim.reset(0.0, 0.0);
/// let push = DeviceAction { translation_mm_s: 30.0, rotation_rad_s: 0.0 };
/// let out = sim.step(&tube, &Action { catheter: push, guidewire: push }).unwrap();
/// assert!((out.guidewire_inserted_mm - 4.0).abs() < 1e-9); // 30 mm/s for 1/7.5 s
/// assert!(out.guidewire_tip_mm.z > 3.9);
/// ```
#[derive(Clone, Debug)]
pub struct Sim {
    params: SimParams,
    insertion: Insertion,
    rod: Rod,
    solver: Solver,
    wire: DeviceState,
    cath: DeviceState,
    loads: Loads,
    forces_n: Vec<DVec3>,
}

/// A stopwatch that only reads the clock when timings are on.
struct Watch(Option<Instant>);

impl Watch {
    fn start(on: bool) -> Watch {
        Watch(on.then(Instant::now))
    }
    fn lap(&mut self, acc: &mut f64) {
        if let Some(t) = self.0 {
            let now = Instant::now();
            *acc += (now - t).as_secs_f64();
            self.0 = Some(now);
        }
    }
}

impl Sim {
    /// A simulator with nothing inserted. Fails on invalid parameters or insertion.
    pub fn new(params: SimParams, insertion: Insertion) -> Result<Sim, SimError> {
        params.validate()?;
        if !insertion.point_mm.is_finite() || !insertion.direction.is_finite() {
            return Err(SimError::InvalidInsertion(
                "point or direction is not finite".into(),
            ));
        }
        let len = insertion.direction.length();
        if (len - 1.0).abs() > 1e-6 {
            return Err(SimError::InvalidInsertion(format!(
                "direction must be a unit vector, has length {len}"
            )));
        }
        let dir = insertion.direction / len;
        let mut sim = Sim {
            params,
            insertion,
            rod: Rod::new(insertion.point_mm, dir),
            solver: Solver::default(),
            wire: DeviceState::default(),
            cath: DeviceState::default(),
            loads: Loads::default(),
            forces_n: Vec::new(),
        };
        sim.reset(0.0, 0.0);
        Ok(sim)
    }

    /// Withdraw both devices (inserted lengths 0) and set their base rotations, rad.
    pub fn reset(&mut self, initial_rotation_wire_rad: f64, initial_rotation_cath_rad: f64) {
        let finite = |v: f64| if v.is_finite() { v } else { 0.0 };
        self.wire = DeviceState {
            length_mm: 0.0,
            rotation_rad: finite(initial_rotation_wire_rad),
        };
        self.cath = DeviceState {
            length_mm: 0.0,
            rotation_rad: finite(initial_rotation_cath_rad),
        };
        self.rod.clear();
        self.solver.clear();
        self.refresh_outputs();
    }

    /// The parameters in use.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The insertion pose.
    pub fn insertion(&self) -> Insertion {
        self.insertion
    }

    /// The base frame (t, u, v): t the insertion direction, u and v ⊥ t (right-handed).
    /// A device at rotation θ has its shaped tip bending toward cos θ·u + sin θ·v where
    /// the rod is straight.
    pub fn base_frame(&self) -> [DVec3; 3] {
        [self.rod.dir, self.rod.u0, self.rod.v0]
    }

    /// Apply dead loads (validation and studies; the navigation task uses none).
    pub fn set_loads(&mut self, loads: Loads) {
        self.loads = loads;
        self.rod
            .update_properties(&self.params, &self.wire, &self.cath, &self.loads);
    }

    /// Lay both devices out straight along the insertion direction with the given inserted
    /// lengths (clamped to [0, length]), mm, without solving. Call [`Sim::relax`] after it
    /// when the straight shape does not fit the lumen or the tip is shaped.
    pub fn deploy_straight(&mut self, guidewire_mm: f64, catheter_mm: f64) -> Result<(), SimError> {
        if !guidewire_mm.is_finite() || !catheter_mm.is_finite() {
            return Err(SimError::InvalidAction(
                "deployed lengths must be finite".into(),
            ));
        }
        self.wire.length_mm = guidewire_mm.clamp(0.0, self.params.guidewire.length_mm);
        self.cath.length_mm = catheter_mm.clamp(0.0, self.params.catheter.length_mm);
        let l_tip = self.wire.length_mm.max(self.cath.length_mm);
        self.rod.lay_straight(l_tip, &self.params.mesh);
        self.rod
            .update_properties(&self.params, &self.wire, &self.cath, &self.loads);
        self.solver.clear();
        self.refresh_outputs();
        Ok(())
    }

    /// Advance one control step ([`SimParams::control_dt_s`]) under `action` in `lumen`.
    pub fn step<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        action: &Action,
    ) -> Result<StepOutput, SimError> {
        let mut out = StepOutput::default();
        self.step_into(lumen, action, &mut out)?;
        Ok(out)
    }

    /// As [`Sim::step`], writing into `out` (reusing its buffers).
    ///
    /// Stages per substep: (1) actuation — clamp the commands, move each device's base,
    /// re-mesh; (2) initial guess — keep new tip material inside the lumen; (3) Newton
    /// iterations with wall contact and friction; (4) safety — recover or fail if a node is
    /// left in the wall. After the last substep: (5) output.
    pub fn step_into<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        action: &Action,
        out: &mut StepOutput,
    ) -> Result<(), SimError> {
        let a = self.clamp_action(action)?;
        let p = self.params;
        let dt = p.substep_dt_s();
        let mut stats = StepStats::default();
        let mut tip_max: f64 = 0.0;
        for _ in 0..p.solver.substeps {
            let mut watch = Watch::start(p.solver.timings);
            self.apply_insertion(lumen, &a, dt);
            watch.lap(&mut stats.timings.insertion_s);
            let (iters, asm, converged) =
                self.iterate(lumen, p.solver.iterations, &mut stats.timings)?;
            let (iters, asm) = self.ensure_inside(lumen, iters, asm, &mut stats.timings)?;
            stats.substeps += 1;
            stats.iterations += iters;
            stats.converged_substeps += u32::from(converged);
            stats.penetration_mm = if stats.substeps == 1 {
                asm.penetration_mm
            } else {
                stats.penetration_mm.max(asm.penetration_mm)
            };
            stats.residual_n = asm.residual_n;
            stats.contacts = asm.active;
            tip_max = tip_max.max(self.tip_force_n().length());
        }
        let mut watch = Watch::start(p.solver.timings);
        self.refresh_outputs();
        stats.nodes = self.rod.x.len();
        self.write_output(out, tip_max);
        watch.lap(&mut stats.timings.output_s);
        out.stats = stats;
        Ok(())
    }

    /// Solve for equilibrium at the current inserted lengths (no actuation), up to
    /// `max_iterations` Newton iterations. Static friction holds the current state.
    /// Fails with [`SimError::NotConverged`] if equilibrium is not reached.
    pub fn relax<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        max_iterations: u32,
    ) -> Result<RelaxStats, SimError> {
        self.rod
            .update_properties(&self.params, &self.wire, &self.cath, &self.loads);
        self.rod.anchor.clear();
        let x = self.rod.x.clone();
        self.rod.anchor.extend_from_slice(&x);
        let mut t = StageTimings::default();
        let (iters, asm, converged) = self.iterate(lumen, max_iterations, &mut t)?;
        self.refresh_outputs();
        if !converged {
            return Err(SimError::NotConverged {
                iterations: iters,
                residual_n: asm.residual_n,
                penetration_mm: asm.penetration_mm,
            });
        }
        Ok(RelaxStats {
            iterations: iters,
            residual_n: asm.residual_n,
            penetration_mm: asm.penetration_mm,
        })
    }

    /// Composite node positions, base to distal end, mm (borrowed, no copy).
    pub fn nodes_mm(&self) -> &[DVec3] {
        &self.rod.x
    }

    /// Arc length of each composite node from the insertion point, mm.
    pub fn node_arc_mm(&self) -> &[f64] {
        &self.rod.s
    }

    /// Wall force on each composite node (normal + friction), N, as of the last step.
    pub fn contact_force_n(&self) -> &[DVec3] {
        &self.forces_n
    }

    /// Inserted length of a device, mm.
    pub fn inserted_length_mm(&self, device: Device) -> f64 {
        self.device(device).length_mm
    }

    /// Base rotation of a device, rad.
    pub fn rotation_rad(&self, device: Device) -> f64 {
        self.device(device).rotation_rad
    }

    /// Distal end of a device, mm.
    pub fn tip_mm(&self, device: Device) -> DVec3 {
        self.point_along_from_tip(device, 0.0)
    }

    /// The point `distance_mm` proximal of a device's distal end along its centreline, mm
    /// (behind the insertion point it lies inside the guide catheter, on the insertion
    /// line). Cheap: an interpolation on the current nodes.
    pub fn point_along_from_tip(&self, device: Device, distance_mm: f64) -> DVec3 {
        self.rod
            .point_at(self.device(device).length_mm - distance_mm)
    }

    /// Guidewire tip force now: resultant wall force on the guidewire nodes within
    /// [`SimParams::tip_force_length_mm`] of its distal end, outside the catheter, N.
    pub fn tip_force_n(&self) -> DVec3 {
        let lw = self.wire.length_mm;
        let from = lw - self.params.tip_force_length_mm - 1e-9;
        let mut f = DVec3::ZERO;
        for k in 1..self.rod.x.len().min(self.solver.contacts.len()) {
            let s = self.rod.s[k];
            if s >= from && s <= lw + 1e-9 && !self.rod.cath_outer[k] {
                f += self.solver.contacts[k].force_n();
            }
        }
        f
    }

    /// Force of the insertion base on the rod, N (its component along the insertion
    /// direction is the push).
    pub fn base_force_n(&self) -> DVec3 {
        self.solver.base_force_n
    }

    fn device(&self, d: Device) -> &DeviceState {
        match d {
            Device::Guidewire => &self.wire,
            Device::Catheter => &self.cath,
        }
    }

    fn clamp_action(&self, a: &Action) -> Result<Action, SimError> {
        let vals = [
            a.catheter.translation_mm_s,
            a.catheter.rotation_rad_s,
            a.guidewire.translation_mm_s,
            a.guidewire.rotation_rad_s,
        ];
        if vals.iter().any(|v| !v.is_finite()) {
            return Err(SimError::InvalidAction(format!(
                "speeds must be finite, got {a:?}"
            )));
        }
        let (vt, vr) = (
            self.params.max_translation_mm_s,
            self.params.max_rotation_rad_s,
        );
        let c = |d: &DeviceAction| DeviceAction {
            translation_mm_s: d.translation_mm_s.clamp(-vt, vt),
            rotation_rad_s: d.rotation_rad_s.clamp(-vr, vr),
        };
        Ok(Action {
            catheter: c(&a.catheter),
            guidewire: c(&a.guidewire),
        })
    }

    /// Stage 1–2: move the bases, re-mesh, set properties and anchors, and pull any new
    /// tip material that starts outside the lumen back onto the wall.
    fn apply_insertion<L: Lumen + ?Sized>(&mut self, lumen: &L, a: &Action, dt: f64) {
        let p = &self.params;
        let move_dev = |st: &mut DeviceState, act: &DeviceAction, max_len: f64| -> f64 {
            let old = st.length_mm;
            st.length_mm = (old + act.translation_mm_s * dt).clamp(0.0, max_len);
            st.rotation_rad += act.rotation_rad_s * dt;
            st.length_mm - old
        };
        let (old_w, old_c) = (self.wire, self.cath);
        let dw = move_dev(&mut self.wire, &a.guidewire, p.guidewire.length_mm);
        let dc = move_dev(&mut self.cath, &a.catheter, p.catheter.length_mm);
        let first_new = self.rod.remesh(&self.wire, &self.cath, dw, dc, &p.mesh);
        let first_bent = self
            .rod
            .prebend(p, (&old_w, &old_c), (&self.wire, &self.cath));
        self.rod
            .update_properties(p, &self.wire, &self.cath, &self.loads);
        // new and re-bent nodes: keep them inside (one projection onto the wall)
        for k in first_new.min(first_bent)..self.rod.x.len() {
            let w = lumen.wall(self.rod.x[k]);
            let g = w.signed_distance_mm + self.rod.radius[k];
            if g > 0.0 {
                self.rod.x[k] -= w.normal * g;
            }
        }
        if self.rod.x.len() > self.solver.contacts.len() {
            self.solver
                .contacts
                .resize(self.rod.x.len(), Default::default());
        }
    }

    /// Stage 3: Newton iterations until converged or `max_iters` spent. Returns the
    /// iterations, the final assembly (at the final positions) and whether it converged.
    fn iterate<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        max_iters: u32,
        t: &mut StageTimings,
    ) -> Result<(u32, Assembly, bool), SimError> {
        let p = self.params;
        let mut iters = 0;
        let mut last_step = f64::INFINITY;
        loop {
            let mut watch = Watch::start(p.solver.timings);
            self.solver.query(&self.rod, lumen);
            watch.lap(&mut t.wall_queries_s);
            self.rod.update_frames();
            let more = iters < max_iters;
            let asm = self.solver.assemble(&self.rod, &p, more);
            watch.lap(&mut t.assembly_s);
            if !asm.residual_n.is_finite() || !asm.penetration_mm.is_finite() {
                return Err(SimError::NonFinite("assembly"));
            }
            if iters > 0 && asm.max_strain > 0.5 {
                return Err(SimError::NotConverged {
                    iterations: iters,
                    residual_n: asm.residual_n,
                    penetration_mm: asm.penetration_mm,
                });
            }
            let converged = asm.residual_n <= p.solver.tolerance_n
                && last_step <= p.solver.step_tolerance_mm
                && asm.penetration_mm <= p.solver.contact_margin_mm
                && !asm.active_changed;
            if converged || !more {
                return Ok((iters, asm, converged));
            }
            last_step = self.solver.newton_step(&mut self.rod, &p)?;
            watch.lap(&mut t.linear_solve_s);
            iters += 1;
        }
    }

    /// Stage 4: if a node is still deeper in the wall than allowed, spend the recovery
    /// iterations; fail if that does not bring it out.
    fn ensure_inside<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        iters: u32,
        asm: Assembly,
        t: &mut StageTimings,
    ) -> Result<(u32, Assembly), SimError> {
        let p = self.params;
        if asm.penetration_mm <= p.solver.max_penetration_mm {
            return Ok((iters, asm));
        }
        let (more, asm2, _) = self.iterate(lumen, p.solver.recovery_iterations, t)?;
        if asm2.penetration_mm > p.solver.max_penetration_mm {
            return Err(SimError::NotConverged {
                iterations: iters + more,
                residual_n: asm2.residual_n,
                penetration_mm: asm2.penetration_mm,
            });
        }
        Ok((iters + more, asm2))
    }

    fn refresh_outputs(&mut self) {
        self.rod.refresh_tangents();
        self.forces_n.clear();
        let n = self.rod.x.len();
        for k in 0..n {
            let f = if k > 0 && k < self.solver.contacts.len() {
                self.solver.contacts[k].force_n()
            } else {
                DVec3::ZERO
            };
            self.forces_n.push(f);
        }
    }

    fn device_nodes(&self, d: Device, out: &mut Vec<DVec3>) {
        out.clear();
        let l = self.device(d).length_mm;
        for (k, &s) in self.rod.s.iter().enumerate() {
            if s < l - 1e-9 || k == 0 {
                out.push(self.rod.x[k]);
            } else {
                break;
            }
        }
        if l >= MIN_FREE_LENGTH_MM {
            out.push(self.rod.point_at(l));
        }
    }

    fn write_output(&self, out: &mut StepOutput, tip_max: f64) {
        self.device_nodes(Device::Guidewire, &mut out.guidewire_nodes_mm);
        self.device_nodes(Device::Catheter, &mut out.catheter_nodes_mm);
        out.guidewire_tip_mm = self.tip_mm(Device::Guidewire);
        out.catheter_tip_mm = self.tip_mm(Device::Catheter);
        out.guidewire_inserted_mm = self.wire.length_mm;
        out.catheter_inserted_mm = self.cath.length_mm;
        out.guidewire_rotation_rad = self.wire.rotation_rad;
        out.catheter_rotation_rad = self.cath.rotation_rad;
        out.nodes_mm.clear();
        out.nodes_mm.extend_from_slice(&self.rod.x);
        out.node_arc_mm.clear();
        out.node_arc_mm.extend_from_slice(&self.rod.s);
        out.contact_force_n.clear();
        out.contact_force_n.extend_from_slice(&self.forces_n);
        out.tip_force_n = self.tip_force_n();
        out.tip_force_max_n = tip_max.max(out.tip_force_n.length());
        out.base_force_n = self.solver.base_force_n;
    }
}
