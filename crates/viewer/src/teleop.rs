//! Keyboard tele-operation: held keys become a normalised action, one control step at a
//! time.
//!
//! The rule (as a person drives a catheter robot's joystick): a device axis moves while its
//! key is held, at a speed proportional to how long the key has been held — `n` control
//! steps after pressing it, the action is `min(1, n·dt / ramp_s)` — so a tap nudges and a
//! long press reaches the task's limit (action ±1 = 40 mm/s or 180 °/s by default), never
//! more. Opposite keys of one axis cancel. A key pressed and released between two steps
//! still counts for the next step, so a quick tap is never lost. The page sends the set of
//! held keys whenever it changes; the server counts steps, so the rule is the same at any
//! network delay and is exactly reproducible when stepping by hand.

use env::{
    Action, ACTION_LEN, CATHETER_ROTATION, CATHETER_TRANSLATION, GUIDEWIRE_ROTATION,
    GUIDEWIRE_TRANSLATION,
};
use serde::{Deserialize, Serialize};

/// Time from pressing a key to full speed, s. Default 1 s: 7.5 control steps at the
/// paper's 7.5 Hz, so single taps move 1/7.5 of the limit (≈ 0.7 mm of push).
pub const DEFAULT_RAMP_S: f64 = 1.0;

/// What a key does. The page maps ↑/↓ ←/→ (guidewire) and W/S A/D (catheter) to these.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Key {
    /// Push the guidewire (↑).
    WirePush,
    /// Pull the guidewire back (↓).
    WirePull,
    /// Rotate the guidewire, positive sense (→).
    WireRotatePos,
    /// Rotate the guidewire, negative sense (←).
    WireRotateNeg,
    /// Push the catheter (W).
    CathPush,
    /// Pull the catheter back (S).
    CathPull,
    /// Rotate the catheter, positive sense (D).
    CathRotatePos,
    /// Rotate the catheter, negative sense (A).
    CathRotateNeg,
}

impl Key {
    /// All keys, in a fixed order.
    pub const ALL: [Key; 8] = [
        Key::WirePush,
        Key::WirePull,
        Key::WireRotatePos,
        Key::WireRotateNeg,
        Key::CathPush,
        Key::CathPull,
        Key::CathRotatePos,
        Key::CathRotateNeg,
    ];

    fn index(self) -> usize {
        Key::ALL.iter().position(|k| *k == self).unwrap_or(0)
    }

    /// The action element this key drives and its sign.
    pub fn axis(self) -> (usize, f64) {
        match self {
            Key::WirePush => (GUIDEWIRE_TRANSLATION, 1.0),
            Key::WirePull => (GUIDEWIRE_TRANSLATION, -1.0),
            Key::WireRotatePos => (GUIDEWIRE_ROTATION, 1.0),
            Key::WireRotateNeg => (GUIDEWIRE_ROTATION, -1.0),
            Key::CathPush => (CATHETER_TRANSLATION, 1.0),
            Key::CathPull => (CATHETER_TRANSLATION, -1.0),
            Key::CathRotatePos => (CATHETER_ROTATION, 1.0),
            Key::CathRotateNeg => (CATHETER_ROTATION, -1.0),
        }
    }

    /// The keyboard key of the page and what it does, for the legend.
    pub fn legend(self) -> (&'static str, &'static str) {
        match self {
            Key::WirePush => ("↑", "push guidewire"),
            Key::WirePull => ("↓", "pull guidewire"),
            Key::WireRotatePos => ("→", "rotate guidewire +"),
            Key::WireRotateNeg => ("←", "rotate guidewire −"),
            Key::CathPush => ("W", "push catheter"),
            Key::CathPull => ("S", "pull catheter"),
            Key::CathRotatePos => ("D", "rotate catheter +"),
            Key::CathRotateNeg => ("A", "rotate catheter −"),
        }
    }
}

/// The held keys and for how many steps each has been held.
#[derive(Clone, Debug, PartialEq)]
pub struct Teleop {
    /// Steps each key has been held (`None`: up).
    held_steps: [Option<u32>; 8],
    /// Pressed since the last step (counts for the next step even if released since).
    tapped: [bool; 8],
    ramp_s: f64,
}

impl Teleop {
    /// No key held; full speed `ramp_s` seconds after pressing (clamped to ≥ 1 ms).
    pub fn new(ramp_s: f64) -> Self {
        Teleop {
            held_steps: [None; 8],
            tapped: [false; 8],
            ramp_s: if ramp_s.is_finite() {
                ramp_s.max(1e-3)
            } else {
                DEFAULT_RAMP_S
            },
        }
    }

    /// The keys now held (the page's whole set; the order and repeats do not matter).
    pub fn set_held(&mut self, keys: &[Key]) {
        let mut now = [false; 8];
        for k in keys {
            now[k.index()] = true;
        }
        for (i, &down) in now.iter().enumerate() {
            match (self.held_steps[i], down) {
                (None, true) => {
                    self.held_steps[i] = Some(0);
                    self.tapped[i] = true;
                }
                (Some(_), false) => self.held_steps[i] = None,
                _ => {}
            }
        }
    }

    /// Release every key (window lost focus, episode reset).
    pub fn release_all(&mut self) {
        *self = Teleop::new(self.ramp_s);
    }

    /// The keys now held.
    pub fn held(&self) -> Vec<Key> {
        Key::ALL
            .iter()
            .copied()
            .filter(|k| self.held_steps[k.index()].is_some())
            .collect()
    }

    /// The action of the next control step of `dt_s` seconds; advances the hold counters.
    pub fn step(&mut self, dt_s: f64) -> Action {
        let mut a = [0.0; ACTION_LEN];
        for k in Key::ALL {
            let i = k.index();
            let n = match self.held_steps[i] {
                Some(n) => {
                    self.held_steps[i] = Some(n + 1);
                    n + 1
                }
                None if self.tapped[i] => 1,
                None => continue,
            };
            let (axis, sign) = k.axis();
            a[axis] += sign * (n as f64 * dt_s / self.ramp_s).min(1.0);
        }
        self.tapped = [false; 8];
        a.map(|x| x.clamp(-1.0, 1.0))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const DT: f64 = 1.0 / 7.5;

    #[test]
    fn speed_grows_with_hold_time_up_to_the_limit() {
        let mut t = Teleop::new(1.0);
        t.set_held(&[Key::WirePush]);
        let pushes: Vec<f64> = (0..10).map(|_| t.step(DT)[GUIDEWIRE_TRANSLATION]).collect();
        for (n, p) in pushes.iter().enumerate() {
            let want = ((n + 1) as f64 * DT).min(1.0);
            assert!((p - want).abs() < 1e-12, "step {n}: {p} vs {want}");
        }
        assert_eq!(pushes[9], 1.0, "capped at the task's limit");
        // Nothing else moves.
        let a = t.step(DT);
        assert_eq!(a[CATHETER_TRANSLATION], 0.0);
        assert_eq!(a[GUIDEWIRE_ROTATION], 0.0);
        // Released: stops at once; pressed again: starts slow again.
        t.set_held(&[]);
        assert_eq!(t.step(DT), [0.0; 4]);
        t.set_held(&[Key::WirePull]);
        assert!((t.step(DT)[GUIDEWIRE_TRANSLATION] + DT).abs() < 1e-12);
    }

    #[test]
    fn opposite_keys_cancel_and_axes_are_independent() {
        let mut t = Teleop::new(0.5);
        t.set_held(&[
            Key::CathPush,
            Key::CathPull,
            Key::WireRotateNeg,
            Key::CathRotatePos,
        ]);
        let a = t.step(DT);
        assert_eq!(a[CATHETER_TRANSLATION], 0.0);
        assert!((a[GUIDEWIRE_ROTATION] + DT / 0.5).abs() < 1e-12);
        assert!((a[CATHETER_ROTATION] - DT / 0.5).abs() < 1e-12);
        assert_eq!(t.held().len(), 4);
    }

    #[test]
    fn a_tap_between_steps_is_not_lost() {
        let mut t = Teleop::new(1.0);
        t.set_held(&[Key::CathPush]);
        t.set_held(&[]);
        let a = t.step(DT);
        assert!((a[CATHETER_TRANSLATION] - DT).abs() < 1e-12);
        assert_eq!(t.step(DT), [0.0; 4], "only once");
        // Re-sending the same held set does not restart the ramp.
        t.set_held(&[Key::WirePush]);
        t.step(DT);
        t.set_held(&[Key::WirePush]);
        assert!((t.step(DT)[GUIDEWIRE_TRANSLATION] - 2.0 * DT).abs() < 1e-12);
        t.release_all();
        assert_eq!(t.step(DT), [0.0; 4]);
    }
}
