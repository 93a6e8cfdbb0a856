//! Hyperparameters of an IRL run: one serde struct, loaded from a TOML file under `configs/`
//! (`irl.toml`: the fast CPU preset and the defaults; `irl-paper.toml`: the paper's
//! settings), saved resolved next to the trained model.

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::error::AgentError;

/// Maximum-entropy IRL: every knob of a reward-network fit (see `irl/mod.rs` for the method).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct IrlConfig {
    /// Seed of everything random (network initialisation, batches, background rollouts).
    /// Default 0.
    pub seed: u64,
    /// Gradient iterations (Adam steps). Default 1_500 (the fast CPU preset; the paper: 1e6).
    pub iterations: u64,
    /// Adam learning rate. Default 1e-3 (the paper: 1e-2).
    pub lr: f64,
    /// Temperature α of the MaxEnt distribution `p(τ) ∝ q(τ)·exp(Σ_t r_θ(o_t)/α − λ·|τ|)`
    /// (the paper's "entropy regularisation α = 0.1"). Default 0.1.
    pub alpha: f64,
    /// Length penalty λ per step in the same exponent (the paper's 0.01). Default 0.01.
    pub length_penalty: f64,
    /// Hidden widths of the reward network; with the output layer the network has
    /// `hidden.len() + 1` fully connected layers (the paper: 4). Default [64, 64, 64].
    pub hidden: Vec<usize>,
    /// Output bound: `r_θ = bound·tanh(z)`, so `|r_θ| < bound` whatever the weights.
    /// Default 1.
    pub output_bound: f64,
    /// L2 penalty `(c/2)·‖θ‖²` on every weight and bias, added to the objective (Adam's
    /// coupled weight decay). Default 1e-4.
    pub weight_decay: f64,
    /// Share ρ of the demonstrator in the importance-sampling mixture `ρ·p_θ + (1−ρ)·q`
    /// (any value in (0, 1) gives a consistent estimate; ½ balances both strata). Default 0.5.
    pub demo_mixture_weight: f64,
    /// Groups (episode contexts) per iteration; 0 = all. Default 8.
    pub groups_per_batch: usize,
    /// Background trajectories per group and iteration, drawn without replacement; 0 = all.
    /// Default 0.
    pub background_per_group: usize,
    /// Record a loss-curve point every this many iterations (and after the first and the
    /// last). Default 10.
    pub log_every: u64,
    /// The navigation task's background sampler (ignored by other tasks).
    pub sampler: SamplerConfig,
}

/// The fixed background sampler of the navigation task: for every demonstration, rollouts
/// of these controllers from the demonstration's own episode start (same case, side,
/// target, initial rotations and scaling).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SamplerConfig {
    /// Uniform random-action rollouts per demonstration. Default 2.
    pub random: usize,
    /// Push-only rollouts per demonstration (deterministic, so 0 or 1). Default 1.
    pub push: usize,
    /// Standard deviations of the Gaussian noise added to the expert's actions (then
    /// clipped to [−1, 1]) for the perturbed-expert rollouts. Default [0.5, 1.0].
    pub perturbed_noise: Vec<f64>,
    /// Perturbed-expert rollouts per noise level and demonstration. Default 3.
    pub perturbed_per_noise: usize,
    /// Hide the previous-action slots (26–29) of the observation from the reward network.
    /// Default true: the scripted expert saturates its actions and random actions are
    /// uniform, so those four numbers alone tell them apart; a reward that keys on them
    /// rewards "saturate the controls", not where the devices are.
    pub mask_previous_action: bool,
}

impl Default for SamplerConfig {
    fn default() -> Self {
        SamplerConfig {
            random: 2,
            push: 1,
            perturbed_noise: vec![0.5, 1.0],
            perturbed_per_noise: 3,
            mask_previous_action: true,
        }
    }
}

impl Default for IrlConfig {
    fn default() -> Self {
        IrlConfig {
            seed: 0,
            iterations: 1_500,
            lr: 1e-3,
            alpha: 0.1,
            length_penalty: 0.01,
            hidden: vec![64, 64, 64],
            output_bound: 1.0,
            weight_decay: 1e-4,
            demo_mixture_weight: 0.5,
            groups_per_batch: 8,
            background_per_group: 0,
            log_every: 10,
            sampler: SamplerConfig::default(),
        }
    }
}

impl IrlConfig {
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
        if self.iterations == 0 {
            return fail("iterations must be at least 1".into());
        }
        if self.log_every == 0 {
            return fail("log_every must be at least 1".into());
        }
        if self.hidden.contains(&0) {
            return fail("hidden layer widths must be at least 1".into());
        }
        for (name, v) in [
            ("lr", self.lr),
            ("alpha", self.alpha),
            ("output_bound", self.output_bound),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return fail(format!("{name} = {v} must be a positive number"));
            }
        }
        for (name, v) in [
            ("length_penalty", self.length_penalty),
            ("weight_decay", self.weight_decay),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return fail(format!("{name} = {v} must be a number >= 0"));
            }
        }
        if !(self.demo_mixture_weight > 0.0 && self.demo_mixture_weight < 1.0) {
            return fail(format!(
                "demo_mixture_weight = {} must lie strictly between 0 and 1",
                self.demo_mixture_weight
            ));
        }
        let s = &self.sampler;
        if s.push > 1 {
            return fail(
                "sampler.push must be 0 or 1 (push-only rollouts are deterministic)".into(),
            );
        }
        if let Some(v) = s
            .perturbed_noise
            .iter()
            .find(|v| !(**v > 0.0 && v.is_finite()))
        {
            return fail(format!(
                "sampler.perturbed_noise holds {v}: each must be > 0"
            ));
        }
        if s.random + s.push + s.perturbed_noise.len() * s.perturbed_per_noise == 0 {
            return fail("the sampler makes no background rollouts (set sampler.random, sampler.push or sampler.perturbed_*)".into());
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_validate_and_round_trip() {
        let c = IrlConfig::default();
        c.validate(Path::new("d")).unwrap();
        let back = IrlConfig::from_toml_str(&c.to_toml(), Path::new("r.toml")).unwrap();
        assert_eq!(back, c);
        let partial =
            IrlConfig::from_toml_str("iterations = 5\n[sampler]\nrandom = 0\n", Path::new("p"))
                .unwrap();
        assert_eq!(partial.iterations, 5);
        assert_eq!(partial.sampler.random, 0);
        assert_eq!(partial.sampler.push, 1);
    }

    #[test]
    fn bad_values_name_the_field() {
        for (text, field) in [
            ("alpha = 0.0", "alpha"),
            ("demo_mixture_weight = 1.0", "demo_mixture_weight"),
            ("hidden = [4, 0]", "hidden"),
            ("[sampler]\npush = 2", "sampler.push"),
            ("[sampler]\nperturbed_noise = [-1.0]", "perturbed_noise"),
            (
                "[sampler]\nrandom = 0\npush = 0\nperturbed_per_noise = 0",
                "no background",
            ),
            ("iteratons = 3", "iteratons"),
        ] {
            let err = IrlConfig::from_toml_str(text, Path::new("x.toml")).unwrap_err();
            assert!(err.to_string().contains(field), "{text}: {err}");
        }
    }
}
