//! Soft Actor-Critic (Haarnoja et al. 2018, with automatic temperature) on sequences, read top
//! to bottom: devices, the squashed Gaussian, the loss terms, then one gradient update.
//! The training loop that calls [`Learner::update`] is in `train.rs`; the LSTM embedders of an
//! update (burn operations or the fused kernel) in `embedder.rs`. About 400 lines of code; the
//! rest of the file is the tests of the loss terms and of the update.
//!
//! One update, on a batch of windows from the replay (see `replay.rs`):
//!
//! 1. The policy LSTM and both critic LSTMs run over every window's observations (with
//!    gradients); the target critics' LSTMs run over the same observations (without).
//! 2. TD target `y_t = r_t + γ·(1 − d_t)·(min_i Q̄_i(h̄_{t+1}, a'_{t+1}) − α·log π(a'_{t+1}))`,
//!    with `a' ~ π` from the same policy pass (detached). Only termination (`d_t = 1`) stops
//!    bootstrapping; a truncated episode is bootstrapped from its final observation.
//! 3. Critic loss `Σ_i mean_masked (Q_i(h_t, a_t) − y_t)²` (CleanRL's sum of two MSEs).
//! 4. Policy loss `mean_masked (α·log π(ã_t) − min_i Q_i(sg(h_t), ã_t))` where `ã_t ~ π` is
//!    reparameterised, and the critics' heads are frozen copies: the policy loss moves only the
//!    policy (its LSTM included), the TD loss only the critics (their LSTMs included).
//! 5. One backward pass over the sum of both losses (their parameter sets are disjoint), one
//!    Adam step for the policy and one for the critics, then Polyak targets.
//! 6. Temperature: `log α` takes an Adam step on `−α·mean_masked(log π + H̄)` (H̄ = target
//!    entropy), using this update's log-probabilities.
//!
//! Both losses use the networks as they were before this update (as in SpinningUp's SAC);
//! CleanRL updates the critics first. The difference is one step of lag and lets one backward
//! pass serve both losses.

use burn::module::Module;
use burn::optim::{AdamConfig, GradientsParams, ModuleOptimizer};
use burn::tensor::activation::{relu, tanh};
use burn::tensor::{Device, Tensor, TensorData};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::config::{Compute, SacConfig};
use crate::embedder::Embedder;
use crate::error::AgentError;
use crate::nets::{Actor, Critics, Mlp, NetSizes};
use crate::policy::PolicySnapshot;
use crate::replay::{Replay, SequenceBatch, Windows};

// ---------------------------------------------------------------------------------------------
// Devices

/// The autodiff device for a compute choice: burn's `flex` CPU backend, or `wgpu` with the
/// `gpu` feature.
pub fn device(compute: Compute) -> Result<Device, AgentError> {
    match compute {
        Compute::Cpu => Ok(Device::flex().autodiff()),
        #[cfg(feature = "gpu")]
        Compute::Gpu => Ok(Device::wgpu(burn::tensor::DeviceKind::DefaultDevice).autodiff()),
        #[cfg(not(feature = "gpu"))]
        Compute::Gpu => Err(AgentError::Config {
            path: "<config>".into(),
            problem: "compute = \"gpu\" needs the `gpu` cargo feature".into(),
        }),
    }
}

/// A rank-N tensor from host values.
pub fn tensor<const D: usize>(values: Vec<f32>, shape: [usize; D], device: &Device) -> Tensor<D> {
    Tensor::from_data(TensorData::new(values, shape), device)
}

/// Host copy of a tensor's values (row-major).
pub fn host<const D: usize>(t: Tensor<D>) -> Vec<f32> {
    t.into_data()
        .convert::<f32>()
        .try_into_vec::<f32>()
        .unwrap_or_default()
}

// ---------------------------------------------------------------------------------------------
// The tanh-squashed Gaussian

/// `softplus(x) = log(1 + eˣ)`, computed as `relu(x) + log1p(e^{−|x|})` (no overflow).
pub fn softplus<const D: usize>(x: Tensor<D>) -> Tensor<D> {
    relu(x.clone()) + x.abs().neg().exp().log1p()
}

/// Samples `a = tanh(u)`, `u = μ + σ·ε`, and returns `(a, log π(a))` with the change of
/// variables `log π(a) = Σ_d [log N(u; μ, σ) − log(1 − tanh²u)]`, where
/// `log(1 − tanh²u) = 2·(log 2 − u − softplus(−2u))` (exact and stable for large |u|).
///
/// `mean`, `log_std`, `eps`: `[batch, time, action_dim]`; returns `[batch, time, action_dim]`
/// and `[batch, time]`.
pub fn squashed_gaussian(
    mean: Tensor<3>,
    log_std: Tensor<3>,
    eps: Tensor<3>,
) -> (Tensor<3>, Tensor<2>) {
    let [b, t, _] = mean.dims();
    let u = mean + log_std.clone().exp() * eps.clone();
    let log_normal =
        eps.square().mul_scalar(-0.5) - log_std - 0.5 * (2.0 * std::f32::consts::PI).ln();
    let log_jac = (u.clone().neg() - softplus(u.clone().mul_scalar(-2.0)))
        .add_scalar(std::f32::consts::LN_2)
        .mul_scalar(2.0);
    let logp = (log_normal - log_jac).sum_dim(2).reshape([b, t]);
    (tanh(u), logp)
}

// ---------------------------------------------------------------------------------------------
// Loss terms (each a small function so tests can check them against hand-computed values)

/// `Σ(mask·x) / Σ mask` — the mean over trained steps.
pub fn masked_mean(x: Tensor<2>, mask: Tensor<2>) -> Tensor<1> {
    let n = mask.clone().sum();
    (x * mask).sum() / n
}

/// TD target `r + γ·not_done·(q_next − α·logp_next)`, all `[batch, time]`; detached.
pub fn td_target(
    reward: Tensor<2>,
    not_done: Tensor<2>,
    q_next: Tensor<2>,
    logp_next: Tensor<2>,
    alpha: f32,
    gamma: f32,
) -> Tensor<2> {
    (reward + not_done.mul_scalar(gamma) * (q_next - logp_next.mul_scalar(alpha))).detach()
}

/// One critic's loss `mean_masked (q − y)²`.
pub fn critic_loss(q: Tensor<2>, y: Tensor<2>, mask: Tensor<2>) -> Tensor<1> {
    masked_mean((q - y).square(), mask)
}

/// Policy loss `mean_masked (α·logp − q_pi)`, `q_pi = min(Q1, Q2)` at the policy's actions.
pub fn actor_loss(logp: Tensor<2>, q_pi: Tensor<2>, mask: Tensor<2>, alpha: f32) -> Tensor<1> {
    masked_mean(logp.mul_scalar(alpha) - q_pi, mask)
}

/// Gradient of the temperature loss `−α·mean(logp + H̄)` with respect to `log α`
/// (`mean_logp` is the masked mean of `log π`).
pub fn alpha_loss_grad(log_alpha: f64, mean_logp: f64, target_entropy: f64) -> f64 {
    -log_alpha.exp() * (mean_logp + target_entropy)
}

/// Adam on one scalar (the temperature's `log α`), with its state.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ScalarAdam {
    /// First moment.
    pub m: f64,
    /// Second moment.
    pub v: f64,
    /// Steps taken.
    pub t: u64,
}

impl ScalarAdam {
    /// Returns the parameter after one step on gradient `g` (β = 0.9, 0.999).
    pub fn step(&mut self, param: f64, g: f64, lr: f64, eps: f64) -> f64 {
        let (b1, b2) = (0.9, 0.999);
        self.t += 1;
        self.m = b1 * self.m + (1.0 - b1) * g;
        self.v = b2 * self.v + (1.0 - b2) * g * g;
        let mh = self.m / (1.0 - b1.powi(self.t as i32));
        let vh = self.v / (1.0 - b2.powi(self.t as i32));
        param - lr * mh / (vh.sqrt() + eps)
    }
}

// ---------------------------------------------------------------------------------------------
// The learner

/// Figures of one update, for the progress log (`/`-namespaced names in `progress.csv`).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct UpdateStats {
    /// `loss/q1`.
    pub q1_loss: f64,
    /// `loss/q2`.
    pub q2_loss: f64,
    /// `loss/policy`.
    pub actor_loss: f64,
    /// `alpha`: the temperature used in this update.
    pub alpha: f64,
    /// `policy/entropy`: −mean log π over trained steps.
    pub entropy: f64,
    /// `q/mean`: mean Q1 over trained steps.
    pub q_mean: f64,
}

/// Everything that changes during learning: networks, optimisers, temperature, sampling RNG.
pub struct Learner {
    /// The run's configuration.
    pub config: SacConfig,
    /// Network sizes.
    pub sizes: NetSizes,
    /// The tensors' device.
    pub device: Device,
    /// The policy.
    pub actor: Actor,
    /// The twin critics.
    pub critics: Critics,
    /// Their Polyak-averaged targets.
    pub target: Critics,
    /// Adam for the policy.
    pub actor_opt: ModuleOptimizer,
    /// Adam for both critics.
    pub critic_opt: ModuleOptimizer,
    /// `log α`.
    pub log_alpha: f64,
    /// Adam state of `log α`.
    pub alpha_opt: ScalarAdam,
    /// Replay sampling and policy noise.
    pub rng: ChaCha8Rng,
    /// Updates done.
    pub updates: u64,
}

/// The RNG stream of one purpose, derived from the run seed.
pub fn stream_rng(seed: u64, stream: u64) -> ChaCha8Rng {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    rng.set_stream(stream);
    rng
}

/// RNG streams: network initialisation.
pub const STREAM_INIT: u64 = 1;
/// RNG streams: replay sampling and policy noise in updates.
pub const STREAM_LEARN: u64 = 2;
/// RNG streams: exploration noise and heatup actions of training environment i is stream
/// `STREAM_ACT_BASE + i`.
pub const STREAM_ACT_BASE: u64 = 1 << 16;
/// RNG streams: episode seeds of training environment i is stream `STREAM_EPISODES_BASE + i`.
pub const STREAM_EPISODES_BASE: u64 = 2 << 16;

fn adam(config: &SacConfig) -> ModuleOptimizer {
    AdamConfig::new()
        .with_epsilon(config.adam_eps as f32)
        .init()
}

impl Learner {
    /// Fresh networks for a task with the given sizes, seeded from `config.seed`.
    pub fn new(config: &SacConfig, obs_dim: usize, action_dim: usize) -> Result<Self, AgentError> {
        let device = device(config.compute)?;
        let sizes = NetSizes {
            obs_dim,
            action_dim,
            lstm_units: config.lstm_units,
            hidden: config.hidden.clone(),
        };
        let mut init = stream_rng(config.seed, STREAM_INIT);
        let actor = Actor::new(&mut init, &sizes, &device);
        let critics = Critics::new(&mut init, &sizes, &device);
        let target = critics.clone().no_grad();
        Ok(Self {
            config: config.clone(),
            sizes,
            device,
            actor,
            critics,
            target,
            actor_opt: adam(config),
            critic_opt: adam(config),
            log_alpha: config.init_alpha.ln(),
            alpha_opt: ScalarAdam::default(),
            rng: stream_rng(config.seed, STREAM_LEARN),
            updates: 0,
        })
    }

    /// How the replay cuts windows for this configuration.
    pub fn windows(&self) -> Windows {
        if self.config.whole_episodes {
            Windows::WholeEpisodes
        } else {
            Windows::Sequences {
                burn_in: self.config.burn_in_steps,
                train: self.config.sequence_steps,
            }
        }
    }

    /// The policy as a host copy for acting.
    pub fn snapshot(&self) -> PolicySnapshot {
        PolicySnapshot::from_actor(&self.actor.valid())
    }

    /// Current temperature α.
    pub fn alpha(&self) -> f64 {
        self.log_alpha.exp()
    }

    /// One gradient update on a batch sampled from `replay` with learning rate `lr`.
    pub fn update(&mut self, replay: &Replay, lr: f64) -> Result<UpdateStats, AgentError> {
        let batch = replay.sample(self.config.batch_size, self.windows(), &mut self.rng)?;
        self.update_on(&batch, lr)
    }

    /// One gradient update on a given batch (see the module doc for the steps).
    pub fn update_on(&mut self, batch: &SequenceBatch, lr: f64) -> Result<UpdateStats, AgentError> {
        let (b, t, bi) = (batch.batch, batch.steps, batch.burn_in);
        let ad = self.sizes.action_dim;
        let dev = self.device.clone();
        let actions = tensor(batch.actions.clone(), [b, t, ad], &dev);
        let reward = tensor(batch.rewards.clone(), [b, t], &dev);
        let not_done = tensor(batch.not_done.clone(), [b, t], &dev);
        let mask = tensor(batch.mask.clone(), [b, t], &dev);
        let eps_values: Vec<f32> = (0..b * (t + 1) * ad)
            .map(|_| StandardNormal.sample(&mut self.rng))
            .collect();
        let eps = tensor(eps_values, [b, t + 1, ad], &dev);
        let alpha = self.alpha() as f32;

        // 1. embeddings at the head positions B..=B+T, and the policy's actions there
        let emb = Embedder::new(self, batch);
        let [(ep, tape_p), (e1, tape_1), (e2, tape_2), (te1, _), (te2, _)] = emb.run_all(
            [
                &self.actor.lstm,
                &self.critics.q1.lstm,
                &self.critics.q2.lstm,
                &self.target.q1.lstm,
                &self.target.q2.lstm,
            ],
            [true, true, true, false, false],
        );
        let (mean, log_std) = self.actor.head_forward(ep);
        let (a_pi, logp) = squashed_gaussian(mean, log_std, eps);

        // 2. TD target from the next steps (t + 1), detached
        let a_next = a_pi.clone().narrow(1, 1, t).detach();
        let logp_next = logp.clone().narrow(1, 1, t).detach();
        let q_next = self
            .target
            .q1
            .q(te1.narrow(1, 1, t), a_next.clone())
            .min_pair(self.target.q2.q(te2.narrow(1, 1, t), a_next));
        let y = td_target(
            reward,
            not_done,
            q_next,
            logp_next,
            alpha,
            self.config.gamma as f32,
        );

        // 3. critic losses on the stored actions
        let q1 = self
            .critics
            .q1
            .q(e1.clone().narrow(1, 0, t), actions.clone());
        let q2 = self.critics.q2.q(e2.clone().narrow(1, 0, t), actions);
        let q1_loss = critic_loss(q1.clone(), y.clone(), mask.clone());
        let q2_loss = critic_loss(q2, y, mask.clone());

        // 4. policy loss through frozen critic heads on detached critic embeddings
        let frozen_1 = self.critics.q1.head.clone().no_grad();
        let frozen_2 = self.critics.q2.head.clone().no_grad();
        let a_now = a_pi.narrow(1, 0, t);
        let logp_now = logp.narrow(1, 0, t);
        let q_of = |head: &Mlp, e: &Tensor<3>| {
            head.forward(Tensor::cat(
                vec![e.clone().narrow(1, 0, t).detach(), a_now.clone()],
                2,
            ))
            .reshape([b, t])
        };
        let q_pi = q_of(&frozen_1, &e1).min_pair(q_of(&frozen_2, &e2));
        let pi_loss = actor_loss(logp_now.clone(), q_pi, mask.clone(), alpha);

        // 5. one backward pass (the fused LSTMs' gradients are added by hand), two Adam
        //    steps, Polyak targets
        let total = q1_loss.clone() + q2_loss.clone() + pi_loss.clone();
        let mut grads = total.backward();
        let mut critic_grads = GradientsParams::from_module(&mut grads, &self.critics);
        let mut actor_grads = GradientsParams::from_module(&mut grads, &self.actor);
        let [g_p, g_1, g_2] = emb.backward_all([tape_p, tape_1, tape_2], &grads);
        emb.register(g_p, &self.actor.lstm, &mut actor_grads);
        emb.register(g_1, &self.critics.q1.lstm, &mut critic_grads);
        emb.register(g_2, &self.critics.q2.lstm, &mut critic_grads);
        self.critics = self.critic_opt.step(lr, self.critics.clone(), critic_grads);
        self.actor = self.actor_opt.step(lr, self.actor.clone(), actor_grads);
        self.target = self.critics.polyak(&self.target, self.config.tau as f32);

        // 6. temperature
        let mean_logp = f64::from(host(masked_mean(logp_now.detach(), mask.clone()))[0]);
        if self.config.autotune_alpha {
            let target_entropy = self.config.target_entropy(ad);
            let g = alpha_loss_grad(self.log_alpha, mean_logp, target_entropy);
            self.log_alpha = self.alpha_opt.step(
                self.log_alpha,
                g,
                self.config.alpha_lr,
                self.config.adam_eps,
            );
        }
        self.updates += 1;
        let _ = bi;
        Ok(UpdateStats {
            q1_loss: f64::from(host(q1_loss)[0]),
            q2_loss: f64::from(host(q2_loss)[0]),
            actor_loss: f64::from(host(pi_loss)[0]),
            alpha: f64::from(alpha),
            entropy: -mean_logp,
            q_mean: f64::from(host(masked_mean(q1.detach(), mask))[0]),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::RngExt;

    fn cpu() -> Device {
        device(Compute::Cpu).unwrap()
    }

    fn close(a: &[f32], b: &[f32], tol: f32) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
    }

    #[test]
    fn loss_terms_match_hand_computed_values() {
        let d = cpu();
        let t = |v: Vec<f32>| tensor(v.clone(), [1, v.len()], &d);
        // y = r + γ·not_done·(q' − α·logp'): 1 + 0.9·(2 − 0.2·(−1)) = 2.98; terminal: 0.5
        let y = td_target(
            t(vec![1.0, 0.5]),
            t(vec![1.0, 0.0]),
            t(vec![2.0, 3.0]),
            t(vec![-1.0, 0.5]),
            0.2,
            0.9,
        );
        assert!(close(&host(y), &[2.98, 0.5], 1e-6));
        // masked MSE: ((1−0)² + (2−2)²) / 2, third step masked out
        let l = critic_loss(
            t(vec![1.0, 2.0, 3.0]),
            t(vec![0.0, 2.0, 5.0]),
            t(vec![1.0, 1.0, 0.0]),
        );
        assert!(close(&host(l), &[0.5], 1e-6));
        // policy: mean(α·logp − q) = ((0.5·(−1) − 3) + (0.5·2 − 1)) / 2 = −1.75
        let l = actor_loss(
            t(vec![-1.0, 2.0]),
            t(vec![3.0, 1.0]),
            t(vec![1.0, 1.0]),
            0.5,
        );
        assert!(close(&host(l), &[-1.75], 1e-6));
        // temperature: −α·(mean logp + H̄) = −0.5·(−3 − 4) = 3.5
        assert!((alpha_loss_grad(0.5f64.ln(), -3.0, -4.0) - 3.5).abs() < 1e-12);
        // Adam's first step is lr·sign(g) (bias-corrected m̂ = g, v̂ = g²)
        let mut adam = ScalarAdam::default();
        assert!((adam.step(1.0, 3.5, 0.1, 1e-12) - 0.9).abs() < 1e-9);
        assert!((adam.step(0.9, -2.0, 0.1, 1e-12) - 0.9).abs() < 0.1);
    }

    #[test]
    fn softplus_is_stable_and_exact() {
        let d = cpu();
        let x = tensor(vec![-100.0, -1.0, 0.0, 2.0, 100.0], [1, 5], &d);
        let y = host(softplus(x));
        let want: Vec<f32> = [-100f64, -1.0, 0.0, 2.0, 100.0]
            .iter()
            .map(|&v| (1.0 + v.exp()).ln() as f32)
            .collect();
        assert!(close(&y, &want, 1e-6), "{y:?}");
    }

    /// log π(a) from the squashed Gaussian for 1-D (μ, log σ) at the action `a`.
    fn logp_at(mu: f32, log_std: f32, a: f64, d: &Device) -> (f64, f64) {
        let u = a.atanh();
        let eps = (u - f64::from(mu)) / f64::from(log_std).exp();
        let (act, lp) = squashed_gaussian(
            tensor(vec![mu], [1, 1, 1], d),
            tensor(vec![log_std], [1, 1, 1], d),
            tensor(vec![eps as f32], [1, 1, 1], d),
        );
        (f64::from(host(act)[0]), f64::from(host(lp)[0]))
    }

    #[test]
    fn squashed_gaussian_log_prob_matches_numerical_density() {
        let d = cpu();
        let (mu, log_std) = (0.3f32, -0.2f32);
        let sigma = f64::from(log_std).exp();
        // (1) against the change of variables with a numerically differentiated atanh
        for a in [-0.95, -0.5, 0.0, 0.4, 0.9] {
            let (act, lp) = logp_at(mu, log_std, a, &d);
            assert!((act - a).abs() < 1e-5);
            let h = 1e-6;
            let du_da = ((a + h).atanh() - (a - h).atanh()) / (2.0 * h);
            let u = a.atanh();
            let normal = (-(u - f64::from(mu)).powi(2) / (2.0 * sigma * sigma)).exp()
                / (sigma * (2.0 * std::f64::consts::PI).sqrt());
            let want = (normal * du_da).ln();
            assert!((lp - want).abs() < 1e-4, "a {a}: {lp} vs {want}");
        }
        // (2) the density integrates to 1 over (−1, 1) (midpoint rule)
        let n = 4000;
        let mut total = 0.0;
        for k in 0..n {
            let a = -1.0 + (k as f64 + 0.5) * 2.0 / n as f64;
            total += logp_at(mu, log_std, a.clamp(-0.999_999, 0.999_999), &d)
                .1
                .exp()
                * 2.0
                / n as f64;
        }
        assert!((total - 1.0).abs() < 2e-3, "integral {total}");
        // (3) far in the tails the log-probability stays finite (no log(0))
        let (_, lp) = squashed_gaussian(
            tensor(vec![25.0, -25.0], [1, 1, 2], &d),
            tensor(vec![0.0, 0.0], [1, 1, 2], &d),
            tensor(vec![0.5, -0.5], [1, 1, 2], &d),
        );
        let lp = host(lp)[0];
        // log(1 − tanh²u) ≈ 2(log 2 − |u|) for large |u|: −0.5·0.25·2 − log(2π) + 2·2·(25.5 − log 2)
        let want =
            -0.25 - (2.0 * std::f32::consts::PI).ln() + 4.0 * (25.5 - std::f32::consts::LN_2);
        assert!(lp.is_finite() && (lp - want).abs() < 1e-3, "{lp} vs {want}");
    }

    fn tiny_config(fused: bool) -> SacConfig {
        SacConfig {
            lstm_units: 6,
            hidden: vec![8],
            batch_size: 4,
            sequence_steps: 3,
            burn_in_steps: 2,
            fused_lstm: fused,
            ..Default::default()
        }
    }

    /// A replay of `episodes` random episodes, episode `e` of `len(e)` steps, every
    /// `terminated_every`-th one terminated.
    fn random_replay(
        rng: &mut ChaCha8Rng,
        (od, ad): (usize, usize),
        capacity: usize,
        episodes: usize,
        len: impl Fn(usize) -> usize,
        terminated_every: usize,
    ) -> Replay {
        let mut replay = Replay::new(od, ad, capacity);
        for e in 0..episodes {
            let n = len(e);
            replay
                .push(crate::replay::Episode {
                    obs: (0..(n + 1) * od)
                        .map(|_| rng.random_range(-1.0..1.0))
                        .collect(),
                    actions: (0..n * ad).map(|_| rng.random_range(-1.0..1.0)).collect(),
                    rewards: (0..n).map(|_| rng.random_range(-1.0..1.0)).collect(),
                    terminated: e % terminated_every == 0,
                })
                .unwrap();
        }
        replay
    }

    fn tiny_replay(rng: &mut ChaCha8Rng, od: usize, ad: usize) -> Replay {
        random_replay(rng, (od, ad), 10, 4, |e| 3 + 2 * e, 2)
    }

    fn params(l: &Learner) -> Vec<f32> {
        let mut v = host(l.actor.lstm.w_h.val());
        v.extend(host(l.actor.head.layers[0].weight.val()));
        v.extend(host(l.critics.q1.lstm.w_x.val()));
        v.extend(host(l.critics.q2.lstm.b.val()));
        v.extend(host(l.critics.q2.head.layers[1].weight.val()));
        v.extend(host(l.target.q1.lstm.w_h.val()));
        v
    }

    #[test]
    fn fused_and_burn_updates_move_every_network_the_same_way() {
        let (od, ad) = (3, 2);
        let mut a = Learner::new(&tiny_config(true), od, ad).unwrap();
        let mut b = Learner::new(&tiny_config(false), od, ad).unwrap();
        let before = params(&a);
        assert_eq!(before, params(&b));
        let replay = tiny_replay(&mut stream_rng(1, 9), od, ad);
        for _ in 0..3 {
            let sa = a.update(&replay, 1e-2).unwrap();
            let sb = b.update(&replay, 1e-2).unwrap();
            assert!(
                (sa.q1_loss - sb.q1_loss).abs() < 1e-4 * (1.0 + sb.q1_loss.abs()),
                "{sa:?} {sb:?}"
            );
        }
        let (pa, pb) = (params(&a), params(&b));
        assert!(close(&pa, &pb, 1e-4), "fused and burn paths diverge");
        // and every part moved (LSTMs included: their gradients reach the optimiser)
        let moved = |x: &[f32], y: &[f32]| x.iter().zip(y).any(|(p, q)| (p - q).abs() > 1e-6);
        let n_actor_lstm = a.actor.lstm.w_h.val().dims().iter().product::<usize>();
        assert!(
            moved(&pa[..n_actor_lstm], &before[..n_actor_lstm]),
            "policy LSTM did not move"
        );
        assert!(moved(&pa, &before));
        // the targets trail the critics by Polyak averaging (τ = 0.005): they move far less
        let dist =
            |x: Vec<f32>, y: Vec<f32>| x.iter().zip(&y).map(|(p, q)| (p - q).abs()).sum::<f32>();
        let fresh = Learner::new(&tiny_config(true), od, ad).unwrap();
        let d_online = dist(
            host(a.critics.q1.lstm.w_h.val()),
            host(fresh.critics.q1.lstm.w_h.val()),
        );
        let d_target = dist(
            host(a.target.q1.lstm.w_h.val()),
            host(fresh.target.q1.lstm.w_h.val()),
        );
        assert!(
            d_target > 0.0 && d_target < 0.05 * d_online,
            "{d_target} vs {d_online}"
        );
    }

    #[test]
    fn fused_and_burn_paths_agree_at_preset_sizes() {
        // the cpu preset's sizes: gemm takes its larger-matrix paths here
        let (od, ad) = (30, 4);
        let config = |fused| SacConfig {
            lstm_units: 64,
            hidden: vec![256, 256],
            batch_size: 32,
            sequence_steps: 8,
            burn_in_steps: 8,
            fused_lstm: fused,
            ..Default::default()
        };
        let mut rng = stream_rng(4, 4);
        let replay = random_replay(&mut rng, (od, ad), 100, 20, |e| 10 + 3 * e, 3);
        let mut a = Learner::new(&config(true), od, ad).unwrap();
        let mut b = Learner::new(&config(false), od, ad).unwrap();
        let before = host(a.critics.q1.lstm.w_h.val());
        for _ in 0..2 {
            a.update(&replay, 1e-3).unwrap();
            b.update(&replay, 1e-3).unwrap();
        }
        for (x, y, what) in [
            (
                host(a.actor.lstm.w_x.val()),
                host(b.actor.lstm.w_x.val()),
                "actor w_x",
            ),
            (
                host(a.actor.lstm.w_h.val()),
                host(b.actor.lstm.w_h.val()),
                "actor w_h",
            ),
            (
                host(a.critics.q1.lstm.w_h.val()),
                host(b.critics.q1.lstm.w_h.val()),
                "q1 w_h",
            ),
            (
                host(a.critics.q2.lstm.b.val()),
                host(b.critics.q2.lstm.b.val()),
                "q2 b",
            ),
            (
                host(a.actor.head.layers[0].weight.val()),
                host(b.actor.head.layers[0].weight.val()),
                "actor head",
            ),
        ] {
            let worst = x
                .iter()
                .zip(&y)
                .map(|(p, q)| (p - q).abs())
                .fold(0.0, f32::max);
            assert!(worst < 2e-5, "{what}: fused and burn differ by {worst}");
        }
        assert_ne!(before, host(a.critics.q1.lstm.w_h.val()));
    }

    #[test]
    fn snapshot_acts_like_the_burn_policy() {
        let d = cpu();
        let mut rng = stream_rng(3, 0);
        let sizes = NetSizes {
            obs_dim: 4,
            action_dim: 3,
            lstm_units: 7,
            hidden: vec![9, 5],
        };
        let actor = Actor::new(&mut rng, &sizes, &d);
        let steps = 6;
        let obs: Vec<f32> = (0..steps * 4)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let (mean, log_std) = actor.forward(tensor(obs.clone(), [1, steps, 4], &d));
        let (mean, log_std) = (host(mean), host(log_std));
        let snap = PolicySnapshot::from_actor(&actor.valid());
        let mut state = snap.zero_state();
        for t in 0..steps {
            let (m, s) = snap.step(&obs[t * 4..(t + 1) * 4], &mut state);
            assert!(close(&m, &mean[t * 3..(t + 1) * 3], 1e-5), "mean at {t}");
            assert!(
                close(&s, &log_std[t * 3..(t + 1) * 3], 1e-5),
                "log σ at {t}"
            );
        }
        // deterministic action is tanh(mean); stochastic actions stay in (−1, 1)
        let mut st = snap.zero_state();
        let a = snap.act(&obs[..4], &mut st, None);
        assert!(close(
            &a,
            &mean[..3].iter().map(|m| m.tanh()).collect::<Vec<_>>(),
            1e-5
        ));
        let mut noise = stream_rng(0, 0);
        for _ in 0..20 {
            assert!(snap
                .act(&obs[..4], &mut snap.zero_state(), Some(&mut noise))
                .iter()
                .all(|a| a.abs() <= 1.0));
        }
    }

    #[test]
    fn learner_thread_count_does_not_change_the_numbers() {
        let (od, ad) = (3, 2);
        let replay = tiny_replay(&mut stream_rng(1, 9), od, ad);
        let run = |threads: usize| {
            let config = SacConfig {
                learner_threads: threads,
                ..tiny_config(true)
            };
            let mut l = Learner::new(&config, od, ad).unwrap();
            let stats: Vec<UpdateStats> =
                (0..3).map(|_| l.update(&replay, 1e-3).unwrap()).collect();
            (params(&l), stats)
        };
        let one = run(1);
        assert_eq!(one, run(2));
        assert_eq!(one, run(5));
    }

    #[test]
    fn same_seed_same_networks_and_updates() {
        let (od, ad) = (3, 2);
        let mut a = Learner::new(&tiny_config(true), od, ad).unwrap();
        let mut b = Learner::new(&tiny_config(true), od, ad).unwrap();
        let replay = tiny_replay(&mut stream_rng(1, 9), od, ad);
        for _ in 0..2 {
            a.update(&replay, 1e-3).unwrap();
            b.update(&replay, 1e-3).unwrap();
        }
        assert_eq!(params(&a), params(&b));
        let c = Learner::new(
            &SacConfig {
                seed: 1,
                ..tiny_config(true)
            },
            od,
            ad,
        )
        .unwrap();
        assert_ne!(
            params(&c),
            params(&Learner::new(&tiny_config(true), od, ad).unwrap())
        );
    }
}
