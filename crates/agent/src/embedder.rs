//! The LSTM embedders of one update, run by burn tensor operations or by the fused CPU kernel
//! of `lstm_cpu.rs` (same maths; the kernel is several times faster at the cpu preset's
//! sizes), so that `sac.rs` reads the same either way.
//!
//! Why the fused path needs care: burn does not see inside the kernel, so the embedding is a
//! gradient leaf; after burn's backward pass, [`Embedder::backward_all`] runs the kernel's own
//! backward from the leaf's gradient, and [`Embedder::register`] hands the weight gradients
//! to the optimiser.
//!
//! The five LSTMs of an update (policy, two critics, two targets) are independent, so their
//! kernels run on `learner_threads` threads, each LSTM whole on one thread: the numbers do
//! not depend on the thread count.

use burn::optim::GradientsParams;
use burn::tensor::{Device, Gradients, Tensor};

use crate::config::Compute;
use crate::lstm_cpu::{self, LstmGrads, LstmTape, LstmWeights};
use crate::nets::Lstm;
use crate::replay::SequenceBatch;
use crate::sac::{host, tensor, Learner};

/// Runs LSTM embedders over a batch's windows, by burn operations or by the fused CPU kernel,
/// and returns embeddings at the head positions `B..=B+T` (`[batch, T + 1, H]`).
pub(crate) struct Embedder<'a> {
    batch: &'a SequenceBatch,
    fused: bool,
    /// Threads for the fused kernels (`learner_threads`).
    threads: usize,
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

/// `f` over `items` on up to `threads` threads (item j on thread `j mod threads`, the calling
/// thread being one of them); the results in item order. Each item is computed whole by one
/// thread, so the results do not depend on the thread count.
pub(crate) fn parallel_map<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    f: impl Fn(&T) -> R + Sync,
) -> Vec<R> {
    let threads = threads.clamp(1, items.len().max(1));
    if threads == 1 {
        return items.iter().map(&f).collect();
    }
    let f = &f;
    let mut parts: Vec<Vec<(usize, R)>> = std::thread::scope(|scope| {
        let others: Vec<_> = (1..threads)
            .map(|k| {
                scope.spawn(move || {
                    (k..items.len())
                        .step_by(threads)
                        .map(|j| (j, f(&items[j])))
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        let mut parts = vec![(0..items.len())
            .step_by(threads)
            .map(|j| (j, f(&items[j])))
            .collect::<Vec<_>>()];
        // a panic in a worker is a bug in the kernel: re-raise it on the calling thread
        parts.extend(
            others
                .into_iter()
                .map(|h| h.join().unwrap_or_else(|p| std::panic::resume_unwind(p))),
        );
        parts
    });
    let mut all: Vec<(usize, R)> = parts.drain(..).flatten().collect();
    all.sort_by_key(|(j, _)| *j);
    all.into_iter().map(|(_, r)| r).collect()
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
            threads: learner.config.learner_threads.max(1),
            device: learner.device.clone(),
            obs,
            keep,
        }
    }

    /// Runs the LSTMs `lstms` over the batch (the fused kernels on parallel threads); entry i
    /// keeps a tape for the backward pass when `grad[i]`.
    pub(crate) fn run_all<const N: usize>(
        &self,
        lstms: [&Lstm; N],
        grad: [bool; N],
    ) -> [(Tensor<3>, Option<FusedTape>); N] {
        let (b, t, bi) = (self.batch.batch, self.batch.steps, self.batch.burn_in);
        let out: Vec<(Tensor<3>, Option<FusedTape>)> = match (&self.obs, self.fused) {
            (Some(obs), false) => lstms
                .iter()
                .map(|lstm| {
                    let out = lstm.forward_masked(obs.clone(), self.keep.clone(), bi);
                    (out.narrow(1, bi, t + 1), None)
                })
                .collect(),
            _ => {
                let weights: Vec<LstmWeights> = lstms.iter().map(|l| lstm_weights(l)).collect();
                let tapes = parallel_map(&weights, self.threads, |w| {
                    lstm_cpu::forward(
                        w,
                        &self.batch.obs,
                        &self.batch.keep,
                        b,
                        self.batch.positions(),
                    )
                });
                weights
                    .into_iter()
                    .zip(tapes)
                    .zip(grad)
                    .map(|((weights, tape), grad)| {
                        let out = tensor(
                            tape.outputs(bi, t + 1),
                            [b, t + 1, weights.hidden],
                            &self.device,
                        );
                        if grad {
                            let leaf = out.require_grad();
                            let ft = FusedTape {
                                weights,
                                tape,
                                leaf: leaf.clone(),
                            };
                            (leaf, Some(ft))
                        } else {
                            (out, None)
                        }
                    })
                    .collect()
            }
        };
        out.try_into()
            .unwrap_or_else(|_| unreachable!("one output per LSTM"))
    }

    /// The fused LSTMs' weight gradients from burn's gradients at their outputs (the kernels'
    /// backward passes on parallel threads); `None` for the burn path, whose gradients burn
    /// computed itself, or an output without a gradient.
    pub(crate) fn backward_all<const N: usize>(
        &self,
        tapes: [Option<FusedTape>; N],
        grads: &Gradients,
    ) -> [Option<LstmGrads>; N] {
        let (t, bi) = (self.batch.steps, self.batch.burn_in);
        let jobs: Vec<Option<(FusedTape, Vec<f32>)>> = tapes
            .into_iter()
            .map(|ft| {
                let ft = ft?;
                let d_out = host(ft.leaf.grad(grads)?);
                Some((ft, d_out))
            })
            .collect();
        let out = parallel_map(&jobs, self.threads, |job| {
            job.as_ref()
                .map(|(ft, d_out)| lstm_cpu::backward(&ft.weights, &ft.tape, d_out, bi, t + 1, bi))
        });
        out.try_into()
            .unwrap_or_else(|_| unreachable!("one gradient per LSTM"))
    }

    /// Registers the weight gradients `g` of `lstm` with the optimiser's `into`.
    pub(crate) fn register(&self, g: Option<LstmGrads>, lstm: &Lstm, into: &mut GradientsParams) {
        let Some(g) = g else { return };
        let (i, h) = (lstm.w_x.dims()[0], lstm.hidden());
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
