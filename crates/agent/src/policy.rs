//! The policy as plain `f32` arrays, for acting: one LSTM step per environment step.
//!
//! Why a separate copy: acting runs one step at a time for a handful of environments, where a
//! tensor library's per-operation overhead (and, on a GPU, a device round trip per step)
//! dominates. A [`PolicySnapshot`] is taken from the learner's [`Actor`] at each phase boundary
//! and handed to the rollout worker; it is `Send`, cheap to evaluate, and is also what
//! evaluation and `endonav eval` run. A test checks it against the burn forward pass.

use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};

use crate::lstm_cpu::cells;
use crate::nets::{Actor, LOG_STD_MAX, LOG_STD_MIN};
use crate::sac::host;

/// One dense layer: `out[j] = b[j] + Σ_i x[i]·w[i·outputs + j]`.
#[derive(Clone, Debug, PartialEq)]
struct Dense {
    inputs: usize,
    outputs: usize,
    w: Vec<f32>,
    b: Vec<f32>,
}

impl Dense {
    fn apply(&self, x: &[f32], out: &mut Vec<f32>) {
        out.clear();
        out.extend_from_slice(&self.b);
        for (i, xi) in x.iter().enumerate().take(self.inputs) {
            let row = &self.w[i * self.outputs..(i + 1) * self.outputs];
            for (o, w) in out.iter_mut().zip(row) {
                *o += xi * w;
            }
        }
    }
}

/// The recurrent state of one environment's policy (zero at episode start).
#[derive(Clone, Debug, PartialEq)]
pub struct LstmState {
    /// Hidden output h.
    pub h: Vec<f32>,
    /// Cell state c.
    pub c: Vec<f32>,
}

/// A host copy of the policy network.
#[derive(Clone, Debug, PartialEq)]
pub struct PolicySnapshot {
    obs_dim: usize,
    action_dim: usize,
    hidden: usize,
    lstm_x: Dense,
    lstm_h: Dense,
    head: Vec<Dense>,
}

impl PolicySnapshot {
    /// Copies the weights of `actor` to the host.
    pub fn from_actor(actor: &Actor) -> Self {
        let [obs_dim, four_h] = actor.lstm.w_x.dims();
        let hidden = four_h / 4;
        let b = host(actor.lstm.b.val());
        let lstm_x = Dense {
            inputs: obs_dim,
            outputs: four_h,
            w: host(actor.lstm.w_x.val()),
            b,
        };
        let lstm_h = Dense {
            inputs: hidden,
            outputs: four_h,
            w: host(actor.lstm.w_h.val()),
            b: vec![0.0; four_h],
        };
        let head: Vec<Dense> = actor
            .head
            .layers
            .iter()
            .map(|l| {
                let [i, o] = l.weight.dims();
                Dense {
                    inputs: i,
                    outputs: o,
                    w: host(l.weight.val()),
                    b: l.bias
                        .as_ref()
                        .map(|b| host(b.val()))
                        .unwrap_or_else(|| vec![0.0; o]),
                }
            })
            .collect();
        let action_dim = head.last().map_or(0, |d| d.outputs / 2);
        Self {
            obs_dim,
            action_dim,
            hidden,
            lstm_x,
            lstm_h,
            head,
        }
    }

    /// Observation length this policy expects.
    pub fn obs_dim(&self) -> usize {
        self.obs_dim
    }

    /// Action dimensions.
    pub fn action_dim(&self) -> usize {
        self.action_dim
    }

    /// The state at episode start.
    pub fn zero_state(&self) -> LstmState {
        LstmState {
            h: vec![0.0; self.hidden],
            c: vec![0.0; self.hidden],
        }
    }

    /// Advances `state` by one observation and returns the Gaussian's (mean, log σ).
    pub fn step(&self, obs: &[f32], state: &mut LstmState) -> (Vec<f32>, Vec<f32>) {
        let hu = self.hidden;
        let mut g = Vec::new();
        let mut gh = Vec::new();
        self.lstm_x.apply(obs, &mut g);
        self.lstm_h.apply(&state.h, &mut gh);
        for (a, b) in g.iter_mut().zip(&gh) {
            *a += b;
        }
        let mut tc = vec![0.0; hu];
        cells(&mut g, &mut state.c, &mut state.h, &mut tc, hu);
        let mut x = state.h.clone();
        let mut y = Vec::new();
        let last = self.head.len() - 1;
        for (n, layer) in self.head.iter().enumerate() {
            layer.apply(&x, &mut y);
            if n < last {
                for v in &mut y {
                    *v = v.max(0.0);
                }
            }
            std::mem::swap(&mut x, &mut y);
        }
        let a = self.action_dim;
        let mean = x[..a].to_vec();
        let log_std = x[a..2 * a]
            .iter()
            .map(|r| LOG_STD_MIN + 0.5 * (LOG_STD_MAX - LOG_STD_MIN) * (r.tanh() + 1.0))
            .collect();
        (mean, log_std)
    }

    /// One action in `[-1, 1]`: `tanh(mean + σ·ε)` with `ε ~ N(0, I)` drawn from `rng`, or the
    /// deterministic `tanh(mean)` when `rng` is `None` (evaluation).
    pub fn act(
        &self,
        obs: &[f32],
        state: &mut LstmState,
        rng: Option<&mut ChaCha8Rng>,
    ) -> Vec<f32> {
        let (mean, log_std) = self.step(obs, state);
        match rng {
            None => mean.iter().map(|m| m.tanh()).collect(),
            Some(rng) => mean
                .iter()
                .zip(&log_std)
                .map(|(m, ls)| {
                    let e: f32 = StandardNormal.sample(rng);
                    (m + ls.exp() * e).tanh()
                })
                .collect(),
        }
    }
}
