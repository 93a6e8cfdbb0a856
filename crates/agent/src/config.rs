//! Hyperparameters of a training run: one serde struct, loaded from a TOML file under
//! `configs/` (presets `paper`, `cpu`, `quick`), saved resolved next to the run's metrics.
//!
//! Why one flat struct: every knob is visible in one place with its default and meaning
//! (CleanRL's `Args`); unknown keys are errors, so a typo never silently falls back to a default.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::AgentError;

/// Where the learner's tensors live.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum Compute {
    /// burn's pure-Rust `flex` CPU backend, single-threaded (default).
    #[default]
    Cpu,
    /// burn's `wgpu` backend (needs the `gpu` cargo feature).
    Gpu,
}

/// Soft Actor-Critic with LSTM embedders: every hyperparameter of a run.
///
/// Steps are *exploration steps*: environment steps summed over all parallel environments.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SacConfig {
    // --- run ---
    /// Seed of everything random (networks, exploration, replay sampling, episodes). Default 0.
    pub seed: u64,
    /// Exploration steps to train for. Default 1_000_000.
    pub total_steps: u64,
    /// Environments stepped together by the rollout worker. Default 4.
    pub n_envs: usize,
    /// Exploration steps per phase. Acting and learning alternate in phases; in parallel mode
    /// the worker collects phase k+1 while the learner trains on data up to phase k, so the
    /// acting policy lags the learner by one phase. Default 500.
    pub phase_steps: u64,
    /// Run the rollout worker on its own thread, in parallel with the learner. Results are the
    /// same bit for bit either way (hand-offs happen only at phase boundaries). Default true.
    pub parallel: bool,
    /// Threads stepping the training environments (each environment owns its RNG streams,
    /// so the results do not depend on this). Evaluation uses `max(2, rollout_threads)`
    /// threads. Default 1 (the 2-core layout: one core learns, one simulates).
    pub rollout_threads: usize,
    /// Threads of the learner's own CPU kernels (the five LSTM passes of an update run side by
    /// side; burn's operations stay on one thread, which measured fastest). The numbers do not
    /// depend on it. Default 2.
    pub learner_threads: usize,
    /// Learner device. Default `cpu`.
    pub compute: Compute,
    /// On the CPU, run the LSTMs (forward and backward) in the hand-written kernel of
    /// `lstm_cpu.rs` instead of burn tensor operations (same maths, several times faster at
    /// these sizes). Ignored on the GPU. Default true.
    pub fused_lstm: bool,

    // --- exploration ---
    /// Initial steps with uniform random actions; learning starts after them. Default 10_000.
    pub heatup_steps: u64,
    /// Gradient updates per exploration step after heatup (update-to-data ratio; the paper's
    /// "1 update per 20 steps" is 0.05). Default 0.25.
    pub updates_per_step: f64,

    // --- networks ---
    /// LSTM hidden units of each embedder (policy, q1, q2 each own one). Default 64.
    pub lstm_units: usize,
    /// Hidden layer widths of the feed-forward heads after the LSTM. Default [256, 256].
    pub hidden: Vec<usize>,

    // --- replay ---
    /// Replay capacity in episodes (oldest dropped first). Default 10_000.
    pub replay_episodes: usize,
    /// Sequences (or whole episodes) per gradient update. Default 32.
    pub batch_size: usize,
    /// Train on whole episodes from their first step (the paper's) instead of sequences.
    /// Default false.
    pub whole_episodes: bool,
    /// Trained steps per sequence (ignored for whole episodes). Default 8.
    pub sequence_steps: usize,
    /// Warm-up steps before the trained ones, fewer near the episode start (ignored for whole
    /// episodes). Default 8.
    pub burn_in_steps: usize,

    // --- optimisation ---
    /// Adam learning rate of the policy and the critics at the start. Default 3e-4.
    pub lr: f64,
    /// The learning rate decays linearly to `lr * lr_end_factor` at `total_steps`
    /// (stEVE: 0.15; 1 = constant). Default 1.0.
    pub lr_end_factor: f64,
    /// Adam ε. Default 1e-8 (PyTorch's).
    pub adam_eps: f64,
    /// Discount factor γ per step. Default 0.99.
    pub gamma: f64,
    /// Polyak factor τ of the target critics, per update. Default 0.005.
    pub tau: f64,
    /// Tune the entropy temperature α automatically. Default true.
    pub autotune_alpha: bool,
    /// Initial (or, without autotuning, fixed) temperature α. Default 0.001, so that
    /// α·|target entropy| ≈ 0.004 matches the size of the paper's per-step rewards (R1:
    /// −0.005 − 0.001·Δpath). CleanRL's 1.0 (`log α = 0`) suits MuJoCo's rewards of ~1–10
    /// per step; with R1 even α = 0.05 keeps the policy near uniform for thousands of updates
    /// (measured on the navigation task with the kinematic stub simulator: 0 % success at
    /// 3000 steps with 0.05, ≥ 75 % with 0.001).
    pub init_alpha: f64,
    /// Learning rate of `log α` (Adam). Default 1e-3 (CleanRL's `q_lr`, which it uses for α).
    /// Slower tuning hurts goal-reaching tasks: while α·entropy per step exceeds the step
    /// penalty, reaching the goal (which ends the episode and its entropy bonus) is worth less
    /// to the soft value than wandering; with 3e-4 the cpu preset learnt the toy task and then
    /// collapsed to slow wandering, with 1e-3 it stayed at 100 % (RESULTS.md).
    pub alpha_lr: f64,
    /// Target entropy; `None` (default) means `-action_dim`.
    pub target_entropy: Option<f64>,

    // --- evaluation and checkpoints ---
    /// Evaluate every this many exploration steps (at the first phase boundary at or past each
    /// multiple; the paper: 250_000). 0 = only at the end. Default 50_000.
    pub eval_every_steps: u64,
    /// Episodes per evaluation, each from a fixed seed (the paper: 80). Default 80.
    pub eval_episodes: usize,
    /// Seed of the first evaluation episode (episode i uses `eval_seed + i`). Default 1_000_000_000.
    pub eval_seed: u64,
    /// Write a resumable checkpoint every this many exploration steps (0 = only at the end
    /// and on interruption). Default 50_000.
    pub checkpoint_every_steps: u64,
}

impl Default for SacConfig {
    fn default() -> Self {
        Self {
            seed: 0,
            total_steps: 1_000_000,
            n_envs: 4,
            phase_steps: 500,
            parallel: true,
            rollout_threads: 1,
            learner_threads: 2,
            compute: Compute::Cpu,
            fused_lstm: true,
            heatup_steps: 10_000,
            updates_per_step: 0.25,
            lstm_units: 64,
            hidden: vec![256, 256],
            replay_episodes: 10_000,
            batch_size: 32,
            whole_episodes: false,
            sequence_steps: 8,
            burn_in_steps: 8,
            lr: 3e-4,
            lr_end_factor: 1.0,
            adam_eps: 1e-8,
            gamma: 0.99,
            tau: 0.005,
            autotune_alpha: true,
            init_alpha: 0.001,
            alpha_lr: 1e-3,
            target_entropy: None,
            eval_every_steps: 50_000,
            eval_episodes: 80,
            eval_seed: 1_000_000_000,
            checkpoint_every_steps: 50_000,
        }
    }
}

impl SacConfig {
    /// Reads and validates a TOML file (missing keys take their defaults).
    pub fn from_toml_file(path: &Path) -> Result<Self, AgentError> {
        let text = std::fs::read_to_string(path).map_err(|e| AgentError::io(path, e))?;
        Self::from_toml_str(&text, path)
    }

    /// Parses and validates TOML text; `origin` names it in errors.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, AgentError> {
        let config: Self = toml::from_str(text).map_err(|e| AgentError::Config {
            path: origin.to_path_buf(),
            problem: e.to_string(),
        })?;
        config.validate(origin)?;
        Ok(config)
    }

    /// The resolved configuration as TOML (every field written).
    pub fn to_toml(&self) -> String {
        toml::to_string(self).unwrap_or_default()
    }

    /// Checks ranges; the error names the field.
    pub fn validate(&self, origin: &Path) -> Result<(), AgentError> {
        let fail = |problem: String| {
            Err(AgentError::Config {
                path: origin.to_path_buf(),
                problem,
            })
        };
        let positive = [
            ("n_envs", self.n_envs),
            ("rollout_threads", self.rollout_threads),
            ("learner_threads", self.learner_threads),
            ("phase_steps", self.phase_steps as usize),
            ("lstm_units", self.lstm_units),
            ("replay_episodes", self.replay_episodes),
            ("batch_size", self.batch_size),
        ];
        for (name, v) in positive {
            if v == 0 {
                return fail(format!("{name} must be at least 1"));
            }
        }
        if !self.whole_episodes && self.sequence_steps == 0 {
            return fail("sequence_steps must be at least 1 (or set whole_episodes = true)".into());
        }
        if self.hidden.contains(&0) {
            return fail("hidden layer widths must be at least 1".into());
        }
        let unit = [
            ("gamma", self.gamma),
            ("tau", self.tau),
            ("lr_end_factor", self.lr_end_factor),
        ];
        for (name, v) in unit {
            if !(0.0..=1.0).contains(&v) {
                return fail(format!("{name} = {v} must lie in [0, 1]"));
            }
        }
        let pos = [
            ("lr", self.lr),
            ("adam_eps", self.adam_eps),
            ("init_alpha", self.init_alpha),
            ("alpha_lr", self.alpha_lr),
        ];
        for (name, v) in pos {
            if !(v > 0.0 && v.is_finite()) {
                return fail(format!("{name} = {v} must be a positive number"));
            }
        }
        if !(self.updates_per_step >= 0.0 && self.updates_per_step.is_finite()) {
            return fail(format!(
                "updates_per_step = {} must be >= 0",
                self.updates_per_step
            ));
        }
        if self.compute == Compute::Gpu && !cfg!(feature = "gpu") {
            return fail(
                "compute = \"gpu\" needs endonav built with the `gpu` cargo feature".into(),
            );
        }
        Ok(())
    }

    /// Evaluation environments (episodes are spread over them, one thread each).
    pub fn eval_envs(&self) -> usize {
        self.rollout_threads.max(2)
    }

    /// Target entropy: the configured one, or `-action_dim`.
    pub fn target_entropy(&self, action_dim: usize) -> f64 {
        self.target_entropy.unwrap_or(-(action_dim as f64))
    }

    /// Learning rate after `steps` exploration steps (linear decay to `lr * lr_end_factor`).
    pub fn lr_at(&self, steps: u64) -> f64 {
        let frac = (steps as f64 / self.total_steps.max(1) as f64).min(1.0);
        self.lr * (1.0 - frac * (1.0 - self.lr_end_factor))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_fill_missing_keys_and_unknown_keys_fail() {
        let c = SacConfig::from_toml_str("seed = 3\nhidden = [32]", Path::new("t.toml")).unwrap();
        assert_eq!(c.seed, 3);
        assert_eq!(c.hidden, vec![32]);
        assert_eq!(c.batch_size, SacConfig::default().batch_size);
        let err = SacConfig::from_toml_str("sead = 3", Path::new("t.toml")).unwrap_err();
        assert!(
            err.to_string().contains("t.toml") && err.to_string().contains("sead"),
            "{err}"
        );
    }

    #[test]
    fn invalid_values_name_the_field() {
        for (text, field) in [
            ("gamma = 1.5", "gamma"),
            ("batch_size = 0", "batch_size"),
            ("lr = -1.0", "lr"),
        ] {
            let err = SacConfig::from_toml_str(text, Path::new("x.toml")).unwrap_err();
            assert!(err.to_string().contains(field), "{err}");
        }
    }

    #[test]
    fn resolved_toml_round_trips() {
        let c = SacConfig {
            target_entropy: Some(-2.5),
            ..Default::default()
        };
        let back = SacConfig::from_toml_str(&c.to_toml(), Path::new("r.toml")).unwrap();
        assert_eq!(back, c);
    }

    #[test]
    fn lr_decays_linearly() {
        let c = SacConfig {
            lr: 1.0,
            lr_end_factor: 0.25,
            total_steps: 100,
            ..Default::default()
        };
        assert_eq!(c.lr_at(0), 1.0);
        assert!((c.lr_at(50) - 0.625).abs() < 1e-12);
        assert!((c.lr_at(100) - 0.25).abs() < 1e-12);
        assert!((c.lr_at(1000) - 0.25).abs() < 1e-12);
    }
}
