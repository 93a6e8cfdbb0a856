//! `VecEnv`: many environments stepped in parallel on a rayon pool.
//!
//! Why it is deterministic whatever the thread count: each environment owns its simulator
//! and its random stream (seeded from the base seed and its index), environments share
//! nothing mutable, and results are collected in index order. Threads only decide *when* an
//! environment is stepped, never *what* it computes.
//!
//! Finished episodes reset automatically (Gymnasium's vector-env convention): the returned
//! outcome carries the final observation of the finished episode and its metrics, and
//! `next_obs` is the first observation of the new one.

use rayon::prelude::*;

use crate::env::Env;
use crate::episode::{ResetInfo, StepOutcome};
use crate::error::{EnvError, Result};
use crate::metrics::EpisodeMetrics;
use crate::observation::Observation;
use crate::sim::Simulator;

/// A seed for stream `stream` derived from `base` (SplitMix64 of both: distinct streams get
/// unrelated seeds).
pub fn derive_seed(base: u64, stream: u64) -> u64 {
    let mut z = base ^ stream.wrapping_mul(0x9E37_79B9_7F4A_7C15);
    z = z.wrapping_add(0x9E37_79B9_7F4A_7C15);
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^ (z >> 31)
}

/// One environment's result from [`VecEnv::step`].
#[derive(Clone, Debug, PartialEq)]
pub struct VecStep {
    /// The step's outcome (on an episode end: its final observation).
    pub outcome: StepOutcome,
    /// The observation to act on next: `outcome.obs`, or the new episode's first one.
    pub next_obs: Observation,
    /// When the episode ended: its metrics and the reset info of the episode that replaced it.
    pub ended: Option<(EpisodeMetrics, ResetInfo)>,
}

/// Environments stepped in parallel.
pub struct VecEnv<S: Simulator> {
    envs: Vec<Env<S>>,
    pool: rayon::ThreadPool,
}

impl<S: Simulator> VecEnv<S> {
    /// Wrap `envs`, stepping them on `threads` worker threads (≥ 1).
    pub fn new(envs: Vec<Env<S>>, threads: usize) -> Result<Self> {
        if envs.is_empty() {
            return Err(EnvError::param("envs", "needs at least one environment"));
        }
        if threads == 0 {
            return Err(EnvError::param("threads", "must be ≥ 1"));
        }
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .map_err(|e| EnvError::param("threads", e.to_string()))?;
        Ok(VecEnv { envs, pool })
    }

    /// Number of environments.
    pub fn len(&self) -> usize {
        self.envs.len()
    }

    /// True when empty (never, by construction).
    pub fn is_empty(&self) -> bool {
        self.envs.is_empty()
    }

    /// The environments (for privileged reads).
    pub fn envs(&self) -> &[Env<S>] {
        &self.envs
    }

    /// Reset every environment: environment `i` gets seed `derive_seed(seed, i)`.
    pub fn reset(&mut self, seed: u64) -> Result<Vec<(Observation, ResetInfo)>> {
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .enumerate()
                .map(|(i, e)| e.reset(Some(derive_seed(seed, i as u64))))
                .collect()
        })
    }

    /// Step every environment with its action; finished episodes reset from their own
    /// random streams.
    pub fn step(&mut self, actions: &[[f64; 4]]) -> Result<Vec<VecStep>> {
        if actions.len() != self.envs.len() {
            return Err(EnvError::Action(format!(
                "{} actions for {} environments",
                actions.len(),
                self.envs.len()
            )));
        }
        let envs = &mut self.envs;
        self.pool.install(|| {
            envs.par_iter_mut()
                .zip(actions.par_iter())
                .map(|(e, a)| {
                    let outcome = e.step(a)?;
                    if outcome.done() {
                        let metrics = e
                            .episode_metrics()
                            .cloned()
                            .expect("a finished episode has metrics");
                        let (next_obs, info) = e.reset(None)?;
                        Ok(VecStep {
                            outcome,
                            next_obs,
                            ended: Some((metrics, info)),
                        })
                    } else {
                        Ok(VecStep {
                            next_obs: outcome.obs,
                            outcome,
                            ended: None,
                        })
                    }
                })
                .collect()
        })
    }
}
