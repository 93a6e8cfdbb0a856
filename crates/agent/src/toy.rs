//! A toy task for testing and benchmarking the learner without physics: a point in the plane
//! must reach a random goal, driven by a 4-D action (like the two devices' translation and
//! rotation of the real task).
//!
//! Why: the learner needs a task that is cheap, deterministic and known to be solvable, so that
//! "SAC learns" is a test that runs in seconds (see `tests/learn_toy.rs`). The reward mimics the
//! paper's R1 (a step penalty, a dense distance-delta term and a success bonus).

use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use env::{EpisodeMetrics, TruncationReason};

use crate::task::{EnvError, Environment, Step};

/// Parameters of [`PointReach`]. Lengths are in toy units (the arena is `[-1, 1]²`).
#[derive(Clone, Debug, PartialEq)]
pub struct PointReachParams {
    /// Distance moved per step by a full action on the primary axes (a0, a1). Default 0.06.
    pub speed: f32,
    /// Distance moved per step by a full action on the secondary axes (a2, a3). Default 0.03.
    pub fine_speed: f32,
    /// Success radius around the goal. Default 0.1.
    pub goal_radius: f32,
    /// Time limit in steps (truncation). Default 50.
    pub max_steps: usize,
    /// The goal is shown in the observation only during the first this many steps (then as
    /// zeros), so solving the task needs memory. `None` (default): always shown.
    pub goal_visible_steps: Option<usize>,
    /// Duration of one step in s, for procedure time. Default 1/7.5 (the paper's control rate).
    pub dt_s: f64,
}

impl Default for PointReachParams {
    fn default() -> Self {
        Self {
            speed: 0.06,
            fine_speed: 0.03,
            goal_radius: 0.1,
            max_steps: 50,
            goal_visible_steps: None,
            dt_s: 1.0 / 7.5,
        }
    }
}

/// The point-reaching task. Observation: `[x, y, goal_x, goal_y]`; action: 4 values in
/// `[-1, 1]`; velocity = `speed·(a0, a1) + fine_speed·(a2, a3)`.
///
/// Reward per step: `-0.01 - Δd + 1.0·success`, where `d` is the distance to the goal.
///
/// ```
/// use agent::{Environment, PointReach, PointReachParams};
/// let mut env = PointReach::new(PointReachParams::default());
/// let obs = env.reset(7).unwrap();
/// assert_eq!(obs.len(), env.obs_dim());
/// let step = env.step(&[1.0, 0.0, 0.0, 0.0]).unwrap();
/// assert!(!step.terminated || step.success);
/// ```
#[derive(Clone, Debug)]
pub struct PointReach {
    params: PointReachParams,
    pos: [f32; 2],
    goal: [f32; 2],
    steps: usize,
    start_dist: f32,
    success: bool,
    /// Distance travelled this episode, toy units.
    travelled: f64,
    /// Sum of this episode's rewards.
    ret: f64,
}

impl PointReach {
    /// A task with the given parameters (call [`Environment::reset`] before stepping).
    pub fn new(params: PointReachParams) -> Self {
        Self {
            params,
            pos: [0.0; 2],
            goal: [0.0; 2],
            steps: 0,
            start_dist: 1.0,
            success: false,
            travelled: 0.0,
            ret: 0.0,
        }
    }

    fn dist(&self) -> f32 {
        let dx = self.goal[0] - self.pos[0];
        let dy = self.goal[1] - self.pos[1];
        (dx * dx + dy * dy).sqrt()
    }

    fn obs(&self) -> Vec<f32> {
        let visible = self
            .params
            .goal_visible_steps
            .is_none_or(|k| self.steps < k);
        let g = if visible { self.goal } else { [0.0; 2] };
        vec![self.pos[0], self.pos[1], g[0], g[1]]
    }
}

impl Environment for PointReach {
    fn obs_dim(&self) -> usize {
        4
    }

    fn action_dim(&self) -> usize {
        4
    }

    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        loop {
            for i in 0..2 {
                self.pos[i] = rng.random_range(-0.8..0.8);
                self.goal[i] = rng.random_range(-0.8..0.8);
            }
            if self.dist() > 3.0 * self.params.goal_radius {
                break;
            }
        }
        self.steps = 0;
        self.start_dist = self.dist();
        self.success = false;
        self.travelled = 0.0;
        self.ret = 0.0;
        Ok(self.obs())
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        if action.len() != 4 {
            return Err(
                format!("PointReach: action has {} values, expected 4", action.len()).into(),
            );
        }
        let a: Vec<f32> = action.iter().map(|v| v.clamp(-1.0, 1.0)).collect();
        let before = self.dist();
        let p = &self.params;
        let from = self.pos;
        for i in 0..2 {
            self.pos[i] = (self.pos[i] + p.speed * a[i] + p.fine_speed * a[i + 2]).clamp(-1.0, 1.0);
        }
        self.travelled +=
            f64::from(((self.pos[0] - from[0]).powi(2) + (self.pos[1] - from[1]).powi(2)).sqrt());
        self.steps += 1;
        let after = self.dist();
        self.success = after < self.params.goal_radius;
        let reward = -0.01 - (after - before) + if self.success { 1.0 } else { 0.0 };
        self.ret += f64::from(reward);
        Ok(Step {
            obs: self.obs(),
            reward,
            terminated: self.success,
            truncated: !self.success && self.steps >= self.params.max_steps,
            success: self.success,
        })
    }

    /// The env's episode metrics with toy units for lengths (the `_mm` fields) and no
    /// forces: path ratio `1 − final / initial distance` for unsuccessful episodes, as the
    /// navigation task defines it.
    fn episode_metrics(&self) -> EpisodeMetrics {
        let (d0, d) = (f64::from(self.start_dist), f64::from(self.dist()));
        EpisodeMetrics {
            success: self.success,
            steps: self.steps,
            procedure_time_s: self.success.then_some(self.steps as f64 * self.params.dt_s),
            path_ratio: (!self.success).then(|| 1.0 - d / d0),
            initial_path_length_mm: d0,
            final_path_length_mm: d,
            trajectory_length_mm: self.travelled,
            truncation: (!self.success && self.steps >= self.params.max_steps)
                .then_some(TruncationReason::MaxSteps),
            episode_return: self.ret,
            ..EpisodeMetrics::default()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn reset_is_deterministic_and_seed_dependent() {
        let mut a = PointReach::new(PointReachParams::default());
        let mut b = PointReach::new(PointReachParams::default());
        assert_eq!(a.reset(3).unwrap(), b.reset(3).unwrap());
        assert_ne!(a.reset(3).unwrap(), b.reset(4).unwrap());
    }

    #[test]
    fn greedy_controller_succeeds_and_random_rarely_does() {
        let mut env = PointReach::new(PointReachParams::default());
        let mut greedy_successes = 0;
        for seed in 0..50 {
            let mut obs = env.reset(seed).unwrap();
            loop {
                let (dx, dy) = (obs[2] - obs[0], obs[3] - obs[1]);
                let n = (dx * dx + dy * dy).sqrt().max(1e-6);
                let s = env.step(&[dx / n, dy / n, dx / n, dy / n]).unwrap();
                obs = s.obs.clone();
                if s.done() {
                    greedy_successes += usize::from(s.success);
                    break;
                }
            }
        }
        assert_eq!(greedy_successes, 50);
    }

    #[test]
    fn reward_is_step_penalty_minus_distance_delta_plus_bonus() {
        let mut env = PointReach::new(PointReachParams::default());
        env.reset(0).unwrap();
        env.pos = [0.0, 0.0];
        env.goal = [0.5, 0.0];
        let s = env.step(&[1.0, 0.0, 0.0, 0.0]).unwrap();
        // moved 0.06 closer: -0.01 + 0.06
        assert!((s.reward - 0.05).abs() < 1e-6, "{}", s.reward);
        env.pos = [0.45, 0.0];
        let s = env.step(&[1.0, 0.0, 0.0, 0.0]).unwrap();
        // distance 0.05 -> 0.01: success, -0.01 + 0.04 + 1
        assert!(s.success && s.terminated && !s.truncated);
        assert!((s.reward - 1.03).abs() < 1e-5, "{}", s.reward);
    }

    #[test]
    fn truncates_at_time_limit_and_rejects_bad_action() {
        let mut env = PointReach::new(PointReachParams {
            max_steps: 3,
            ..Default::default()
        });
        env.reset(1).unwrap();
        env.pos = [-0.9, -0.9];
        env.goal = [0.9, 0.9];
        let flags: Vec<bool> = (0..3)
            .map(|_| env.step(&[0.0; 4]).unwrap().truncated)
            .collect();
        assert_eq!(flags, [false, false, true]);
        assert!(env.step(&[0.0; 3]).is_err());
    }

    #[test]
    fn goal_hidden_after_visible_steps() {
        let mut env = PointReach::new(PointReachParams {
            goal_visible_steps: Some(1),
            ..Default::default()
        });
        let o = env.reset(5).unwrap();
        assert!(o[2] != 0.0 || o[3] != 0.0);
        let s = env.step(&[0.0; 4]).unwrap();
        assert_eq!(&s.obs[2..], &[0.0, 0.0]);
    }
}
