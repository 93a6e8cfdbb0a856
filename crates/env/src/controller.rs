//! Controllers: things that choose actions (the baselines here, the scripted expert, a
//! trained policy in the agent crate).
//!
//! Why a trait: several unrelated implementations choose actions through the same call:
//! the random and push-only baselines and the scripted expert here, a trained policy in the
//! agent crate, keyboard tele-operation in the viewer. Each sees the observation; the
//! expert also reads privileged state (route, device shapes) through [`ControllerInput`].

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::action::{Action, CATHETER_TRANSLATION, GUIDEWIRE_TRANSLATION};
use crate::course::{Centerlines, Course};
use crate::observation::Observation;
use crate::params::EnvParams;
use crate::sim::SimSnapshot;

/// What a controller may look at before choosing an action.
#[derive(Clone, Copy)]
pub struct ControllerInput<'a> {
    /// The agent's observation (no geometry, no force).
    pub obs: &'a Observation,
    /// Privileged: the devices' 3D state.
    pub snapshot: &'a SimSnapshot,
    /// Privileged: the route to the target and path lengths.
    pub course: &'a Course,
    /// Privileged: the case's centerlines.
    pub centerlines: &'a Centerlines,
    /// The task parameters (speeds, control rate).
    pub params: &'a EnvParams,
    /// Steps taken so far in the episode.
    pub step: usize,
}

/// Chooses a normalised action each step.
pub trait Controller: Send {
    /// A short name for reports ("random", "push", "expert").
    fn name(&self) -> &str;
    /// Start of an episode; `seed` drives any randomness of the controller.
    fn reset(&mut self, seed: u64);
    /// The next action.
    fn act(&mut self, input: &ControllerInput<'_>) -> Action;
}

/// Uniform random actions in [−1, 1]⁴ (the random baseline and SAC's heat-up policy).
#[derive(Clone, Debug)]
pub struct RandomController {
    rng: ChaCha8Rng,
}

impl RandomController {
    /// A random controller (reseeded at every reset).
    pub fn new() -> Self {
        RandomController {
            rng: ChaCha8Rng::seed_from_u64(0),
        }
    }
}

impl Default for RandomController {
    fn default() -> Self {
        Self::new()
    }
}

impl Controller for RandomController {
    fn name(&self) -> &str {
        "random"
    }
    fn reset(&mut self, seed: u64) {
        self.rng = ChaCha8Rng::seed_from_u64(seed);
    }
    fn act(&mut self, _: &ControllerInput<'_>) -> Action {
        std::array::from_fn(|_| self.rng.random_range(-1.0..=1.0))
    }
}

/// Push both devices forward, never rotate (the "push only" baseline).
#[derive(Clone, Debug)]
pub struct PushOnly {
    /// Guidewire translation action, in [−1, 1]. Default: 1 (full speed).
    pub guidewire: f64,
    /// Catheter translation action, in [−1, 1]. Default: 1 (full speed).
    pub catheter: f64,
}

impl Default for PushOnly {
    fn default() -> Self {
        PushOnly {
            guidewire: 1.0,
            catheter: 1.0,
        }
    }
}

impl Controller for PushOnly {
    fn name(&self) -> &str {
        "push"
    }
    fn reset(&mut self, _: u64) {}
    fn act(&mut self, _: &ControllerInput<'_>) -> Action {
        let mut a = [0.0; 4];
        a[CATHETER_TRANSLATION] = self.catheter;
        a[GUIDEWIRE_TRANSLATION] = self.guidewire;
        a
    }
}

/// Wire-lead push: the guidewire alone advances until it is `lead_mm` (10 mm) further
/// inserted than the catheter, then both devices are pushed at full speed, never rotating
/// (the baseline of an operator who leads with the wire but never steers it).
///
/// Why a baseline of its own: push-only keeps the wire inside the catheter, so the curved
/// wire tip never matters to it; here the wire's tip is out in front from the start, so the
/// baseline shows what the free curved tip does without rotation (it follows its random
/// initial orientation into whichever branch it points at).
#[derive(Clone, Debug)]
pub struct WireLeadPush {
    /// How far the wire leads the catheter (inserted length) before both are pushed, mm.
    /// Default: 10.
    pub lead_mm: f64,
}

impl Default for WireLeadPush {
    fn default() -> Self {
        WireLeadPush { lead_mm: 10.0 }
    }
}

impl Controller for WireLeadPush {
    fn name(&self) -> &str {
        "wire-lead"
    }
    fn reset(&mut self, _: u64) {}
    fn act(&mut self, input: &ControllerInput<'_>) -> Action {
        let s = input.snapshot;
        let gap_mm = s.guidewire.inserted_mm - s.catheter.inserted_mm;
        let step_mm = input.params.max_translation_mm_s * input.params.dt_s();
        let mut a = [0.0; 4];
        if gap_mm < self.lead_mm - 1e-9 {
            // the wire alone, its last step cut so that it leads by exactly `lead_mm`
            a[GUIDEWIRE_TRANSLATION] = ((self.lead_mm - gap_mm) / step_mm).clamp(0.0, 1.0);
        } else {
            a[CATHETER_TRANSLATION] = 1.0;
            a[GUIDEWIRE_TRANSLATION] = 1.0;
        }
        a
    }
}
