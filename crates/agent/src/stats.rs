//! Significance tests of the experiment reports: two-tailed paired and Welch t-tests and the
//! one-way ANOVA, with the Student t and F distributions from `statrs`.
//!
//! Why statrs: the p-values need the regularised incomplete beta function; a hand-written
//! one is easy to get subtly wrong in the tails. The tests below check every function
//! against textbook values (Student's sleep data, R's `PlantGrowth`, t and F tables).
//!
//! Degenerate samples are answered, not refused: fewer than two values (or pairs) per side
//! give `None`; zero variance with a non-zero mean difference gives `t = ±∞, p = 0`, and
//! zero variance with no difference `t = 0, p = 1`, so that "two policies that succeed on
//! every episode" reads as "no difference" rather than as an error.

use serde::{Deserialize, Serialize};
use statrs::distribution::{ContinuousCDF, FisherSnedecor, StudentsT};

/// A t-test's result.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct TTest {
    /// Mean of the first sample minus mean of the second (paired: mean of the differences).
    pub mean_diff: f64,
    /// The t statistic.
    pub t: f64,
    /// Degrees of freedom (Welch: the Welch–Satterthwaite value, not an integer).
    pub df: f64,
    /// Two-tailed p-value.
    pub p: f64,
    /// Pairs (paired test) or the smaller sample size (Welch).
    pub n: usize,
}

/// A one-way ANOVA's result.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Anova {
    /// The F statistic (between-group over within-group mean square).
    pub f: f64,
    /// Between-group degrees of freedom (groups − 1).
    pub df_between: f64,
    /// Within-group degrees of freedom (values − groups).
    pub df_within: f64,
    /// p-value (upper tail of F).
    pub p: f64,
}

/// Mean and sample standard deviation (n − 1; 0 for one value; `(NaN, NaN)` for none).
pub fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len();
    if n == 0 {
        return (f64::NAN, f64::NAN);
    }
    let mean = xs.iter().sum::<f64>() / n as f64;
    if n == 1 {
        return (mean, 0.0);
    }
    let ss: f64 = xs.iter().map(|x| (x - mean).powi(2)).sum();
    (mean, (ss / (n - 1) as f64).sqrt())
}

/// Two-tailed p of a t statistic with `df` degrees of freedom.
pub fn t_two_tailed_p(t: f64, df: f64) -> f64 {
    if t.is_nan() || df.is_nan() || df <= 0.0 {
        return f64::NAN;
    }
    if t.is_infinite() {
        return 0.0;
    }
    match StudentsT::new(0.0, 1.0, df) {
        Ok(d) => (2.0 * d.sf(t.abs())).min(1.0),
        Err(_) => f64::NAN,
    }
}

/// The t result from a mean difference and its standard error, handling zero variance.
fn t_result(mean_diff: f64, se: f64, df: f64, n: usize) -> TTest {
    let t = if se > 0.0 {
        mean_diff / se
    } else if mean_diff == 0.0 {
        0.0
    } else {
        mean_diff.signum() * f64::INFINITY
    };
    TTest {
        mean_diff,
        t,
        df,
        p: if se > 0.0 || mean_diff != 0.0 {
            t_two_tailed_p(t, df)
        } else {
            1.0
        },
        n,
    }
}

/// Two-tailed paired Student's t-test of `a[i]` against `b[i]` (`None` for fewer than two
/// pairs or unequal lengths).
pub fn paired_t_test(a: &[f64], b: &[f64]) -> Option<TTest> {
    if a.len() != b.len() || a.len() < 2 {
        return None;
    }
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let n = d.len();
    let (mean, sd) = mean_sd(&d);
    Some(t_result(mean, sd / (n as f64).sqrt(), (n - 1) as f64, n))
}

/// Two-tailed Welch's unpaired t-test (unequal variances; `None` when a sample has fewer
/// than two values).
pub fn welch_t_test(a: &[f64], b: &[f64]) -> Option<TTest> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    let (ma, sa) = mean_sd(a);
    let (mb, sb) = mean_sd(b);
    let (va, vb) = (sa * sa / a.len() as f64, sb * sb / b.len() as f64);
    let se = (va + vb).sqrt();
    let df = if va + vb > 0.0 {
        (va + vb).powi(2) / (va * va / (a.len() - 1) as f64 + vb * vb / (b.len() - 1) as f64)
    } else {
        (a.len() + b.len() - 2) as f64
    };
    Some(t_result(ma - mb, se, df, a.len().min(b.len())))
}

/// One-way ANOVA over `groups` (`None` with fewer than two non-empty groups or no
/// within-group degrees of freedom). Zero within-group variance gives `F = ∞, p = 0` when
/// the group means differ and `F = 0, p = 1` when they do not.
pub fn one_way_anova(groups: &[Vec<f64>]) -> Option<Anova> {
    let groups: Vec<&Vec<f64>> = groups.iter().filter(|g| !g.is_empty()).collect();
    let k = groups.len();
    let n: usize = groups.iter().map(|g| g.len()).sum();
    if k < 2 || n <= k {
        return None;
    }
    let grand = groups.iter().flat_map(|g| g.iter()).sum::<f64>() / n as f64;
    let mut ss_between = 0.0;
    let mut ss_within = 0.0;
    for g in &groups {
        let (m, _) = mean_sd(g);
        ss_between += g.len() as f64 * (m - grand).powi(2);
        ss_within += g.iter().map(|x| (x - m).powi(2)).sum::<f64>();
    }
    let (df_b, df_w) = ((k - 1) as f64, (n - k) as f64);
    let (ms_b, ms_w) = (ss_between / df_b, ss_within / df_w);
    // Sums of squares below rounding noise of the values count as zero.
    let tiny = 1e-12
        * groups
            .iter()
            .flat_map(|g| g.iter())
            .map(|x| x * x)
            .sum::<f64>();
    let (f, p) = if ss_within > tiny {
        let f = ms_b / ms_w;
        let p = FisherSnedecor::new(df_b, df_w).map_or(f64::NAN, |d| d.sf(f));
        (f, p)
    } else if ss_between > tiny {
        (f64::INFINITY, 0.0)
    } else {
        (0.0, 1.0)
    };
    Some(Anova {
        f,
        df_between: df_b,
        df_within: df_w,
        p,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    // Student (1908) / Cushny & Peebles: extra hours of sleep under two drugs, ten patients
    // (R's `sleep` data set).
    const SLEEP1: [f64; 10] = [0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0];
    const SLEEP2: [f64; 10] = [1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4];

    #[test]
    fn t_distribution_matches_the_table() {
        // t tables: t(0.975; 10) = 2.228, t(0.995; 5) = 4.032, t(0.975; 1) = 12.706
        assert!((t_two_tailed_p(2.228, 10.0) - 0.05).abs() < 2e-4);
        assert!((t_two_tailed_p(-4.032, 5.0) - 0.01).abs() < 1e-4);
        assert!((t_two_tailed_p(12.706, 1.0) - 0.05).abs() < 1e-4);
        assert_eq!(t_two_tailed_p(0.0, 7.0), 1.0);
        assert_eq!(t_two_tailed_p(f64::INFINITY, 7.0), 0.0);
    }

    #[test]
    fn paired_test_on_students_sleep_data() {
        // R: t.test(extra ~ group, data = sleep, paired = TRUE):
        // t = -4.0621, df = 9, p-value = 0.002833, mean difference -1.58
        let r = paired_t_test(&SLEEP1, &SLEEP2).unwrap();
        assert!((r.t + 4.0621).abs() < 1e-4, "{r:?}");
        assert_eq!(r.df, 9.0);
        assert!((r.p - 0.002833).abs() < 1e-6, "{r:?}");
        assert!((r.mean_diff + 1.58).abs() < 1e-12);
        assert_eq!(r.n, 10);
    }

    #[test]
    fn welch_test_on_students_sleep_data() {
        // R: t.test(extra ~ group, data = sleep): t = -1.8608, df = 17.776, p-value = 0.07939
        let r = welch_t_test(&SLEEP1, &SLEEP2).unwrap();
        assert!((r.t + 1.8608).abs() < 1e-4, "{r:?}");
        assert!((r.df - 17.776).abs() < 1e-3, "{r:?}");
        assert!((r.p - 0.07939).abs() < 1e-5, "{r:?}");
    }

    #[test]
    fn anova_on_plant_growth() {
        // R: summary(aov(weight ~ group, data = PlantGrowth)): F = 4.846 on 2 and 27 df,
        // p = 0.01591
        let ctrl = vec![4.17, 5.58, 5.18, 6.11, 4.50, 4.61, 5.17, 4.53, 5.33, 5.14];
        let trt1 = vec![4.81, 4.17, 4.41, 3.59, 5.87, 3.83, 6.03, 4.89, 4.32, 4.69];
        let trt2 = vec![6.31, 5.12, 5.54, 5.50, 5.37, 5.29, 4.92, 6.15, 5.80, 5.26];
        let a = one_way_anova(&[ctrl, trt1, trt2]).unwrap();
        assert!((a.f - 4.846).abs() < 1e-3, "{a:?}");
        assert_eq!((a.df_between, a.df_within), (2.0, 27.0));
        assert!((a.p - 0.01591).abs() < 1e-5, "{a:?}");
        // F table: F(0.95; 2, 27) = 3.354
        let d = FisherSnedecor::new(2.0, 27.0).unwrap();
        assert!((d.sf(3.354) - 0.05).abs() < 1e-4);
    }

    #[test]
    fn two_group_anova_is_the_squared_pooled_t_test() {
        // With two groups, F = t² of Student's pooled-variance t-test and the p-values agree.
        let a = one_way_anova(&[SLEEP1.to_vec(), SLEEP2.to_vec()]).unwrap();
        let (m1, s1) = mean_sd(&SLEEP1);
        let (m2, s2) = mean_sd(&SLEEP2);
        let sp = ((s1 * s1 + s2 * s2) / 2.0).sqrt();
        let t = (m1 - m2) / (sp * (2.0f64 / 10.0).sqrt());
        assert!((a.f - t * t).abs() < 1e-9);
        assert!((a.p - t_two_tailed_p(t, 18.0)).abs() < 1e-9);
    }

    #[test]
    fn degenerate_samples() {
        assert!(paired_t_test(&[1.0], &[0.0]).is_none());
        assert!(paired_t_test(&[1.0, 2.0], &[0.0]).is_none());
        assert!(welch_t_test(&[1.0], &[0.0, 1.0]).is_none());
        // every pair differs by the same amount: certain difference
        let r = paired_t_test(&[1.0, 1.0, 1.0], &[0.0, 0.0, 0.0]).unwrap();
        assert_eq!((r.t, r.p), (f64::INFINITY, 0.0));
        // identical samples: no difference
        let r = paired_t_test(&[1.0, 1.0], &[1.0, 1.0]).unwrap();
        assert_eq!((r.t, r.p), (0.0, 1.0));
        let r = welch_t_test(&[1.0, 1.0], &[1.0, 1.0, 1.0]).unwrap();
        assert_eq!(r.p, 1.0);
        let a = one_way_anova(&[vec![1.0, 1.0], vec![1.0, 1.0]]).unwrap();
        assert_eq!((a.f, a.p), (0.0, 1.0));
        let a = one_way_anova(&[vec![1.0, 1.0], vec![0.0, 0.0]]).unwrap();
        assert_eq!((a.f, a.p), (f64::INFINITY, 0.0));
        assert!(one_way_anova(&[vec![1.0, 2.0]]).is_none());
        assert!(one_way_anova(&[vec![1.0], vec![2.0]]).is_none());
        let (m, s) = mean_sd(&[]);
        assert!(m.is_nan() && s.is_nan());
    }
}
