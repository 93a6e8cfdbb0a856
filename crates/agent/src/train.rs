//! The training loop: rollout and learning in phases, evaluation on fixed seeds, metrics,
//! checkpoints and exact resume.
//!
//! Why phases: the rollout worker and the learner run in parallel, yet every number must be
//! reproducible (`--resume` continues bit for bit). So they meet only at phase boundaries.
//! During phase k the worker steps the environments for `phase_steps` exploration steps with
//! the policy snapshot taken at boundary k, while the learner does the updates owed for the data
//! collected before boundary k. At the boundary the new episodes enter the replay, a new
//! snapshot is taken, and evaluation and checkpoints happen. The two jobs share nothing during
//! a phase, so running them on two threads (`parallel = true`) or one after the other gives
//! identical results; the price is that acting lags learning by one phase (off-policy SAC does
//! not mind). The learner runs on the calling thread, the worker on a scoped thread.
//!
//! ```text
//! boundary k:  replay += episodes(k-1); snapshot(k) = policy; eval? checkpoint?
//! phase k:     worker: collect phase_steps with snapshot(k)  ‖  learner: updates owed
//! ```

use std::collections::VecDeque;
use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use burn::module::Module;
use burn::store::ModuleRecord;
use burn::tensor::Bytes;
use rand::{Rng, RngExt};
use rand_chacha::ChaCha8Rng;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{bytes_to_f32s, f32s_to_bytes, Bundle, RngState};
use crate::config::SacConfig;
use crate::error::AgentError;
use crate::nets::Actor;
use crate::policy::{LstmState, PolicySnapshot};
use crate::replay::{Episode, Replay};
use crate::sac::{stream_rng, Learner, UpdateStats, STREAM_ACT_BASE, STREAM_EPISODES_BASE};
use crate::task::{Environment, EpisodeStats};

/// Which environment a factory is asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnvRole {
    /// Training environment number i (of `n_envs`).
    Train(usize),
    /// Evaluation environment number i (evaluation episodes are spread over these).
    Eval(usize),
}

// ---------------------------------------------------------------------------------------------
// Rollout

/// An episode in progress in one training environment.
/// One training environment with its episode in progress and its own RNG streams (so that
/// environments can be stepped on several threads with the same results).
struct Slot<E> {
    env: E,
    /// Seed of the episode in progress.
    seed: u64,
    obs: Vec<f32>,
    actions: Vec<f32>,
    rewards: Vec<f32>,
    /// The acting policy's recurrent state.
    state: LstmState,
    /// Exploration noise and heatup actions of this environment.
    act_rng: ChaCha8Rng,
    /// Episode seeds of this environment.
    seed_rng: ChaCha8Rng,
}

/// An episode finished during a phase.
#[derive(Clone, Debug)]
pub struct Finished {
    /// The transitions, for the replay.
    pub episode: Episode,
    /// The environment's metrics of it.
    pub stats: EpisodeStats,
    /// Undiscounted return.
    pub ret: f64,
}

/// The training environments: a phase's steps go round-robin over them (step j of a phase is
/// environment `j mod n_envs`'s), so each environment's share of the steps, and the global
/// step index of each of its steps, is fixed in advance. With each environment owning its RNG
/// streams, they can then be stepped on any number of threads with identical results.
struct Rollout<E> {
    slots: Vec<Slot<E>>,
    threads: usize,
}

/// RNG stream of environment `i`'s exploration noise.
fn stream_act(i: usize) -> u64 {
    STREAM_ACT_BASE + i as u64
}

/// RNG stream of environment `i`'s episode seeds.
fn stream_episodes(i: usize) -> u64 {
    STREAM_EPISODES_BASE + i as u64
}

impl<E: Environment> Slot<E> {
    /// Steps this environment `count` times; its k-th step has index `offset + k·stride` in
    /// the phase. Returns the finished episodes with the phase index of their last step.
    #[allow(clippy::too_many_arguments)]
    fn collect(
        &mut self,
        policy: &PolicySnapshot,
        count: u64,
        offset: u64,
        stride: u64,
        first_step: u64,
        heatup: u64,
    ) -> Result<Vec<(u64, Finished)>, AgentError> {
        let od = policy.obs_dim();
        let mut finished = Vec::new();
        for k in 0..count {
            let index = offset + k * stride;
            let obs = &self.obs[self.obs.len() - od..];
            let mut action = policy.act(obs, &mut self.state, Some(&mut self.act_rng));
            if first_step + index < heatup {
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
                let stats = self.env.episode_stats();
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
                        stats,
                        ret,
                    },
                ));
            }
        }
        Ok(finished)
    }
}

impl<E: Environment> Rollout<E> {
    fn new(envs: Vec<E>, seed: u64, hidden: usize, threads: usize) -> Result<Self, AgentError> {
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
    /// Finished episodes come back in the order they finished in the round-robin sequence.
    fn collect(
        &mut self,
        policy: &PolicySnapshot,
        n: u64,
        first_step: u64,
        heatup: u64,
    ) -> Result<Vec<Finished>, AgentError> {
        let m = self.slots.len() as u64;
        let share = |i: u64| n / m + u64::from(i < n % m);
        let per_thread = self.slots.len().div_ceil(self.threads);
        let mut finished: Vec<(u64, Finished)> = Vec::new();
        if self.threads == 1 {
            for (i, slot) in self.slots.iter_mut().enumerate() {
                let i = i as u64;
                finished.extend(slot.collect(policy, share(i), i, m, first_step, heatup)?);
            }
        } else {
            let results: Vec<Result<Vec<(u64, Finished)>, AgentError>> =
                std::thread::scope(|scope| {
                    let handles: Vec<_> = self
                        .slots
                        .chunks_mut(per_thread)
                        .enumerate()
                        .map(|(c, chunk)| {
                            scope.spawn(move || {
                                let mut out = Vec::new();
                                for (j, slot) in chunk.iter_mut().enumerate() {
                                    let i = (c * per_thread + j) as u64;
                                    out.extend(slot.collect(
                                        policy,
                                        share(i),
                                        i,
                                        m,
                                        first_step,
                                        heatup,
                                    )?);
                                }
                                Ok(out)
                            })
                        })
                        .collect();
                    handles
                        .into_iter()
                        .map(|h| {
                            h.join().unwrap_or_else(|_| {
                                Err(AgentError::Shape("rollout thread panicked".into()))
                            })
                        })
                        .collect()
                });
            for r in results {
                finished.extend(r?);
            }
        }
        finished.sort_by_key(|(index, _)| *index);
        Ok(finished.into_iter().map(|(_, f)| f).collect())
    }
}

fn zero_state(hidden: usize) -> LstmState {
    LstmState {
        h: vec![0.0; hidden],
        c: vec![0.0; hidden],
    }
}

// ---------------------------------------------------------------------------------------------
// Evaluation

/// Mean and standard deviation (sample SD, n−1) of a set of values; `None` when empty.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeanSd {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub sd: f64,
    /// Number of values.
    pub n: usize,
}

impl MeanSd {
    /// Of `values`, or `None` if there are none.
    pub fn of(values: &[f64]) -> Option<Self> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        Some(Self {
            mean,
            sd: var.sqrt(),
            n,
        })
    }
}

/// One evaluation's results, by the paper's protocol.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EvalSummary {
    /// Episodes evaluated.
    pub episodes: usize,
    /// Fraction of successful episodes, in [0, 1].
    pub success_rate: f64,
    /// Procedure time in s over successful episodes.
    pub procedure_time_s: Option<MeanSd>,
    /// Path ratio over unsuccessful episodes.
    pub path_ratio: Option<MeanSd>,
    /// Per-episode mean tip force in N.
    pub mean_tip_force_n: Option<MeanSd>,
    /// Per-episode maximum tip force in N.
    pub max_tip_force_n: Option<MeanSd>,
    /// Undiscounted return.
    pub ret: Option<MeanSd>,
}

impl EvalSummary {
    /// Summarises per-episode results.
    pub fn of(episodes: &[(EpisodeStats, f64)]) -> Self {
        let pick = |f: &dyn Fn(&EpisodeStats) -> Option<f64>, only: Option<bool>| {
            let v: Vec<f64> = episodes
                .iter()
                .filter(|(s, _)| only.is_none_or(|o| s.success == o))
                .filter_map(|(s, _)| f(s))
                .collect();
            MeanSd::of(&v)
        };
        let n = episodes.len();
        Self {
            episodes: n,
            success_rate: episodes.iter().filter(|(s, _)| s.success).count() as f64
                / n.max(1) as f64,
            procedure_time_s: pick(&|s| s.procedure_time_s, Some(true)),
            path_ratio: pick(&|s| s.path_ratio, Some(false)),
            mean_tip_force_n: pick(&|s| s.mean_tip_force_n, None),
            max_tip_force_n: pick(&|s| s.max_tip_force_n, None),
            ret: MeanSd::of(&episodes.iter().map(|(_, r)| *r).collect::<Vec<_>>()),
        }
    }
}

/// Runs `episodes` deterministic-policy episodes, episode i from seed `seed + i`, spread over
/// `envs` (episode i on env `i % envs.len()`, the envs on parallel threads). Returns each
/// episode's stats and return, in episode order.
pub fn evaluate<E: Environment>(
    envs: &mut [E],
    policy: &PolicySnapshot,
    episodes: usize,
    seed: u64,
) -> Result<Vec<(EpisodeStats, f64)>, AgentError> {
    let n_envs = envs.len().max(1);
    let run_one = |env: &mut E, i: usize| -> Result<(EpisodeStats, f64), AgentError> {
        let mut obs = env.reset(seed + i as u64).map_err(AgentError::Env)?;
        let mut state = policy.zero_state();
        let mut ret = 0.0;
        loop {
            let a = policy.act(&obs, &mut state, None);
            let step = env.step(&a).map_err(AgentError::Env)?;
            ret += f64::from(step.reward);
            if step.done() {
                return Ok((env.episode_stats(), ret));
            }
            obs = step.obs;
        }
    };
    type Numbered = Vec<(usize, (EpisodeStats, f64))>;
    let per_env: Vec<Result<Numbered, AgentError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = envs
            .iter_mut()
            .enumerate()
            .map(|(k, env)| {
                scope.spawn(move || {
                    (k..episodes)
                        .step_by(n_envs)
                        .map(|i| run_one(env, i).map(|r| (i, r)))
                        .collect::<Result<Vec<_>, _>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|_| Err(AgentError::Shape("evaluation thread panicked".into())))
            })
            .collect()
    });
    let mut all = Vec::with_capacity(episodes);
    for r in per_env {
        all.extend(r?);
    }
    all.sort_by_key(|(i, _)| *i);
    Ok(all.into_iter().map(|(_, r)| r).collect())
}

// ---------------------------------------------------------------------------------------------
// Progress, metrics files

/// What the training loop reports after each phase (the CLI draws its progress bar from it).
#[derive(Clone, Debug, Default)]
pub struct Progress {
    /// Exploration steps so far.
    pub steps: u64,
    /// Exploration steps of the whole run.
    pub total_steps: u64,
    /// Finished training episodes.
    pub episodes: u64,
    /// Gradient updates so far.
    pub updates: u64,
    /// Exploration steps per second of wall time in this session.
    pub steps_per_s: f64,
    /// Updates per second of wall time in this session.
    pub updates_per_s: f64,
    /// Success rate of the last evaluation.
    pub last_eval_success: Option<f64>,
    /// The evaluation done at this boundary, if any.
    pub eval: Option<EvalSummary>,
    /// Mean return of the training episodes finished in the last 100.
    pub recent_return: Option<f64>,
    /// Success rate of the training episodes in the last 100.
    pub recent_success: Option<f64>,
    /// Figures of the last update.
    pub update: Option<UpdateStats>,
}

/// Header of `metrics.csv` (one row per evaluation; empty cells where a metric does not apply).
pub const METRICS_HEADER: &str = "exploration_steps,updates,wall_s,episodes,success_rate,\
procedure_time_s_mean,procedure_time_s_sd,path_ratio_mean,path_ratio_sd,\
mean_tip_force_n_mean,mean_tip_force_n_sd,max_tip_force_n_mean,max_tip_force_n_sd,return_mean,return_sd";

fn metrics_row(steps: u64, updates: u64, wall_s: f64, e: &EvalSummary) -> String {
    let ms = |m: &Option<MeanSd>| m.map_or(",".to_string(), |m| format!("{},{}", m.mean, m.sd));
    format!(
        "{steps},{updates},{wall_s:.1},{},{},{},{},{},{},{}",
        e.episodes,
        e.success_rate,
        ms(&e.procedure_time_s),
        ms(&e.path_ratio),
        ms(&e.mean_tip_force_n),
        ms(&e.max_tip_force_n),
        ms(&e.ret)
    )
}

/// Header of `progress.csv` (one row per phase after learning starts; `/`-namespaced names).
pub const PROGRESS_HEADER: &str =
    "exploration_steps,updates,wall_s,loss/q1,loss/q2,loss/policy,alpha,\
policy/entropy,q/mean,episode/return,episode/success,episode/length";

fn append_line(path: &Path, header: &str, line: &str) -> Result<(), AgentError> {
    let new = !path.exists();
    let mut f = fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .map_err(|e| AgentError::io(path, e))?;
    if new {
        writeln!(f, "{header}").map_err(|e| AgentError::io(path, e))?;
    }
    writeln!(f, "{line}").map_err(|e| AgentError::io(path, e))
}

/// Drops rows of a CSV file whose first column (exploration steps) exceeds `steps`, so that
/// a resumed run does not repeat rows written after its checkpoint.
fn truncate_rows(path: &Path, steps: u64) -> Result<(), AgentError> {
    let Ok(text) = fs::read_to_string(path) else {
        return Ok(());
    };
    let kept: Vec<&str> = text
        .lines()
        .enumerate()
        .filter(|(i, l)| {
            *i == 0
                || l.split(',')
                    .next()
                    .and_then(|s| s.parse::<u64>().ok())
                    .is_some_and(|s| s <= steps)
        })
        .map(|(_, l)| l)
        .collect();
    fs::write(path, kept.join("\n") + "\n").map_err(|e| AgentError::io(path, e))
}

// ---------------------------------------------------------------------------------------------
// The trainer

/// Counters and bookkeeping saved in checkpoints.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Counters {
    steps: u64,
    episodes: u64,
    phases: u64,
    next_eval: u64,
    last_eval_steps: Option<u64>,
    next_checkpoint: u64,
    best_success: Option<f64>,
    last_eval_success: Option<f64>,
    wall_s: f64,
}

/// How a call to [`Trainer::run`] ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// `total_steps` reached; the final checkpoint is written.
    Finished,
    /// Stopped by the caller's flag; a checkpoint is written and `--resume` continues.
    Interrupted,
}

/// A training run: learner, replay, rollout worker and evaluation environments.
pub struct Trainer<E: Environment> {
    /// The resolved configuration.
    pub config: SacConfig,
    /// Networks and optimisers.
    pub learner: Learner,
    /// Stored episodes.
    pub replay: Replay,
    rollout: Rollout<E>,
    eval_envs: Vec<E>,
    counters: Counters,
    /// Episodes collected in the last phase, entering the replay at the next boundary.
    pending: Vec<Finished>,
    recent: VecDeque<(f64, bool, usize)>,
    run_dir: Option<PathBuf>,
}

impl<E: Environment> Trainer<E> {
    /// A fresh run. `make_env` builds each training and evaluation environment; `run_dir`, if
    /// given, receives `config.toml`, `metrics.csv`, `progress.csv`, `checkpoint/`, `best/`.
    pub fn new(
        config: &SacConfig,
        mut make_env: impl FnMut(EnvRole) -> Result<E, crate::task::EnvError>,
        run_dir: Option<&Path>,
    ) -> Result<Self, AgentError> {
        let envs = (0..config.n_envs)
            .map(|i| make_env(EnvRole::Train(i)).map_err(AgentError::Env))
            .collect::<Result<Vec<_>, _>>()?;
        let eval_envs = (0..config.eval_envs())
            .map(|i| make_env(EnvRole::Eval(i)).map_err(AgentError::Env))
            .collect::<Result<Vec<_>, _>>()?;
        let (od, ad) = (envs[0].obs_dim(), envs[0].action_dim());
        let learner = Learner::new(config, od, ad)?;
        let rollout = Rollout::new(envs, config.seed, config.lstm_units, config.rollout_threads)?;
        if let Some(dir) = run_dir {
            fs::create_dir_all(dir).map_err(|e| AgentError::io(dir, e))?;
            let p = dir.join("config.toml");
            fs::write(&p, config.to_toml()).map_err(|e| AgentError::io(&p, e))?;
            for f in ["metrics.csv", "progress.csv"] {
                let _ = fs::remove_file(dir.join(f));
            }
        }
        Ok(Self {
            config: config.clone(),
            learner,
            replay: Replay::new(od, ad, config.replay_episodes),
            rollout,
            eval_envs,
            counters: Counters {
                next_eval: first_multiple(config.eval_every_steps),
                next_checkpoint: first_multiple(config.checkpoint_every_steps),
                ..Default::default()
            },
            pending: Vec::new(),
            recent: VecDeque::new(),
            run_dir: run_dir.map(Path::to_path_buf),
        })
    }

    /// Exploration steps so far.
    pub fn steps(&self) -> u64 {
        self.counters.steps
    }

    /// The current policy as a host copy.
    pub fn snapshot(&self) -> PolicySnapshot {
        self.learner.snapshot()
    }

    /// Trains until `total_steps` or until `stop` is set (checked at phase boundaries).
    /// `progress` is called after every phase.
    pub fn run(
        &mut self,
        stop: &AtomicBool,
        progress: &mut dyn FnMut(&Progress),
    ) -> Result<Outcome, AgentError> {
        let session = Instant::now();
        let (steps0, updates0) = (self.counters.steps, self.learner.updates);
        let wall0 = self.counters.wall_s;
        let mut last_update: Option<UpdateStats> = None;
        loop {
            // --- boundary: data in, snapshot, evaluation, checkpoint ---
            for f in self.pending.drain(..) {
                self.recent
                    .push_back((f.ret, f.stats.success, f.episode.len()));
                if self.recent.len() > 100 {
                    self.recent.pop_front();
                }
                self.replay.push(f.episode)?;
            }
            self.counters.wall_s = wall0 + session.elapsed().as_secs_f64();
            let snapshot = self.learner.snapshot();
            let finished = self.counters.steps >= self.config.total_steps;
            let mut eval = None;
            let eval_due = self.counters.steps >= self.counters.next_eval
                || (finished && self.counters.last_eval_steps != Some(self.counters.steps));
            if eval_due && self.counters.steps > 0 {
                let summary = self.evaluate_and_record(&snapshot)?;
                eval = Some(summary);
                while self.counters.next_eval <= self.counters.steps {
                    self.counters.next_eval += self.config.eval_every_steps.max(1);
                    if self.config.eval_every_steps == 0 {
                        self.counters.next_eval = u64::MAX;
                    }
                }
            }
            let stopping = stop.load(Ordering::SeqCst);
            if finished || stopping || self.counters.steps >= self.counters.next_checkpoint {
                self.write_checkpoint()?;
                while self.counters.next_checkpoint <= self.counters.steps {
                    if self.config.checkpoint_every_steps == 0 {
                        self.counters.next_checkpoint = u64::MAX;
                    } else {
                        self.counters.next_checkpoint += self.config.checkpoint_every_steps;
                    }
                }
            }
            let elapsed = session.elapsed().as_secs_f64().max(1e-9);
            progress(&Progress {
                steps: self.counters.steps,
                total_steps: self.config.total_steps,
                episodes: self.counters.episodes,
                updates: self.learner.updates,
                steps_per_s: (self.counters.steps - steps0) as f64 / elapsed,
                updates_per_s: (self.learner.updates - updates0) as f64 / elapsed,
                last_eval_success: self.counters.last_eval_success,
                eval,
                recent_return: (!self.recent.is_empty()).then(|| {
                    self.recent.iter().map(|r| r.0).sum::<f64>() / self.recent.len() as f64
                }),
                recent_success: (!self.recent.is_empty()).then(|| {
                    self.recent.iter().filter(|r| r.1).count() as f64 / self.recent.len() as f64
                }),
                update: last_update.clone(),
            });
            if finished {
                return Ok(Outcome::Finished);
            }
            if stopping {
                return Ok(Outcome::Interrupted);
            }

            // --- phase: collect ‖ learn ---
            let n = self
                .config
                .phase_steps
                .min(self.config.total_steps - self.counters.steps);
            let owed = self.updates_owed();
            let lr = self.config.lr_at(self.counters.steps);
            let first = self.counters.steps;
            let heatup = self.config.heatup_steps;
            let (collected, learned) = if self.config.parallel {
                let rollout = &mut self.rollout;
                let learner = &mut self.learner;
                let replay = &self.replay;
                std::thread::scope(|scope| {
                    let worker = scope.spawn(|| rollout.collect(&snapshot, n, first, heatup));
                    let learned = learn(learner, replay, owed, lr);
                    let collected = worker.join().unwrap_or_else(|_| {
                        Err(AgentError::Shape("rollout thread panicked".into()))
                    });
                    (collected, learned)
                })
            } else {
                let collected = self.rollout.collect(&snapshot, n, first, heatup);
                (collected, learn(&mut self.learner, &self.replay, owed, lr))
            };
            let collected = collected?;
            if let Some(stats) = learned? {
                self.record_progress(&stats, &collected)?;
                last_update = Some(stats);
            }
            self.counters.steps += n;
            self.counters.episodes += collected.len() as u64;
            self.counters.phases += 1;
            self.pending = collected;
        }
    }

    /// Updates due for the data in the replay now: `floor((steps − heatup)·ratio) − done`
    /// (none while the replay is empty).
    fn updates_owed(&self) -> u64 {
        if self.replay.transitions() == 0 {
            return 0;
        }
        let past = self.counters.steps.saturating_sub(self.config.heatup_steps);
        let due = (past as f64 * self.config.updates_per_step).floor() as u64;
        due.saturating_sub(self.learner.updates)
    }

    fn evaluate_and_record(
        &mut self,
        snapshot: &PolicySnapshot,
    ) -> Result<EvalSummary, AgentError> {
        let results = evaluate(
            &mut self.eval_envs,
            snapshot,
            self.config.eval_episodes,
            self.config.eval_seed,
        )?;
        let summary = EvalSummary::of(&results);
        self.counters.last_eval_steps = Some(self.counters.steps);
        self.counters.last_eval_success = Some(summary.success_rate);
        if let Some(dir) = &self.run_dir {
            let row = metrics_row(
                self.counters.steps,
                self.learner.updates,
                self.counters.wall_s,
                &summary,
            );
            append_line(&dir.join("metrics.csv"), METRICS_HEADER, &row)?;
        }
        if self
            .counters
            .best_success
            .is_none_or(|b| summary.success_rate > b)
        {
            self.counters.best_success = Some(summary.success_rate);
            if let Some(dir) = &self.run_dir {
                save_policy(
                    &dir.join("best"),
                    &self.config,
                    &self.learner.actor,
                    self.counters.steps,
                    &summary,
                )?;
            }
        }
        Ok(summary)
    }

    fn record_progress(&self, s: &UpdateStats, eps: &[Finished]) -> Result<(), AgentError> {
        let Some(dir) = &self.run_dir else {
            return Ok(());
        };
        let n = eps.len().max(1) as f64;
        let (ret, succ, len) = if eps.is_empty() {
            (String::new(), String::new(), String::new())
        } else {
            (
                format!("{}", eps.iter().map(|f| f.ret).sum::<f64>() / n),
                format!(
                    "{}",
                    eps.iter().filter(|f| f.stats.success).count() as f64 / n
                ),
                format!(
                    "{}",
                    eps.iter().map(|f| f.episode.len()).sum::<usize>() as f64 / n
                ),
            )
        };
        let line = format!(
            "{},{},{:.1},{},{},{},{},{},{},{ret},{succ},{len}",
            self.counters.steps
                + self
                    .config
                    .phase_steps
                    .min(self.config.total_steps - self.counters.steps),
            self.learner.updates,
            self.counters.wall_s,
            s.q1_loss,
            s.q2_loss,
            s.actor_loss,
            s.alpha,
            s.entropy,
            s.q_mean
        );
        append_line(&dir.join("progress.csv"), PROGRESS_HEADER, &line)
    }
}

/// The learner's part of a phase: `owed` updates at learning rate `lr`; the last update's
/// figures, or `None` if there were none.
fn learn(
    learner: &mut Learner,
    replay: &Replay,
    owed: u64,
    lr: f64,
) -> Result<Option<UpdateStats>, AgentError> {
    let mut last = None;
    for _ in 0..owed {
        last = Some(learner.update(replay, lr)?);
    }
    Ok(last)
}

fn first_multiple(every: u64) -> u64 {
    if every == 0 {
        u64::MAX
    } else {
        every
    }
}

// ---------------------------------------------------------------------------------------------
// Checkpoints

/// JSON part of a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct SavedState {
    counters: Counters,
    updates: u64,
    log_alpha: f64,
    alpha_opt: crate::sac::ScalarAdam,
    learn_rng: RngState,
    act_rngs: Vec<RngState>,
    seed_rngs: Vec<RngState>,
    slot_seeds: Vec<u64>,
    slot_lengths: Vec<usize>,
    recent: Vec<(f64, bool, usize)>,
    obs_dim: usize,
    action_dim: usize,
}

fn record_bytes<M: Module>(m: &M) -> Result<Vec<u8>, AgentError> {
    m.clone()
        .into_record()
        .into_bytes()
        .map(|b| b.to_vec())
        .map_err(|e| AgentError::Checkpoint(format!("cannot serialise network: {e}")))
}

fn load_module<M: Module>(m: M, bytes: &[u8], what: &str) -> Result<M, AgentError> {
    let record = ModuleRecord::from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| AgentError::Checkpoint(format!("{what}: {e}")))?;
    m.try_load_record(record)
        .map_err(|e| AgentError::Checkpoint(format!("{what}: {e}")))
}

/// Writes `dir/config.toml` and `dir/checkpoint.bin` holding only the policy (for evaluation).
pub fn save_policy(
    dir: &Path,
    config: &SacConfig,
    actor: &Actor,
    steps: u64,
    eval: &EvalSummary,
) -> Result<(), AgentError> {
    fs::create_dir_all(dir).map_err(|e| AgentError::io(dir, e))?;
    let mut b = Bundle::default();
    b.put("config.toml", config.to_toml().into_bytes());
    b.put("actor", record_bytes(actor)?);
    let [od, four_h] = actor.lstm.w_x.dims();
    let ad = actor
        .head
        .layers
        .last()
        .map_or(0, |l| l.weight.dims()[1] / 2);
    let info = serde_json::json!({ "exploration_steps": steps, "eval": eval, "obs_dim": od, "action_dim": ad, "lstm_units": four_h / 4 });
    b.put(
        "info.json",
        serde_json::to_vec_pretty(&info).unwrap_or_default(),
    );
    b.write_atomic(&dir.join("checkpoint.bin"))?;
    let p = dir.join("config.toml");
    fs::write(&p, config.to_toml()).map_err(|e| AgentError::io(&p, e))
}

/// Loads the policy of a checkpoint folder (`best/`, `checkpoint/`, or a run folder, which
/// means its `checkpoint/`), with the configuration it was trained with.
pub fn load_policy(path: &Path) -> Result<(SacConfig, PolicySnapshot), AgentError> {
    let mut file = path.join("checkpoint.bin");
    if !file.exists() && path.join("checkpoint").join("checkpoint.bin").exists() {
        file = path.join("checkpoint").join("checkpoint.bin");
    }
    let b = Bundle::read(&file)?;
    let config = SacConfig::from_toml_str(&String::from_utf8_lossy(b.get("config.toml")?), &file)?;
    let info: serde_json::Value = serde_json::from_slice(b.get("info.json")?)
        .map_err(|e| AgentError::Checkpoint(format!("info.json: {e}")))?;
    let dim = |k: &str| {
        info[k]
            .as_u64()
            .map(|v| v as usize)
            .ok_or_else(|| AgentError::Checkpoint(format!("info.json lacks {k}")))
    };
    let learner_cfg = SacConfig {
        compute: crate::config::Compute::Cpu,
        ..config.clone()
    };
    let fresh = Learner::new(&learner_cfg, dim("obs_dim")?, dim("action_dim")?)?;
    let actor = load_module(fresh.actor, b.get("actor")?, "actor")?;
    Ok((config, PolicySnapshot::from_actor(&actor)))
}

impl<E: Environment> Trainer<E> {
    fn write_checkpoint(&self) -> Result<(), AgentError> {
        let Some(dir) = &self.run_dir else {
            return Ok(());
        };
        let dir = dir.join("checkpoint");
        fs::create_dir_all(&dir).map_err(|e| AgentError::io(&dir, e))?;
        let l = &self.learner;
        let r = &self.rollout;
        let state = SavedState {
            counters: self.counters.clone(),
            updates: l.updates,
            log_alpha: l.log_alpha,
            alpha_opt: l.alpha_opt.clone(),
            learn_rng: RngState::of(&l.rng),
            act_rngs: r.slots.iter().map(|s| RngState::of(&s.act_rng)).collect(),
            seed_rngs: r.slots.iter().map(|s| RngState::of(&s.seed_rng)).collect(),
            slot_seeds: r.slots.iter().map(|s| s.seed).collect(),
            slot_lengths: r.slots.iter().map(|s| s.rewards.len()).collect(),
            recent: self.recent.iter().cloned().collect(),
            obs_dim: l.sizes.obs_dim,
            action_dim: l.sizes.action_dim,
        };
        let mut b = Bundle::default();
        b.put("config.toml", self.config.to_toml().into_bytes());
        b.put(
            "state.json",
            serde_json::to_vec_pretty(&state).unwrap_or_default(),
        );
        let info = serde_json::json!({
            "exploration_steps": self.counters.steps, "obs_dim": l.sizes.obs_dim,
            "action_dim": l.sizes.action_dim, "lstm_units": l.sizes.lstm_units });
        b.put(
            "info.json",
            serde_json::to_vec_pretty(&info).unwrap_or_default(),
        );
        b.put("actor", record_bytes(&l.actor)?);
        b.put("critics", record_bytes(&l.critics)?);
        b.put("target", record_bytes(&l.target)?);
        let opt = |o: &burn::optim::ModuleOptimizer, what: &str| {
            o.into_bytes()
                .map(|b| b.to_vec())
                .map_err(|e| AgentError::Checkpoint(format!("cannot serialise {what}: {e}")))
        };
        b.put("actor_opt", opt(&l.actor_opt, "policy optimiser")?);
        b.put("critic_opt", opt(&l.critic_opt, "critic optimiser")?);
        let mut slots = Vec::new();
        for s in &r.slots {
            slots.extend(f32s_to_bytes(&s.obs));
            slots.extend(f32s_to_bytes(&s.actions));
            slots.extend(f32s_to_bytes(&s.rewards));
            slots.extend(f32s_to_bytes(&s.state.h));
            slots.extend(f32s_to_bytes(&s.state.c));
        }
        b.put("slots", slots);
        // checkpoints are written at a boundary, after the last phase's episodes entered the
        // replay, so nothing is pending
        debug_assert!(self.pending.is_empty());
        let mut bytes = Vec::new();
        self.replay
            .write_to(&mut bytes)
            .map_err(|e| AgentError::io(&dir, e))?;
        b.put("replay", bytes);
        b.write_atomic(&dir.join("checkpoint.bin"))
    }

    /// Continues the run saved in `run_dir/checkpoint/`. The environments are rebuilt with
    /// `make_env`; episodes that were in progress are replayed action by action from their
    /// seeds (an error if an environment does not reproduce its observations exactly).
    pub fn resume(
        run_dir: &Path,
        mut make_env: impl FnMut(EnvRole) -> Result<E, crate::task::EnvError>,
    ) -> Result<Self, AgentError> {
        let file = run_dir.join("checkpoint").join("checkpoint.bin");
        let b = Bundle::read(&file)?;
        let config =
            SacConfig::from_toml_str(&String::from_utf8_lossy(b.get("config.toml")?), &file)?;
        let st: SavedState = serde_json::from_slice(b.get("state.json")?)
            .map_err(|e| AgentError::Checkpoint(format!("state.json: {e}")))?;
        let mut learner = Learner::new(&config, st.obs_dim, st.action_dim)?;
        learner.actor = load_module(learner.actor, b.get("actor")?, "actor")?;
        learner.critics = load_module(learner.critics, b.get("critics")?, "critics")?;
        learner.target = load_module(learner.target, b.get("target")?, "target")?.no_grad();
        let load_opt = |o: burn::optim::ModuleOptimizer, bytes: &[u8], what: &str| {
            o.from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
                .map_err(|e| AgentError::Checkpoint(format!("{what}: {e}")))
        };
        learner.actor_opt = load_opt(learner.actor_opt, b.get("actor_opt")?, "policy optimiser")?;
        learner.critic_opt =
            load_opt(learner.critic_opt, b.get("critic_opt")?, "critic optimiser")?;
        learner.log_alpha = st.log_alpha;
        learner.alpha_opt = st.alpha_opt.clone();
        learner.rng = st.learn_rng.restore()?;
        learner.updates = st.updates;

        let (od, ad, hu) = (st.obs_dim, st.action_dim, config.lstm_units);
        let floats = bytes_to_f32s(b.get("slots")?)?;
        let mut at = 0;
        let mut take = |n: usize| -> Result<Vec<f32>, AgentError> {
            let v = floats
                .get(at..at + n)
                .ok_or_else(|| AgentError::Checkpoint("slots truncated".into()))?
                .to_vec();
            at += n;
            Ok(v)
        };
        let mut slots = Vec::with_capacity(config.n_envs);
        if [st.slot_lengths.len(), st.act_rngs.len(), st.seed_rngs.len()]
            != [st.slot_seeds.len(); 3]
        {
            return Err(AgentError::Checkpoint(
                "state.json: per-environment lists differ in length".into(),
            ));
        }
        for (i, (&seed, &len)) in st.slot_seeds.iter().zip(&st.slot_lengths).enumerate() {
            let mut env = make_env(EnvRole::Train(i)).map_err(AgentError::Env)?;
            let slot_obs = take((len + 1) * od)?;
            let slot_actions = take(len * ad)?;
            let slot_rewards = take(len)?;
            let first = env.reset(seed).map_err(AgentError::Env)?;
            let mismatch = || {
                AgentError::Checkpoint(format!(
                    "training env {i} does not reproduce its episode from seed {seed}: \
                     the environment is not deterministic"
                ))
            };
            if first != slot_obs[..od] {
                return Err(mismatch());
            }
            for k in 0..len {
                let step = env
                    .step(&slot_actions[k * ad..(k + 1) * ad])
                    .map_err(AgentError::Env)?;
                if step.obs != slot_obs[(k + 1) * od..(k + 2) * od]
                    || step.reward.to_bits() != slot_rewards[k].to_bits()
                {
                    return Err(mismatch());
                }
            }
            slots.push(Slot {
                env,
                seed,
                obs: slot_obs,
                actions: slot_actions,
                rewards: slot_rewards,
                state: LstmState {
                    h: take(hu)?,
                    c: take(hu)?,
                },
                act_rng: st.act_rngs[i].restore()?,
                seed_rng: st.seed_rngs[i].restore()?,
            });
        }
        let eval_envs = (0..config.eval_envs())
            .map(|i| make_env(EnvRole::Eval(i)).map_err(AgentError::Env))
            .collect::<Result<Vec<_>, _>>()?;
        let rollout = Rollout {
            slots,
            threads: config.rollout_threads.max(1),
        };
        let replay = Replay::read_from(&mut b.get("replay")?)?;
        for f in ["metrics.csv", "progress.csv"] {
            truncate_rows(&run_dir.join(f), st.counters.steps)?;
        }
        Ok(Self {
            config,
            learner,
            replay,
            rollout,
            eval_envs,
            counters: st.counters,
            pending: Vec::new(),
            recent: st.recent.into_iter().collect(),
            run_dir: Some(run_dir.to_path_buf()),
        })
    }
}
