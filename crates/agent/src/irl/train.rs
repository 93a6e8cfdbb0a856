//! `irl::train`: fit a reward network to demonstrations by maximum-entropy IRL, read top to
//! bottom: the data, the network, one iteration, the loop, the export.
//!
//! One iteration, on a batch of groups (episode contexts):
//! 1. the network scores every state of the batch's trajectories, `r_s = bound·tanh(z_s)`;
//! 2. each trajectory's log-weight over the common horizon `H` ([`IrlData::horizon`]):
//!    `f_j = (Σ_{s∈τ_j} r_s + (H − |τ_j|)·r_{last(τ_j)})/α − λ·|τ_j|`: an episode that ended
//!    after `|τ_j| < H` steps (success, a vessel end) stays in its final state, absorbing, for
//!    the rest of the horizon, and the length penalty counts the steps actually taken. Every
//!    trajectory of a group is then scored over the same `H` states, so a constant added to
//!    `r` adds the same `H/α` to every `f_j` and cancels in the normalised weights: length
//!    alone no longer tells a short demonstration from a long rollout (the absorbing-state
//!    treatment of Kostrikov et al. 2019, "Discriminator-Actor-Critic");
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
    /// The common horizon `H`, in states (steps): every trajectory is scored over `H` states,
    /// one that ended sooner holding its final state for the remaining `H − len` (absorbing;
    /// see the module doc). At least the longest trajectory; for the navigation task the
    /// task's `max_steps`.
    pub horizon: usize,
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
        if let Some((g, k, len)) = self.groups.iter().enumerate().find_map(|(g, grp)| {
            grp.demos
                .iter()
                .chain(&grp.background)
                .enumerate()
                .find(|(_, t)| t.len > self.horizon)
                .map(|(k, t)| (g, k, t.len))
        }) {
            return shape(format!(
                "group {g}, trajectory {k}: {len} states, beyond the horizon of {} steps",
                self.horizon
            ));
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

/// One trajectory's log-weight over the horizon: `(Σ_t r_t + (H − len)·r_last)/α − λ·len`,
/// `r` its states' rewards (`len = r.len()` steps taken, `1 ≤ len ≤ H`): an ended
/// trajectory holds its final state for the rest of the horizon, and the length penalty λ
/// counts the steps taken (the paper's 0.01 per step; the held state takes no step).
pub fn trajectory_log_weight(
    r: impl ExactSizeIterator<Item = f64>,
    horizon: usize,
    alpha: f64,
    length_penalty: f64,
) -> f64 {
    let len = r.len();
    let (mut sum, mut last) = (0.0, 0.0);
    for v in r {
        sum += v;
        last = v;
    }
    let held = horizon.saturating_sub(len) as f64;
    (sum + held * last) / alpha - length_penalty * len as f64
}

/// Per-trajectory log-weights `f_j` from per-state rewards.
fn log_weights(
    r: &[f32],
    trajs: &[(usize, bool, usize, usize)],
    horizon: usize,
    cfg: &IrlConfig,
) -> Vec<f64> {
    trajs
        .iter()
        .map(|&(_, _, first, len)| {
            trajectory_log_weight(
                r[first..first + len].iter().map(|&v| f64::from(v)),
                horizon,
                cfg.alpha,
                cfg.length_penalty,
            )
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
        let f = log_weights(&r_host, &b.trajs, data.horizon, config);
        let BatchLoss {
            loss,
            nll,
            coef,
            ess,
            share,
        } = loss_and_coefficients(&f, &b.trajs, b.groups, config.demo_mixture_weight).ok_or_else(
            || AgentError::Shape(format!("iteration {it}: the reward became non-finite")),
        )?;
        // 4. surrogate whose gradient is the MaxEnt gradient (the final state of an ended
        //    trajectory counts once per held step, as in `f`)
        let mut g = vec![0.0f32; n];
        let (mut rd, mut nd, mut rb, mut nb) = (0.0, 0usize, 0.0, 0usize);
        for (j, &(_, is_demo, first, len)) in b.trajs.iter().enumerate() {
            let c = coef[j] / config.alpha;
            g[first..first + len].fill(c as f32);
            g[first + len - 1] = (c * (1 + data.horizon - len) as f64) as f32;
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
            let r: Vec<f64> = t
                .states
                .chunks(data.dim)
                .map(|s| f64::from(net.forward(s)))
                .collect();
            f.push(trajectory_log_weight(
                r.into_iter(),
                data.horizon,
                config.alpha,
                config.length_penalty,
            ));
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
            horizon: 1,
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
    fn a_constant_reward_cancels_whatever_the_lengths() {
        // Trajectories of 3 and 7 steps on a horizon of 7: with r ≡ c the log-weights differ
        // by the length penalty alone (−λ·Δlen), for any c; the held final state counts once
        // per remaining step.
        let (h, alpha, lambda) = (7, 0.1, 0.01);
        for c in [-0.9, 0.0, 0.4] {
            let short = trajectory_log_weight(std::iter::repeat_n(c, 3), h, alpha, lambda);
            let long = trajectory_log_weight(std::iter::repeat_n(c, 7), h, alpha, lambda);
            assert!(
                (short - long - lambda * 4.0).abs() < 1e-9,
                "c {c}: {short} vs {long}"
            );
        }
        let f = trajectory_log_weight([0.1, -0.2, 0.5].into_iter(), 5, 0.5, 0.01);
        let want = (0.1 - 0.2 + 0.5 * 3.0) / 0.5 - 0.01 * 3.0;
        assert!((f - want).abs() < 1e-12, "{f} vs {want}");
    }

    #[test]
    fn length_alone_does_not_separate() {
        // Demonstrations and background visit the same 3 one-hot states uniformly at random;
        // only their lengths differ (demonstrations end after 4 steps, background runs the
        // horizon of 20). There is nothing to learn: the fit must leave the reward flat and
        // the model's mass on the demonstrations near its share at the start. Scoring each
        // trajectory on its own states only (no held final state), a constant negative
        // reward favours the short demonstrations: a constant shift of −1 alone gives them
        // most of the mass (> 80 %, checked below with the unpadded weights).
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let mut traj = |len: usize| {
            let states: Vec<Vec<f32>> = (0..len)
                .map(|_| {
                    let mut v = vec![0.0; 3];
                    v[rng.random_range(0..3usize)] = 1.0;
                    v
                })
                .collect();
            Trajectory::from_states(&states)
        };
        let groups = (0..24)
            .map(|_| Group {
                demos: (0..4).map(|_| traj(4)).collect(),
                background: (0..8).map(|_| traj(20)).collect(),
            })
            .collect();
        let data = IrlData {
            dim: 3,
            horizon: 20,
            input_mask: vec![true; 3],
            groups,
            side: None,
            source: "length test".into(),
        };
        let cfg = IrlConfig {
            iterations: 200,
            lr: 3e-3,
            alpha: 1.0,
            hidden: vec![8, 8],
            output_bound: 2.0,
            log_every: 50,
            ..IrlConfig::default()
        };
        let out = train(&data, &cfg, &mut |_| true).unwrap();
        let r: Vec<f64> = (0..3)
            .map(|k| {
                let mut v = vec![0.0; 3];
                v[k] = 1.0;
                f64::from(out.net.forward(&v))
            })
            .collect();
        let (first, last) = (&out.history[0], out.history.last().unwrap());
        let spread =
            r.iter().copied().fold(f64::MIN, f64::max) - r.iter().copied().fold(f64::MAX, f64::min);
        assert!(spread < 0.3, "rewards {r:?} from length alone");
        assert!(
            last.demo_share < first.demo_share + 0.2 && last.demo_share < 0.8,
            "the demonstrations took the mass: {} -> {}",
            first.demo_share,
            last.demo_share
        );
        // The unpadded weights on the fitted reward: a constant shift would separate them.
        let unpadded = |shift: f64| {
            let mut share = 0.0;
            for g in &data.groups {
                let f: Vec<f64> = g
                    .demos
                    .iter()
                    .chain(&g.background)
                    .map(|t| {
                        let rs = t
                            .states
                            .chunks(3)
                            .map(|s| f64::from(out.net.forward(s)) + shift);
                        trajectory_log_weight(rs.clone(), t.len, cfg.alpha, cfg.length_penalty)
                    })
                    .collect();
                let is_demo: Vec<bool> = (0..f.len()).map(|j| j < g.demos.len()).collect();
                share += estimate_group(&f, &is_demo, 0.5).unwrap().demo_share;
            }
            share / data.groups.len() as f64
        };
        assert!(
            unpadded(-1.0) > 0.8,
            "without the held state, a constant −1 gives the demonstrations {}",
            unpadded(-1.0)
        );
    }

    #[test]
    fn bad_data_is_refused_with_its_place() {
        let t = Trajectory::from_states(&[vec![0.0, 1.0], vec![1.0, 0.0]]);
        let mut data = IrlData {
            dim: 2,
            horizon: 2,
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
        data.groups[0].background[0] = t.clone();
        data.validate().unwrap();
        data.groups[0].background.push(Trajectory::from_states(&[
            vec![0.0; 2],
            vec![0.0; 2],
            vec![0.0; 2],
        ]));
        assert!(data
            .validate()
            .unwrap_err()
            .to_string()
            .contains("beyond the horizon of 2"));
        data.groups[0].background.pop();
        assert_eq!(data.counts(), (1, 1));
    }
}
