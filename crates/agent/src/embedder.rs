//! The LSTM embedders of one update, run by burn tensor operations or by the fused CPU kernel
//! of `lstm_cpu.rs` (same maths; the kernel is several times faster at the cpu preset's
//! sizes), so that `sac.rs` reads the same either way.
//!
//! Why the fused path needs care: burn does not see inside the kernel, so the embedding is a
//! gradient leaf; after burn's backward pass, [`Embedder::backward`] runs the kernel's own
//! backward from the leaf's gradient and registers the weight gradients with the optimiser.

use burn::optim::GradientsParams;
use burn::tensor::{Device, Gradients, Tensor};

use crate::config::Compute;
use crate::lstm_cpu::{self, LstmTape, LstmWeights};
use crate::nets::Lstm;
use crate::replay::SequenceBatch;
use crate::sac::{host, tensor, Learner};

/// Runs LSTM embedders over a batch's windows, by burn operations or by the fused CPU kernel,
/// and returns embeddings at the head positions `B..=B+T` (`[batch, T + 1, H]`).
pub(crate) struct Embedder<'a> {
    batch: &'a SequenceBatch,
    fused: bool,
    device: Device,
    obs: Option<Tensor<3>>,
    keep: Option<Tensor<2>>,
}

/// What the fused kernel keeps for the backward pass of one embedder.
pub(crate) struct FusedTape {
    weights: LstmWeights,
    tape: LstmTape,
    /// The embedding leaf tensor whose gradient burn computes.
    leaf: Tensor<3>,
}

fn lstm_weights(lstm: &Lstm) -> LstmWeights {
    let [input, g4] = lstm.w_x.dims();
    LstmWeights {
        input,
        hidden: g4 / 4,
        w_x: host(lstm.w_x.val()),
        w_h: host(lstm.w_h.val()),
        b: host(lstm.b.val()),
    }
}

impl<'a> Embedder<'a> {
    pub(crate) fn new(learner: &Learner, batch: &'a SequenceBatch) -> Self {
        let fused = learner.config.fused_lstm && learner.config.compute == Compute::Cpu;
        let (b, p, od) = (batch.batch, batch.positions(), learner.sizes.obs_dim);
        let (obs, keep) = if fused {
            (None, None)
        } else {
            (
                Some(tensor(batch.obs.clone(), [b, p, od], &learner.device)),
                Some(tensor(batch.keep.clone(), [b, p], &learner.device)),
            )
        };
        Self {
            batch,
            fused,
            device: learner.device.clone(),
            obs,
            keep,
        }
    }

    pub(crate) fn run(&self, lstm: &Lstm, grad: bool) -> (Tensor<3>, Option<FusedTape>) {
        let (b, t, bi) = (self.batch.batch, self.batch.steps, self.batch.burn_in);
        match (&self.obs, self.fused) {
            (Some(obs), false) => {
                let out = lstm.forward_masked(obs.clone(), self.keep.clone(), bi);
                (out.narrow(1, bi, t + 1), None)
            }
            _ => {
                let weights = lstm_weights(lstm);
                let tape = lstm_cpu::forward(
                    &weights,
                    &self.batch.obs,
                    &self.batch.keep,
                    b,
                    self.batch.positions(),
                );
                let out = tensor(
                    tape.outputs(bi, t + 1),
                    [b, t + 1, weights.hidden],
                    &self.device,
                );
                if grad {
                    let leaf = out.require_grad();
                    (
                        leaf.clone(),
                        Some(FusedTape {
                            weights,
                            tape,
                            leaf,
                        }),
                    )
                } else {
                    (out, None)
                }
            }
        }
    }

    /// Adds the fused LSTM's weight gradients (from burn's gradient at its output) to `into`.
    pub(crate) fn backward(
        &self,
        tape: Option<FusedTape>,
        lstm: &Lstm,
        grads: &Gradients,
        into: &mut GradientsParams,
    ) {
        let Some(ft) = tape else { return };
        let (t, bi) = (self.batch.steps, self.batch.burn_in);
        let Some(d_out) = ft.leaf.grad(grads) else {
            return;
        };
        let g = lstm_cpu::backward(&ft.weights, &ft.tape, &host(d_out), bi, t + 1, bi);
        let (i, h) = (ft.weights.input, ft.weights.hidden);
        let inner = |v: Vec<f32>, shape: [usize; 2]| tensor(v, shape, &self.device).inner();
        into.register(lstm.w_x.id, inner(g.w_x, [i, 4 * h]));
        into.register(lstm.w_h.id, inner(g.w_h, [h, 4 * h]));
        into.register(lstm.b.id, tensor(g.b, [4 * h], &self.device).inner());
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sac::{device, stream_rng};
    use rand::RngExt;
    use rand_chacha::ChaCha8Rng;

    fn close(a: &[f32], b: &[f32], tol: f32) -> bool {
        a.len() == b.len()
            && a.iter()
                .zip(b)
                .all(|(x, y)| (x - y).abs() <= tol * (1.0 + y.abs()))
    }

    fn random_batch(rng: &mut ChaCha8Rng, b: usize, p: usize, n: usize) -> (Vec<f32>, Vec<f32>) {
        let x: Vec<f32> = (0..b * p * n)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let mut keep = vec![1.0; b * p];
        keep[p] = 0.0; // sample 1: one position of front padding
        keep[p + 1] = 0.0;
        (x, keep)
    }

    #[test]
    fn burn_lstm_and_fused_kernel_agree_in_outputs_and_gradients() {
        let d = device(Compute::Cpu).unwrap();
        let mut rng = stream_rng(5, 0);
        let (b, p, input, hidden, stop) = (3, 7, 3, 5, 2);
        let lstm = Lstm::new(&mut rng, input, hidden, &d);
        let (x, keep) = random_batch(&mut rng, b, p, input);
        let r: Vec<f32> = (0..b * (p - stop) * hidden)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        // burn
        let out = lstm.forward_masked(
            tensor(x.clone(), [b, p, input], &d),
            Some(tensor(keep.clone(), [b, p], &d)),
            stop,
        );
        let head = out.narrow(1, stop, p - stop);
        let loss = (head.clone() * tensor(r.clone(), [b, p - stop, hidden], &d)).sum();
        let grads = loss.backward();
        let g_burn: Vec<Vec<f32>> = [&lstm.w_x, &lstm.w_h]
            .iter()
            .map(|w| host(w.val().grad(&grads).unwrap()))
            .chain(std::iter::once(host(lstm.b.val().grad(&grads).unwrap())))
            .collect();
        // fused
        let w = lstm_weights(&lstm);
        let tape = lstm_cpu::forward(&w, &x, &keep, b, p);
        assert!(close(&tape.outputs(stop, p - stop), &host(head), 1e-5));
        let g = lstm_cpu::backward(&w, &tape, &r, stop, p - stop, stop);
        assert!(close(&g.w_x, &g_burn[0], 1e-4), "w_x");
        assert!(close(&g.w_h, &g_burn[1], 1e-4), "w_h");
        assert!(close(&g.b, &g_burn[2], 1e-4), "b");
    }
}
