//! Actions: four numbers in [−1, 1], scaled to the devices' speed limits.
//!
//! Why normalised: a policy's Gaussian head and a Gymnasium `Box(−1, 1, (4,))` need no
//! knowledge of the device limits; the env scales once, here.

use crate::error::{EnvError, Result};
use crate::params::EnvParams;
use crate::sim::{DeviceCommand, DeviceVelocity};

/// Number of action elements.
pub const ACTION_LEN: usize = 4;

/// A normalised action, each element in [−1, 1]:
/// `[catheter translation, catheter rotation, guidewire translation, guidewire rotation]`.
/// Translation +1 pushes at `max_translation_mm_s`, rotation +1 turns at `max_rotation_deg_s`
/// (positive = counter-clockwise seen from the proximal end looking distally).
pub type Action = [f64; ACTION_LEN];

/// Index of catheter translation in an [`Action`].
pub const CATHETER_TRANSLATION: usize = 0;
/// Index of catheter rotation in an [`Action`].
pub const CATHETER_ROTATION: usize = 1;
/// Index of guidewire translation in an [`Action`].
pub const GUIDEWIRE_TRANSLATION: usize = 2;
/// Index of guidewire rotation in an [`Action`].
pub const GUIDEWIRE_ROTATION: usize = 3;

/// Check an action's length and finiteness and clip each element to [−1, 1].
pub fn parse_action(a: &[f64]) -> Result<Action> {
    if a.len() != ACTION_LEN {
        return Err(EnvError::Action(format!(
            "expected {ACTION_LEN} elements, got {}",
            a.len()
        )));
    }
    let mut out = [0.0; ACTION_LEN];
    for (i, (o, &x)) in out.iter_mut().zip(a).enumerate() {
        if !x.is_finite() {
            return Err(EnvError::Action(format!("element {i} is not finite ({x})")));
        }
        *o = x.clamp(-1.0, 1.0);
    }
    Ok(out)
}

/// The device command for a (clipped) action: speeds scaled by the limits, held for one
/// control step.
pub fn device_command(a: &Action, p: &EnvParams) -> DeviceCommand {
    let vmax = p.max_translation_mm_s;
    let wmax = p.max_rotation_rad_s();
    DeviceCommand {
        catheter: DeviceVelocity {
            translation_mm_s: a[CATHETER_TRANSLATION] * vmax,
            rotation_rad_s: a[CATHETER_ROTATION] * wmax,
        },
        guidewire: DeviceVelocity {
            translation_mm_s: a[GUIDEWIRE_TRANSLATION] * vmax,
            rotation_rad_s: a[GUIDEWIRE_ROTATION] * wmax,
        },
        duration_s: p.dt_s(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn actions_are_clipped_and_checked() {
        assert_eq!(
            parse_action(&[2.0, -3.0, 0.5, -0.25]).unwrap(),
            [1.0, -1.0, 0.5, -0.25]
        );
        assert!(parse_action(&[0.0; 3]).is_err());
        assert!(parse_action(&[0.0, f64::NAN, 0.0, 0.0]).is_err());
        assert!(parse_action(&[0.0, 0.0, f64::INFINITY, 0.0]).is_err());
    }

    #[test]
    fn commands_scale_to_40_mm_s_and_180_deg_s_for_one_seventh_and_a_half_second() {
        let c = device_command(&[1.0, -0.5, 0.25, 1.0], &EnvParams::default());
        assert_eq!(c.catheter.translation_mm_s, 40.0);
        assert!((c.catheter.rotation_rad_s + 0.5 * std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(c.guidewire.translation_mm_s, 10.0);
        assert!((c.guidewire.rotation_rad_s - std::f64::consts::PI).abs() < 1e-12);
        assert!((c.duration_s - 2.0 / 15.0).abs() < 1e-15);
        // Full push for one step advances 40 / 7.5 = 5.333… mm.
        assert!((c.catheter.translation_mm_s * c.duration_s - 16.0 / 3.0).abs() < 1e-12);
    }
}
