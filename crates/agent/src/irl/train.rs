//! `irl::train`: fit a reward network to demonstrations by maximum-entropy IRL, read top to
//! bottom: the data, the network, one iteration, the loop, the export.
//!
//! One iteration, on a batch of groups (episode contexts):
//! 1. the network scores every state of the batch's trajectories, `r_s = bound·tanh(z_s)`;
//! 2. each trajectory's log-weight `f_j = Σ_{s∈τ_j} r_s/α − λ·|τ_j|`;
//! 3. per group, `log Ẑ_g` and the importance weights `π_j` ([`estimate_group`]);
//! 4. the MaxEnt gradient `∇L = E_{p_θ}[∇f] − E_D[∇f]` per group, with the model expectation
//!    estimated by the importance weights: `∂L/∂f_j = (π_j − [j∈D_g]/n_D)/G`; the backward pass
//!    runs through the surrogate `Σ_s (∂L/∂f_{j(s)}/α)·r_s`, whose gradient in θ is this sum.
//!    The same step is (up to the factor 1/ρ) the gradient of the noise-contrastive loss
//!    `J = −ρ·mean_D log σ(ℓ_j) − (1−ρ)·mean_B log σ(−ℓ_j)`, `ℓ_j = f_j − log Ẑ + log(ρ/(1−ρ))`,
//!    at its optimal offset: the self-consistency equation for `Ẑ` is exactly `∂J/∂log Ẑ = 0`.
//!    So the descended objective is `J` (≥ 0, the loss curve), whose minimiser is the MaxEnt
//!    maximum-likelihood reward as the samples grow (Gutmann & Hyvärinen 2010);
//! 5. one Adam step with coupled L2 weight decay (the penalty `(c/2)·‖θ‖²`).

use std::time::Instant;

use anatomy::Side;
use burn::module::Module;
use burn::optim::decay::WeightDecayConfig;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::activation::tanh;
use burn::tensor::Device;
use env::{DenseLayer, IrlModelInfo, IrlRewardNet, IRL_MODEL_FORMAT, IRL_MODEL_VERSION};
use rand::seq::SliceRandom;
use rand_chacha::ChaCha8Rng;

use super::config::IrlConfig;
use super::estimator::{estimate_group, log_sigmoid};
use crate::error::AgentError;
use crate::nets::Mlp;
use crate::sac::{host, stream_rng, tensor, STREAM_INIT, STREAM_LEARN};

// ---------------------------------------------------------------------------------------------
// Data

/// One trajectory: the feature vectors of the states it visits after each step (the state
/// at reset carries no reward and is left out), row-major `len × dim`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    /// `len × dim` features.
    pub states: Vec<f32>,
    /// Number of states (steps).
    pub len: usize,
}

impl Trajectory {
    /// A trajectory from its states' feature vectors (each of the same length).
    pub fn from_states(states: &[Vec<f32>]) -> Self {
        Trajectory {
            states: states.iter().flatten().copied().collect(),
            len: states.len(),
        }
    }
}

/// The trajectories of one episode context (same start, same task): the demonstrations
/// started there and the fixed sampler's background rollouts from the same start. The
/// MaxEnt distribution is normalised per group, so a demonstration competes only with
/// trajectories of its own episode.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Group {
    /// Demonstrations (at least one).
    pub demos: Vec<Trajectory>,
    /// Background rollouts (at least one).
    pub background: Vec<Trajectory>,
}

/// What `irl::train` learns from.
#[derive(Clone, Debug, PartialEq)]
pub struct IrlData {
    /// Feature length of a state.
    pub dim: usize,
    /// Features the network sees (the others are zeroed after standardising).
    pub input_mask: Vec<bool>,
    /// The groups.
    pub groups: Vec<Group>,
    /// The side a navigation model is for (written into the model).
    pub side: Option<Side>,
    /// What the data is (written into the model's provenance).
    pub source: String,
}

impl IrlData {
    /// Checks shapes; the error says which group and trajectory is wrong.
    pub fn validate(&self) -> Result<(), AgentError> {
        let shape = |m: String| Err(AgentError::Shape(m));
        if self.dim == 0 || self.input_mask.len() != self.dim {
            return shape(format!(
                "feature length {} with an input mask of {}",
                self.dim,
                self.input_mask.len()
            ));
        }
        if self.groups.is_empty() {
            return shape("no groups (no demonstrations)".into());
        }
        for (g, grp) in self.groups.iter().enumerate() {
            if grp.demos.is_empty() || grp.background.is_empty() {
                return shape(format!(
                    "group {g} has {} demonstrations and {} background trajectories; each needs ≥ 1",
                    grp.demos.len(),
                    grp.background.len()
                ));
            }
            for (k, t) in grp.demos.iter().chain(&grp.background).enumerate() {
                if t.len == 0 || t.states.len() != t.len * self.dim {
                    return shape(format!(
                        "group {g}, trajectory {k}: {} values for {} states of {}",
                        t.states.len(),
                        t.len,
                        self.dim
                    ));
                }
                if t.states.iter().any(|v| !v.is_finite()) {
                    return shape(format!("group {g}, trajectory {k}: a non-finite feature"));
                }
            }
        }
        Ok(())
    }

    /// Numbers of demonstrations and background trajectories.
    pub fn counts(&self) -> (usize, usize) {
        self.groups.iter().fold((0, 0), |(d, b), g| {
            (d + g.demos.len(), b + g.background.len())
        })
    }

    fn trajectories(&self) -> impl Iterator<Item = &Trajectory> {
        self.groups
            .iter()
            .flat_map(|g| g.demos.iter().chain(&g.background))
    }

    /// Per-feature mean and 1/standard deviation over every state (demonstrations and
    /// background alike); a constant feature gets the factor 1.
    fn standardisation(&self) -> (Vec<f32>, Vec<f32>) {
        let mut n = 0.0f64;
        let mut sum = vec![0.0f64; self.dim];
        let mut sq = vec![0.0f64; self.dim];
        for t in self.trajectories() {
            for s in t.states.chunks(self.dim) {
                n += 1.0;
                for (k, &v) in s.iter().enumerate() {
                    sum[k] += f64::from(v);
                    sq[k] += f64::from(v) * f64::from(v);
                }
            }
        }
        let mean: Vec<f64> = sum.iter().map(|s| s / n).collect();
        let scale = sq
            .iter()
            .zip(&mean)
            .map(|(q, m)| {
                let var = (q / n - m * m).max(0.0);
                if var.sqrt() > 1e-6 {
                    (1.0 / var.sqrt()) as f32
                } else {
                    1.0
                }
            })
            .collect();
        (mean.iter().map(|&m| m as f32).collect(), scale)
    }
}

// ---------------------------------------------------------------------------------------------
// Results

/// One loss-curve point.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct IterStats {
    /// Iterations done.
    pub iteration: u64,
    /// The loss the iterations descend, per group: the contrastive loss
    /// `−ρ·mean_D log σ(ℓ_j) − (1−ρ)·mean_B log σ(−ℓ_j)`, `ℓ_j = f_j − log Ẑ + log(ρ/(1−ρ))`,
    /// which is ≥ 0 (see the module doc). Mean over the batch's groups.
    pub loss: f64,
    /// The batch's MaxEnt negative log-likelihood per demonstration with the estimated
    /// normaliser, `mean_g[−mean_D f + log Ẑ]` (a diagnostic: it is not the descended loss).
    pub nll: f64,
    /// Mean `r_θ` over the batch's demonstration states.
    pub demo_reward: f64,
    /// Mean `r_θ` over the batch's background states.
    pub background_reward: f64,
    /// Mean effective sample size of the groups' importance weights.
    pub ess: f64,
    /// Mean share of the groups' model mass on their demonstrations.
    pub demo_share: f64,
    /// Seconds since the start of training.
    pub seconds: f64,
}

/// A finished (or stopped) fit.
#[derive(Clone, Debug)]
pub struct IrlOutcome {
    /// The reward network as plain arrays (what `env` evaluates).
    pub net: IrlRewardNet,
    /// The loss curve, one point per `log_every` iterations.
    pub history: Vec<IterStats>,
    /// Iterations done (fewer than configured when the progress callback stopped it).
    pub iterations: u64,
    /// Wall-clock seconds of the fit.
    pub seconds: f64,
}

// ---------------------------------------------------------------------------------------------
// The loop

struct Batch {
    x: Vec<f32>,
    /// Per trajectory: (group slot, is demo, first state, len).
    trajs: Vec<(usize, bool, usize, usize)>,
    groups: usize,
}

fn pick(rng: &mut ChaCha8Rng, n: usize, k: usize) -> Vec<usize> {
    let mut ix: Vec<usize> = (0..n).collect();
    if k == 0 || k >= n {
        return ix;
    }
    ix.shuffle(rng);
    ix.truncate(k);
    ix.sort_unstable();
    ix
}

fn batch(
    data: &IrlData,
    std_states: &[Vec<Vec<f32>>],
    cfg: &IrlConfig,
    rng: &mut ChaCha8Rng,
) -> Batch {
    let mut x = Vec::new();
    let mut trajs = Vec::new();
    let chosen = pick(rng, data.groups.len(), cfg.groups_per_batch);
    for (slot, &g) in chosen.iter().enumerate() {
        let grp = &data.groups[g];
        let nd = grp.demos.len();
        let bg = pick(rng, grp.background.len(), cfg.background_per_group);
        for (k, is_demo) in (0..nd)
            .map(|k| (k, true))
            .chain(bg.iter().map(|&k| (nd + k, false)))
        {
            let s = &std_states[g][k];
            trajs.push((slot, is_demo, x.len() / data.dim, s.len() / data.dim));
            x.extend_from_slice(s);
        }
    }
    Batch {
        x,
        trajs,
        groups: chosen.len(),
    }
}

/// Per-trajectory log-weights `f_j` from per-state rewards.
fn log_weights(r: &[f32], trajs: &[(usize, bool, usize, usize)], cfg: &IrlConfig) -> Vec<f64> {
    trajs
        .iter()
        .map(|&(_, _, first, len)| {
            let sum: f64 = r[first..first + len].iter().map(|&v| f64::from(v)).sum();
            sum / cfg.alpha - cfg.length_penalty * len as f64
        })
        .collect()
}

struct BatchLoss {
    loss: f64,
    nll: f64,
    coef: Vec<f64>,
    ess: f64,
    share: f64,
}

/// The batch's losses and `∂L/∂f_j`; `None` when a group's estimate fails (non-finite values).
fn loss_and_coefficients(
    f: &[f64],
    trajs: &[(usize, bool, usize, usize)],
    groups: usize,
    rho: f64,
) -> Option<BatchLoss> {
    let mut coef = vec![0.0; f.len()];
    let (mut nll, mut loss, mut ess, mut share) = (0.0, 0.0, 0.0, 0.0);
    let mut start = 0;
    for g in 0..groups {
        let end = start + trajs[start..].iter().take_while(|t| t.0 == g).count();
        let idx = start..end;
        let is_demo: Vec<bool> = trajs[idx.clone()].iter().map(|t| t.1).collect();
        let est = estimate_group(&f[idx.clone()], &is_demo, rho)?;
        let nd = is_demo.iter().filter(|&&d| d).count() as f64;
        let demo_mean: f64 = idx
            .clone()
            .filter(|&j| trajs[j].1)
            .map(|j| f[j])
            .sum::<f64>()
            / nd;
        nll += est.log_z - demo_mean;
        // the contrastive loss at c = log Ẑ (see `IterStats::loss`)
        let (ln_rb, rho_n, beta_n) = (
            (rho / (1.0 - rho)).ln(),
            rho / nd,
            (1.0 - rho) / (is_demo.len() as f64 - nd),
        );
        for j in idx.clone() {
            let l = f[j] - est.log_z + ln_rb;
            loss += if trajs[j].1 {
                -rho_n * log_sigmoid(l)
            } else {
                -beta_n * log_sigmoid(-l)
            };
        }
        ess += est.ess;
        share += est.demo_share;
        for (k, j) in idx.enumerate() {
            let d = if trajs[j].1 { 1.0 / nd } else { 0.0 };
            coef[j] = (est.weights[k] - d) / groups as f64;
        }
        start = end;
    }
    let n = groups as f64;
    Some(BatchLoss {
        loss: loss / n,
        nll: nll / n,
        coef,
        ess: ess / n,
        share: share / n,
    })
}

/// Fit a reward network to `data` with `config`. `progress` is called every
/// `config.log_every` iterations and after the last one; returning `false` stops the fit
/// there (the model so far is returned).
pub fn train(
    data: &IrlData,
    config: &IrlConfig,
    progress: &mut dyn FnMut(&IterStats) -> bool,
) -> Result<IrlOutcome, AgentError> {
    data.validate()?;
    config.validate(std::path::Path::new("<irl config>"))?;
    let start = Instant::now();
    let dim = data.dim;
    let (mean, scale) = data.standardisation();
    let standardise = |t: &Trajectory| -> Vec<f32> {
        t.states
            .iter()
            .enumerate()
            .map(|(i, &v)| {
                let k = i % dim;
                if data.input_mask[k] {
                    (v - mean[k]) * scale[k]
                } else {
                    0.0
                }
            })
            .collect()
    };
    let std_states: Vec<Vec<Vec<f32>>> = data
        .groups
        .iter()
        .map(|g| {
            g.demos
                .iter()
                .chain(&g.background)
                .map(standardise)
                .collect()
        })
        .collect();

    let device = Device::flex().autodiff();
    let mut init = stream_rng(config.seed, STREAM_INIT);
    let mut mlp = Mlp::new(&mut init, dim, &config.hidden, 1, &device);
    let mut opt: ModuleOptimizer = AdamConfig::new()
        .with_weight_decay(Some(WeightDecayConfig::new(config.weight_decay as f32)))
        .init();
    let mut rng = stream_rng(config.seed, STREAM_LEARN);
    let bound = config.output_bound as f32;
    let mut history = Vec::new();
    let mut done = 0;
    for it in 1..=config.iterations {
        // 1. score the batch's states
        let b = batch(data, &std_states, config, &mut rng);
        let n = b.x.len() / dim;
        let x = tensor(b.x, [n, dim], &device);
        let r = tanh(mlp.forward(x)).mul_scalar(bound).reshape([n]);
        let r_host = host(r.clone());
        // 2.–3. log-weights, per-group estimates, ∂L/∂f
        let f = log_weights(&r_host, &b.trajs, config);
        let BatchLoss {
            loss,
            nll,
            coef,
            ess,
            share,
        } = loss_and_coefficients(&f, &b.trajs, b.groups, config.demo_mixture_weight).ok_or_else(
            || AgentError::Shape(format!("iteration {it}: the reward became non-finite")),
        )?;
        // 4. surrogate whose gradient is the MaxEnt gradient
        let mut g = vec![0.0f32; n];
        let (mut rd, mut nd, mut rb, mut nb) = (0.0, 0usize, 0.0, 0usize);
        for (j, &(_, is_demo, first, len)) in b.trajs.iter().enumerate() {
            let c = (coef[j] / config.alpha) as f32;
            g[first..first + len].fill(c);
            let s: f64 = r_host[first..first + len]
                .iter()
                .map(|&v| f64::from(v))
                .sum();
            if is_demo {
                rd += s;
                nd += len;
            } else {
                rb += s;
                nb += len;
            }
        }
        let surrogate = (r * tensor(g, [n], &device)).sum();
        // 5. one Adam step
        let mut grads = surrogate.backward();
        let grads = GradientsParams::from_module(&mut grads, &mlp);
        mlp = opt.step(config.lr, mlp, grads);
        done = it;
        if it == 1 || it % config.log_every == 0 || it == config.iterations {
            let s = IterStats {
                iteration: it,
                loss,
                nll,
                demo_reward: rd / nd.max(1) as f64,
                background_reward: rb / nb.max(1) as f64,
                ess,
                demo_share: share,
                seconds: start.elapsed().as_secs_f64(),
            };
            let go_on = progress(&s);
            history.push(s);
            if !go_on {
                break;
            }
        }
    }
    let (d, bg) = data.counts();
    let net = export(
        &mlp.valid(),
        data,
        mean,
        scale,
        config,
        IrlModelInfo {
            trained_on: data.source.clone(),
            demonstrations: d,
            background: bg,
            iterations: done,
            alpha: config.alpha,
            config: config.to_toml(),
        },
    );
    Ok(IrlOutcome {
        net,
        history,
        iterations: done,
        seconds: start.elapsed().as_secs_f64(),
    })
}

// ---------------------------------------------------------------------------------------------
// Export

fn export(
    mlp: &Mlp,
    data: &IrlData,
    mean: Vec<f32>,
    scale: Vec<f32>,
    config: &IrlConfig,
    info: IrlModelInfo,
) -> IrlRewardNet {
    let layers = mlp
        .layers
        .iter()
        .map(|l| {
            let [inputs, outputs] = l.weight.dims();
            DenseLayer {
                inputs,
                outputs,
                weight: host(l.weight.val()),
                bias: l
                    .bias
                    .as_ref()
                    .map_or_else(|| vec![0.0; outputs], |b| host(b.val())),
            }
        })
        .collect();
    IrlRewardNet {
        format: IRL_MODEL_FORMAT.into(),
        version: IRL_MODEL_VERSION,
        side: data.side,
        input_len: data.dim,
        input_mean: mean,
        input_scale: scale,
        input_mask: data.input_mask.clone(),
        layers,
        output_bound: config.output_bound as f32,
        info,
    }
}

/// The MaxEnt negative log-likelihood per demonstration of `net` on all of `data` (every
/// group, every background trajectory), as the trainer defines it; `None` when a group's
/// estimate fails. For held-out demonstrations with their own background this is the
/// held-out loss.
pub fn nll(net: &IrlRewardNet, data: &IrlData, config: &IrlConfig) -> Option<f64> {
    let mut total = 0.0;
    for grp in &data.groups {
        let mut f = Vec::new();
        let mut is_demo = Vec::new();
        for (t, d) in grp
            .demos
            .iter()
            .map(|t| (t, true))
            .chain(grp.background.iter().map(|t| (t, false)))
        {
            let sum: f64 = t
                .states
                .chunks(data.dim)
                .map(|s| f64::from(net.forward(s)))
                .sum();
            f.push(sum / config.alpha - config.length_penalty * t.len as f64);
            is_demo.push(d);
        }
        let est = estimate_group(&f, &is_demo, config.demo_mixture_weight)?;
        let nd = grp.demos.len() as f64;
        total += est.log_z - f[..grp.demos.len()].iter().sum::<f64>() / nd;
    }
    Some(total / data.groups.len() as f64)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    #[test]
    fn the_exported_network_is_the_trained_one() {
        // burn's forward on standardised, masked inputs and env's plain forward agree.
        let device = Device::flex();
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let mlp = Mlp::new(&mut rng, 5, &[7, 6, 4], 1, &device);
        let mean = vec![0.1, -0.2, 0.3, 0.0, 1.0];
        let scale = vec![2.0, 0.5, 1.0, 3.0, 1.0];
        let data = IrlData {
            dim: 5,
            input_mask: vec![true, true, false, true, true],
            groups: Vec::new(),
            side: Some(Side::Left),
            source: "test".into(),
        };
        let cfg = IrlConfig {
            output_bound: 2.5,
            ..IrlConfig::default()
        };
        let net = export(
            &mlp,
            &data,
            mean.clone(),
            scale.clone(),
            &cfg,
            IrlModelInfo::default(),
        );
        net.validate(std::path::Path::new("t")).unwrap();
        assert_eq!(net.side, Some(Side::Left));
        for _ in 0..20 {
            let x: Vec<f32> = (0..5).map(|_| rng.random_range(-2.0..2.0)).collect();
            let xs: Vec<f32> = (0..5)
                .map(|k| {
                    if data.input_mask[k] {
                        (x[k] - mean[k]) * scale[k]
                    } else {
                        0.0
                    }
                })
                .collect();
            let t = tanh(mlp.forward(tensor(xs, [1, 5], &device))).mul_scalar(2.5);
            let want = host(t)[0];
            let got = net.forward(&x);
            assert!((want - got).abs() < 1e-5, "{want} vs {got}");
        }
    }

    #[test]
    fn bad_data_is_refused_with_its_place() {
        let t = Trajectory::from_states(&[vec![0.0, 1.0], vec![1.0, 0.0]]);
        let mut data = IrlData {
            dim: 2,
            input_mask: vec![true; 2],
            groups: vec![Group {
                demos: vec![t.clone()],
                background: vec![],
            }],
            side: None,
            source: String::new(),
        };
        let msg = data.validate().unwrap_err().to_string();
        assert!(msg.contains("group 0"), "{msg}");
        data.groups[0].background.push(Trajectory {
            states: vec![0.0; 3],
            len: 2,
        });
        assert!(data
            .validate()
            .unwrap_err()
            .to_string()
            .contains("trajectory 1"));
        data.groups[0].background[0] = t;
        data.validate().unwrap();
        assert_eq!(data.counts(), (1, 1));
    }
}
