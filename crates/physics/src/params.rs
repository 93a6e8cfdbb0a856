//! Parameters of the devices and of the simulator, with units and defaults.
//!
//! **Why one place.** Every number that shapes the mechanics (device sizes and moduli,
//! friction, mesh spacing, solver steps) lives here, documented with its unit and default,
//! so a run can be reproduced from its serialised [`SimParams`]. Derived quantities (E·I,
//! G·J, E·A) are methods, never stored twice.
//!
//! **Internal units.** The simulator works in millimetres and newtons throughout, so
//! Young's moduli are in N/mm² (= MPa), bending stiffness E·I in N·mm², axial stiffness
//! E·A in N, and forces in N. No conversion happens at the boundary except that device
//! rotation speeds are given in rad/s and positions in mm, as everywhere in endonav.
//! (Beware: 1 N·m² = 10⁶ N·mm², so the guidewire's E·I ≈ 3.4·10⁻⁸ N·m² is 0.034 N·mm².)

use serde::{Deserialize, Serialize};

use crate::error::SimError;

/// The pre-shaped distal tip of a device: a planar circular arc of `radius_mm` turning
/// through `angle_rad`, ending at the device's distal end, after a straight shaft.
///
/// An angle of 0 means a straight tip. The arc lies in the device's bending plane, which
/// turns with the device's rotation (see [`crate::Sim::base_frame`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TipShape {
    /// Radius of the tip arc, mm (> 0). Guidewire default 3.0 mm.
    pub radius_mm: f64,
    /// Angle through which the tip arc turns, rad (0 = straight, at most π). Guidewire
    /// default π/3 (60°).
    pub angle_rad: f64,
}

impl TipShape {
    /// A straight tip (no pre-shape).
    pub const STRAIGHT: TipShape = TipShape {
        radius_mm: 1.0,
        angle_rad: 0.0,
    };

    /// Arc length of the shaped part, mm (0 for a straight tip).
    pub fn arc_length_mm(&self) -> f64 {
        if self.angle_rad > 0.0 {
            self.radius_mm * self.angle_rad
        } else {
            0.0
        }
    }
}

/// One device (micro-guidewire or micro-catheter) as an elastic tube or wire.
///
/// There is no `Default`: the two presets are [`DeviceParams::synchro14`] (guidewire) and
/// [`DeviceParams::echelon10`] (catheter). When a device section is given in a config
/// file, all of its fields must be given.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DeviceParams {
    /// Outer diameter, mm. Synchro 14: 0.356 mm (0.014 in); Echelon 10: 0.57 mm (1.7 F).
    pub outer_diameter_mm: f64,
    /// Inner diameter (lumen), mm; 0 for a solid wire. Synchro 14: 0; Echelon 10: 0.43 mm.
    pub inner_diameter_mm: f64,
    /// Effective Young's modulus, MPa (= N/mm²). Synchro 14: 43 MPa; Echelon 10: 47 MPa
    /// (the paper's tensile-test values).
    pub young_modulus_mpa: f64,
    /// Poisson's ratio (for the shear modulus G = E / (2(1 + ν))). Both presets: 0.49.
    pub poisson_ratio: f64,
    /// Longest length that can be inserted beyond the guide catheter tip, mm. Both
    /// presets: 300 mm (the insertion point to the distal MCA is ≈ 150–200 mm).
    pub length_mm: f64,
    /// Pre-shaped distal tip. Synchro 14 preset: radius 3 mm, angle 60° (a typical
    /// hand-shaped neuro micro-guidewire curve: its 1.5 mm lateral reach fits the 2–2.5 mm
    /// ICA/M1 lumen radius and can point into a branch); Echelon 10 preset: straight.
    pub tip: TipShape,
}

impl DeviceParams {
    /// Micro-guidewire like Stryker Synchro 14: solid 0.356 mm, E = 43 MPa, 60° tip of
    /// radius 3 mm.
    pub fn synchro14() -> Self {
        DeviceParams {
            outer_diameter_mm: 0.356,
            inner_diameter_mm: 0.0,
            young_modulus_mpa: 43.0,
            poisson_ratio: 0.49,
            length_mm: 300.0,
            tip: TipShape {
                radius_mm: 3.0,
                angle_rad: std::f64::consts::FRAC_PI_3,
            },
        }
    }

    /// Micro-catheter like Medtronic Echelon 10: 0.57 mm outer, 0.43 mm inner, E = 47 MPa,
    /// straight tip.
    pub fn echelon10() -> Self {
        DeviceParams {
            outer_diameter_mm: 0.57,
            inner_diameter_mm: 0.43,
            young_modulus_mpa: 47.0,
            poisson_ratio: 0.49,
            length_mm: 300.0,
            tip: TipShape::STRAIGHT,
        }
    }

    /// Outer radius, mm: the contact radius against the vessel wall.
    pub fn outer_radius_mm(&self) -> f64 {
        0.5 * self.outer_diameter_mm
    }

    /// Cross-section area, mm².
    pub fn area_mm2(&self) -> f64 {
        let (ro, ri) = (0.5 * self.outer_diameter_mm, 0.5 * self.inner_diameter_mm);
        std::f64::consts::PI * (ro * ro - ri * ri)
    }

    /// Second moment of area I = π(r⁴ − r_in⁴)/4, mm⁴.
    pub fn second_moment_mm4(&self) -> f64 {
        let (ro, ri) = (0.5 * self.outer_diameter_mm, 0.5 * self.inner_diameter_mm);
        0.25 * std::f64::consts::PI * (ro.powi(4) - ri.powi(4))
    }

    /// Bending stiffness E·I, N·mm² (Synchro 14 ≈ 0.034, Echelon 10 ≈ 0.165).
    pub fn bending_stiffness_n_mm2(&self) -> f64 {
        self.young_modulus_mpa * self.second_moment_mm4()
    }

    /// Shear modulus G = E / (2(1 + ν)), MPa.
    pub fn shear_modulus_mpa(&self) -> f64 {
        self.young_modulus_mpa / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Torsional stiffness G·J with J = 2I, N·mm². Reported for reference: rotation is
    /// transmitted 1:1 (torsionally rigid devices), so it does not enter the mechanics.
    pub fn torsional_stiffness_n_mm2(&self) -> f64 {
        self.shear_modulus_mpa() * 2.0 * self.second_moment_mm4()
    }

    /// Axial stiffness E·A, N (Synchro 14 ≈ 4.3 N): large against the mN forces here, so
    /// the devices are effectively inextensible (strain ≈ 10⁻⁴ per mN).
    pub fn axial_stiffness_n(&self) -> f64 {
        self.young_modulus_mpa * self.area_mm2()
    }

    /// Check that every field is finite and in range; `which` names the device in errors.
    pub fn validate(&self, which: &str) -> Result<(), SimError> {
        let bad = |field: &str, reason: &str| {
            Err(SimError::InvalidParams(format!(
                "{which}.{field}: {reason}"
            )))
        };
        let finite = [
            self.outer_diameter_mm,
            self.inner_diameter_mm,
            self.young_modulus_mpa,
            self.poisson_ratio,
            self.length_mm,
            self.tip.radius_mm,
            self.tip.angle_rad,
        ];
        if finite.iter().any(|v| !v.is_finite()) {
            return bad("*", "all values must be finite");
        }
        if self.outer_diameter_mm <= 0.0 {
            return bad("outer_diameter_mm", "must be > 0");
        }
        if self.inner_diameter_mm < 0.0 || self.inner_diameter_mm >= self.outer_diameter_mm {
            return bad("inner_diameter_mm", "must be in [0, outer_diameter_mm)");
        }
        if self.young_modulus_mpa <= 0.0 {
            return bad("young_modulus_mpa", "must be > 0");
        }
        if !(-1.0..0.5).contains(&self.poisson_ratio) {
            return bad("poisson_ratio", "must be in [-1, 0.5)");
        }
        if self.length_mm <= 0.0 {
            return bad("length_mm", "must be > 0");
        }
        if self.tip.angle_rad < 0.0 || self.tip.angle_rad > std::f64::consts::PI {
            return bad("tip.angle_rad", "must be in [0, π]");
        }
        if self.tip.angle_rad > 0.0 && self.tip.radius_mm <= 0.0 {
            return bad("tip.radius_mm", "must be > 0 for a shaped tip");
        }
        if self.tip.arc_length_mm() > self.length_mm {
            return bad("tip", "arc is longer than the device");
        }
        Ok(())
    }
}

/// How the inserted composite rod is cut into nodes along its arc length.
///
/// A fine zone of `tip_zone_mm` follows the distal end of the composite (the leading
/// device's tip) with nodes every `tip_spacing_mm`, so the shaped tip and the tip contact
/// are resolved wherever the tip goes; behind it, shaft nodes sit on a fixed grid every
/// `shaft_spacing_mm` from the insertion point, so they do not move along the rod as the
/// devices advance (no re-interpolation, no numerical smoothing there).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MeshParams {
    /// Node spacing in the distal zone, mm. Default 0.5 mm.
    pub tip_spacing_mm: f64,
    /// Length of the distal fine zone, mm. Default 20 mm.
    pub tip_zone_mm: f64,
    /// Node spacing along the shaft, mm. Default 2.0 mm. (The chord of a 2 mm segment
    /// in a bend of radius 5 mm strays 0.1 mm from the arc.)
    pub shaft_spacing_mm: f64,
}

impl Default for MeshParams {
    fn default() -> Self {
        MeshParams {
            tip_spacing_mm: 0.5,
            tip_zone_mm: 20.0,
            shaft_spacing_mm: 2.0,
        }
    }
}

/// Settings of the quasi-static solver (see [`crate::Sim`] for the formulation).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SolverParams {
    /// Solver substeps per control step. Default 2 (1/15 s each, at most 2.67 mm of travel
    /// per substep at 40 mm/s; the re-meshing carries the shape along, so a substep may
    /// travel past several nodes).
    pub substeps: u32,
    /// Most regular Newton iterations per substep (fewer when converged earlier). Default 2
    /// (the settle and recovery iterations below add more where needed).
    /// An unconverged substep carries its state into the next one, like one implicit
    /// step of a heavily damped dynamics.
    pub iterations: u32,
    /// Extra iterations allowed when a substep ends with a node deeper in the wall than
    /// `max_penetration_mm` (or far from equilibrium, see `recovery_residual_n`); if that
    /// does not cure the penetration the substep is rolled back (no actuation in it, see
    /// [`crate::StepStats::rejected_substeps`]). Default 30.
    pub recovery_iterations: u32,
    /// Convergence needs the largest unbalanced nodal force below this, N. Default 1e-6 N
    /// (contact forces here are 10⁻⁵–10⁻² N).
    pub tolerance_n: f64,
    /// Convergence also needs the last Newton step to have moved no node more than this,
    /// mm. Default 1e-4 mm. (A force criterion alone is not enough: a 100 mm free wire
    /// has a lateral stiffness of E·I/L³ ≈ 3·10⁻⁸ N/mm, so 10⁻⁷ N of residual can hide
    /// millimetres of error; the Newton step measures the distance to equilibrium.)
    pub step_tolerance_mm: f64,
    /// Smallest Levenberg–Marquardt damping added to the stiffness diagonal, N/mm. The
    /// damping adapts (it grows when a step would raise the energy and shrinks after each
    /// accepted step); it vanishes at convergence, so it changes no equilibrium, but it must
    /// stay far below the softest mode of a long free rod (≈ 10⁻⁸ N/mm). Default 0.
    pub damping_n_per_mm: f64,
    /// Largest node displacement per Newton iteration, mm (the whole step is scaled
    /// down to respect it). Default 1 mm.
    pub max_step_mm: f64,
    /// Stiffness of the stick (static friction) constraint, N/mm: tangential forces
    /// below μ·λ_n hold a node with this compliance. Default 10 N/mm (≈ the axial
    /// stiffness of a 0.5 mm segment), i.e. < 10⁻⁵ mm of creep at the forces seen here.
    pub stick_stiffness_n_per_mm: f64,
    /// Stiffness of the wall constraint, N/mm (its compliance is 1/k): the normal force is
    /// k·(penetration), so the rod surface sits 10⁻⁵ mm in the wall per millinewton at the
    /// default 100 N/mm (10⁻³ mm at the drive's 0.1 N slip force). Much softer walls
    /// (≈ 2 N/mm) need fewer factorisations per step but converge slowly where the rod is
    /// pushed along the wall: in the Y-bifurcation test the catheter then jammed behind the
    /// wire in 3 of 10 runs.
    pub wall_stiffness_n_per_mm: f64,
    /// A Newton step that would drive a free node more than this into the wall is solved
    /// again with that node's wall term (predictive contact), mm. Default 0.01 mm.
    pub contact_margin_mm: f64,
    /// Most predictive re-solves per Newton iteration. Default 3 (each is one more
    /// factorisation; without them a step overshoots into the wall and is damped).
    pub contact_passes: u32,
    /// Deepest penetration of the rod surface into the wall accepted at the end of a
    /// substep, mm. Default 0.1 mm (the issue's bound).
    pub max_penetration_mm: f64,
    /// Most extra Newton iterations for a substep whose regular iterations leave an
    /// unbalanced nodal force above `settle_residual_n` (e.g. the catheter straightening
    /// the wire's shaped tip as it advances over it). Default 4.
    pub settle_iterations: u32,
    /// Unbalanced nodal force above which the settle iterations are spent, N. Default
    /// 2e-3 N.
    pub settle_residual_n: f64,
    /// A substep that still ends with an unbalanced nodal force above this counts as
    /// jammed: the devices are not advanced in the next substep (withdrawal and rotation
    /// go on) until the rod has relaxed, as a drive slips on a device that does not
    /// follow. Default 3e-3 N.
    pub jam_residual_n: f64,
    /// A substep that ends with an unbalanced nodal force above this gets the recovery
    /// iterations too, N. Default 0.2 N (far from equilibrium: twice the drive's slip
    /// force; smaller residuals are left to the next substeps, like the lag of a damped
    /// dynamics).
    pub recovery_residual_n: f64,
    /// Keep the negative geometric stiffness of compressed segments in the Newton matrix
    /// (a modified Cholesky then turns negative pivots positive). Default false: the
    /// Gauss–Newton matrix without it is positive semi-definite, so every step is a descent
    /// step for the line search; a compressed rod still bows wherever it is not perfectly
    /// straight (and the drive slips beyond `max_push_force_n`). With it, buckling is
    /// found in fewer iterations when it works, but contact-rich buckling becomes erratic.
    pub geometric_stiffness: bool,
    /// Use the exact bending Hessian (Gauss–Newton plus the curvature's second derivatives
    /// times the curvature error, by finite differences of the analytic gradients) instead
    /// of Gauss–Newton alone. Default false: the exact Hessian converges faster for a
    /// shaped tip held far from its rest shape, but costs a quarter more per step and
    /// stalled (indefinite steps among many contacts) when a rod is pushed into a dead end,
    /// where Gauss–Newton converges.
    pub exact_bending_hessian: bool,
    /// Measure wall-clock time per stage into [`crate::StepStats`]. Default true.
    pub timings: bool,
}

impl Default for SolverParams {
    fn default() -> Self {
        SolverParams {
            substeps: 2,
            iterations: 2,
            recovery_iterations: 30,
            settle_iterations: 4,
            settle_residual_n: 2e-3,
            jam_residual_n: 3e-3,
            tolerance_n: 1e-6,
            step_tolerance_mm: 1e-4,
            damping_n_per_mm: 0.0,
            max_step_mm: 1.0,
            stick_stiffness_n_per_mm: 10.0,
            wall_stiffness_n_per_mm: 100.0,
            contact_margin_mm: 0.01,
            contact_passes: 3,
            max_penetration_mm: 0.1,
            recovery_residual_n: 0.2,
            geometric_stiffness: false,
            exact_bending_hessian: false,
            timings: true,
        }
    }
}

/// The drive at the devices' bases: how long one control command is held and how fast
/// it may move each device.
///
/// **Why apart from [`SimParams`].** These belong to the task (the paper's 7.5 Hz control
/// and its 40 mm/s, 180 °/s limits), so the env owns the one copy and hands it to
/// [`crate::Sim::new`]; [`SimParams`] holds only the mechanics.
///
/// ```
/// use physics::DriveLimits;
///
/// let d = DriveLimits::default();
/// assert_eq!(d.control_dt_s, 1.0 / 7.5);
/// assert!(d.validate().is_ok());
/// assert!(DriveLimits { control_dt_s: 0.0, ..d }.validate().is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriveLimits {
    /// Duration of one control step, s (each [`crate::Action`] is held this long).
    /// Default 1/7.5 s (the paper's 7.5 Hz).
    pub control_dt_s: f64,
    /// Translation speed limit per device, mm/s (commands are clamped to ±this).
    /// Default 40 mm/s (the paper's limit).
    pub max_translation_mm_s: f64,
    /// Rotation speed limit per device, rad/s (commands are clamped to ±this).
    /// Default π rad/s (the paper's 180 °/s).
    pub max_rotation_rad_s: f64,
}

impl Default for DriveLimits {
    fn default() -> Self {
        DriveLimits {
            control_dt_s: 1.0 / 7.5,
            max_translation_mm_s: 40.0,
            max_rotation_rad_s: std::f64::consts::PI,
        }
    }
}

impl DriveLimits {
    /// Check every field; errors name the field.
    pub fn validate(&self) -> Result<(), SimError> {
        let bad = |field: &str, reason: &str| {
            Err(SimError::InvalidParams(format!("drive.{field}: {reason}")))
        };
        if !(self.control_dt_s.is_finite() && self.control_dt_s > 0.0) {
            return bad("control_dt_s", "must be finite and > 0");
        }
        if !(self.max_translation_mm_s.is_finite() && self.max_translation_mm_s >= 0.0) {
            return bad("max_translation_mm_s", "must be finite and ≥ 0");
        }
        if !(self.max_rotation_rad_s.is_finite() && self.max_rotation_rad_s >= 0.0) {
            return bad("max_rotation_rad_s", "must be finite and ≥ 0");
        }
        Ok(())
    }

    /// Duration of one solver substep when a control step is cut into `substeps`, s.
    pub fn substep_dt_s(&self, substeps: u32) -> f64 {
        self.control_dt_s / substeps.max(1) as f64
    }
}

/// The mechanics: everything the simulator needs besides the lumen, the insertion pose and
/// the drive ([`DriveLimits`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SimParams {
    /// The micro-guidewire. Default [`DeviceParams::synchro14`].
    pub guidewire: DeviceParams,
    /// The micro-catheter. Default [`DeviceParams::echelon10`].
    pub catheter: DeviceParams,
    /// Coulomb friction coefficient μ between device and vessel wall (dimensionless).
    /// Default 0.02: hydrophilic-coated neuro devices in blood are usually modelled at
    /// 0.01–0.05; stEVE's BeamAdapter scenes use 0.001–0.1 (0.001 in its dual-device
    /// neuro scene, which is nearly frictionless). Wire-in-catheter friction is not
    /// modelled (the devices share nodes).
    pub friction: f64,
    /// Drive slip force, N: while the insertion base already pushes on the rod with more
    /// than this, advancing commands are not executed (the devices slip in the drive and
    /// bow inside the guide catheter, outside the simulated length); likewise for pulling.
    /// Default 0.1 N, about what a micro-guidewire transmits through a guide catheter
    /// before it buckles there, and 100× the forces of navigation. Without it a head-on
    /// blocked push would compress the rod without bound.
    pub max_push_force_n: f64,
    /// The guidewire tip force is the resultant wall force on the guidewire nodes within
    /// this distance of its distal end (where the wire is not inside the catheter), mm.
    /// Default 3 mm (the shaped tip; the env tracks 4 mm of tip).
    pub tip_force_length_mm: f64,
    /// Node layout.
    pub mesh: MeshParams,
    /// Solver settings.
    pub solver: SolverParams,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            guidewire: DeviceParams::synchro14(),
            catheter: DeviceParams::echelon10(),
            friction: 0.02,
            max_push_force_n: 0.1,
            tip_force_length_mm: 3.0,
            mesh: MeshParams::default(),
            solver: SolverParams::default(),
        }
    }
}

impl SimParams {
    /// Check every field; errors name the field.
    pub fn validate(&self) -> Result<(), SimError> {
        self.guidewire.validate("guidewire")?;
        self.catheter.validate("catheter")?;
        let bad =
            |field: &str, reason: &str| Err(SimError::InvalidParams(format!("{field}: {reason}")));
        if !(self.friction.is_finite() && self.friction >= 0.0) {
            return bad("friction", "must be finite and ≥ 0");
        }
        if !(self.max_push_force_n.is_finite() && self.max_push_force_n > 0.0) {
            return bad("max_push_force_n", "must be finite and > 0");
        }
        if !(self.tip_force_length_mm.is_finite() && self.tip_force_length_mm >= 0.0) {
            return bad("tip_force_length_mm", "must be finite and ≥ 0");
        }
        let m = &self.mesh;
        if !(m.tip_spacing_mm.is_finite() && m.tip_spacing_mm >= 0.05) {
            return bad("mesh.tip_spacing_mm", "must be ≥ 0.05 mm");
        }
        if !(m.shaft_spacing_mm.is_finite() && m.shaft_spacing_mm >= m.tip_spacing_mm) {
            return bad("mesh.shaft_spacing_mm", "must be ≥ mesh.tip_spacing_mm");
        }
        if !(m.tip_zone_mm.is_finite() && m.tip_zone_mm >= 0.0) {
            return bad("mesh.tip_zone_mm", "must be finite and ≥ 0");
        }
        let max_len = self.guidewire.length_mm.max(self.catheter.length_mm);
        let nodes = max_len / m.shaft_spacing_mm + m.tip_zone_mm / m.tip_spacing_mm;
        if nodes > 20_000.0 {
            return bad("mesh", "more than 20 000 nodes would be needed");
        }
        let s = &self.solver;
        if s.substeps == 0 || s.substeps > 1000 {
            return bad("solver.substeps", "must be in 1..=1000");
        }
        if s.iterations == 0 {
            return bad("solver.iterations", "must be ≥ 1");
        }
        let positive = [
            ("solver.tolerance_n", s.tolerance_n),
            ("solver.step_tolerance_mm", s.step_tolerance_mm),
            ("solver.max_step_mm", s.max_step_mm),
            ("solver.wall_stiffness_n_per_mm", s.wall_stiffness_n_per_mm),
            ("solver.max_penetration_mm", s.max_penetration_mm),
            ("solver.recovery_residual_n", s.recovery_residual_n),
            ("solver.settle_residual_n", s.settle_residual_n),
            ("solver.jam_residual_n", s.jam_residual_n),
        ];
        for (name, v) in positive {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, "must be finite and > 0");
            }
        }
        let non_negative = [
            ("solver.damping_n_per_mm", s.damping_n_per_mm),
            (
                "solver.stick_stiffness_n_per_mm",
                s.stick_stiffness_n_per_mm,
            ),
            ("solver.contact_margin_mm", s.contact_margin_mm),
        ];
        for (name, v) in non_negative {
            if !(v.is_finite() && v >= 0.0) {
                return bad(name, "must be finite and ≥ 0");
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_stiffnesses_match_physics_notes() {
        let w = DeviceParams::synchro14();
        let c = DeviceParams::echelon10();
        // PHYSICS.md: I = 7.9e-4 mm⁴ and EI = 3.4e-8 N·m² (= 0.034 N·mm²) for the wire,
        // I = 3.5e-3 mm⁴ and EI = 1.65e-7 N·m² for the catheter.
        assert!((w.second_moment_mm4() - 7.885e-4).abs() < 1e-6);
        assert!((w.bending_stiffness_n_mm2() - 0.0339).abs() < 5e-4);
        assert!((c.second_moment_mm4() - 3.50e-3).abs() < 2e-5);
        assert!((c.bending_stiffness_n_mm2() - 0.1646).abs() < 2e-3);
        assert!((w.axial_stiffness_n() - 4.28).abs() < 0.02);
        assert!((w.shear_modulus_mpa() - 43.0 / 2.98).abs() < 1e-12);
    }

    #[test]
    fn validation_names_the_field() {
        let mut p = SimParams::default();
        assert!(p.validate().is_ok());
        p.catheter.inner_diameter_mm = 0.6;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("catheter.inner_diameter_mm"), "{e}");
        let p = SimParams {
            friction: f64::NAN,
            ..SimParams::default()
        };
        assert!(p.validate().unwrap_err().to_string().contains("friction"));
    }

    #[test]
    fn params_round_trip_through_toml_and_reject_unknown_fields() {
        let p = SimParams::default();
        let text = toml::to_string(&p).unwrap();
        let back: SimParams = toml::from_str(&text).unwrap();
        assert_eq!(p, back);
        let partial: SimParams =
            toml::from_str("friction = 0.05\n[solver]\nsubsteps = 2\n").unwrap();
        assert_eq!(partial.friction, 0.05);
        assert_eq!(partial.solver.substeps, 2);
        assert_eq!(
            partial.solver.iterations,
            SolverParams::default().iterations
        );
        assert!(toml::from_str::<SimParams>("frction = 0.05").is_err());
        // the drive is not part of the mechanics any more
        assert!(toml::from_str::<SimParams>("control_dt_s = 0.1").is_err());
    }

    #[test]
    fn drive_limits_default_to_the_paper_and_name_bad_fields() {
        let d = DriveLimits::default();
        assert_eq!(d.control_dt_s, 1.0 / 7.5);
        assert_eq!(d.max_translation_mm_s, 40.0);
        assert_eq!(d.max_rotation_rad_s, std::f64::consts::PI);
        for (bad, field) in [
            (
                DriveLimits {
                    control_dt_s: -1.0,
                    ..d
                },
                "control_dt_s",
            ),
            (
                DriveLimits {
                    max_translation_mm_s: f64::NAN,
                    ..d
                },
                "max_translation_mm_s",
            ),
            (
                DriveLimits {
                    max_rotation_rad_s: f64::INFINITY,
                    ..d
                },
                "max_rotation_rad_s",
            ),
        ] {
            let e = bad.validate().unwrap_err().to_string();
            assert!(e.contains(field), "{e}");
        }
        let back: DriveLimits = toml::from_str(&toml::to_string(&d).unwrap()).unwrap();
        assert_eq!(back, d);
        assert_eq!(d.substep_dt_s(2), d.control_dt_s / 2.0);
    }
}
