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

/// Second moment of area I = π(r⁴ − r_in⁴)/4 of a tube, mm⁴.
fn second_moment_mm4(outer_diameter_mm: f64, inner_diameter_mm: f64) -> f64 {
    let (ro, ri) = (0.5 * outer_diameter_mm, 0.5 * inner_diameter_mm);
    0.25 * std::f64::consts::PI * (ro.powi(4) - ri.powi(4))
}

/// Cross-section area π(r² − r_in²) of a tube, mm².
fn area_mm2(outer_diameter_mm: f64, inner_diameter_mm: f64) -> f64 {
    let (ro, ri) = (0.5 * outer_diameter_mm, 0.5 * inner_diameter_mm);
    std::f64::consts::PI * (ro * ro - ri * ri)
}

/// A distal section of a device with its own cross-section and modulus, from the distal
/// end back `length_mm`: a softer tip (stEVE's JShaped devices give the tip arc its own
/// modulus and diameter: 17 vs 80 MPa by default) or a thinner distal catheter.
///
/// ```
/// use physics::{DevicePreset, DistalSection};
///
/// let mut wire = DevicePreset::Synchro14J.params();
/// let shaft_ei = wire.bending_stiffness_n_mm2();
/// wire.distal = Some(DistalSection {
///     length_mm: 15.0,
///     outer_diameter_mm: wire.outer_diameter_mm,
///     inner_diameter_mm: 0.0,
///     young_modulus_mpa: 0.2 * wire.young_modulus_mpa,
/// });
/// assert!(wire.validate("guidewire").is_ok());
/// // 5 mm from the tip the wire is five times softer than its shaft
/// assert!((wire.bending_stiffness_at_n_mm2(5.0) - 0.2 * shaft_ei).abs() < 1e-12);
/// assert_eq!(wire.bending_stiffness_at_n_mm2(20.0), shaft_ei);
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DistalSection {
    /// Length of the section, measured back from the device's distal end, mm (> 0, at most
    /// the device length).
    pub length_mm: f64,
    /// Outer diameter over the section, mm.
    pub outer_diameter_mm: f64,
    /// Inner diameter over the section, mm (0 for a solid wire).
    pub inner_diameter_mm: f64,
    /// Young's modulus over the section, MPa (= N/mm²).
    pub young_modulus_mpa: f64,
}

/// One device (micro-guidewire or micro-catheter) as an elastic tube or wire: a shaft,
/// optionally a distal section of its own, and a pre-shaped tip.
///
/// There is no `Default`: the presets are [`crate::DevicePreset`] (product and literature
/// data, see `docs/devices.md`). In a config file a device is either a preset's name
/// (`guidewire = "synchro14-j"`) or a table that gives every field (`distal` may be
/// left out).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct DeviceParams {
    /// Outer diameter of the shaft, mm. Synchro 14: 0.356 mm (0.014 in); Echelon 10:
    /// 0.57 mm (1.7 F, its distal outer diameter).
    pub outer_diameter_mm: f64,
    /// Inner diameter (lumen) of the shaft, mm; 0 for a solid wire. Synchro 14: 0;
    /// Echelon 10: 0.43 mm (0.017 in).
    pub inner_diameter_mm: f64,
    /// Effective Young's modulus of the shaft, MPa (= N/mm²). Synchro 14: 43 MPa;
    /// Echelon 10: 47 MPa (the paper's tensile-test values).
    pub young_modulus_mpa: f64,
    /// Poisson's ratio (for the shear modulus G = E / (2(1 + ν))). Every preset: 0.49
    /// (stEVE's value).
    pub poisson_ratio: f64,
    /// Longest length that can be inserted beyond the guide catheter tip, mm. Paper
    /// presets: 300 mm (the insertion point to the distal MCA is ≈ 150–200 mm).
    pub length_mm: f64,
    /// Pre-shaped distal tip (see the presets for the sourced shapes).
    pub tip: TipShape,
    /// A distal section with its own cross-section and modulus, or none (the shaft's
    /// properties to the tip). Paper presets: none (the paper gives one modulus per
    /// device).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub distal: Option<DistalSection>,
}

impl DeviceParams {
    /// Outer radius of the shaft, mm: the contact radius against the vessel wall.
    pub fn outer_radius_mm(&self) -> f64 {
        0.5 * self.outer_diameter_mm
    }

    /// Outer radius `from_tip_mm` back from the distal end, mm (the distal section's
    /// within it, the shaft's beyond).
    pub fn outer_radius_at_mm(&self, from_tip_mm: f64) -> f64 {
        match self.distal {
            Some(d) if from_tip_mm < d.length_mm => 0.5 * d.outer_diameter_mm,
            _ => self.outer_radius_mm(),
        }
    }

    /// Largest outer diameter of the device (shaft or distal section), mm.
    pub fn max_outer_diameter_mm(&self) -> f64 {
        self.distal.map_or(self.outer_diameter_mm, |d| {
            d.outer_diameter_mm.max(self.outer_diameter_mm)
        })
    }

    /// Smallest inner diameter of the device (shaft or distal section), mm.
    pub fn min_inner_diameter_mm(&self) -> f64 {
        self.distal.map_or(self.inner_diameter_mm, |d| {
            d.inner_diameter_mm.min(self.inner_diameter_mm)
        })
    }

    /// Cross-section area of the shaft, mm².
    pub fn area_mm2(&self) -> f64 {
        area_mm2(self.outer_diameter_mm, self.inner_diameter_mm)
    }

    /// Second moment of area of the shaft I = π(r⁴ − r_in⁴)/4, mm⁴.
    pub fn second_moment_mm4(&self) -> f64 {
        second_moment_mm4(self.outer_diameter_mm, self.inner_diameter_mm)
    }

    /// Bending stiffness E·I of the shaft, N·mm² (Synchro 14 ≈ 0.034, Echelon 10 ≈ 0.165).
    pub fn bending_stiffness_n_mm2(&self) -> f64 {
        self.young_modulus_mpa * self.second_moment_mm4()
    }

    /// Bending stiffness E·I `from_tip_mm` back from the distal end, N·mm².
    pub fn bending_stiffness_at_n_mm2(&self, from_tip_mm: f64) -> f64 {
        match self.distal {
            Some(d) if from_tip_mm < d.length_mm => d.bending_stiffness_n_mm2(),
            _ => self.bending_stiffness_n_mm2(),
        }
    }

    /// Shear modulus G = E / (2(1 + ν)) of the shaft, MPa.
    pub fn shear_modulus_mpa(&self) -> f64 {
        self.young_modulus_mpa / (2.0 * (1.0 + self.poisson_ratio))
    }

    /// Torsional stiffness G·J of the shaft with J = 2I, N·mm². Reported for reference:
    /// rotation is transmitted 1:1 (torsionally rigid devices), so it does not enter the
    /// mechanics.
    pub fn torsional_stiffness_n_mm2(&self) -> f64 {
        self.shear_modulus_mpa() * 2.0 * self.second_moment_mm4()
    }

    /// Axial stiffness E·A of the shaft, N (Synchro 14 ≈ 4.3 N): large against the mN
    /// forces here, so the devices are effectively inextensible (strain ≈ 10⁻⁴ per mN).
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
        if let Some(d) = self.distal {
            let vals = [
                d.length_mm,
                d.outer_diameter_mm,
                d.inner_diameter_mm,
                d.young_modulus_mpa,
            ];
            if vals.iter().any(|v| !v.is_finite()) {
                return bad("distal.*", "all values must be finite");
            }
            if d.length_mm <= 0.0 || d.length_mm > self.length_mm {
                return bad("distal.length_mm", "must be in (0, length_mm]");
            }
            if d.outer_diameter_mm <= 0.0 {
                return bad("distal.outer_diameter_mm", "must be > 0");
            }
            if d.inner_diameter_mm < 0.0 || d.inner_diameter_mm >= d.outer_diameter_mm {
                return bad(
                    "distal.inner_diameter_mm",
                    "must be in [0, distal.outer_diameter_mm)",
                );
            }
            if d.young_modulus_mpa <= 0.0 {
                return bad("distal.young_modulus_mpa", "must be > 0");
            }
        }
        Ok(())
    }
}

impl DistalSection {
    /// Bending stiffness E·I of the section, N·mm².
    pub fn bending_stiffness_n_mm2(&self) -> f64 {
        self.young_modulus_mpa * second_moment_mm4(self.outer_diameter_mm, self.inner_diameter_mm)
    }

    /// Axial stiffness E·A of the section, N.
    pub fn axial_stiffness_n(&self) -> f64 {
        self.young_modulus_mpa * area_mm2(self.outer_diameter_mm, self.inner_diameter_mm)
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
///
/// The default is the [`crate::Preset::Paper`] scene. In serde form (TOML, JSON) a
/// `preset` key names a scene ([`crate::Preset`]) and the other keys override it; the
/// devices may be given by name ([`crate::DevicePreset`]):
/// ```
/// use physics::{DevicePreset, SimParams};
///
/// let p: SimParams = toml::from_str(
///     "preset = \"steve-dualdevice\"\ncatheter = \"echelon10-45\"\nfriction = 0.05",
/// )
/// .unwrap();
/// assert_eq!(p.catheter, DevicePreset::Echelon10Angle45.params());
/// assert_eq!(p.guidewire, DevicePreset::SteveMicroGuidewire.params());
/// assert_eq!(p.friction, 0.05);
/// assert!(toml::from_str::<SimParams>("preset = \"papr\"").is_err());
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SimParams {
    /// The micro-guidewire. Default [`crate::DevicePreset::Synchro14J`].
    pub guidewire: DeviceParams,
    /// The micro-catheter. Default [`crate::DevicePreset::Echelon10J`].
    pub catheter: DeviceParams,
    /// Coulomb friction coefficient μ between device and vessel wall (dimensionless).
    /// Default 0.02: hydrophilic coatings cut sliding friction to about 1/6 of bare steel
    /// (Schröder 1993), coated guidewires measure ≈ 0.02 against a counter-surface in water,
    /// and 0.01–0.05 is the usual modelling range for coated devices in blood; stEVE's
    /// BeamAdapter scenes use 0.001–0.1 (0.001 in its two-device scenes). See
    /// `docs/devices.md`. Friction between the wire and the catheter is not modelled (see
    /// there why it would change no shape in this composite rod).
    pub friction: f64,
    /// Drive slip force, N: while the insertion base already pushes on the rod with more
    /// than this, advancing commands are not executed (the devices slip in the drive and
    /// bow inside the guide catheter, outside the simulated length); likewise for pulling.
    /// Default 0.1 N, about what a micro-guidewire transmits through a guide catheter
    /// before it buckles there, and 100× the forces of navigation. Without it a head-on
    /// blocked push would compress the rod without bound.
    pub max_push_force_n: f64,
    /// A device's tip force is the resultant wall force on the composite nodes within this
    /// distance of its distal end, whether or not the other device covers them (shared
    /// nodes carry both devices, as BeamAdapter's combined collision model), mm. Default
    /// 3 mm (the env tracks 4 mm of tip).
    pub tip_force_length_mm: f64,
    /// Node layout.
    pub mesh: MeshParams,
    /// Solver settings.
    pub solver: SolverParams,
}

impl Default for SimParams {
    fn default() -> Self {
        crate::presets::Preset::Paper.params()
    }
}

impl SimParams {
    /// Check every field; errors name the field.
    pub fn validate(&self) -> Result<(), SimError> {
        self.guidewire.validate("guidewire")?;
        self.catheter.validate("catheter")?;
        if self.guidewire.max_outer_diameter_mm() > self.catheter.min_inner_diameter_mm() {
            return Err(SimError::InvalidParams(format!(
                "guidewire: its outer diameter {} mm does not fit the catheter's inner diameter {} mm",
                self.guidewire.max_outer_diameter_mm(),
                self.catheter.min_inner_diameter_mm()
            )));
        }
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
        let w = crate::DevicePreset::Synchro14J.params();
        let c = crate::DevicePreset::Echelon10.params();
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
    fn every_preset_is_valid_round_trips_and_is_selected_by_name() {
        use crate::{DevicePreset, Preset};
        for d in DevicePreset::ALL {
            d.params().validate(d.name()).unwrap();
            assert_eq!(DevicePreset::from_name(d.name()), Some(d));
            let toml_text = format!("guidewire = \"{}\"", d.name());
            match toml::from_str::<SimParams>(&toml_text) {
                Ok(p) => assert_eq!(p.guidewire, d.params()),
                Err(e) => panic!("{}: {e}", d.name()),
            }
        }
        for s in Preset::ALL {
            let p = s.params();
            p.validate().unwrap();
            let named: SimParams = toml::from_str(&format!("preset = \"{}\"", s.name())).unwrap();
            assert_eq!(named, p);
            let back: SimParams = toml::from_str(&toml::to_string(&p).unwrap()).unwrap();
            assert_eq!(back, p, "{}", s.name());
        }
        assert_eq!(SimParams::default(), Preset::Paper.params());
        // the paper's scene: both J tips, the paper's moduli
        let p = SimParams::default();
        assert_eq!(p.guidewire.tip, crate::STEVE_J_TIP);
        assert_eq!(p.catheter.tip, crate::STEVE_J_TIP);
        assert_eq!(
            (p.guidewire.young_modulus_mpa, p.catheter.young_modulus_mpa),
            (43.0, 47.0)
        );
        // stEVE's scene: its friction and its catheter's thinner tip arc
        let s = Preset::SteveDualdevice.params();
        assert_eq!(s.friction, 0.001);
        assert_eq!(s.catheter.outer_radius_at_mm(1.0), 0.3);
        assert_eq!(s.catheter.outer_radius_at_mm(20.0), 0.35);
        // bad names say what is known
        let e = toml::from_str::<SimParams>("catheter = \"echelon11\"").unwrap_err();
        assert!(e.to_string().contains("echelon10-45"), "{e}");
        let e = toml::from_str::<SimParams>("preset = \"nope\"").unwrap_err();
        assert!(e.to_string().contains("steve-dualdevice"), "{e}");
        // a table must give every field
        assert!(toml::from_str::<SimParams>("[catheter]\nouter_diameter_mm = 0.6").is_err());
    }

    #[test]
    fn a_wire_that_does_not_fit_the_catheter_is_an_error() {
        let mut p = SimParams::default();
        p.guidewire.outer_diameter_mm = 0.5;
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("does not fit"), "{e}");
        let mut p = SimParams::default();
        p.guidewire.distal = Some(DistalSection {
            length_mm: 5.0,
            outer_diameter_mm: 0.3,
            inner_diameter_mm: 0.3,
            young_modulus_mpa: 10.0,
        });
        let e = p.validate().unwrap_err().to_string();
        assert!(e.contains("guidewire.distal.inner_diameter_mm"), "{e}");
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
