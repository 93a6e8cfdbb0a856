//! The task of a training run: which environment it trains and evaluates on, saved as
//! `env.toml` in the run folder, and the environments built from it.
//!
//! Why here and not in the CLI: `endonav train`, `train --resume`, `eval --checkpoint`, the
//! experiment runner and Python must rebuild *the same* environments from a run folder. The
//! navigation task's evaluation environments run the fixed schedule of `env::evaluation`
//! ([`ScheduledNav`]), so a run's evaluations are exactly the episodes `endonav eval
//! --checkpoint DIR` runs, and that command reproduces the run's `metrics.csv`.

use std::path::Path;
use std::str::FromStr;
use std::sync::Arc;

use env::{CaseSet, EnvParams, PhysicsSim};
use serde::{Deserialize, Serialize};

use crate::error::AgentError;
use crate::nav::NavEnv;
use crate::task::{EnvError, Environment, Step};
use crate::toy::{PointReach, PointReachParams};
use crate::EnvRole;

/// The file in a run folder that holds its [`EnvSpec`].
pub const ENV_FILE: &str = "env.toml";

/// Which task a run trains and evaluates on.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvKind {
    /// The navigation task (env crate) on the device mechanics (physics crate).
    Nav,
    /// The toy point-reaching task (2-D point, random goal, 4-D action).
    Toy,
    /// The toy task with the goal shown only in the first observation: solving it needs the
    /// LSTM's memory (and windows that reach back to the episode start).
    ToyMemory,
}

impl EnvKind {
    /// Every kind, by its name (`nav`, `toy`, `toy-memory`).
    pub const ALL: [(&'static str, EnvKind); 3] = [
        ("nav", EnvKind::Nav),
        ("toy", EnvKind::Toy),
        ("toy-memory", EnvKind::ToyMemory),
    ];

    /// The kind's name.
    pub fn name(self) -> &'static str {
        Self::ALL
            .iter()
            .find(|(_, k)| *k == self)
            .map_or("nav", |(n, _)| n)
    }
}

impl FromStr for EnvKind {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        Self::ALL
            .iter()
            .find(|(n, _)| *n == s)
            .map(|(_, k)| *k)
            .ok_or_else(|| format!("unknown task '{s}' (nav, toy, toy-memory)"))
    }
}

/// The task of a run, saved as `env.toml` in its folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvSpec {
    /// Which task.
    pub kind: EnvKind,
    /// The navigation task of the training environments (`nav` only).
    pub nav: Option<EnvParams>,
    /// The navigation task of the evaluation environments (`nav` only).
    pub nav_eval: Option<EnvParams>,
}

impl EnvSpec {
    /// A toy task (`kind` other than `nav`).
    pub fn toy(kind: EnvKind) -> Self {
        Self {
            kind,
            nav: None,
            nav_eval: None,
        }
    }

    /// The navigation task: training environments of `train`, evaluation environments of
    /// `eval` (usually the same but for the targets).
    pub fn nav(train: EnvParams, eval: EnvParams) -> Self {
        Self {
            kind: EnvKind::Nav,
            nav: Some(train),
            nav_eval: Some(eval),
        }
    }

    /// The toy task's parameters.
    pub fn toy_params(&self) -> PointReachParams {
        match self.kind {
            EnvKind::ToyMemory => PointReachParams {
                goal_visible_steps: Some(1),
                ..Default::default()
            },
            _ => PointReachParams::default(),
        }
    }

    /// The training and evaluation task parameters of a navigation run, validated.
    pub fn nav_params(&self) -> Result<(EnvParams, EnvParams), AgentError> {
        let bad = |problem: String| AgentError::Config {
            path: ENV_FILE.into(),
            problem,
        };
        match (&self.nav, &self.nav_eval) {
            (Some(t), Some(e)) => {
                t.validate().map_err(|err| bad(format!("[nav]: {err}")))?;
                e.validate()
                    .map_err(|err| bad(format!("[nav_eval]: {err}")))?;
                Ok((t.clone(), e.clone()))
            }
            _ => Err(bad("kind nav needs [nav] and [nav_eval] tables".into())),
        }
    }

    /// Whether this is a toy task.
    pub fn is_toy(&self) -> bool {
        self.kind != EnvKind::Nav
    }

    /// Write `env.toml` into `dir`.
    pub fn save(&self, dir: &Path) -> Result<(), AgentError> {
        let p = dir.join(ENV_FILE);
        let text = toml::to_string(self).map_err(|e| AgentError::Config {
            path: p.clone(),
            problem: e.to_string(),
        })?;
        crate::fsutil::write_atomic(&p, text.as_bytes())
    }

    /// `env.toml` of a run folder, or of the parent of a checkpoint folder in one.
    pub fn load_near(path: &Path) -> Result<Self, AgentError> {
        let p = run_file(path, ENV_FILE).ok_or_else(|| AgentError::Config {
            path: path.join(ENV_FILE),
            problem: format!(
                "no {ENV_FILE} in {} or its parent folder: is it a run folder or a checkpoint in one?",
                path.display()
            ),
        })?;
        let text = std::fs::read_to_string(&p).map_err(|e| AgentError::io(&p, e))?;
        toml::from_str(&text).map_err(|e| AgentError::Config {
            path: p,
            problem: e.to_string(),
        })
    }
}

/// `file` in the run folder `path`, or in its parent when `path` is a checkpoint folder
/// inside a run (`best/`, `checkpoint/`); `None` when neither has it.
pub fn run_file(path: &Path, file: &str) -> Option<std::path::PathBuf> {
    [Some(path), path.parent()]
        .into_iter()
        .flatten()
        .map(|d| d.join(file))
        .find(|p| p.exists())
}

/// The environments of a toy run.
pub fn toy_factory(spec: &EnvSpec) -> impl FnMut(EnvRole) -> Result<PointReach, EnvError> {
    let params = spec.toy_params();
    move |_role| Ok(PointReach::new(params.clone()))
}

/// A navigation environment of a run: training environments draw their episodes from the
/// seed (`env::Env::reset`); evaluation environments run the fixed schedule
/// ([`ScheduledNav`]).
pub enum NavRunEnv {
    /// A training environment.
    Train(NavEnv<PhysicsSim>),
    /// An evaluation environment.
    Eval(ScheduledNav),
}

/// An evaluation environment whose episode `i` (reset with seed `base_seed + i`) is
/// `env::evaluation::interleaved_episode(.., base_seed, i)`: episode `i / n` of case
/// `i mod n` of `endonav eval --seed base_seed` (sides alternate, targets cycle, rotations
/// from the episode seed).
pub struct ScheduledNav {
    env: NavEnv<PhysicsSim>,
    base_seed: u64,
}

impl ScheduledNav {
    /// Wraps `env`, whose episode `i` is reset with seed `base_seed + i`.
    pub fn new(env: NavEnv<PhysicsSim>, base_seed: u64) -> Self {
        Self { env, base_seed }
    }
}

impl Environment for NavRunEnv {
    fn obs_dim(&self) -> usize {
        env::OBS_LEN
    }
    fn action_dim(&self) -> usize {
        env::ACTION_LEN
    }
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, EnvError> {
        match self {
            NavRunEnv::Train(e) => e.reset(seed),
            NavRunEnv::Eval(s) => {
                let i = seed.wrapping_sub(s.base_seed) as usize;
                let inner = s.env.inner_mut();
                let cases = inner.cases().clone();
                let ep =
                    env::evaluation::interleaved_episode(inner.params(), &cases, s.base_seed, i)?;
                let (obs, _) = inner.reset_to(ep.spec)?;
                Ok(obs.to_vec())
            }
        }
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, EnvError> {
        match self {
            NavRunEnv::Train(e) => e.step(action),
            NavRunEnv::Eval(s) => s.env.step(action),
        }
    }
    fn episode_metrics(&self) -> env::EpisodeMetrics {
        match self {
            NavRunEnv::Train(e) => e.episode_metrics(),
            NavRunEnv::Eval(s) => s.env.episode_metrics(),
        }
    }
}

/// The environments of a navigation run (the cases are loaded once and shared); the
/// evaluation environments' schedule starts at `eval_seed`.
pub fn nav_factory(
    spec: &EnvSpec,
    eval_seed: u64,
) -> Result<impl FnMut(EnvRole) -> Result<NavRunEnv, EnvError>, AgentError> {
    let (train, eval) = spec.nav_params()?;
    let load = |p: &EnvParams| CaseSet::load(&p.cases).map_err(|e| AgentError::Env(e.into()));
    let train_cases = Arc::new(load(&train)?);
    let eval_cases = if eval.cases == train.cases {
        train_cases.clone()
    } else {
        Arc::new(load(&eval)?)
    };
    Ok(move |role| {
        Ok(match role {
            EnvRole::Train(_) => NavRunEnv::Train(NavEnv::new(env::evaluation::make_env(
                &train,
                &train_cases,
            )?)),
            EnvRole::Eval(_) => NavRunEnv::Eval(ScheduledNav::new(
                NavEnv::new(env::evaluation::make_env(&eval, &eval_cases)?),
                eval_seed,
            )),
        })
    })
}
