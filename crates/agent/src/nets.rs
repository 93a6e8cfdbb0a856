//! The networks: an LSTM embedder followed by a feed-forward head, for the policy and for each
//! of the two critics (the paper's architecture: LSTM, then fully connected layers).
//!
//! Why our own LSTM instead of `burn::nn::Lstm`: burn's LSTM runs eight small matrix products
//! per time step (one per gate and input) and writes each output into a growing tensor. Ours
//! projects the inputs of all time steps in one product, then does one `[B, H] × [H, 4H]`
//! product per step for all four gates (gate order i, f, g, o as in PyTorch).
//!
//! Why each network owns its embedder: stEVE shares one LSTM between the policy and both
//! critics but updates it only through q1's optimiser, so the policy and q2 read features they
//! cannot shape. Here the policy's LSTM is trained by the policy loss and each critic's LSTM by
//! its own TD loss; the target critics hold Polyak copies of the critic LSTMs. The policy loss
//! evaluates the critics' heads on their (detached) embeddings, so it never moves critic weights.
//!
//! All weights are drawn from our own seeded RNG (PyTorch's default ranges), not burn's global
//! one, so a seed fixes the initial networks bit for bit.

use burn::module::{Module, Param};
use burn::nn::Linear;
use burn::tensor::activation::{relu, sigmoid, tanh};
use burn::tensor::{Device, Tensor, TensorData};
use rand::RngExt;
use rand_chacha::ChaCha8Rng;

/// `log σ` of the policy is squashed into `[LOG_STD_MIN, LOG_STD_MAX]` (from SpinUp / Denis
/// Yarats, as in CleanRL's `sac_continuous_action.py`).
pub const LOG_STD_MIN: f32 = -5.0;
/// Upper bound of the policy's `log σ` (see [`LOG_STD_MIN`]).
pub const LOG_STD_MAX: f32 = 2.0;

fn uniform(rng: &mut ChaCha8Rng, n: usize, bound: f32) -> Vec<f32> {
    (0..n).map(|_| rng.random_range(-bound..bound)).collect()
}

fn param2(
    rng: &mut ChaCha8Rng,
    rows: usize,
    cols: usize,
    bound: f32,
    device: &Device,
) -> Param<Tensor<2>> {
    Param::from_data(
        TensorData::new(uniform(rng, rows * cols, bound), [rows, cols]),
        device,
    )
}

fn param1(values: Vec<f32>, device: &Device) -> Param<Tensor<1>> {
    let n = values.len();
    Param::from_data(TensorData::new(values, [n]), device)
}

/// A fully connected layer `[fan_in] -> [fan_out]`, weights and bias `U(±1/√fan_in)`.
fn linear(rng: &mut ChaCha8Rng, fan_in: usize, fan_out: usize, device: &Device) -> Linear {
    let bound = 1.0 / (fan_in as f32).sqrt();
    Linear {
        weight: param2(rng, fan_in, fan_out, bound, device),
        bias: Some(param1(uniform(rng, fan_out, bound), device)),
    }
}

/// Polyak average of one parameter: `τ·online + (1-τ)·target`, detached, keeping the
/// target's id (so its optimiser-free record stays stable).
fn polyak_param<const D: usize>(
    online: &Param<Tensor<D>>,
    target: &Param<Tensor<D>>,
    tau: f32,
) -> Param<Tensor<D>> {
    let v = (target.val().mul_scalar(1.0 - tau) + online.val().mul_scalar(tau)).detach();
    Param::initialized(target.id, v).set_require_grad(false)
}

fn polyak_linear(online: &Linear, target: &Linear, tau: f32) -> Linear {
    Linear {
        weight: polyak_param(&online.weight, &target.weight, tau),
        bias: match (&online.bias, &target.bias) {
            (Some(o), Some(t)) => Some(polyak_param(o, t, tau)),
            _ => None,
        },
    }
}

/// A single-layer LSTM over `[batch, time, input]` sequences, starting from a zero state.
#[derive(Module, Debug)]
pub struct Lstm {
    /// Input weights `[input, 4·hidden]` (gates i, f, g, o).
    pub w_x: Param<Tensor<2>>,
    /// Recurrent weights `[hidden, 4·hidden]`.
    pub w_h: Param<Tensor<2>>,
    /// Gate biases `[4·hidden]` (forget-gate part initialised to 1).
    pub b: Param<Tensor<1>>,
}

impl Lstm {
    /// A new LSTM with weights `U(±1/√hidden)`, biases 0 except the forget gate's 1.
    pub fn new(rng: &mut ChaCha8Rng, input: usize, hidden: usize, device: &Device) -> Self {
        let bound = 1.0 / (hidden as f32).sqrt();
        let mut b = vec![0.0; 4 * hidden];
        b[hidden..2 * hidden].fill(1.0);
        Self {
            w_x: param2(rng, input, 4 * hidden, bound, device),
            w_h: param2(rng, hidden, 4 * hidden, bound, device),
            b: param1(b, device),
        }
    }

    /// Hidden units.
    pub fn hidden(&self) -> usize {
        self.w_h.dims()[0]
    }

    /// Runs the LSTM over `x: [batch, time, input]` from a zero state; returns every step's
    /// hidden output `[batch, time, hidden]`.
    pub fn forward(&self, x: Tensor<3>) -> Tensor<3> {
        self.forward_masked(x, None, 0)
    }

    /// As [`Lstm::forward`], with `keep: [batch, time]` (0 holds the state at zero: front
    /// padding) and truncated back-propagation: the state entering step `stop` is detached, so
    /// steps before it (burn-in) receive no gradient.
    pub fn forward_masked(&self, x: Tensor<3>, keep: Option<Tensor<2>>, stop: usize) -> Tensor<3> {
        let [batch, time, input] = x.dims();
        let h_units = self.hidden();
        let device = x.device();
        // input projections of all time steps at once: [batch, time, 4H]
        let xp = x
            .reshape([batch * time, input])
            .matmul(self.w_x.val())
            .add(self.b.val().unsqueeze_dim(0))
            .reshape([batch, time, 4 * h_units]);
        let w_h = self.w_h.val();
        let mut h = Tensor::<2>::zeros([batch, h_units], &device);
        let mut c = Tensor::<2>::zeros([batch, h_units], &device);
        let mut outs = Vec::with_capacity(time);
        for t in 0..time {
            if t == stop && t > 0 {
                h = h.detach();
                c = c.detach();
            }
            let g =
                xp.clone().narrow(1, t, 1).reshape([batch, 4 * h_units]) + h.matmul(w_h.clone());
            let s = sigmoid(g.clone());
            let i = s.clone().narrow(1, 0, h_units);
            let f = s.clone().narrow(1, h_units, h_units);
            let o = s.narrow(1, 3 * h_units, h_units);
            let cand = tanh(g.narrow(1, 2 * h_units, h_units));
            c = f * c + i * cand;
            h = o * tanh(c.clone());
            if let Some(keep) = &keep {
                let k = keep.clone().narrow(1, t, 1);
                c = c * k.clone();
                h = h * k;
            }
            outs.push(h.clone());
        }
        Tensor::stack(outs, 1)
    }

    fn polyak(&self, target: &Self, tau: f32) -> Self {
        Self {
            w_x: polyak_param(&self.w_x, &target.w_x, tau),
            w_h: polyak_param(&self.w_h, &target.w_h, tau),
            b: polyak_param(&self.b, &target.b, tau),
        }
    }
}

/// Fully connected layers with ReLU between them (none after the last).
#[derive(Module, Debug)]
pub struct Mlp {
    /// The layers in order.
    pub layers: Vec<Linear>,
}

impl Mlp {
    /// `input -> hidden[0] -> ... -> output`.
    pub fn new(
        rng: &mut ChaCha8Rng,
        input: usize,
        hidden: &[usize],
        output: usize,
        device: &Device,
    ) -> Self {
        let mut sizes = vec![input];
        sizes.extend_from_slice(hidden);
        sizes.push(output);
        let layers = sizes
            .windows(2)
            .map(|w| linear(rng, w[0], w[1], device))
            .collect();
        Self { layers }
    }

    /// Applies the layers to the last dimension of `x`.
    pub fn forward<const D: usize>(&self, x: Tensor<D>) -> Tensor<D> {
        let last = self.layers.len() - 1;
        let mut x = x;
        for (k, layer) in self.layers.iter().enumerate() {
            x = layer.forward(x);
            if k < last {
                x = relu(x);
            }
        }
        x
    }

    fn polyak(&self, target: &Self, tau: f32) -> Self {
        Self {
            layers: self
                .layers
                .iter()
                .zip(&target.layers)
                .map(|(o, t)| polyak_linear(o, t, tau))
                .collect(),
        }
    }
}

/// Network sizes shared by the policy and the critics.
#[derive(Clone, Debug, PartialEq)]
pub struct NetSizes {
    /// Observation values per step.
    pub obs_dim: usize,
    /// Action dimensions.
    pub action_dim: usize,
    /// LSTM hidden units.
    pub lstm_units: usize,
    /// Hidden layer widths of the feed-forward heads.
    pub hidden: Vec<usize>,
}

/// The policy: LSTM over observations, then a head giving the Gaussian's mean and `log σ`.
#[derive(Module, Debug)]
pub struct Actor {
    /// The policy's own embedder.
    pub lstm: Lstm,
    /// Head `lstm_units -> hidden... -> 2·action_dim` (mean, then raw `log σ`).
    pub head: Mlp,
}

impl Actor {
    /// A freshly initialised policy.
    pub fn new(rng: &mut ChaCha8Rng, s: &NetSizes, device: &Device) -> Self {
        Self {
            lstm: Lstm::new(rng, s.obs_dim, s.lstm_units, device),
            head: Mlp::new(rng, s.lstm_units, &s.hidden, 2 * s.action_dim, device),
        }
    }

    /// `obs: [batch, time, obs_dim]` → (mean, log σ), each `[batch, time, action_dim]`, with
    /// `log σ` squashed into `[LOG_STD_MIN, LOG_STD_MAX]` by a tanh.
    pub fn forward(&self, obs: Tensor<3>) -> (Tensor<3>, Tensor<3>) {
        self.head_forward(self.lstm.forward(obs))
    }

    /// The head alone: embeddings `[batch, time, lstm_units]` → (mean, log σ).
    pub fn head_forward(&self, emb: Tensor<3>) -> (Tensor<3>, Tensor<3>) {
        let out = self.head.forward(emb);
        let a = out.dims()[2] / 2;
        let mean = out.clone().narrow(2, 0, a);
        let log_std = squash_log_std(out.narrow(2, a, a));
        (mean, log_std)
    }
}

/// `LOG_STD_MIN + ½(MAX − MIN)(tanh(x) + 1)` (CleanRL's form).
pub fn squash_log_std<const D: usize>(raw: Tensor<D>) -> Tensor<D> {
    tanh(raw)
        .add_scalar(1.0)
        .mul_scalar(0.5 * (LOG_STD_MAX - LOG_STD_MIN))
        .add_scalar(LOG_STD_MIN)
}

/// A Q network: LSTM over observations; head over `[embedding, action]` giving one value.
#[derive(Module, Debug)]
pub struct Critic {
    /// This critic's own embedder.
    pub lstm: Lstm,
    /// Head `lstm_units + action_dim -> hidden... -> 1`.
    pub head: Mlp,
}

impl Critic {
    /// A freshly initialised critic.
    pub fn new(rng: &mut ChaCha8Rng, s: &NetSizes, device: &Device) -> Self {
        Self {
            lstm: Lstm::new(rng, s.obs_dim, s.lstm_units, device),
            head: Mlp::new(rng, s.lstm_units + s.action_dim, &s.hidden, 1, device),
        }
    }

    /// Embeddings `[batch, time, lstm_units]` of `obs: [batch, time, obs_dim]`.
    pub fn embed(&self, obs: Tensor<3>) -> Tensor<3> {
        self.lstm.forward(obs)
    }

    /// Q values `[batch, time]` from embeddings and actions `[batch, time, action_dim]`.
    pub fn q(&self, emb: Tensor<3>, action: Tensor<3>) -> Tensor<2> {
        let [b, t, _] = action.dims();
        self.head
            .forward(Tensor::cat(vec![emb, action], 2))
            .reshape([b, t])
    }

    fn polyak(&self, target: &Self, tau: f32) -> Self {
        Self {
            lstm: self.lstm.polyak(&target.lstm, tau),
            head: self.head.polyak(&target.head, tau),
        }
    }
}

/// The twin critics, trained together by one optimiser on the sum of their losses.
#[derive(Module, Debug)]
pub struct Critics {
    /// First critic.
    pub q1: Critic,
    /// Second critic.
    pub q2: Critic,
}

impl Critics {
    /// Two independently initialised critics.
    pub fn new(rng: &mut ChaCha8Rng, s: &NetSizes, device: &Device) -> Self {
        Self {
            q1: Critic::new(rng, s, device),
            q2: Critic::new(rng, s, device),
        }
    }

    /// The target networks' update: returns `τ·self + (1−τ)·target`, detached.
    pub fn polyak(&self, target: &Self, tau: f32) -> Self {
        Self {
            q1: self.q1.polyak(&target.q1, tau),
            q2: self.q2.polyak(&target.q2, tau),
        }
    }
}
