//! What the simulator is given: where the devices are inserted and how their bases move.
//!
//! **Why plain data.** The env (or a script) builds these every step; the speeds are
//! clamped by the simulator to its [`crate::DriveLimits`], so an action never needs to know the
//! limits to be valid (only finite).

use glam::DVec3;
use serde::{Deserialize, Serialize};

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
    /// ±[`crate::DriveLimits::max_translation_mm_s`].
    pub translation_mm_s: f64,
    /// Rotation speed about the device axis at the base, rad/s (right-handed about the
    /// insertion direction). Clamped to ±[`crate::DriveLimits::max_rotation_rad_s`].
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
