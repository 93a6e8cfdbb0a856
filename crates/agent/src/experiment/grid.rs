//! The experiment folder: the resolved spec, one run folder per (reward, seed) exactly as
//! `endonav train` writes it, which runs are finished, and the per-episode evaluations the
//! report's paired tests need (each best model and each baseline on the same episodes).
//!
//! ```text
//! DIR/spec.toml                 the resolved spec (--resume refuses a different one)
//! DIR/runs/r1-seed0/            a run folder (config.toml, env.toml, metrics.csv, best/, …)
//! DIR/runs/r1-seed0.done.json   written when the run reached total_steps
//! DIR/evals/r1-seed0.json       best/ on the evaluation episodes, episode by episode
//! DIR/evals/baseline-push.json  a baseline on the same episodes
//! ```
//!
//! Why the markers live beside the run folders: the run folders stay exactly what `endonav
//! train` writes (so `train --resume` and `eval --checkpoint` work on them), and a grid
//! interrupted anywhere continues: no folder → start; a checkpoint → resume it (bit for bit);
//! a folder without a checkpoint (stopped before its first one) → start it again.

use std::path::{Path, PathBuf};
use std::sync::Arc;

use env::evaluation::{make_controller, run_schedule};
use env::{CaseSet, Controller, EpisodeMetrics, EpisodeSpec, RewardKind};
use serde::{Deserialize, Serialize};

use crate::error::AgentError;
use crate::experiment::spec::{ExperimentSpec, RunId};

/// The resolved spec's file in an experiment folder.
pub const SPEC_FILE: &str = "spec.toml";

/// Where a run of the grid stands.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum RunStatus {
    /// No run folder yet.
    New,
    /// A run folder without a checkpoint (stopped before its first one): start it again.
    Restart,
    /// A checkpoint to resume from.
    Resume,
    /// Reached its total steps.
    Finished,
}

/// What the finished marker of a run records.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Finished {
    /// Exploration steps trained.
    pub exploration_steps: u64,
    /// Training wall-clock over all sessions, s.
    pub wall_s: f64,
}

/// One evaluated episode of a controller.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeRecord {
    /// The case's report key.
    pub case_key: String,
    /// The episode's number within its case.
    pub k: usize,
    /// The episode's seed.
    pub seed: u64,
    /// The episode (case index, side, target, initial rotations).
    pub spec: EpisodeSpec,
    /// Its metrics.
    pub metrics: EpisodeMetrics,
}

/// A controller's evaluation on the experiment's evaluation episodes.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeEvals {
    /// `r1-seed0` for a run's best model, the controller's name for a baseline.
    pub controller: String,
    /// Exploration steps of the evaluated model (`None` for a scripted controller).
    pub exploration_steps: Option<u64>,
    /// Episodes, case by case (the schedule's order).
    pub episodes: Vec<EpisodeRecord>,
}

/// An experiment folder and its resolved spec.
#[derive(Clone, Debug)]
pub struct ExperimentDir {
    /// The folder.
    pub dir: PathBuf,
    /// Its resolved spec.
    pub spec: ExperimentSpec,
}

impl ExperimentDir {
    /// A new experiment folder for `spec` (refused if `dir` holds anything).
    pub fn create(dir: &Path, spec: &ExperimentSpec) -> Result<Self, AgentError> {
        if dir.exists() && std::fs::read_dir(dir).map_or(true, |mut d| d.next().is_some()) {
            return Err(AgentError::Config {
                path: dir.to_path_buf(),
                problem: "exists and is not empty: pass --resume to continue the experiment in it"
                    .into(),
            });
        }
        std::fs::create_dir_all(dir.join("runs")).map_err(|e| AgentError::io(dir, e))?;
        let p = dir.join(SPEC_FILE);
        std::fs::write(&p, spec.to_toml()?).map_err(|e| AgentError::io(&p, e))?;
        Ok(Self {
            dir: dir.to_path_buf(),
            spec: spec.clone(),
        })
    }

    /// An existing experiment folder (its `spec.toml`).
    pub fn open(dir: &Path) -> Result<Self, AgentError> {
        let p = dir.join(SPEC_FILE);
        if !p.exists() {
            return Err(AgentError::Config {
                path: p,
                problem: "not found: is this a folder written by `endonav experiment run`?".into(),
            });
        }
        Ok(Self {
            dir: dir.to_path_buf(),
            spec: ExperimentSpec::load_resolved(&p)?,
        })
    }

    /// An existing experiment folder to continue with `spec`, which must resolve to the
    /// folder's spec (the error names the first part that differs).
    pub fn resume(dir: &Path, spec: &ExperimentSpec) -> Result<Self, AgentError> {
        let found = Self::open(dir)?;
        if &found.spec != spec {
            let a = toml::Value::try_from(&found.spec).ok();
            let b = toml::Value::try_from(spec).ok();
            let differs = match (a, b) {
                (Some(toml::Value::Table(a)), Some(toml::Value::Table(b))) => a
                    .keys()
                    .filter(|k| a.get(*k) != b.get(*k))
                    .cloned()
                    .collect::<Vec<_>>()
                    .join(", "),
                _ => String::new(),
            };
            return Err(AgentError::Config {
                path: dir.join(SPEC_FILE),
                problem: format!(
                    "the spec given resolves differently from the experiment's (differs in: \
                     {differs}); continue with the same spec, or start a new --out folder"
                ),
            });
        }
        Ok(found)
    }

    /// The run folder of `id`.
    pub fn run_dir(&self, id: RunId) -> PathBuf {
        self.dir.join("runs").join(id.name())
    }

    fn done_path(&self, id: RunId) -> PathBuf {
        self.dir
            .join("runs")
            .join(format!("{}.done.json", id.name()))
    }

    /// The per-episode evaluation file of a run's best model or of a baseline.
    pub fn evals_path(&self, controller: &str) -> PathBuf {
        self.dir.join("evals").join(format!("{controller}.json"))
    }

    /// Where run `id` stands.
    pub fn status(&self, id: RunId) -> RunStatus {
        let run = self.run_dir(id);
        if self.done_path(id).exists() {
            RunStatus::Finished
        } else if run.join("checkpoint").join("checkpoint.bin").exists() {
            RunStatus::Resume
        } else if run.exists() {
            RunStatus::Restart
        } else {
            RunStatus::New
        }
    }

    /// The finished marker of `id`, if it has one.
    pub fn finished(&self, id: RunId) -> Option<Finished> {
        let text = std::fs::read_to_string(self.done_path(id)).ok()?;
        serde_json::from_str(&text).ok()
    }

    /// Records that `id` reached its total steps.
    pub fn mark_finished(&self, id: RunId, f: &Finished) -> Result<(), AgentError> {
        let p = self.done_path(id);
        let text = serde_json::to_string_pretty(f).unwrap_or_default();
        write_atomic(&p, &text)
    }

    /// The evaluation episodes' schedule: episodes per case and base seed (the learner's
    /// `eval_seed`, so these are exactly the episodes of every run's `metrics.csv` rows).
    fn schedule(&self) -> (usize, u64) {
        (self.spec.episodes_per_case(), self.spec.learner.eval_seed)
    }

    /// Runs `make`'s controller over the evaluation episodes (in parallel on the current
    /// rayon pool; `reward` only changes the episode return).
    fn evaluate(
        &self,
        name: &str,
        reward: RewardKind,
        steps: Option<u64>,
        make: &(dyn Fn() -> env::Result<Box<dyn Controller>> + Sync),
    ) -> Result<EpisodeEvals, AgentError> {
        let params = env::EnvParams {
            reward,
            ..self.spec.eval.clone()
        };
        let env_err = |e: env::EnvError| AgentError::Env(e.into());
        let cases = Arc::new(CaseSet::load(&params.cases).map_err(env_err)?);
        let (per_case, seed) = self.schedule();
        let runs = run_schedule(make, &params, &cases, per_case, seed, false).map_err(env_err)?;
        let keys = cases.keys();
        Ok(EpisodeEvals {
            controller: name.to_string(),
            exploration_steps: steps,
            episodes: runs
                .into_iter()
                .map(|r| EpisodeRecord {
                    case_key: keys[r.episode.case_index].clone(),
                    k: r.episode.k,
                    seed: r.episode.seed,
                    spec: r.episode.spec,
                    metrics: r.metrics,
                })
                .collect(),
        })
    }

    /// The per-episode evaluation of run `id`'s best model, computed and saved if missing.
    pub fn run_evals(&self, id: RunId) -> Result<EpisodeEvals, AgentError> {
        let p = self.evals_path(&id.name());
        if let Some(e) = read_evals(&p)? {
            return Ok(e);
        }
        let best = self.run_dir(id).join("best");
        let (_, policy) = crate::load_policy(&best)?;
        let steps = best_row(&self.run_dir(id).join("metrics.csv"))?.map(|b| b.steps);
        let make = || -> env::Result<Box<dyn Controller>> {
            crate::PolicyController::new(policy.clone(), "sac")
                .map(|c| Box::new(c) as Box<dyn Controller>)
                .map_err(|e| env::EnvError::param("controller", e.to_string()))
        };
        let evals = self.evaluate(&id.name(), id.reward, steps, &make)?;
        save_evals(&p, &evals)?;
        Ok(evals)
    }

    /// The per-episode evaluation of a baseline, computed and saved if missing.
    pub fn baseline_evals(&self, name: &str) -> Result<EpisodeEvals, AgentError> {
        let p = self.evals_path(&format!("baseline-{name}"));
        if let Some(e) = read_evals(&p)? {
            return Ok(e);
        }
        let make = || make_controller(name);
        let evals = self.evaluate(name, RewardKind::R1, None, &make)?;
        save_evals(&p, &evals)?;
        Ok(evals)
    }
}

/// The row of `metrics.csv` that made `best/`: the first with the highest success rate.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BestRow {
    /// Its exploration steps.
    pub steps: u64,
    /// Its success rate, 0–1.
    pub success_rate: f64,
}

/// The learning curve of a run: `(exploration steps, success rate)` per evaluation.
pub fn learning_curve(metrics_csv: &Path) -> Result<Vec<(u64, f64)>, AgentError> {
    let text = std::fs::read_to_string(metrics_csv).map_err(|e| AgentError::io(metrics_csv, e))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap_or_default().split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let (Some(s), Some(r)) = (col("exploration_steps"), col("success_rate")) else {
        return Err(AgentError::Config {
            path: metrics_csv.to_path_buf(),
            problem: "no exploration_steps/success_rate columns".into(),
        });
    };
    lines
        .filter(|l| !l.trim().is_empty())
        .map(|l| {
            let c: Vec<&str> = l.split(',').collect();
            let steps = c.get(s).and_then(|v| v.parse().ok());
            let rate = c.get(r).and_then(|v| v.parse().ok());
            steps.zip(rate).ok_or_else(|| AgentError::Config {
                path: metrics_csv.to_path_buf(),
                problem: format!("unreadable row `{l}`"),
            })
        })
        .collect()
}

/// The row that made `best/` (`None` for a run without evaluations).
pub fn best_row(metrics_csv: &Path) -> Result<Option<BestRow>, AgentError> {
    let curve = learning_curve(metrics_csv)?;
    let mut best: Option<BestRow> = None;
    for (steps, success_rate) in curve {
        if best.is_none_or(|b| success_rate > b.success_rate) {
            best = Some(BestRow {
                steps,
                success_rate,
            });
        }
    }
    Ok(best)
}

fn read_evals(p: &Path) -> Result<Option<EpisodeEvals>, AgentError> {
    if !p.exists() {
        return Ok(None);
    }
    let text = std::fs::read_to_string(p).map_err(|e| AgentError::io(p, e))?;
    serde_json::from_str(&text)
        .map(Some)
        .map_err(|e| AgentError::Config {
            path: p.to_path_buf(),
            problem: format!("{e} (delete it to evaluate again)"),
        })
}

fn save_evals(p: &Path, e: &EpisodeEvals) -> Result<(), AgentError> {
    let text = serde_json::to_string(e).map_err(|err| AgentError::Config {
        path: p.to_path_buf(),
        problem: err.to_string(),
    })?;
    write_atomic(p, &text)
}

/// Writes `text` to `p` through a temporary file and a rename.
fn write_atomic(p: &Path, text: &str) -> Result<(), AgentError> {
    if let Some(parent) = p.parent() {
        std::fs::create_dir_all(parent).map_err(|e| AgentError::io(parent, e))?;
    }
    let tmp = p.with_extension("json.tmp");
    std::fs::write(&tmp, text).map_err(|e| AgentError::io(&tmp, e))?;
    std::fs::rename(&tmp, p).map_err(|e| AgentError::io(p, e))
}
