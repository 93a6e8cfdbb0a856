//! Learning for endonav: Soft Actor-Critic with LSTM embedders over observation histories.
//!
//! - [`Environment`]: the small task interface the learner needs (the real navigation task
//!   through [`NavEnv`], and the toy [`PointReach`], implement it); episodes are measured
//!   with the env crate's [`env::EpisodeMetrics`] and summarised by [`env::summarise`].
//! - [`SacConfig`]: every hyperparameter, loaded from a TOML preset under `configs/`.
//! - [`Trainer`]: a run — rollout in phases beside the [`Learner`], evaluations on fixed
//!   seeds ([`evaluate`]), `metrics.csv`/`progress.csv`, checkpoints with exact resume.
//! - [`PolicySnapshot`]: the policy as plain arrays for acting and evaluation;
//!   [`PolicyController`] runs it as an `env::Controller`.
//! - [`EnvSpec`]: the task of a run (`env.toml`) and the environments built from it
//!   ([`nav_factory`], [`toy_factory`]; evaluation on `env::evaluation`'s schedule).
//! - [`Provenance`]: what a run ran on (`provenance.toml`: case geometry and settings hashes,
//!   commit) and [`check_run`], which `eval --checkpoint` and `train --resume` apply.
//! - [`irl`]: maximum-entropy IRL reward networks from demonstrations (R2, R3, R5, R6).
//! - [`experiment`]: grids of runs from one spec and the analysis of their report;
//!   [`stats`]: the t-tests and the ANOVA it uses.
//!
//! Invariant: a run's numbers depend only on its configuration (seed included), its task and
//! the CPU's instruction set, never on thread timing or load (see `train.rs`).
#![warn(missing_docs)]

mod checkpoint;
mod config;
mod controller;
mod cpu_clock;
mod embedder;
mod error;
mod evaluation;
pub mod experiment;
mod fsutil;
pub mod irl;
mod logbook;
mod lstm_cpu;
mod nav;
mod nets;
mod policy;
mod provenance;
mod replay;
mod resume;
mod rollout;
mod run_task;
mod sac;
pub mod stats;
mod task;
mod toy;
mod train;

pub use checkpoint::{load_policy, save_policy};
pub use config::{Compute, SacConfig};
pub use controller::PolicyController;
pub use error::AgentError;
pub use evaluation::evaluate;
pub use nav::NavEnv;
pub use policy::{LstmState, PolicySnapshot};
pub use provenance::{
    case_sources, check_run, settings_sha256, CaseRecord, Change, Provenance, RunCheck,
    PROVENANCE_FILE,
};
pub use replay::{Episode, Replay};
pub use run_task::{
    nav_factory, run_file, toy_factory, EnvKind, EnvSpec, NavRunEnv, ScheduledNav, ENV_FILE,
};
pub use sac::{Learner, UpdateStats};
pub use task::{EnvError, Environment, Step};
pub use toy::{PointReach, PointReachParams};
pub use train::{EnvRole, Outcome, PhaseTimes, Progress, Trainer};
