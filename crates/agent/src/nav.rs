//! The navigation task (`env` crate) as an agent [`Environment`].
//!
//! Why an adapter: `env::Env` speaks Gymnasium with `f64` actions, fixed-size `f32`
//! observations and the paper's full episode metrics; the learner needs the small
//! [`Environment`] interface. Generic over the simulator, so the same adapter drives the
//! kinematic `env::StubSim` (tests) and the physics simulator.

use std::sync::Arc;

use env::{CaseSet, EnvParams, EpisodeMetrics, Simulator};

use crate::task::{EnvError, Environment, Step};

/// An `env::Env` seen through the agent's [`Environment`] interface.
pub struct NavEnv<S: Simulator> {
    inner: env::Env<S>,
}

impl<S: Simulator> NavEnv<S> {
    /// Wraps an environment.
    pub fn new(inner: env::Env<S>) -> Self {
        Self { inner }
    }

    /// Builds the environment of `params` over `cases` (loaded once and shared) with `sim`.
    pub fn build(params: EnvParams, cases: Arc<CaseSet>, sim: S) -> Result<Self, EnvError> {
        Ok(Self::new(env::Env::new(params, cases, sim)?))
    }

    /// The wrapped environment.
    pub fn inner(&self) -> &env::Env<S> {
        &self.inner
    }

    /// The wrapped environment, mutably.
    pub fn inner_mut(&mut self) -> &mut env::Env<S> {
        &mut self.inner
    }

    /// The paper's metrics of the episode that just ended (as the scripted expert reports).
    pub fn metrics(&self) -> Option<&EpisodeMetrics> {
        self.inner.episode_metrics()
    }
}

impl<S: Simulator> Environment for NavEnv<S> {
    fn obs_dim(&self) -> usize {
        env::OBS_LEN
    }

    fn action_dim(&self) -> usize {
        env::ACTION_LEN
    }

    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        let (obs, _) = self.inner.reset(Some(seed))?;
        Ok(obs.to_vec())
    }

    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        let a: Vec<f64> = action.iter().map(|&v| f64::from(v)).collect();
        let out = self.inner.step(&a)?;
        Ok(Step {
            obs: out.obs.to_vec(),
            reward: out.reward as f32,
            terminated: out.terminated,
            truncated: out.truncated,
            success: out.info.success,
        })
    }

    fn episode_metrics(&self) -> EpisodeMetrics {
        self.inner.episode_metrics().cloned().unwrap_or_default()
    }
}
