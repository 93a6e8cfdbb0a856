//! The partition-function estimator: per episode context ("group"), the log normaliser of
//! `p_θ(τ) = q(τ)·e^{f_θ(τ)} / Z` from the group's demonstrations and background
//! trajectories, and the self-normalised importance weights that turn `∇ log Z = E_{p_θ}[∇f]`
//! into a weighted sum over the sample.
//!
//! Samples come from the mixture `m = ρ·p_D + (1−ρ)·q`: demonstrations (from the
//! demonstrator `p_D`) and background trajectories (from the fixed sampler `q`). With the
//! demonstrator's density approximated by the model itself (`p_D ≈ p_θ`, exact at the
//! optimum; the guided-cost-learning device, Finn et al. 2016), the importance ratio
//! `q/m = 1 / (ρ·e^{f}/Z + 1 − ρ)` needs no sampler density at all, and
//! `Z = E_m[e^f·q/m]` becomes the self-consistency equation
//!
//! ```text
//! Z = Σ_j c_j · e^{f_j} / (ρ·e^{f_j}/Z + 1 − ρ),   c_j = ρ/n_D (demos), (1−ρ)/n_B (background)
//! ```
//!
//! (the bridge-sampling estimator of Meng & Wong 1996 with the model as one bridge end). Its
//! root is unique (see [`estimate_group`]). Because the demonstrations are in the sample,
//! `Ẑ` grows with their own weights: once the model puts its mass on a group's
//! demonstrations (`Σ_D π_j → 1`), their gradient `π_j − 1/n_D` vanishes and the fit stops
//! pushing them up. Without them, `Ẑ = mean_B e^{f}` would not depend on the
//! demonstrations at all, and raising `f` on them alone would lower the loss without end.
//! The weights `π_j = c_j·e^{f_j}·(q/m)_j / Z` sum to 1; with them the gradient of the
//! group's negative log-likelihood is `−mean_D ∇f + Σ_j π_j ∇f_j`, which is also the
//! gradient of noise-contrastive estimation with `log Z` as the learned offset.

/// One group's estimate.
#[derive(Clone, Debug, PartialEq)]
pub struct GroupEstimate {
    /// `log Ẑ`.
    pub log_z: f64,
    /// `π_j` for every trajectory of the group, in input order (they sum to 1).
    pub weights: Vec<f64>,
    /// Effective sample size of the weights, `1 / Σ π_j²` (1 … number of trajectories).
    pub ess: f64,
    /// `Σ_{j ∈ demos} π_j`: the share of the model's mass the demonstrations carry.
    pub demo_share: f64,
}

fn log_sum_exp(v: impl Iterator<Item = f64> + Clone) -> f64 {
    let m = v.clone().fold(f64::NEG_INFINITY, f64::max);
    if !m.is_finite() {
        return m;
    }
    m + v.map(|x| (x - m).exp()).sum::<f64>().ln()
}

/// `log σ(x) = −log(1 + e^{−x})`, stable for large |x|.
pub(crate) fn log_sigmoid(x: f64) -> f64 {
    if x >= 0.0 {
        -(-x).exp().ln_1p()
    } else {
        x - x.exp().ln_1p()
    }
}

/// Solve the self-consistency equation for one group. `f[j]` is `f_θ(τ_j)`, `is_demo[j]`
/// its stratum, `rho` the demonstrator's mixture share. `None` unless the group has at
/// least one demonstration and one background trajectory and every `f` is finite.
///
/// Dividing the equation by `Z` gives, with `ℓ_j = f_j − y + log(ρ/(1−ρ))` and `y = log Z`,
/// `(ρ/n_D)·Σ_D σ(−ℓ_j) = ((1−ρ)/n_B)·Σ_B σ(ℓ_j)`: the left side rises and the right side
/// falls with `y`, and both are sums of log-sigmoids, so the root is found by bisection on
/// the difference of their logarithms without cancellation (the plain form `Z = Σ …`
/// cancels to rounding when one trajectory dominates).
pub fn estimate_group(f: &[f64], is_demo: &[bool], rho: f64) -> Option<GroupEstimate> {
    let n_d = is_demo.iter().filter(|&&d| d).count();
    let n_b = is_demo.len() - n_d;
    if f.len() != is_demo.len() || n_d == 0 || n_b == 0 || f.iter().any(|v| !v.is_finite()) {
        return None;
    }
    let beta = 1.0 - rho;
    let ln_odds = (rho / beta).ln();
    let (ln_wd, ln_wb) = ((rho / n_d as f64).ln(), (beta / n_b as f64).ln());
    // g(y) = log LHS − log RHS, increasing in y.
    let g = |y: f64| {
        let lhs = log_sum_exp(
            (0..f.len())
                .filter(|&j| is_demo[j])
                .map(|j| log_sigmoid(-(f[j] - y + ln_odds))),
        );
        let rhs = log_sum_exp(
            (0..f.len())
                .filter(|&j| !is_demo[j])
                .map(|j| log_sigmoid(f[j] - y + ln_odds)),
        );
        (ln_wd + lhs) - (ln_wb + rhs)
    };
    let (fmin, fmax) = f
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &v| {
            (a.min(v), b.max(v))
        });
    let (mut lo, mut hi) = (fmin - 1.0, fmax + 1.0);
    let mut step = 1.0;
    while g(lo) > 0.0 || g(hi) < 0.0 {
        step *= 2.0;
        lo = fmin - step;
        hi = fmax + step;
        if step > 1e8 {
            return None;
        }
    }
    // Bisection: 200 halvings reach f64 resolution from any bracket.
    for _ in 0..200 {
        let mid = 0.5 * (lo + hi);
        if mid <= lo || mid >= hi {
            break;
        }
        if g(mid) < 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let y = 0.5 * (lo + hi);
    // π_j = (c_j/ρ)·σ(ℓ_j): 1/n_D·σ for demonstrations, (1−ρ)/(ρ·n_B)·σ for background.
    let mut weights: Vec<f64> = (0..f.len())
        .map(|j| {
            let w = if is_demo[j] {
                1.0 / n_d as f64
            } else {
                beta / (rho * n_b as f64)
            };
            w * log_sigmoid(f[j] - y + ln_odds).exp()
        })
        .collect();
    let s: f64 = weights.iter().sum();
    for w in &mut weights {
        *w /= s; // they sum to 1 at the root; this removes the bisection's last rounding
    }
    let ess = 1.0 / weights.iter().map(|w| w * w).sum::<f64>();
    let demo_share = weights
        .iter()
        .zip(is_demo)
        .filter(|(_, &d)| d)
        .map(|(w, _)| w)
        .sum();
    Some(GroupEstimate {
        log_z: y,
        weights,
        ess,
        demo_share,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;
    use rand_chacha::ChaCha8Rng;
    use rand_distr::{Distribution, Normal};

    #[test]
    fn one_demo_one_background_by_hand() {
        // ρ = ½, u = e^{a1}, v = e^{a2}: 1 = u/(u+Z) + v/(v+Z) ⇒ Z² = uv, log Z = (a1 + a2)/2,
        // π_1 = u/(u+Z).
        let e = estimate_group(&[2.0, 0.0], &[true, false], 0.5).unwrap();
        assert!((e.log_z - 1.0).abs() < 1e-12, "{}", e.log_z);
        let u = 2f64.exp();
        let z = 1f64.exp();
        assert!((e.weights[0] - u / (u + z)).abs() < 1e-12);
        assert!((e.weights.iter().sum::<f64>() - 1.0).abs() < 1e-12);
        assert!((e.demo_share - e.weights[0]).abs() < 1e-15);
        // Equal log-weights: Z = 1, equal shares, ESS 2.
        let e = estimate_group(&[0.0, 0.0], &[true, false], 0.5).unwrap();
        assert!(e.log_z.abs() < 1e-12 && (e.ess - 2.0).abs() < 1e-9);
    }

    #[test]
    fn huge_log_weights_stay_finite_and_bounded() {
        // A demonstration far above every background trajectory: for e^{f_D} ≫ Z ≫ e^{f_B}
        // the equation reads Z² ≈ e^{f_D}·Σ_B c_j e^{f_j}/(1−ρ), here
        // log Z = (2000 + log(½·(e^{−5} + e^{3})))/2; the demonstration carries almost all
        // the mass, so its gradient π_D − 1 vanishes: the fit stops pushing it up.
        let e = estimate_group(&[2000.0, -5.0, 3.0], &[true, false, false], 0.5).unwrap();
        let want = 0.5 * (2000.0 + (0.5 * ((-5f64).exp() + 3f64.exp())).ln());
        assert!((e.log_z - want).abs() < 1e-9, "{} vs {want}", e.log_z);
        assert!(e.demo_share <= 1.0 + 1e-12 && 1.0 - e.demo_share < 1e-100);
        assert!(estimate_group(&[1.0, 2.0], &[true, true], 0.5).is_none());
        assert!(estimate_group(&[1.0, f64::NAN], &[true, false], 0.5).is_none());
    }

    #[test]
    fn consistent_for_a_known_normaliser() {
        // Background f ~ N(0, 1) under q; demonstrations from p ∝ q·e^f, i.e. f ~ N(1, 1);
        // the true Z = E_q[e^f] = e^{1/2}.
        let mut rng = ChaCha8Rng::seed_from_u64(7);
        let (q, p) = (
            Normal::new(0.0, 1.0).unwrap(),
            Normal::new(1.0, 1.0).unwrap(),
        );
        let mut f = Vec::new();
        let mut d = Vec::new();
        for _ in 0..20_000 {
            f.push(p.sample(&mut rng));
            d.push(true);
            f.push(q.sample(&mut rng));
            d.push(false);
        }
        for rho in [0.2, 0.5, 0.8] {
            let e = estimate_group(&f, &d, rho).unwrap();
            assert!((e.log_z - 0.5).abs() < 0.02, "rho {rho}: {}", e.log_z);
        }
    }
}
