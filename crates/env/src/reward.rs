//! Rewards R1–R6, exactly as in the paper (Eqs. 1–4).
//!
//! - R1 = −0.005 − 0.001·Δpathlength + 1.0·[target reached], where pathlength is the
//!   guidewire tip's shortest centerline distance to the target in mm and
//!   Δpathlength = pathlength(t) − pathlength(t−1).
//! - R2 = the learned (IRL) reward of the episode's side, from a [`RewardModel`].
//! - R3 = R1 + 0.001·R2.
//! - R4, R5, R6 = R1, R2, R3 − 0.01·(‖P‖ − threshold) when the guidewire tip force
//!   ‖P‖ > threshold ([`DEFAULT_FORCE_THRESHOLD_N`] = 29.6 mN by default, derived from our
//!   demonstrations as the paper derived its 0.85 N from its own), else unchanged.
//!
//! Why a hook instead of a network here: the learned reward comes from a later stage (the
//! agent crate's IRL); the env only needs a value per observation, so any model that
//! implements [`RewardModel`] plugs in.

use anatomy::Side;
use serde::{Deserialize, Serialize};

use crate::error::{EnvError, Result};

/// R1's constant per-step penalty (paper Eq. 1).
pub const STEP_PENALTY: f64 = -0.005;
/// R1's weight on Δpathlength, per mm (paper Eq. 1).
pub const PATH_WEIGHT_PER_MM: f64 = 0.001;
/// R1's bonus when the target is reached (paper Eq. 1).
pub const SUCCESS_BONUS: f64 = 1.0;
/// R3's weight α on the learned reward (paper Eq. 3).
pub const LEARNED_WEIGHT: f64 = 0.001;
/// R4–R6's weight on the force excess, per N (paper Eq. 4).
pub const FORCE_WEIGHT_PER_N: f64 = 0.01;
/// R4–R6's default force threshold, N: 29.6 mN, the paper's rule (just above the largest
/// tip force of the demonstrations, `max × 17/16`, [`crate::force_threshold_from_demonstrations`])
/// applied to ours with the honest tip force (the wire's distal 3 mm, covered or not):
/// `endonav demo record --per-case 4 --out demos/` (the expert, vasc01–vasc10, 80
/// successful episodes, 7 255 steps, `paper` devices, 2026-12-18) then `endonav demo stats
/// demos/`: largest converged reading 27.87 mN. The 1 424 unconverged steps (residual above
/// [`crate::UNCONVERGED_RESIDUAL_N`]) are left out: their readings reach 1.66 N and are no
/// device force. The paper's own 0.85 N is 29× above anything our devices produce at
/// equilibrium (docs/demonstrations.md says why), so with it R4–R6 would equal R1–R3.
pub const DEFAULT_FORCE_THRESHOLD_N: f64 = 0.0296;

/// Which reward function.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum RewardKind {
    /// Dense path-length reward.
    #[serde(alias = "R1")]
    R1,
    /// Learned (IRL) reward.
    #[serde(alias = "R2")]
    R2,
    /// R1 + 0.001·R2.
    #[serde(alias = "R3")]
    R3,
    /// R1 with the tip force penalty.
    #[serde(alias = "R4")]
    R4,
    /// R2 with the tip force penalty.
    #[serde(alias = "R5")]
    R5,
    /// R3 with the tip force penalty.
    #[serde(alias = "R6")]
    R6,
}

impl RewardKind {
    /// All six, in order.
    pub const ALL: [RewardKind; 6] = [
        RewardKind::R1,
        RewardKind::R2,
        RewardKind::R3,
        RewardKind::R4,
        RewardKind::R5,
        RewardKind::R6,
    ];

    /// "R1" … "R6".
    pub fn name(self) -> &'static str {
        match self {
            RewardKind::R1 => "R1",
            RewardKind::R2 => "R2",
            RewardKind::R3 => "R3",
            RewardKind::R4 => "R4",
            RewardKind::R5 => "R5",
            RewardKind::R6 => "R6",
        }
    }

    /// True for the kinds that use a learned reward model (R2, R3, R5, R6).
    pub fn needs_model(self) -> bool {
        matches!(
            self,
            RewardKind::R2 | RewardKind::R3 | RewardKind::R5 | RewardKind::R6
        )
    }

    /// True for the force-penalised kinds (R4, R5, R6).
    pub fn penalises_force(self) -> bool {
        matches!(self, RewardKind::R4 | RewardKind::R5 | RewardKind::R6)
    }
}

/// A learned reward: a value for the observation reached after a step, given the episode's
/// side (the paper trains one model per side, RICA and LICA, and uses the ipsilateral one).
pub trait RewardModel: Send + Sync {
    /// The learned reward for `obs` (the observation after the step) on `side`.
    fn reward(&self, side: Side, obs: &[f32]) -> f64;
}

/// What a step's reward is computed from.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RewardInputs {
    /// Path length before the step, mm.
    pub path_length_prev_mm: f64,
    /// Path length after the step, mm.
    pub path_length_mm: f64,
    /// The step reached the target (terminated by success).
    pub target_reached: bool,
    /// Guidewire tip force for the step, N (the reading chosen by `force_sample`).
    pub tip_force_n: f64,
    /// Learned reward for the step, when a model is in use.
    pub learned: Option<f64>,
}

/// A step's reward and its parts.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct RewardTerms {
    /// R1 for this step.
    pub dense: f64,
    /// The learned reward (R2), when a model is in use.
    pub learned: Option<f64>,
    /// 0.01·(‖P‖ − threshold) when ‖P‖ > threshold, else 0 (≥ 0; subtracted for R4–R6).
    pub force_penalty: f64,
    /// The reward of the configured kind.
    pub total: f64,
}

/// R1 (paper Eq. 1).
pub fn dense_reward(i: &RewardInputs) -> f64 {
    let delta_mm = i.path_length_mm - i.path_length_prev_mm;
    STEP_PENALTY - PATH_WEIGHT_PER_MM * delta_mm
        + if i.target_reached { SUCCESS_BONUS } else { 0.0 }
}

/// The force penalty of Eq. 4 as a non-negative number: 0.01·(‖P‖ − threshold) when
/// ‖P‖ > threshold, else 0.
pub fn force_penalty(tip_force_n: f64, threshold_n: f64) -> f64 {
    if tip_force_n > threshold_n {
        FORCE_WEIGHT_PER_N * (tip_force_n - threshold_n)
    } else {
        0.0
    }
}

/// The reward of `kind` for one step, with its parts. Errors when `kind` needs a learned
/// reward and `inputs.learned` is `None`.
pub fn reward(kind: RewardKind, inputs: &RewardInputs, threshold_n: f64) -> Result<RewardTerms> {
    let dense = dense_reward(inputs);
    let learned = match (kind.needs_model(), inputs.learned) {
        (true, None) => return Err(EnvError::MissingRewardModel(kind.name())),
        (_, l) => l,
    };
    let penalty = force_penalty(inputs.tip_force_n, threshold_n);
    let l = learned.unwrap_or(0.0);
    let base = match kind {
        RewardKind::R1 | RewardKind::R4 => dense,
        RewardKind::R2 | RewardKind::R5 => l,
        RewardKind::R3 | RewardKind::R6 => dense + LEARNED_WEIGHT * l,
    };
    let total = if kind.penalises_force() {
        base - penalty
    } else {
        base
    };
    Ok(RewardTerms {
        dense,
        learned,
        force_penalty: penalty,
        total,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A stub model that returns a known value per side and checks it sees the observation.
    struct Stub;
    impl RewardModel for Stub {
        fn reward(&self, side: Side, obs: &[f32]) -> f64 {
            let base = match side {
                Side::Right => 2.0,
                Side::Left => -3.0,
            };
            base + obs[0] as f64
        }
    }

    fn inputs(
        prev: f64,
        now: f64,
        reached: bool,
        force: f64,
        learned: Option<f64>,
    ) -> RewardInputs {
        RewardInputs {
            path_length_prev_mm: prev,
            path_length_mm: now,
            target_reached: reached,
            tip_force_n: force,
            learned,
        }
    }

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }

    #[test]
    fn r1_by_hand() {
        // 3 mm closer: −0.005 + 0.003 = −0.002.
        close(dense_reward(&inputs(100.0, 97.0, false, 0.0, None)), -0.002);
        // 2 mm farther: −0.005 − 0.002 = −0.007.
        close(dense_reward(&inputs(50.0, 52.0, false, 0.0, None)), -0.007);
        // Reached with 4 mm of progress: −0.005 + 0.004 + 1 = 0.999.
        close(dense_reward(&inputs(8.0, 4.0, true, 0.0, None)), 0.999);
        // Standing still: the step penalty alone.
        close(dense_reward(&inputs(10.0, 10.0, false, 0.0, None)), -0.005);
    }

    #[test]
    fn force_penalty_by_hand() {
        close(force_penalty(0.85, 0.85), 0.0); // at the threshold: no penalty (strict >)
        close(force_penalty(0.5, 0.85), 0.0);
        close(force_penalty(1.05, 0.85), 0.002); // 0.01 · 0.2
        close(force_penalty(2.85, 0.85), 0.02);
        close(force_penalty(0.3, 0.1), 0.002);
    }

    #[test]
    fn every_kind_by_hand_with_a_stub_model() {
        let model = Stub;
        let obs = [0.5f32, 0.0];
        // Right side: learned = 2 + 0.5 = 2.5. 3 mm closer, force 1.25 N (0.4 N over).
        let l = model.reward(Side::Right, &obs);
        close(l, 2.5);
        let i = inputs(100.0, 97.0, false, 1.25, Some(l));
        let r = |k| reward(k, &i, 0.85).unwrap().total;
        close(r(RewardKind::R1), -0.002);
        close(r(RewardKind::R2), 2.5);
        close(r(RewardKind::R3), -0.002 + 0.001 * 2.5); // 0.0005
        close(r(RewardKind::R4), -0.002 - 0.004);
        close(r(RewardKind::R5), 2.5 - 0.004);
        close(r(RewardKind::R6), 0.0005 - 0.004);
        // Left side model value differs: −3 + 0.5 = −2.5; success step, force below threshold.
        let l = model.reward(Side::Left, &obs);
        close(l, -2.5);
        let i = inputs(6.0, 4.5, true, 0.2, Some(l));
        let r = |k| reward(k, &i, 0.85).unwrap();
        close(r(RewardKind::R1).total, -0.005 + 0.0015 + 1.0);
        close(r(RewardKind::R3).total, 0.9965 - 0.0025);
        close(r(RewardKind::R6).total, 0.9965 - 0.0025);
        close(r(RewardKind::R5).total, -2.5);
        assert_eq!(r(RewardKind::R4).force_penalty, 0.0);
        // The parts are reported whatever the kind.
        let t = r(RewardKind::R1);
        close(t.dense, 0.9965);
        assert_eq!(t.learned, Some(-2.5));
    }

    #[test]
    fn learned_kinds_need_a_model() {
        let i = inputs(1.0, 1.0, false, 0.0, None);
        for k in RewardKind::ALL {
            assert_eq!(reward(k, &i, 0.85).is_err(), k.needs_model(), "{k:?}");
        }
        let msg = reward(RewardKind::R6, &i, 0.85).unwrap_err().to_string();
        assert!(msg.contains("R6"), "{msg}");
    }

    #[test]
    fn the_threshold_is_configurable() {
        let i = inputs(10.0, 10.0, false, 0.5, None);
        close(reward(RewardKind::R4, &i, 0.85).unwrap().total, -0.005);
        close(
            reward(RewardKind::R4, &i, 0.3).unwrap().total,
            -0.005 - 0.002,
        );
    }
}
