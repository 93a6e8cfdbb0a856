//! What the environment needs from a device simulator, as plain data.
//!
//! Why a trait: there are two implementations with different purposes. The physics adapter
//! runs the elastic-rod mechanics of the `physics` crate in the case's lumen; [`StubSim`]
//! moves the devices kinematically along a given route, with no mechanics, so the task
//! logic (observations, rewards, termination, metrics, demonstrations, vectorisation) can be
//! tested quickly and exactly. The env talks to both through [`Simulator`] and owns the
//! returned [`SimSnapshot`]s; nothing in the env holds a reference into simulator state.
//!
//! [`StubSim`]: crate::StubSim

use anatomy::Lumen;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// The two devices, in the order used by actions and observations.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Device {
    /// The micro-catheter (Echelon 10).
    Catheter,
    /// The micro-guidewire (Synchro 14), inside the catheter, curved tip.
    Guidewire,
}

impl Device {
    /// Both devices, catheter first.
    pub const BOTH: [Device; 2] = [Device::Catheter, Device::Guidewire];
}

/// One device's state as the env may use it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviceState {
    /// Tracking points, mm, world frame: the tip first, then points `tracking_spacing_mm`
    /// and twice that proximal along the device.
    pub tracking_mm: [DVec3; 3],
    /// Length pushed out beyond the guide catheter tip (insertion point), mm (≥ 0).
    pub inserted_mm: f64,
    /// Accumulated proximal rotation, rad.
    pub rotation_rad: f64,
}

impl DeviceState {
    /// The device tip, mm (world frame).
    pub fn tip_mm(&self) -> DVec3 {
        self.tracking_mm[0]
    }
}

/// A step whose unbalanced nodal force ([`SimSnapshot::residual_n`]) exceeds this is
/// *unconverged*: its wall forces are not balanced and its tip force readings can be far
/// above any equilibrium value (single end-of-step readings of 1–9 N while the drive pushes
/// with ≈ 5 mN, see docs/devices.md, "Caveat"), N. 20 mN: 10× the solver's settle
/// tolerance (`SolverParams::settle_residual_n`, 2 mN) and a fifth of the drive's slip force
/// (0.1 N); the physics docs' measurement found 13 of 16 readings above 0.1 N beyond it.
pub const UNCONVERGED_RESIDUAL_N: f64 = 0.02;

/// The devices after a reset or a control step: all the env ever reads from a simulator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SimSnapshot {
    /// The micro-catheter.
    pub catheter: DeviceState,
    /// The micro-guidewire.
    pub guidewire: DeviceState,
    /// Magnitude ‖P‖ of the wall force resultant on the guidewire's distal segment at the
    /// end of the step, whether or not the catheter covers it, N.
    pub tip_force_n: f64,
    /// Largest ‖P‖ over the solver substeps of the step, N (≥ `tip_force_n`).
    pub tip_force_max_n: f64,
    /// Magnitude of the wall force resultant on the catheter's distal segment at the end of
    /// the step, N (0 from simulators that do not resolve it).
    #[serde(default)]
    pub catheter_tip_force_n: f64,
    /// Largest catheter tip force over the solver substeps of the step, N (≥
    /// `catheter_tip_force_n`).
    #[serde(default)]
    pub catheter_tip_force_max_n: f64,
    /// Magnitude of the tip force of whichever device leads (its tip distal; the guidewire
    /// when level) at the end of the step, N.
    #[serde(default)]
    pub lead_tip_force_n: f64,
    /// Largest tip force of the leading device (whichever led then) over the solver
    /// substeps of the step, N (≥ `lead_tip_force_n`).
    #[serde(default)]
    pub lead_tip_force_max_n: f64,
    /// Largest unbalanced nodal force at the end of the step, N: how far the forces above
    /// are from an equilibrium (0 from simulators that solve exactly, and at reset). A
    /// reading of a step above [`UNCONVERGED_RESIDUAL_N`] is not a device force.
    #[serde(default)]
    pub residual_n: f64,
    /// Guidewire centerline nodes from the tip proximally, mm (privileged: for the scripted
    /// expert and pictures, never in observations). May be empty.
    pub guidewire_shape_mm: Vec<DVec3>,
    /// Catheter centerline nodes from the tip proximally, mm (privileged, as above: for
    /// pictures). May be empty.
    #[serde(default)]
    pub catheter_shape_mm: Vec<DVec3>,
}

impl SimSnapshot {
    /// A device's state.
    pub fn device(&self, d: Device) -> &DeviceState {
        match d {
            Device::Catheter => &self.catheter,
            Device::Guidewire => &self.guidewire,
        }
    }

    /// The guidewire tip, mm (world frame).
    pub fn guidewire_tip_mm(&self) -> DVec3 {
        self.guidewire.tip_mm()
    }

    /// The device whose tip is distal: the one inserted farther (the guidewire when level),
    /// as the physics' `Sim::leading_device`.
    pub fn leading_device(&self) -> Device {
        if self.guidewire.inserted_mm >= self.catheter.inserted_mm {
            Device::Guidewire
        } else {
            Device::Catheter
        }
    }

    /// True when every coordinate and force is finite.
    pub fn is_finite(&self) -> bool {
        [&self.catheter, &self.guidewire].iter().all(|d| {
            d.tracking_mm.iter().all(|p| p.is_finite())
                && d.inserted_mm.is_finite()
                && d.rotation_rad.is_finite()
        }) && [
            self.tip_force_n,
            self.tip_force_max_n,
            self.catheter_tip_force_n,
            self.catheter_tip_force_max_n,
            self.lead_tip_force_n,
            self.lead_tip_force_max_n,
            self.residual_n,
        ]
        .iter()
        .all(|f| f.is_finite())
    }
}

/// Where and how the devices start an episode.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviceStart {
    /// The guide catheter tip, where both devices emerge, mm (world frame).
    pub insertion_point_mm: DVec3,
    /// Unit direction in which they emerge (distal, along the ICA).
    pub insertion_direction: DVec3,
    /// Initial rotation of the catheter, rad.
    pub catheter_rotation_rad: f64,
    /// Initial rotation of the guidewire (orientation of its curved tip), rad.
    pub guidewire_rotation_rad: f64,
    /// Spacing of the tracking points along each device, mm.
    pub tracking_spacing_mm: f64,
}

/// Proximal velocities of one device.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DeviceVelocity {
    /// Translation speed, mm/s (positive = push, negative = pull).
    pub translation_mm_s: f64,
    /// Rotation speed about the device axis, rad/s.
    pub rotation_rad_s: f64,
}

/// One control step's command: both devices' proximal velocities, held for `duration_s`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct DeviceCommand {
    /// The catheter.
    pub catheter: DeviceVelocity,
    /// The guidewire.
    pub guidewire: DeviceVelocity,
    /// How long the velocities are applied, s.
    pub duration_s: f64,
}

/// A simulator failure during reset or a step (diverged solver, non-finite state, ...).
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize, thiserror::Error)]
#[error("{message}")]
pub struct SimFailure {
    /// What went wrong, for logs and metrics.
    pub message: String,
}

impl SimFailure {
    /// A failure with a message.
    pub fn new(message: impl Into<String>) -> Self {
        SimFailure {
            message: message.into(),
        }
    }
}

/// A device simulator as the env sees it: start the devices, apply a command, report a
/// snapshot. Implementations: the physics adapter and [`crate::StubSim`].
///
/// Contract: `reset` may be called at any time and discards the previous episode; `step`
/// is only called after a successful `reset`. A returned `Err` ends the episode (the env
/// truncates it and flags the failure); implementations must not panic on any command.
pub trait Simulator: Send {
    /// Start both devices at `start` in `lumen`.
    fn reset(&mut self, lumen: &dyn Lumen, start: &DeviceStart) -> Result<SimSnapshot, SimFailure>;

    /// Apply `command` for `command.duration_s` and report the devices.
    fn step(
        &mut self,
        lumen: &dyn Lumen,
        command: &DeviceCommand,
    ) -> Result<SimSnapshot, SimFailure>;
}
