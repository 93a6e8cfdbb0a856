//! The simulator: actuation of both devices at the base, then a quasi-static solve of the
//! composite rod against the vessel wall, a few substeps per control step.
//!
//! **Why quasi-static.** Inertia of these devices is below a micronewton at 40 mm/s, so
//! each substep looks for the equilibrium of the rod under the new base motion, contact
//! and friction, warm-started from the previous substep. When a substep's iterations do
//! not reach equilibrium, the next substep continues from there, which behaves like one
//! implicit step of a heavily damped dynamics (SOFA's BeamAdapter takes one linear solve per
//! 6 ms step; here a substep is 67 ms with two regular iterations, up to four more while
//! the unbalanced force exceeds 2 mN and up to thirty to recover from a penetration).
//!
//! **Drive slip and jams.** A base that already pushes with more than
//! [`SimParams::max_push_force_n`] does not advance further, and a substep that ends
//! further from equilibrium than [`crate::SolverParams::jam_residual_n`] pauses insertion
//! for the next substep (withdrawal and rotation go on): the commanded travel is then not
//! all delivered, as with a real drive on a device that does not follow. A substep whose
//! recovery fails is rolled back (counted in [`StepStats::rejected_substeps`]); only
//! non-finite numbers and invalid input are errors.

use std::time::Instant;

use anatomy::Lumen;
use glam::DVec3;

use crate::action::{Action, DeviceAction, Insertion};
use crate::error::SimError;
use crate::guess;
use crate::output::{StageTimings, StepOutput, StepStats};
use crate::params::{DriveLimits, SimParams};
use crate::rod::{Device, DeviceState, Loads, Rod, MIN_FREE_LENGTH_MM};
use crate::solver::{Assembly, Solver};

/// A substep that ends with an edge stretched or compressed by more than this fails: the
/// devices are effectively inextensible, so such a state is no longer physical.
const MAX_STRAIN: f64 = 0.3;

/// A pre-bend that would put a node deeper than this into the wall is undone, mm.
const PREBEND_MAX_PENETRATION_MM: f64 = 0.02;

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
/// use physics::{tube::Tubes, Action, DeviceAction, DriveLimits, Insertion, Sim, SimParams};
///
/// let tube = Tubes::straight(DVec3::ZERO, DVec3::Z, 2.0, 10.0, 200.0);
/// let insertion = Insertion { point_mm: DVec3::ZERO, direction: DVec3::Z };
/// let mut sim = Sim::new(SimParams::default(), DriveLimits::default(), insertion).unwrap();
/// sim.reset(0.0, 0.0);
/// let push = DeviceAction { translation_mm_s: 30.0, rotation_rad_s: 0.0 };
/// let out = sim.step(&tube, &Action { catheter: push, guidewire: push }).unwrap();
/// assert!((out.guidewire_inserted_mm - 4.0).abs() < 1e-9); // 30 mm/s for 1/7.5 s
/// assert!(out.guidewire_tip_mm.z > 3.9);
/// ```
#[derive(Clone, Debug)]
pub struct Sim {
    params: SimParams,
    drive: DriveLimits,
    insertion: Insertion,
    rod: Rod,
    solver: Solver,
    wire: DeviceState,
    cath: DeviceState,
    loads: Loads,
    forces_n: Vec<DVec3>,
    /// Positions before the pre-bend (scratch).
    unbent: Vec<DVec3>,
    /// Node abscissae and positions at the start of the substep (for a rollback).
    backup_s: Vec<f64>,
    backup_x: Vec<DVec3>,
    /// The last substep ended far from equilibrium (residual above
    /// `solver.recovery_residual_n`): insertion pauses until the rod has relaxed.
    jammed: bool,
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
    /// A simulator with nothing inserted, driven within `drive`. Fails on invalid
    /// parameters, drive limits or insertion.
    pub fn new(
        params: SimParams,
        drive: DriveLimits,
        insertion: Insertion,
    ) -> Result<Sim, SimError> {
        params.validate()?;
        drive.validate()?;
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
            drive,
            insertion,
            rod: Rod::new(insertion.point_mm, dir),
            solver: Solver::default(),
            wire: DeviceState::default(),
            cath: DeviceState::default(),
            loads: Loads::default(),
            forces_n: Vec::new(),
            jammed: false,
            unbent: Vec::new(),
            backup_s: Vec::new(),
            backup_x: Vec::new(),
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
        self.jammed = false;
        self.refresh_outputs();
    }

    /// The parameters in use.
    pub fn params(&self) -> &SimParams {
        &self.params
    }

    /// The drive's control period and speed limits in use.
    pub fn drive(&self) -> &DriveLimits {
        &self.drive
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

    /// Advance one control step ([`DriveLimits::control_dt_s`]) under `action` in `lumen`.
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
    /// Each substep runs three stages: (1) actuation — base motion within the speed limits
    /// and the drive slip, re-mesh,
    /// the new layout's properties and an initial guess that keeps new material inside the
    /// lumen; (2) equilibrium — Newton iterations with wall contact and friction; (3) safety
    /// — recover a rod left in the wall or far from equilibrium, or roll the substep back.
    /// After the last substep: (4) output.
    pub fn step_into<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        action: &Action,
        out: &mut StepOutput,
    ) -> Result<(), SimError> {
        let a = self.clamp_action(action)?;
        let p = self.params;
        let dt = self.drive.substep_dt_s(p.solver.substeps);
        let mut stats = StepStats::default();
        let mut tip_max = TipForceMax::default();
        let factorizations0 = self.solver.factorizations;
        for _ in 0..p.solver.substeps {
            let mut watch = Watch::start(p.solver.timings);
            // 1. actuation (the state before it is kept for a rollback)
            let before = self.save_substep();
            self.apply_insertion(lumen, &a, dt);
            watch.lap(&mut stats.timings.insertion_s);
            // 2. equilibrium
            let (iters, asm, converged) = self.iterate(
                lumen,
                p.solver.iterations,
                p.solver.settle_iterations,
                &mut stats.timings,
            )?;
            // 3. safety
            let (iters, asm, rejected) =
                match self.ensure_inside(lumen, iters, asm, &mut stats.timings) {
                    Ok((iters, asm)) => (iters, asm, false),
                    Err(SimError::NotConverged { iterations, .. }) => {
                        (iterations, self.roll_back(lumen, before), true)
                    }
                    Err(e) => return Err(e),
                };
            self.jammed = rejected || asm.residual_n > p.solver.jam_residual_n;
            record_substep(&mut stats, iters, &asm, converged, rejected);
            tip_max.add(self);
        }
        // 4. output
        let mut watch = Watch::start(p.solver.timings);
        self.refresh_outputs();
        stats.nodes = self.rod.x.len();
        stats.factorizations = (self.solver.factorizations - factorizations0) as u32;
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
        // rounds of iterations with frames refreshed at the start of each, until a round
        // converges at once (the frames then belong to the equilibrium)
        let mut total = 0;
        loop {
            let (iters, asm, converged) = self.iterate(lumen, max_iterations - total, 0, &mut t)?;
            total += iters;
            if !converged || total >= max_iterations {
                self.refresh_outputs();
                return Err(SimError::NotConverged {
                    iterations: total,
                    residual_n: asm.residual_n,
                    penetration_mm: asm.penetration_mm,
                });
            }
            if iters <= 1 {
                self.refresh_outputs();
                return Ok(RelaxStats {
                    iterations: total,
                    residual_n: asm.residual_n,
                    penetration_mm: asm.penetration_mm,
                });
            }
        }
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

    /// Solver counters: (factorisations, rejected damped steps, predictive contact passes)
    /// since the simulator was made (diagnostics).
    pub fn solver_counters(&self) -> (u64, u64, u64) {
        (
            self.solver.factorizations,
            self.solver.rejects,
            self.solver.pass_count,
        )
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

    /// Guidewire tip force now: the resultant wall force on the composite nodes within
    /// [`SimParams::tip_force_length_mm`] of the wire's distal end, whether or not the
    /// catheter covers them, N (see [`Sim::device_tip_force_n`]).
    pub fn tip_force_n(&self) -> DVec3 {
        self.device_tip_force_n(Device::Guidewire)
    }

    /// Tip force of `device` now: the resultant wall force on the composite nodes within
    /// [`SimParams::tip_force_length_mm`] of its distal end, N. Shared nodes carry both
    /// devices (BeamAdapter's combined collision model), so a wire flush with the catheter
    /// tip reports the force on the pair's tip, and a wire retracted inside the catheter by
    /// more than that length reports none (it touches only the catheter's lumen). Zero
    /// while the device is not inserted.
    pub fn device_tip_force_n(&self, device: Device) -> DVec3 {
        let l = self.device(device).length_mm;
        let from = l - self.params.tip_force_length_mm - 1e-9;
        let mut f = DVec3::ZERO;
        for k in 1..self.rod.x.len().min(self.solver.contacts.len()) {
            let s = self.rod.s[k];
            if s >= from && s <= l + 1e-9 {
                f += self.solver.contacts[k].force_n();
            }
        }
        f
    }

    /// The device whose tip is distal (the guidewire when both are level).
    pub fn leading_device(&self) -> Device {
        if self.wire.length_mm >= self.cath.length_mm {
            Device::Guidewire
        } else {
            Device::Catheter
        }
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
            self.drive.max_translation_mm_s,
            self.drive.max_rotation_rad_s,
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

    /// Stage 1 of a substep: move the bases, re-mesh (with the anchors friction needs), set
    /// the properties of the new layout, and guess its shape.
    fn apply_insertion<L: Lumen + ?Sized>(&mut self, lumen: &L, a: &Action, dt: f64) {
        let p = self.params;
        let (old_w, old_c) = (self.wire, self.cath);
        let (dw, dc) = self.advance_devices(a, dt);
        let first_new = self.rod.remesh(&self.wire, &self.cath, dw, dc, &p.mesh);
        self.rod
            .update_properties(&p, &self.wire, &self.cath, &self.loads);
        // the initial guess: the pre-bend of a free shaped tip, nodes the catheter has just
        // covered, and the new tip material, each kept inside the lumen
        self.prebend(lumen, (&old_w, &old_c));
        if dc > 0.0 {
            guess::fit_newly_covered(&mut self.rod, lumen, old_c.length_mm);
        }
        guess::place_new_tip(&mut self.rod, lumen, first_new, dw.max(dc) > 0.0);
        self.solver.positions_changed();
    }

    /// The drive: advance and turn each device by its command over `dt`, except that a base
    /// that already pushes (pulls) with more than the slip force cannot advance (withdraw)
    /// the devices further, and a rod left far from equilibrium by the last substep (jammed
    /// in a dead end) is not pushed further until it has relaxed (withdrawing is always
    /// allowed). Returns how far the guidewire and the catheter advanced, mm.
    fn advance_devices(&mut self, a: &Action, dt: f64) -> (f64, f64) {
        let p = &self.params;
        let push = self.solver.base_force_n.dot(self.rod.dir);
        let slip = p.max_push_force_n;
        let jammed = self.jammed;
        let move_dev = |st: &mut DeviceState, act: &DeviceAction, max_len: f64| -> f64 {
            let old = st.length_mm;
            let v = act.translation_mm_s;
            let hold = (v > 0.0 && (push > slip || jammed)) || (v < 0.0 && push < -slip);
            let v = if hold { 0.0 } else { v };
            st.length_mm = (old + v * dt).clamp(0.0, max_len);
            st.rotation_rad += act.rotation_rad_s * dt;
            st.length_mm - old
        };
        let dw = move_dev(&mut self.wire, &a.guidewire, p.guidewire.length_mm);
        let dc = move_dev(&mut self.cath, &a.catheter, p.catheter.length_mm);
        (dw, dc)
    }

    /// The pre-bend of the guess (the rest shape moved with the material and turned with
    /// the device, see [`Rod::prebend`]) helps a free shaped tip; where it would swing the
    /// rod into the wall (a tip in contact, the wire turning inside the catheter) it is
    /// undone.
    fn prebend<L: Lumen + ?Sized>(&mut self, lumen: &L, old: (&DeviceState, &DeviceState)) {
        self.unbent.clear();
        self.unbent.extend_from_slice(&self.rod.x);
        let first_bent = self
            .rod
            .prebend(&self.params, old, (&self.wire, &self.cath));
        if first_bent < self.rod.x.len()
            && guess::any_deeper(&self.rod, lumen, first_bent, PREBEND_MAX_PENETRATION_MM)
        {
            self.rod.x.copy_from_slice(&self.unbent);
        }
    }

    /// Keep what a rollback needs: the node layout and positions (in the scratch buffers)
    /// and the device states (returned).
    fn save_substep(&mut self) -> (DeviceState, DeviceState) {
        self.backup_s.clone_from(&self.rod.s);
        self.backup_x.clone_from(&self.rod.x);
        (self.wire, self.cath)
    }

    /// Roll a substep back after its recovery failed: the rod returns to its last valid
    /// state and the devices to where they were (no actuation in this substep; the caller
    /// pauses insertion). Returns the assembly of the restored state.
    fn roll_back<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        devices: (DeviceState, DeviceState),
    ) -> Assembly {
        let p = self.params;
        self.rod.s.clone_from(&self.backup_s);
        self.rod.x.clone_from(&self.backup_x);
        (self.wire, self.cath) = devices;
        self.rod
            .update_properties(&p, &self.wire, &self.cath, &self.loads);
        self.rod.anchor.clone_from(&self.rod.x);
        self.solver.positions_changed();
        self.solver.query(&self.rod, lumen);
        self.rod.update_frames();
        self.solver.assemble(&self.rod, lumen, &p, false)
    }

    /// Stage 2: Newton iterations until converged or `max_iters` spent, then up to
    /// `settle_iters` more while the unbalanced force stays above the settle threshold.
    /// Returns the iterations, the final assembly (at the final positions) and whether it
    /// converged.
    fn iterate<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        max_iters: u32,
        settle_iters: u32,
        t: &mut StageTimings,
    ) -> Result<(u32, Assembly, bool), SimError> {
        let p = self.params;
        let mut iters = 0;
        let mut last_step = f64::INFINITY;
        loop {
            let mut watch = Watch::start(p.solver.timings);
            self.solver.query(&self.rod, lumen);
            watch.lap(&mut t.wall_queries_s);
            // the Bishop frames are taken at the start and held through the iterations, so
            // the iterations minimise one fixed energy (refreshing them every iteration
            // made the iteration a fixed point that could cycle in contact)
            if iters == 0 {
                self.rod.update_frames();
            }
            let mut more = iters < max_iters;
            // the matrix is assembled whenever an iteration may follow: during the settle
            // iterations too, whose use is decided from this assembly's residual (the
            // gradient is the same with or without the matrix, so assembling once with it
            // costs less than assembling the gradient, then both again)
            let settling = iters < max_iters + settle_iters;
            let asm = self.solver.assemble(&self.rod, lumen, &p, more || settling);
            if !more
                && settling
                && asm.residual_n > p.solver.settle_residual_n
                && asm.residual_n.is_finite()
            {
                // far from equilibrium after the regular iterations: settle a little more
                more = true;
            }
            watch.lap(&mut t.assembly_s);
            if !asm.residual_n.is_finite() || !asm.penetration_mm.is_finite() {
                return Err(SimError::NonFinite("assembly"));
            }
            let converged = asm.residual_n <= p.solver.tolerance_n
                && last_step <= p.solver.step_tolerance_mm
                && asm.penetration_mm <= p.solver.contact_margin_mm
                && !asm.active_changed;
            if converged || !more {
                return Ok((iters, asm, converged));
            }
            let step = self.solver.newton_step(&mut self.rod, lumen, &p)?;
            watch.lap(&mut t.linear_solve_s);
            iters += 1;
            match step {
                Some(d) => last_step = d,
                None => {
                    // stalled: no descent left along the Newton direction; the final
                    // assembly below reports the state as it is
                    let asm = self.solver.assemble(&self.rod, lumen, &p, false);
                    return Ok((iters, asm, false));
                }
            }
        }
    }

    /// Stage 3: if a node is still deeper in the wall than allowed, or the rod is far from
    /// equilibrium, spend the recovery iterations; fail if a node is still in the wall.
    fn ensure_inside<L: Lumen + ?Sized>(
        &mut self,
        lumen: &L,
        iters: u32,
        asm: Assembly,
        t: &mut StageTimings,
    ) -> Result<(u32, Assembly), SimError> {
        let p = self.params;
        let bad = |a: &Assembly| {
            a.penetration_mm > p.solver.max_penetration_mm
                || a.residual_n > p.solver.recovery_residual_n
                || a.max_strain > MAX_STRAIN
        };
        if !bad(&asm) {
            return Ok((iters, asm));
        }
        let (more, asm2, _) = self.iterate(lumen, p.solver.recovery_iterations, 0, t)?;
        if asm2.penetration_mm > p.solver.max_penetration_mm || asm2.max_strain > MAX_STRAIN {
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

    fn write_output(&self, out: &mut StepOutput, tip_max: TipForceMax) {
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
        out.tip_force_max_n = tip_max.guidewire_n.max(out.tip_force_n.length());
        out.catheter_tip_force_n = self.device_tip_force_n(Device::Catheter);
        out.catheter_tip_force_max_n = tip_max.catheter_n.max(out.catheter_tip_force_n.length());
        out.leading_device = self.leading_device();
        out.lead_tip_force_n = self.device_tip_force_n(out.leading_device);
        out.lead_tip_force_max_n = tip_max.lead_n.max(out.lead_tip_force_n.length());
        out.base_force_n = self.solver.base_force_n;
    }
}

/// The largest tip forces at the end of any substep of a step, N.
#[derive(Clone, Copy, Debug, Default)]
struct TipForceMax {
    guidewire_n: f64,
    catheter_n: f64,
    lead_n: f64,
}

impl TipForceMax {
    fn add(&mut self, sim: &Sim) {
        let f = |d| sim.device_tip_force_n(d).length();
        self.guidewire_n = self.guidewire_n.max(f(Device::Guidewire));
        self.catheter_n = self.catheter_n.max(f(Device::Catheter));
        self.lead_n = self.lead_n.max(f(sim.leading_device()));
    }
}

/// Add one substep's solver figures to the step's statistics (the end-of-step residual
/// and contacts are the last substep's, the penetration the deepest of any).
fn record_substep(
    stats: &mut StepStats,
    iters: u32,
    asm: &Assembly,
    converged: bool,
    rejected: bool,
) {
    stats.substeps += 1;
    stats.iterations += iters;
    stats.converged_substeps += u32::from(converged);
    stats.rejected_substeps += u32::from(rejected);
    stats.penetration_mm = if stats.substeps == 1 {
        asm.penetration_mm
    } else {
        stats.penetration_mm.max(asm.penetration_mm)
    };
    stats.residual_n = asm.residual_n;
    stats.contacts = asm.active;
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tube::FreeSpace;

    /// In free space the guess after advancing (and turning) a relaxed shaped wire is
    /// already close to its new equilibrium (the re-meshing keeps the tip polygon; the
    /// pre-bend moves the rest shape with the material).
    #[test]
    fn free_space_guess_after_advancing_is_in_equilibrium() {
        let mut p = SimParams::default();
        p.solver.timings = false;
        p.solver.tolerance_n = 1e-12;
        p.solver.step_tolerance_mm = 1e-10;
        let mut sim = Sim::new(
            p,
            DriveLimits::default(),
            Insertion {
                point_mm: DVec3::ZERO,
                direction: DVec3::Z,
            },
        )
        .unwrap();
        sim.deploy_straight(12.0, 0.0).unwrap();
        sim.relax(&FreeSpace, 200).unwrap();
        let a = Action {
            guidewire: DeviceAction {
                translation_mm_s: 30.0,
                rotation_rad_s: 1.0,
            },
            ..Action::default()
        };
        for _ in 0..3 {
            let dt = sim.drive.substep_dt_s(p.solver.substeps);
            sim.apply_insertion(&FreeSpace, &a, dt);
            sim.solver.query(&sim.rod, &FreeSpace);
            sim.rod.update_frames();
            let asm = sim.solver.assemble(&sim.rod, &FreeSpace, &p, false);
            // (it was 2·10⁻² N before the re-meshing kept the tip polygon and the pre-bend
            // took the old tip's actual turning; what is left comes from the rotation)
            assert!(
                asm.residual_n < 1e-4,
                "residual of the guess {:.3e} N",
                asm.residual_n
            );
            sim.relax(&FreeSpace, 200).unwrap();
        }
    }
}
