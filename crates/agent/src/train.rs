//! The training run: rollout and learning in phases, with evaluation, logging and checkpoints
//! at the phase boundaries. [`Trainer::run`] is the schedule; each job lives in its own
//! module (`rollout`, `evaluation`, `logbook`, `resume`).
//!
//! Why phases: the rollout worker and the learner run in parallel, yet every number must be
//! reproducible (`--resume` continues bit for bit, and no result may depend on thread timing).
//! So they meet only at phase boundaries. During phase k the worker steps the environments for
//! `phase_steps` exploration steps with the policy snapshot taken at boundary k, while the
//! learner does the updates owed for the data collected before boundary k. At the boundary
//! the new episodes enter the replay, a new snapshot is taken, and evaluation and checkpoints
//! happen. The two jobs share nothing during a phase, so running them on two threads
//! (`parallel = true`) or one after the other gives identical results; the price is that
//! acting lags learning by one phase (off-policy SAC does not mind). The learner runs on the
//! calling thread, the worker on a scoped thread.
//!
//! ```text
//! boundary k:  replay += episodes(k-1); snapshot(k) = policy; eval? checkpoint?
//! phase k:     worker: collect phase_steps with snapshot(k)  ‖  learner: updates owed
//! ```

use std::collections::VecDeque;
use std::fs;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use env::MetricsSummary;
use serde::{Deserialize, Serialize};

use crate::config::SacConfig;
use crate::cpu_clock::timed;
use crate::error::AgentError;
use crate::evaluation::evaluate;
use crate::logbook::{append_line, metrics_header, metrics_row, progress_row, PROGRESS_HEADER};
use crate::policy::PolicySnapshot;
use crate::replay::Replay;
use crate::rollout::{Finished, Rollout};
use crate::sac::{Learner, UpdateStats};
use crate::task::{EnvError, Environment};

/// Which environment a factory is asked for.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnvRole {
    /// Training environment number i (of `n_envs`).
    Train(usize),
    /// Evaluation environment number i (evaluation episodes are spread over these).
    Eval(usize),
}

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
    pub eval: Option<MetricsSummary>,
    /// Mean return of the training episodes finished in the last 100.
    pub recent_return: Option<f64>,
    /// Success rate of the training episodes in the last 100.
    pub recent_success: Option<f64>,
    /// Figures of the last update.
    pub update: Option<UpdateStats>,
    /// Where this session's wall time went.
    pub times: PhaseTimes,
}

/// Where a session's wall time went, summed over its phases and boundaries (like rapier's
/// stage counters): whether a run is bound by the rollout or by the learner shows here.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Phases (collect ‖ learn), s.
    pub phase_s: f64,
    /// The rollout's part of the phases (done when its steps are collected), s.
    pub rollout_s: f64,
    /// The learner's part of the phases (done when its updates are), s.
    pub learn_s: f64,
    /// Boundaries: replay intake, snapshot, evaluation, logging, checkpoints, s.
    pub boundary_s: f64,
    /// CPU time of the rollout threads, s (0 where the OS does not report thread times).
    pub rollout_cpu_s: f64,
    /// CPU time of the learner's own thread (burn's operations, the replay sampling; not the
    /// kernel threads it starts), s (0 where unknown).
    pub learn_cpu_s: f64,
}

/// How a call to [`Trainer::run`] ended.
#[derive(Clone, Debug, PartialEq)]
pub enum Outcome {
    /// `total_steps` reached; the final checkpoint is written.
    Finished,
    /// Stopped by the caller's flag; a checkpoint is written and `--resume` continues.
    Interrupted,
}

/// Counters and bookkeeping saved in checkpoints.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(crate) struct Counters {
    pub(crate) steps: u64,
    pub(crate) episodes: u64,
    pub(crate) phases: u64,
    /// The step at or past which the next evaluation is due.
    pub(crate) next_eval: u64,
    pub(crate) last_eval_steps: Option<u64>,
    /// The step at or past which the next checkpoint is due.
    pub(crate) next_checkpoint: u64,
    pub(crate) best_success: Option<f64>,
    pub(crate) last_eval_success: Option<f64>,
    pub(crate) wall_s: f64,
}

/// The first due step of a job done every `every` exploration steps (0 = never).
fn first_due(every: u64) -> u64 {
    if every == 0 {
        u64::MAX
    } else {
        every
    }
}

/// The due step after the job ran at `steps`: the first multiple of `every` past `steps`
/// (boundaries need not fall on multiples; 0 = never again).
fn next_due(due: u64, every: u64, steps: u64) -> u64 {
    if every == 0 {
        return u64::MAX;
    }
    let mut due = due;
    while due <= steps {
        due += every;
    }
    due
}

/// The last 100 training episodes' return, success and length, for the progress line.
#[derive(Clone, Debug, Default)]
pub(crate) struct Recent(pub(crate) VecDeque<(f64, bool, usize)>);

impl Recent {
    fn push(&mut self, f: &Finished) {
        self.0
            .push_back((f.ret, f.metrics.success, f.episode.len()));
        if self.0.len() > 100 {
            self.0.pop_front();
        }
    }

    fn mean_return(&self) -> Option<f64> {
        (!self.0.is_empty()).then(|| self.0.iter().map(|r| r.0).sum::<f64>() / self.0.len() as f64)
    }

    fn success(&self) -> Option<f64> {
        (!self.0.is_empty())
            .then(|| self.0.iter().filter(|r| r.1).count() as f64 / self.0.len() as f64)
    }
}

/// A training run: learner, replay, rollout worker and evaluation environments.
pub struct Trainer<E: Environment> {
    /// The resolved configuration.
    pub config: SacConfig,
    /// Networks and optimisers.
    pub learner: Learner,
    /// Stored episodes.
    pub replay: Replay,
    pub(crate) rollout: Rollout<E>,
    pub(crate) eval_envs: Vec<E>,
    pub(crate) counters: Counters,
    /// Episodes collected in the last phase, entering the replay at the next boundary.
    pub(crate) pending: Vec<Finished>,
    pub(crate) recent: Recent,
    pub(crate) run_dir: Option<PathBuf>,
    /// This session's timers (not checkpointed).
    pub(crate) times: PhaseTimes,
}

/// Wall-clock bookkeeping of one call to [`Trainer::run`] (rates are per session).
struct Session {
    start: Instant,
    steps0: u64,
    updates0: u64,
    wall0: f64,
}

impl<E: Environment> Trainer<E> {
    /// A fresh run. `make_env` builds each training and evaluation environment; `run_dir`, if
    /// given, receives `config.toml`, `metrics.csv`, `progress.csv`, `checkpoint/`, `best/`.
    pub fn new(
        config: &SacConfig,
        mut make_env: impl FnMut(EnvRole) -> Result<E, EnvError>,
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
            crate::fsutil::write_atomic(&dir.join("config.toml"), config.to_toml().as_bytes())?;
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
                next_eval: first_due(config.eval_every_steps),
                next_checkpoint: first_due(config.checkpoint_every_steps),
                ..Default::default()
            },
            pending: Vec::new(),
            recent: Recent::default(),
            run_dir: run_dir.map(Path::to_path_buf),
            times: PhaseTimes::default(),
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
        let session = Session {
            start: Instant::now(),
            steps0: self.counters.steps,
            updates0: self.learner.updates,
            wall0: self.counters.wall_s,
        };
        let mut last_update = None;
        self.times = PhaseTimes::default();
        loop {
            // boundary: last phase's episodes in, a snapshot, evaluation and checkpoint if due
            let boundary = Instant::now();
            self.admit_pending()?;
            self.counters.wall_s = session.wall0 + session.start.elapsed().as_secs_f64();
            let snapshot = self.learner.snapshot();
            let finished = self.counters.steps >= self.config.total_steps;
            let eval = self.evaluate_if_due(&snapshot, finished)?;
            let stopping = stop.load(Ordering::SeqCst);
            self.checkpoint_if_due(finished || stopping)?;
            self.times.boundary_s += boundary.elapsed().as_secs_f64();
            progress(&self.progress(&session, eval, &last_update));
            if finished {
                return Ok(Outcome::Finished);
            }
            if stopping {
                return Ok(Outcome::Interrupted);
            }
            // phase: collect with the snapshot ‖ learn on the replay
            if let Some(stats) = self.phase(&snapshot)? {
                last_update = Some(stats);
            }
        }
    }

    /// The episodes of the last phase enter the replay (and the recent-episode figures).
    fn admit_pending(&mut self) -> Result<(), AgentError> {
        for f in std::mem::take(&mut self.pending) {
            self.recent.push(&f);
            self.replay.push(f.episode)?;
        }
        Ok(())
    }

    /// Evaluates `snapshot` if an evaluation is due (or the run just finished without one at
    /// this step), logging the row and keeping the best policy.
    fn evaluate_if_due(
        &mut self,
        snapshot: &PolicySnapshot,
        finished: bool,
    ) -> Result<Option<MetricsSummary>, AgentError> {
        let steps = self.counters.steps;
        let due = steps >= self.counters.next_eval
            || (finished && self.counters.last_eval_steps != Some(steps));
        if !due || steps == 0 {
            return Ok(None);
        }
        let episodes = evaluate(
            &mut self.eval_envs,
            snapshot,
            self.config.eval_episodes,
            self.config.eval_seed,
        )?;
        let summary = env::summarise(&episodes);
        self.counters.last_eval_steps = Some(steps);
        self.counters.last_eval_success = Some(summary.success_rate);
        let best = self
            .counters
            .best_success
            .is_none_or(|b| summary.success_rate > b);
        if best {
            self.counters.best_success = Some(summary.success_rate);
        }
        if let Some(dir) = &self.run_dir {
            let row = metrics_row(steps, self.learner.updates, self.counters.wall_s, &summary);
            append_line(&dir.join("metrics.csv"), &metrics_header(), &row)?;
            if best {
                crate::checkpoint::save_policy(
                    &dir.join("best"),
                    &self.config,
                    &self.learner.actor,
                    steps,
                    &summary,
                )?;
            }
        }
        self.counters.next_eval =
            next_due(self.counters.next_eval, self.config.eval_every_steps, steps);
        Ok(Some(summary))
    }

    /// Writes the resumable checkpoint if one is due or `now`.
    fn checkpoint_if_due(&mut self, now: bool) -> Result<(), AgentError> {
        let steps = self.counters.steps;
        if now || steps >= self.counters.next_checkpoint {
            self.write_checkpoint()?;
            self.counters.next_checkpoint = next_due(
                self.counters.next_checkpoint,
                self.config.checkpoint_every_steps,
                steps,
            );
        }
        Ok(())
    }

    fn progress(
        &self,
        session: &Session,
        eval: Option<MetricsSummary>,
        last_update: &Option<UpdateStats>,
    ) -> Progress {
        let elapsed = session.start.elapsed().as_secs_f64().max(1e-9);
        Progress {
            steps: self.counters.steps,
            total_steps: self.config.total_steps,
            episodes: self.counters.episodes,
            updates: self.learner.updates,
            steps_per_s: (self.counters.steps - session.steps0) as f64 / elapsed,
            updates_per_s: (self.learner.updates - session.updates0) as f64 / elapsed,
            last_eval_success: self.counters.last_eval_success,
            eval,
            recent_return: self.recent.mean_return(),
            recent_success: self.recent.success(),
            update: last_update.clone(),
            times: self.times,
        }
    }

    /// One phase: the worker collects `phase_steps` (fewer at the end) with `snapshot` while
    /// the learner does the updates owed; returns the last update's figures, if any.
    fn phase(&mut self, snapshot: &PolicySnapshot) -> Result<Option<UpdateStats>, AgentError> {
        let first = self.counters.steps;
        let n = self.config.phase_steps.min(self.config.total_steps - first);
        let owed = self.updates_owed();
        let lr = self.config.lr_at(first);
        let heatup = self.config.heatup_steps;
        let start = Instant::now();
        let (collected, learned, rollout_s, learn_s, rollout_cpu_s, learn_cpu_s) =
            if self.config.parallel {
                let rollout = &mut self.rollout;
                let learner = &mut self.learner;
                let replay = &self.replay;
                std::thread::scope(|scope| {
                    let worker = scope.spawn(|| {
                        let (c, cpu) = rollout.collect(snapshot, n, first, heatup);
                        (c, start.elapsed().as_secs_f64(), cpu)
                    });
                    let (learned, learn_cpu) = timed(|| learn(learner, replay, owed, lr));
                    let learn_s = start.elapsed().as_secs_f64();
                    let (collected, rollout_s, cpu) = worker
                        .join()
                        .unwrap_or_else(|p| (Err(AgentError::panicked("rollout", p)), 0.0, 0.0));
                    (collected, learned, rollout_s, learn_s, cpu, learn_cpu)
                })
            } else {
                let (collected, cpu) = self.rollout.collect(snapshot, n, first, heatup);
                let rollout_s = start.elapsed().as_secs_f64();
                let (learned, learn_cpu) =
                    timed(|| learn(&mut self.learner, &self.replay, owed, lr));
                let learn_s = start.elapsed().as_secs_f64() - rollout_s;
                (collected, learned, rollout_s, learn_s, cpu, learn_cpu)
            };
        self.times.rollout_cpu_s += rollout_cpu_s;
        self.times.learn_cpu_s += learn_cpu_s;
        self.times.phase_s += start.elapsed().as_secs_f64();
        self.times.rollout_s += rollout_s;
        self.times.learn_s += learn_s;
        let collected = collected?;
        let learned = learned?;
        if let (Some(stats), Some(dir)) = (&learned, &self.run_dir) {
            let row = progress_row(
                first + n,
                self.learner.updates,
                self.counters.wall_s,
                stats,
                &collected,
            );
            append_line(&dir.join("progress.csv"), PROGRESS_HEADER, &row)?;
        }
        self.counters.steps += n;
        self.counters.episodes += collected.len() as u64;
        self.counters.phases += 1;
        self.pending = collected;
        Ok(learned)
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn due_steps_advance_past_the_boundary_by_multiples() {
        assert_eq!(first_due(0), u64::MAX);
        assert_eq!(first_due(500), 500);
        // a boundary at 1 200 (phases need not land on multiples): next due at 1 500
        assert_eq!(next_due(500, 500, 1_200), 1_500);
        assert_eq!(next_due(1_500, 500, 1_500), 2_000);
        assert_eq!(next_due(2_000, 500, 1_999), 2_000);
        assert_eq!(next_due(u64::MAX, 0, 10), u64::MAX);
    }
}
