//! A hand-written LSTM forward and backward pass for the CPU learner.
//!
//! Why: measured on this machine (one thread, batch 32, LSTM 64, 17 positions), the LSTM built
//! from burn-flex tensor operations cost about two thirds of a SAC update: each time step is a
//! dozen small tensor operations (plus their backward nodes), and burn-flex evaluates sigmoid
//! and tanh with scalar libm calls and a branch per element. Here one time step is one matrix
//! product (the `gemm` crate burn-flex itself uses) plus one fused, auto-vectorised loop over
//! the gates with a polynomial `exp`, and the backward pass is written out by hand.
//!
//! The kernel is used by [`crate::Learner`] when `fused_lstm = true` on the CPU; the burn
//! version in `nets.rs` (same parameters, same maths) runs on the GPU and is the reference the
//! tests compare against. Gradients are checked against finite differences in the tests.
//!
//! Layout: inputs and outputs are batch-major `[batch, positions, ·]`; internally time-major.
//! Gate order i, f, g, o (PyTorch's). `keep[b, t] = 0` holds the state at zero (front padding).
//! The backward pass stops at position `stop` (truncated BPTT: positions before it are burn-in,
//! as in R2D2, and receive no gradient).

/// Weights of one LSTM, row-major host copies.
#[derive(Clone, Debug, PartialEq)]
pub struct LstmWeights {
    /// Input values per position.
    pub input: usize,
    /// Hidden units H.
    pub hidden: usize,
    /// `[input, 4H]`.
    pub w_x: Vec<f32>,
    /// `[H, 4H]`.
    pub w_h: Vec<f32>,
    /// `[4H]`.
    pub b: Vec<f32>,
}

/// Gradients of the loss with respect to an LSTM's weights (same shapes as [`LstmWeights`]).
#[derive(Clone, Debug, PartialEq)]
pub struct LstmGrads {
    /// `[input, 4H]`.
    pub w_x: Vec<f32>,
    /// `[H, 4H]`.
    pub w_h: Vec<f32>,
    /// `[4H]`.
    pub b: Vec<f32>,
}

/// Activations saved by [`forward`] for [`backward`]. All time-major.
#[derive(Clone, Debug)]
pub struct LstmTape {
    batch: usize,
    positions: usize,
    input: usize,
    hidden: usize,
    x: Vec<f32>,
    keep: Vec<f32>,
    gates: Vec<f32>,
    c: Vec<f32>,
    tc: Vec<f32>,
    h: Vec<f32>,
}

/// `eˣ` to about 2e-7 relative error, branch-free so loops over it vectorise: `2^n · e^r` with
/// `n = round(x·log₂e)` and a degree-7 Taylor polynomial for `e^r`, |r| ≤ ln2/2.
#[inline(always)]
pub fn exp_approx(x: f32) -> f32 {
    let x = x.clamp(-87.0, 88.0);
    let t = x * std::f32::consts::LOG2_E;
    // round to nearest with the 1.5·2²³ trick (no SSE4.1 needed)
    let n = (t + 12_582_912.0) - 12_582_912.0;
    // Cody-Waite: ln 2 split in a part exact in f32 and a correction
    let r = (x - n * 0.693_359_4) - n * -2.121_944_4e-4;
    let p = 1.0
        + r * (1.0
            + r * (0.5
                + r * (1.0 / 6.0
                    + r * (1.0 / 24.0
                        + r * (1.0 / 120.0 + r * (1.0 / 720.0 + r * (1.0 / 5040.0)))))));
    // 2^n from the bits of (n + 127 + 2²³), whose low mantissa bits hold n + 127 (avoids a
    // float-to-int conversion, which does not vectorise on baseline x86-64)
    let biased = (n + (127.0 + 8_388_608.0)).to_bits() - 0x4B00_0000;
    p * f32::from_bits(biased << 23)
}

/// Logistic sigmoid via [`exp_approx`].
#[inline(always)]
pub fn sigmoid_approx(x: f32) -> f32 {
    1.0 / (1.0 + exp_approx(-x))
}

/// tanh as `2·sigmoid(2x) − 1` via [`exp_approx`] (absolute error about 2e-7): the identity
/// [`cells`] applies inline, kept for the accuracy test.
#[cfg(test)]
pub fn tanh_approx(x: f32) -> f32 {
    2.0 * sigmoid_approx(2.0 * x) - 1.0
}

/// `c[m×n] = (accumulate ? c : 0) + op(a)·op(b)`, row-major; `op(a)` is `m×k` (stored `k×m`
/// when `ta`), `op(b)` is `k×n` (stored `n×k` when `tb`). Single-threaded.
#[allow(clippy::too_many_arguments)]
pub fn matmul(
    c: &mut [f32],
    a: &[f32],
    b: &[f32],
    m: usize,
    k: usize,
    n: usize,
    ta: bool,
    tb: bool,
    accumulate: bool,
) {
    assert!(
        c.len() >= m * n && a.len() >= m * k && b.len() >= k * n,
        "matmul: slice too short"
    );
    if m == 0 || n == 0 {
        return;
    }
    if k == 0 {
        if !accumulate {
            c[..m * n].fill(0.0);
        }
        return;
    }
    // strides of op(a) (row i, column p) and op(b) (row p, column j)
    let (a_rs, a_cs) = if ta { (1, m as isize) } else { (k as isize, 1) };
    let (b_rs, b_cs) = if tb { (1, k as isize) } else { (n as isize, 1) };
    // SAFETY: the asserts above guarantee every index the strides reach lies inside the slices
    // (max index of op(a) is (m-1)·rs + (k-1)·cs < m·k, likewise for b and c), and `c` is
    // borrowed mutably so it does not alias `a` or `b`.
    unsafe {
        gemm::gemm(
            m,
            n,
            k,
            c.as_mut_ptr(),
            1,
            n as isize,
            accumulate,
            a.as_ptr(),
            a_cs,
            a_rs,
            b.as_ptr(),
            b_cs,
            b_rs,
            1.0,
            1.0,
            false,
            false,
            false,
            gemm::Parallelism::None,
        );
    }
}

/// `x ← sigmoid(x)` over a slice (a plain loop the compiler vectorises).
#[inline]
pub fn sigmoid_inplace(xs: &mut [f32]) {
    for x in xs {
        *x = sigmoid_approx(*x);
    }
}

/// The LSTM cell for `rows` rows at once. `g: [rows, 4H]` holds the pre-activations on entry
/// and the gate activations (i, f, g, o) on exit; `c: [rows, H]` holds the previous cell
/// state on entry and the new one on exit; `tc` receives tanh(c) and `h` the output.
pub fn cells(g: &mut [f32], c: &mut [f32], h: &mut [f32], tc: &mut [f32], hidden: usize) {
    let hu = hidden;
    // tanh(x) = 2·sigmoid(2x) − 1 on the candidate part, so that one vectorised sigmoid pass
    // activates all four gates
    for row in g.chunks_exact_mut(4 * hu) {
        for v in &mut row[2 * hu..3 * hu] {
            *v *= 2.0;
        }
    }
    sigmoid_inplace(g);
    for (((row, c), h), tc) in g
        .chunks_exact_mut(4 * hu)
        .zip(c.chunks_exact_mut(hu))
        .zip(h.chunks_exact_mut(hu))
        .zip(tc.chunks_exact_mut(hu))
    {
        let (i, rest) = row.split_at_mut(hu);
        let (f, rest) = rest.split_at_mut(hu);
        let (cand, o) = rest.split_at_mut(hu);
        for v in cand.iter_mut() {
            *v = 2.0 * *v - 1.0;
        }
        for (((c, i), f), cand) in c.iter_mut().zip(i.iter()).zip(f.iter()).zip(cand.iter()) {
            *c = f * *c + i * cand;
        }
        for (t, c) in tc.iter_mut().zip(c.iter()) {
            *t = 2.0 * *c;
        }
        sigmoid_inplace(tc);
        for ((h, t), o) in h.iter_mut().zip(tc.iter_mut()).zip(o.iter()) {
            *t = 2.0 * *t - 1.0;
            *h = o * *t;
        }
    }
}

/// Runs the LSTM over `x: [batch, positions, input]` (batch-major) from a zero state.
pub fn forward(
    w: &LstmWeights,
    x: &[f32],
    keep: &[f32],
    batch: usize,
    positions: usize,
) -> LstmTape {
    let (ni, hu) = (w.input, w.hidden);
    let g4 = 4 * hu;
    assert_eq!(x.len(), batch * positions * ni, "lstm forward: input size");
    assert_eq!(keep.len(), batch * positions, "lstm forward: keep size");
    // time-major copies
    let mut xt = vec![0.0; positions * batch * ni];
    let mut kt = vec![0.0; positions * batch];
    for b in 0..batch {
        for t in 0..positions {
            let src = (b * positions + t) * ni;
            xt[(t * batch + b) * ni..][..ni].copy_from_slice(&x[src..src + ni]);
            kt[t * batch + b] = keep[b * positions + t];
        }
    }
    let rows = positions * batch;
    let mut gates = vec![0.0; rows * g4];
    for r in 0..rows {
        gates[r * g4..(r + 1) * g4].copy_from_slice(&w.b);
    }
    matmul(&mut gates, &xt, &w.w_x, rows, ni, g4, false, false, true);
    let mut c = vec![0.0; rows * hu];
    let mut tc = vec![0.0; rows * hu];
    let mut h = vec![0.0; rows * hu];
    let bh = batch * hu;
    for t in 0..positions {
        if t > 0 {
            let (h_prev, _) = h.split_at(t * bh);
            matmul(
                &mut gates[t * batch * g4..(t + 1) * batch * g4],
                &h_prev[(t - 1) * bh..],
                &w.w_h,
                batch,
                hu,
                g4,
                false,
                false,
                true,
            );
            c.copy_within((t - 1) * bh..t * bh, t * bh);
        }
        cells(
            &mut gates[t * batch * g4..(t + 1) * batch * g4],
            &mut c[t * bh..(t + 1) * bh],
            &mut h[t * bh..(t + 1) * bh],
            &mut tc[t * bh..(t + 1) * bh],
            hu,
        );
        for b in 0..batch {
            if kt[t * batch + b] == 0.0 {
                c[t * bh + b * hu..t * bh + (b + 1) * hu].fill(0.0);
                h[t * bh + b * hu..t * bh + (b + 1) * hu].fill(0.0);
            }
        }
    }
    LstmTape {
        batch,
        positions,
        input: ni,
        hidden: hu,
        x: xt,
        keep: kt,
        gates,
        c,
        tc,
        h,
    }
}

impl LstmTape {
    /// Hidden outputs at positions `from..from + count`, batch-major `[batch, count, H]`.
    pub fn outputs(&self, from: usize, count: usize) -> Vec<f32> {
        let hu = self.hidden;
        let mut out = vec![0.0; self.batch * count * hu];
        for b in 0..self.batch {
            for k in 0..count {
                let r = (from + k) * self.batch + b;
                out[(b * count + k) * hu..][..hu].copy_from_slice(&self.h[r * hu..(r + 1) * hu]);
            }
        }
        out
    }
}

/// Gradients of the weights given `d_out = ∂L/∂h` at positions `from..from + count`
/// (batch-major `[batch, count, H]`), back-propagated through time down to position `stop`.
pub fn backward(
    w: &LstmWeights,
    tape: &LstmTape,
    d_out: &[f32],
    from: usize,
    count: usize,
    stop: usize,
) -> LstmGrads {
    let (batch, ni, hu) = (tape.batch, tape.input, tape.hidden);
    let g4 = 4 * hu;
    assert_eq!(
        d_out.len(),
        batch * count * hu,
        "lstm backward: gradient size"
    );
    assert!(
        from + count <= tape.positions && stop <= from,
        "lstm backward: positions"
    );
    let positions = from + count;
    let mut dgates = vec![0.0; positions * batch * g4];
    let mut dh_next = vec![0.0; batch * hu];
    let mut dc_next = vec![0.0; batch * hu];
    for t in (stop..positions).rev() {
        for b in 0..batch {
            let r = t * batch + b;
            let dh = &mut dh_next[b * hu..(b + 1) * hu];
            if t >= from {
                let src = &d_out[(b * count + t - from) * hu..][..hu];
                for (d, s) in dh.iter_mut().zip(src) {
                    *d += s;
                }
            }
            let dc_n = &mut dc_next[b * hu..(b + 1) * hu];
            let dg = &mut dgates[r * g4..(r + 1) * g4];
            if tape.keep[r] == 0.0 {
                dc_n.fill(0.0);
                continue;
            }
            let g = &tape.gates[r * g4..(r + 1) * g4];
            let tc = &tape.tc[r * hu..(r + 1) * hu];
            for k in 0..hu {
                let (i, f, cand, o) = (g[k], g[hu + k], g[2 * hu + k], g[3 * hu + k]);
                let c_prev = if t > 0 {
                    tape.c[(r - batch) * hu + k]
                } else {
                    0.0
                };
                let d_o = dh[k] * tc[k];
                let dc = dh[k] * o * (1.0 - tc[k] * tc[k]) + dc_n[k];
                dg[k] = dc * cand * i * (1.0 - i);
                dg[hu + k] = dc * c_prev * f * (1.0 - f);
                dg[2 * hu + k] = dc * i * (1.0 - cand * cand);
                dg[3 * hu + k] = d_o * o * (1.0 - o);
                dc_n[k] = dc * f;
            }
        }
        // ∂L/∂h(t-1) = dgates(t) · W_hᵀ (the state before `stop` receives nothing)
        if t > stop {
            matmul(
                &mut dh_next,
                &dgates[t * batch * g4..(t + 1) * batch * g4],
                &w.w_h,
                batch,
                g4,
                hu,
                false,
                true,
                false,
            );
        }
    }
    let rows = (positions - stop) * batch;
    let dg = &dgates[stop * batch * g4..];
    let mut d_wx = vec![0.0; ni * g4];
    matmul(
        &mut d_wx,
        &tape.x[stop * batch * ni..],
        dg,
        ni,
        rows,
        g4,
        true,
        false,
        false,
    );
    let mut d_wh = vec![0.0; hu * g4];
    // h(t-1) pairs with dgates(t); h(-1) = 0, so position 0 contributes nothing
    let first = stop.max(1);
    if first < positions {
        let rows_h = (positions - first) * batch;
        matmul(
            &mut d_wh,
            &tape.h[(first - 1) * batch * hu..],
            &dgates[first * batch * g4..],
            hu,
            rows_h,
            g4,
            true,
            false,
            false,
        );
    }
    let mut d_b = vec![0.0; g4];
    for row in dg.chunks_exact(g4) {
        for (d, v) in d_b.iter_mut().zip(row) {
            *d += v;
        }
    }
    LstmGrads {
        w_x: d_wx,
        w_h: d_wh,
        b: d_b,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    #[test]
    fn approximations_match_libm() {
        let mut worst = [0f32; 3];
        for i in -2000..=2000 {
            let x = i as f32 * 0.01;
            worst[0] = worst[0].max(((exp_approx(x) - x.exp()) / x.exp()).abs());
            worst[1] = worst[1].max((sigmoid_approx(x) - 1.0 / (1.0 + (-x).exp())).abs());
            worst[2] = worst[2].max((tanh_approx(x) - x.tanh()).abs());
        }
        assert!(
            worst[0] < 5e-7 && worst[1] < 5e-7 && worst[2] < 5e-7,
            "{worst:?}"
        );
        assert_eq!(exp_approx(-1000.0), (-87f32).exp().max(exp_approx(-87.0)));
        assert!(exp_approx(1000.0).is_finite());
    }

    #[test]
    fn matmul_matches_naive_with_transposes() {
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        let (m, k, n) = (3, 5, 4);
        let a: Vec<f32> = (0..m * k).map(|_| rng.random_range(-1.0..1.0)).collect();
        let b: Vec<f32> = (0..k * n).map(|_| rng.random_range(-1.0..1.0)).collect();
        let naive = |i: usize, j: usize| (0..k).map(|p| a[i * k + p] * b[p * n + j]).sum::<f32>();
        let at: Vec<f32> = (0..k * m).map(|q| a[(q % m) * k + q / m]).collect(); // [k, m]
        let bt: Vec<f32> = (0..n * k).map(|q| b[(q % k) * n + q / k]).collect(); // [n, k]
        for (ta, tb) in [(false, false), (true, false), (false, true), (true, true)] {
            let mut c = vec![1.0; m * n];
            let aa = if ta { &at } else { &a };
            let bb = if tb { &bt } else { &b };
            matmul(&mut c, aa, bb, m, k, n, ta, tb, true);
            for i in 0..m {
                for j in 0..n {
                    assert!(
                        (c[i * n + j] - 1.0 - naive(i, j)).abs() < 1e-5,
                        "ta {ta} tb {tb}"
                    );
                }
            }
        }
    }

    fn random_weights(rng: &mut ChaCha8Rng, input: usize, hidden: usize) -> LstmWeights {
        let mut u = |n: usize| {
            (0..n)
                .map(|_| rng.random_range(-0.6..0.6))
                .collect::<Vec<f32>>()
        };
        LstmWeights {
            input,
            hidden,
            w_x: u(input * 4 * hidden),
            w_h: u(hidden * 4 * hidden),
            b: u(4 * hidden),
        }
    }

    /// Loss Σ r ⊙ h over positions from..from+count, in f64 via the forward pass.
    #[allow(clippy::too_many_arguments)]
    fn loss(
        w: &LstmWeights,
        x: &[f32],
        keep: &[f32],
        batch: usize,
        pos: usize,
        r: &[f32],
        from: usize,
        count: usize,
    ) -> f64 {
        let tape = forward(w, x, keep, batch, pos);
        tape.outputs(from, count)
            .iter()
            .zip(r)
            .map(|(h, r)| f64::from(*h) * f64::from(*r))
            .sum()
    }

    #[test]
    fn gradients_match_finite_differences() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        let (batch, pos, input, hidden) = (3, 6, 2, 3);
        let w = random_weights(&mut rng, input, hidden);
        let x: Vec<f32> = (0..batch * pos * input)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        // sample 1 has one padded position in front
        let mut keep = vec![1.0; batch * pos];
        keep[pos] = 0.0;
        let (from, count, stop) = (2, 4, 0);
        let r: Vec<f32> = (0..batch * count * hidden)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let tape = forward(&w, &x, &keep, batch, pos);
        let g = backward(&w, &tape, &r, from, count, stop);
        let h = 1e-2f32;
        let mut worst = 0f64;
        for which in 0..3 {
            let n = [w.w_x.len(), w.w_h.len(), w.b.len()][which];
            for q in 0..n {
                let mut wp = w.clone();
                let mut wm = w.clone();
                let (p, m) = match which {
                    0 => (&mut wp.w_x[q], &mut wm.w_x[q]),
                    1 => (&mut wp.w_h[q], &mut wm.w_h[q]),
                    _ => (&mut wp.b[q], &mut wm.b[q]),
                };
                *p += h;
                *m -= h;
                let fd = (loss(&wp, &x, &keep, batch, pos, &r, from, count)
                    - loss(&wm, &x, &keep, batch, pos, &r, from, count))
                    / (2.0 * f64::from(h));
                let an = f64::from([&g.w_x, &g.w_h, &g.b][which][q]);
                worst = worst.max((fd - an).abs() / (1e-2 + fd.abs()));
            }
        }
        assert!(worst < 2e-3, "worst relative error {worst}");
    }

    /// Reference LSTM in f64: positions before `split` use `early`, the rest `late`;
    /// returns Σ r ⊙ h over positions from..from+count.
    #[allow(clippy::too_many_arguments)]
    fn ref_loss(
        early: &LstmWeights,
        late: &LstmWeights,
        split: usize,
        x: &[f32],
        batch: usize,
        pos: usize,
        r: &[f32],
        from: usize,
        count: usize,
    ) -> f64 {
        let (ni, hu) = (early.input, early.hidden);
        let sig = |v: f64| 1.0 / (1.0 + (-v).exp());
        let mut total = 0.0;
        for b in 0..batch {
            let (mut h, mut c) = (vec![0f64; hu], vec![0f64; hu]);
            for t in 0..pos {
                let w = if t < split { early } else { late };
                let mut g = vec![0f64; 4 * hu];
                for (j, gj) in g.iter_mut().enumerate() {
                    *gj = f64::from(w.b[j])
                        + (0..ni)
                            .map(|i| {
                                f64::from(x[(b * pos + t) * ni + i])
                                    * f64::from(w.w_x[i * 4 * hu + j])
                            })
                            .sum::<f64>()
                        + (0..hu)
                            .map(|i| h[i] * f64::from(w.w_h[i * 4 * hu + j]))
                            .sum::<f64>();
                }
                for k in 0..hu {
                    c[k] = sig(g[hu + k]) * c[k] + sig(g[k]) * g[2 * hu + k].tanh();
                    h[k] = sig(g[3 * hu + k]) * c[k].tanh();
                }
                if t >= from && t < from + count {
                    total += (0..hu)
                        .map(|k| h[k] * f64::from(r[(b * count + t - from) * hu + k]))
                        .sum::<f64>();
                }
            }
        }
        total
    }

    #[test]
    fn stop_truncates_backpropagation_through_time() {
        // With stop = s the gradient is that of the loss where the weights act as constants at
        // positions before s (the burn-in builds the state but is not trained).
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        let (batch, pos, input, hidden) = (2, 6, 2, 2);
        let w = random_weights(&mut rng, input, hidden);
        let x: Vec<f32> = (0..batch * pos * input)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let keep = vec![1.0; batch * pos];
        let (from, count, stop) = (3, 3, 2);
        let r: Vec<f32> = (0..batch * count * hidden)
            .map(|_| rng.random_range(-1.0..1.0))
            .collect();
        let tape = forward(&w, &x, &keep, batch, pos);
        let g = backward(&w, &tape, &r, from, count, stop);
        let h = 1e-3f32;
        let mut worst = 0f64;
        for q in 0..w.w_h.len() {
            let (mut wp, mut wm) = (w.clone(), w.clone());
            wp.w_h[q] += h;
            wm.w_h[q] -= h;
            let fd = (ref_loss(&w, &wp, stop, &x, batch, pos, &r, from, count)
                - ref_loss(&w, &wm, stop, &x, batch, pos, &r, from, count))
                / (2.0 * f64::from(h));
            worst = worst.max((fd - f64::from(g.w_h[q])).abs() / (1e-2 + fd.abs()));
        }
        assert!(
            worst < 2e-3,
            "truncated gradient, worst relative error {worst}"
        );
        // and it differs from the full gradient
        let full = backward(&w, &tape, &r, from, count, 0);
        assert!(full
            .w_h
            .iter()
            .zip(&g.w_h)
            .any(|(a, b)| (a - b).abs() > 1e-3));
    }
}
