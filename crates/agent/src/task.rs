//! The small interface the learner needs from a task.
//!
//! Why a trait: the learner is written before the real navigation task (`env` crate) and is
//! tested on a toy task ([`crate::PointReach`]); both implement [`Environment`]. The interface
//! is deliberately minimal (Gymnasium-like, with `terminated` kept apart from `truncated`) so
//! an adapter over any task is a few lines.
//!
//! Actions are normalised to `[-1, 1]` per dimension: the environment maps them to its own
//! physical limits (for the navigation task, mm/s and rad/s).

/// Error an environment may return from `reset` or `step` (boxed so any task's error fits).
pub type EnvError = Box<dyn std::error::Error + Send + Sync + 'static>;

/// What one environment step returns.
#[derive(Clone, Debug, PartialEq)]
pub struct Step {
    /// Observation after the step (`obs_dim` values). On a terminal or truncated step this is
    /// the final observation of the episode (SAC bootstraps from it on truncation).
    pub obs: Vec<f32>,
    /// Reward for this transition (unitless).
    pub reward: f32,
    /// The episode ended by reaching a terminal state (success or failure): no bootstrapping.
    pub terminated: bool,
    /// The episode was cut off (time limit); the value of the final state is bootstrapped.
    pub truncated: bool,
    /// The task was accomplished at this step (counted by evaluation).
    pub success: bool,
}

impl Step {
    /// `terminated || truncated`: the episode is over and the env must be reset.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// A task the agent can learn: reset with a seed, then step with normalised actions.
///
/// Implementations must be deterministic: the same seed and the same actions give the same
/// observations bit for bit (checkpoint resume relies on it: in-flight episodes are rebuilt by
/// replaying their actions).
pub trait Environment: Send {
    /// Length of every observation vector.
    fn obs_dim(&self) -> usize;
    /// Number of action dimensions (each in `[-1, 1]`).
    fn action_dim(&self) -> usize;
    /// Starts a new episode drawn from `seed`; returns the first observation.
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError>;
    /// Applies one action (`action_dim` values in `[-1, 1]`).
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError>;
    /// The paper's metrics of the current (usually just finished) episode, as the env crate
    /// defines them ([`env::EpisodeMetrics`]; a task without a notion leaves its default).
    fn episode_metrics(&self) -> env::EpisodeMetrics;
}
