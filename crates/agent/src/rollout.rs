//! Rollout: the training environments stepped with a policy snapshot, episodes collected.
//!
//! Why this layout: every number of a run must be reproducible whatever the thread count and
//! the machine's load. A phase's steps go round-robin over the environments (step j of a phase
//! is environment `j mod n_envs`'s), so each environment's share of the steps, and the index
//! of each of its steps, is fixed in advance; each environment owns its RNG streams
//! (exploration noise, episode seeds). Environments can then be stepped on any number of
//! threads, and the finished episodes are put back in round-robin order, with identical
//! results.

use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;

use crate::cpu_clock::timed;
use crate::error::AgentError;
use crate::policy::{LstmState, PolicySnapshot};
use crate::replay::Episode;
use crate::sac::{stream_rng, STREAM_ACT_BASE, STREAM_EPISODES_BASE};
use crate::task::Environment;
use env::EpisodeMetrics;

/// One training environment with its episode in progress and its own RNG streams.
pub(crate) struct Slot<E> {
    pub(crate) env: E,
    /// Seed of the episode in progress.
    pub(crate) seed: u64,
    /// Observations of the episode so far (one more than actions).
    pub(crate) obs: Vec<f32>,
    pub(crate) actions: Vec<f32>,
    pub(crate) rewards: Vec<f32>,
    /// The acting policy's recurrent state.
    pub(crate) state: LstmState,
    /// Exploration noise and heatup actions of this environment.
    pub(crate) act_rng: ChaCha8Rng,
    /// Episode seeds of this environment.
    pub(crate) seed_rng: ChaCha8Rng,
}

/// An episode finished during a phase.
#[derive(Clone, Debug)]
pub(crate) struct Finished {
    /// The transitions, for the replay.
    pub(crate) episode: Episode,
    /// The environment's metrics of it.
    pub(crate) metrics: EpisodeMetrics,
    /// Undiscounted return (sum of the stored `f32` rewards).
    pub(crate) ret: f64,
}

/// One thread's finished episodes, each with the phase index of its last step.
type ChunkResult = Result<Vec<(u64, Finished)>, AgentError>;

/// The training environments.
pub(crate) struct Rollout<E> {
    pub(crate) slots: Vec<Slot<E>>,
    pub(crate) threads: usize,
}

/// RNG stream of environment `i`'s exploration noise.
fn stream_act(i: usize) -> u64 {
    STREAM_ACT_BASE + i as u64
}

/// RNG stream of environment `i`'s episode seeds.
fn stream_episodes(i: usize) -> u64 {
    STREAM_EPISODES_BASE + i as u64
}

/// The recurrent state at an episode start.
pub(crate) fn zero_state(hidden: usize) -> LstmState {
    LstmState {
        h: vec![0.0; hidden],
        c: vec![0.0; hidden],
    }
}

/// Where a phase's steps go: `n` steps round-robin over `m` environments.
#[derive(Clone, Copy, Debug)]
struct PhasePlan {
    n: u64,
    m: u64,
    /// Exploration steps before this phase.
    first_step: u64,
    /// Uniform random actions while the global step index is below this.
    heatup: u64,
}

impl PhasePlan {
    /// Steps of environment `i` in this phase.
    fn share(&self, i: u64) -> u64 {
        self.n / self.m + u64::from(i < self.n % self.m)
    }
}

impl<E: Environment> Slot<E> {
    /// Steps environment `i` for its share of the phase; its k-th step has index `i + k·m` in
    /// the phase. Returns the finished episodes with the phase index of their last step.
    fn collect(
        &mut self,
        policy: &PolicySnapshot,
        i: u64,
        plan: PhasePlan,
    ) -> Result<Vec<(u64, Finished)>, AgentError> {
        let od = policy.obs_dim();
        let mut finished = Vec::new();
        for k in 0..plan.share(i) {
            let index = i + k * plan.m;
            let obs = &self.obs[self.obs.len() - od..];
            let mut action = policy.act(obs, &mut self.state, Some(&mut self.act_rng));
            if plan.first_step + index < plan.heatup {
                for a in &mut action {
                    *a = self.act_rng.random_range(-1.0..1.0);
                }
            }
            let step = self.env.step(&action).map_err(AgentError::Env)?;
            if step.obs.len() != od {
                return Err(AgentError::Shape(format!(
                    "observation has {} values, expected {od}",
                    step.obs.len()
                )));
            }
            self.actions.extend_from_slice(&action);
            self.rewards.push(step.reward);
            self.obs.extend_from_slice(&step.obs);
            if step.done() {
                let ret = self.rewards.iter().map(|&r| f64::from(r)).sum();
                let metrics = self.env.episode_metrics();
                self.seed = self.seed_rng.next_u64();
                let first = self.env.reset(self.seed).map_err(AgentError::Env)?;
                self.state = policy.zero_state();
                let episode = Episode {
                    obs: std::mem::replace(&mut self.obs, first),
                    actions: std::mem::take(&mut self.actions),
                    rewards: std::mem::take(&mut self.rewards),
                    terminated: step.terminated,
                };
                finished.push((
                    index,
                    Finished {
                        episode,
                        metrics,
                        ret,
                    },
                ));
            }
        }
        Ok(finished)
    }
}

impl<E: Environment> Rollout<E> {
    /// Fresh environments, each reset to the first seed of its episode stream.
    pub(crate) fn new(
        envs: Vec<E>,
        seed: u64,
        hidden: usize,
        threads: usize,
    ) -> Result<Self, AgentError> {
        let mut slots = Vec::with_capacity(envs.len());
        for (i, mut env) in envs.into_iter().enumerate() {
            let mut seed_rng = stream_rng(seed, stream_episodes(i));
            let s = seed_rng.next_u64();
            let obs = env.reset(s).map_err(AgentError::Env)?;
            slots.push(Slot {
                env,
                seed: s,
                obs,
                actions: Vec::new(),
                rewards: Vec::new(),
                state: zero_state(hidden),
                act_rng: stream_rng(seed, stream_act(i)),
                seed_rng,
            });
        }
        Ok(Self {
            slots,
            threads: threads.max(1),
        })
    }

    /// Steps the environments for `n` exploration steps (round-robin order); `first_step` is
    /// the global count before this phase (heatup uses uniform actions while below `heatup`).
    /// Finished episodes come back in the order they finished in the round-robin sequence,
    /// with the CPU seconds the rollout's threads used (for the phase timers).
    pub(crate) fn collect(
        &mut self,
        policy: &PolicySnapshot,
        n: u64,
        first_step: u64,
        heatup: u64,
    ) -> (Result<Vec<Finished>, AgentError>, f64) {
        let plan = PhasePlan {
            n,
            m: self.slots.len() as u64,
            first_step,
            heatup,
        };
        let per_thread = self.slots.len().div_ceil(self.threads);
        // the slots of one thread, in order; the CPU time it took
        let run_chunk = |c: usize, chunk: &mut [Slot<E>]| {
            timed(|| {
                let mut out = Vec::new();
                for (j, slot) in chunk.iter_mut().enumerate() {
                    let i = (c * per_thread + j) as u64;
                    out.extend(slot.collect(policy, i, plan)?);
                }
                Ok::<_, AgentError>(out)
            })
        };
        let results: Vec<(ChunkResult, f64)> = if self.threads == 1 {
            vec![run_chunk(0, &mut self.slots)]
        } else {
            std::thread::scope(|scope| {
                let handles: Vec<_> = self
                    .slots
                    .chunks_mut(per_thread)
                    .enumerate()
                    .map(|(c, chunk)| scope.spawn(move || run_chunk(c, chunk)))
                    .collect();
                handles
                    .into_iter()
                    .map(|h| {
                        h.join()
                            .unwrap_or_else(|p| (Err(AgentError::panicked("rollout", p)), 0.0))
                    })
                    .collect()
            })
        };
        let cpu = results.iter().map(|r| r.1).sum();
        let mut finished: Vec<(u64, Finished)> = Vec::new();
        for (r, _) in results {
            match r {
                Ok(f) => finished.extend(f),
                Err(e) => return (Err(e), cpu),
            }
        }
        finished.sort_by_key(|(index, _)| *index);
        (Ok(finished.into_iter().map(|(_, f)| f).collect()), cpu)
    }
}
