//! What an experiment report says, as plain data: the Table 2/3 rows (each reward's best
//! models and each baseline on the same evaluation episodes), the spread across seeds, the
//! significance tests and the learning curves. The CLI writes it as markdown and pictures.
//!
//! **Pairing.** Every controller runs the same evaluation episodes (the experiment's
//! schedule). A paired test of reward A against reward B pairs A's seed-s model with B's
//! seed-s model on the same episode, for every seed and episode (n = seeds × episodes); a
//! test against a baseline pairs each model's episode with the baseline's run of that
//! episode. Procedure time pairs only episodes both succeeded in, path ratio only episodes
//! both failed (the paper's metrics are defined on those subsets). **Unpaired**: Welch's
//! t-test on the per-seed success rates (the seed-to-seed spread of training), and
//! [`compare_experiments`] between two experiments' evaluations of one reward (different
//! episodes). **ANOVA**: one-way per metric over the rewards' per-episode values.

use env::{summarise, EpisodeMetrics, MetricsSummary, RewardKind};
use serde::{Deserialize, Serialize};

use crate::error::AgentError;
use crate::experiment::grid::{best_row, learning_curve, EpisodeEvals, ExperimentDir, RunStatus};
use crate::experiment::spec::RunId;
use crate::stats::{mean_sd, one_way_anova, paired_t_test, welch_t_test, Anova, TTest};

/// Significance threshold (the paper's p = 0.05).
pub const ALPHA: f64 = 0.05;

/// A compared metric (the paper's Table 2/3 columns).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Metric {
    /// Success, % of episodes (each episode 0 or 100).
    Success,
    /// Procedure time of successful episodes, s.
    ProcedureTime,
    /// Path ratio of unsuccessful episodes, %.
    PathRatio,
    /// Mean guidewire tip force of an episode, N.
    MeanForce,
}

impl Metric {
    /// All four, in table order.
    pub const ALL: [Metric; 4] = [
        Metric::Success,
        Metric::ProcedureTime,
        Metric::PathRatio,
        Metric::MeanForce,
    ];

    /// Column title with unit.
    pub fn title(self) -> &'static str {
        match self {
            Metric::Success => "success (%)",
            Metric::ProcedureTime => "procedure time (s)",
            Metric::PathRatio => "path ratio (%)",
            Metric::MeanForce => "mean tip force (N)",
        }
    }

    /// The episode's value, when the metric is defined for it.
    pub fn value(self, m: &EpisodeMetrics) -> Option<f64> {
        match self {
            Metric::Success => Some(if m.success { 100.0 } else { 0.0 }),
            Metric::ProcedureTime => m.procedure_time_s,
            Metric::PathRatio => m.path_ratio.map(|r| 100.0 * r),
            Metric::MeanForce => Some(m.mean_tip_force_n),
        }
    }
}

/// A controller's row: one reward's best models (one per finished seed) or a baseline.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Row {
    /// `R1` … or the baseline's name.
    pub label: String,
    /// The reward, for a reward row.
    pub reward: Option<RewardKind>,
    /// Seeds whose best model is in the row.
    pub seeds: Vec<u64>,
    /// All episodes of all its models together (the table's mean ± SD; the tip force pooled
    /// over steps as in `endonav eval`).
    pub pooled: MetricsSummary,
    /// Each seed's success rate, % (spread across seeds).
    pub seed_success: Vec<f64>,
    /// Exploration steps of each seed's best model.
    pub best_steps: Vec<u64>,
    /// Per seed, per episode metrics (a baseline has one "seed").
    pub episodes: Vec<Vec<EpisodeMetrics>>,
}

/// One paired test.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct PairedTest {
    /// The metric.
    pub metric: Metric,
    /// First controller.
    pub a: String,
    /// Second controller.
    pub b: String,
    /// The result (`None` when fewer than two pairs have the metric defined).
    pub test: Option<TTest>,
}

/// How a reward fares against push-only on success.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Verdict {
    /// The reward.
    pub reward: String,
    /// The paired test of success (reward − push), percentage points.
    pub test: Option<TTest>,
    /// Significantly better than push-only (difference > 0 and p < 0.05).
    pub beats_push: bool,
}

/// A run whose best model matched or not its own `metrics.csv` when re-evaluated.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Consistency {
    /// The run.
    pub run: String,
    /// Success of the best row in `metrics.csv`, %.
    pub logged: f64,
    /// Success of `best/` re-evaluated on the same episodes, %.
    pub reevaluated: f64,
}

/// A run's learning curve: its name, its reward, `(exploration steps, success 0–1)` per
/// evaluation.
pub type Curve = (String, RewardKind, Vec<(u64, f64)>);

/// Everything a report shows.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Analysis {
    /// One row per reward that has at least one finished run.
    pub rewards: Vec<Row>,
    /// One row per baseline.
    pub baselines: Vec<Row>,
    /// Paired tests between rewards, per metric.
    pub reward_pairs: Vec<PairedTest>,
    /// Paired tests of every reward against every baseline, per metric.
    pub against_baselines: Vec<PairedTest>,
    /// Welch's t-test on per-seed success rates between rewards (needs ≥ 2 seeds each).
    pub seed_welch: Vec<PairedTest>,
    /// One-way ANOVA over the rewards, per metric.
    pub anova: Vec<(Metric, Option<Anova>)>,
    /// Each reward against push-only.
    pub verdicts: Vec<Verdict>,
    /// Learning curves `(steps, success 0–1)` of every run with evaluations.
    pub curves: Vec<Curve>,
    /// Runs of the grid not finished (left out of the tables).
    pub unfinished: Vec<String>,
    /// Re-evaluation check of each best model.
    pub consistency: Vec<Consistency>,
}

fn values(eps: &[EpisodeMetrics], metric: Metric) -> Vec<f64> {
    eps.iter().filter_map(|m| metric.value(m)).collect()
}

/// Pairs of `metric` values of two episode lists over the same episodes (both defined).
fn pairs(a: &[EpisodeMetrics], b: &[EpisodeMetrics], metric: Metric) -> (Vec<f64>, Vec<f64>) {
    a.iter()
        .zip(b)
        .filter_map(|(x, y)| Some((metric.value(x)?, metric.value(y)?)))
        .unzip()
}

fn row(label: &str, reward: Option<RewardKind>, evals: &[(u64, EpisodeEvals)]) -> Row {
    let episodes: Vec<Vec<EpisodeMetrics>> = evals
        .iter()
        .map(|(_, e)| e.episodes.iter().map(|r| r.metrics.clone()).collect())
        .collect();
    let all: Vec<EpisodeMetrics> = episodes.iter().flatten().cloned().collect();
    Row {
        label: label.to_string(),
        reward,
        seeds: evals.iter().map(|(s, _)| *s).collect(),
        pooled: summarise(&all),
        seed_success: episodes
            .iter()
            .map(|e| 100.0 * summarise(e).success_rate)
            .collect(),
        best_steps: evals
            .iter()
            .filter_map(|(_, e)| e.exploration_steps)
            .collect(),
        episodes,
    }
}

/// Paired test of two rows on `metric`: seed i of `a` with seed i of `b`, or with the
/// baseline's one evaluation when `b` has one.
fn paired(a: &Row, b: &Row, metric: Metric) -> PairedTest {
    let mut xs = Vec::new();
    let mut ys = Vec::new();
    for (i, ea) in a.episodes.iter().enumerate() {
        let eb = if b.episodes.len() == 1 {
            &b.episodes[0]
        } else if let Some(e) = b.episodes.get(i) {
            e
        } else {
            continue;
        };
        let (x, y) = pairs(ea, eb, metric);
        xs.extend(x);
        ys.extend(y);
    }
    PairedTest {
        metric,
        a: a.label.clone(),
        b: b.label.clone(),
        test: paired_t_test(&xs, &ys),
    }
}

/// Analyses an experiment folder: evaluates what is missing (each finished run's best model
/// and each baseline on the evaluation episodes, saved under `evals/`), then builds the
/// tables and tests. Unfinished runs are listed, not used.
pub fn analyse(x: &ExperimentDir) -> Result<Analysis, AgentError> {
    let spec = &x.spec;
    let mut unfinished = Vec::new();
    let mut curves = Vec::new();
    let mut consistency = Vec::new();
    let mut by_reward: Vec<(RewardKind, Vec<(u64, EpisodeEvals)>)> = Vec::new();
    for &reward in &spec.rewards {
        let mut evals = Vec::new();
        for &seed in &spec.seeds {
            let id = RunId { reward, seed };
            let metrics = x.run_dir(id).join("metrics.csv");
            if metrics.exists() {
                curves.push((id.name(), reward, learning_curve(&metrics)?));
            }
            if x.status(id) != RunStatus::Finished {
                unfinished.push(id.name());
                continue;
            }
            let e = x.run_evals(id)?;
            if let Some(b) = best_row(&metrics)? {
                consistency.push(Consistency {
                    run: id.name(),
                    logged: 100.0 * b.success_rate,
                    reevaluated: 100.0
                        * summarise(
                            &e.episodes
                                .iter()
                                .map(|r| r.metrics.clone())
                                .collect::<Vec<_>>(),
                        )
                        .success_rate,
                });
            }
            evals.push((seed, e));
        }
        if !evals.is_empty() {
            by_reward.push((reward, evals));
        }
    }
    let rewards: Vec<Row> = by_reward
        .iter()
        .map(|(r, e)| row(r.name(), Some(*r), e))
        .collect();
    let baselines = spec
        .baselines
        .iter()
        .map(|b| Ok(row(b, None, &[(0, x.baseline_evals(b)?)])))
        .collect::<Result<Vec<_>, AgentError>>()?;
    let mut reward_pairs = Vec::new();
    let mut seed_welch = Vec::new();
    for (i, a) in rewards.iter().enumerate() {
        for b in &rewards[i + 1..] {
            for m in Metric::ALL {
                reward_pairs.push(paired(a, b, m));
            }
            seed_welch.push(PairedTest {
                metric: Metric::Success,
                a: a.label.clone(),
                b: b.label.clone(),
                test: welch_t_test(&a.seed_success, &b.seed_success),
            });
        }
    }
    let against_baselines = rewards
        .iter()
        .flat_map(|a| {
            baselines
                .iter()
                .flat_map(move |b| Metric::ALL.map(|m| paired(a, b, m)))
        })
        .collect::<Vec<_>>();
    let anova = Metric::ALL
        .iter()
        .map(|&m| {
            let groups: Vec<Vec<f64>> = rewards
                .iter()
                .map(|r| r.episodes.iter().flat_map(|e| values(e, m)).collect())
                .collect();
            (m, one_way_anova(&groups))
        })
        .collect();
    let verdicts = against_baselines
        .iter()
        .filter(|t| t.metric == Metric::Success && t.b == "push")
        .map(|t| Verdict {
            reward: t.a.clone(),
            test: t.test,
            beats_push: t.test.is_some_and(|r| r.mean_diff > 0.0 && r.p < ALPHA),
        })
        .collect();
    Ok(Analysis {
        rewards,
        baselines,
        reward_pairs,
        against_baselines,
        seed_welch,
        anova,
        verdicts,
        curves,
        unfinished,
        consistency,
    })
}

/// Welch's t-test per metric between two experiments' rows of the same reward (their
/// episodes differ, so the test is unpaired): `(reward, metric, test)`.
pub fn compare_experiments(a: &Analysis, b: &Analysis) -> Vec<(String, Metric, Option<TTest>)> {
    let mut out = Vec::new();
    for ra in &a.rewards {
        let Some(rb) = b.rewards.iter().find(|r| r.label == ra.label) else {
            continue;
        };
        for m in Metric::ALL {
            let xa: Vec<f64> = ra.episodes.iter().flat_map(|e| values(e, m)).collect();
            let xb: Vec<f64> = rb.episodes.iter().flat_map(|e| values(e, m)).collect();
            out.push((ra.label.clone(), m, welch_t_test(&xa, &xb)));
        }
    }
    out
}

/// Mean ± SD of a list (across seeds), `None` when empty.
pub fn spread(xs: &[f64]) -> Option<(f64, f64)> {
    (!xs.is_empty()).then(|| mean_sd(xs))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn ep(success: bool, t: f64, force: f64) -> EpisodeMetrics {
        EpisodeMetrics {
            success,
            steps: 10,
            procedure_time_s: success.then_some(t),
            path_ratio: (!success).then_some(t / 10.0),
            mean_tip_force_n: force,
            ..Default::default()
        }
    }

    fn row_of(label: &str, seeds: Vec<Vec<EpisodeMetrics>>) -> Row {
        let all: Vec<EpisodeMetrics> = seeds.iter().flatten().cloned().collect();
        Row {
            label: label.into(),
            reward: None,
            seeds: (0..seeds.len() as u64).collect(),
            pooled: summarise(&all),
            seed_success: seeds
                .iter()
                .map(|e| 100.0 * summarise(e).success_rate)
                .collect(),
            best_steps: vec![],
            episodes: seeds,
        }
    }

    #[test]
    fn pairs_match_seeds_and_episodes_and_subsets() {
        let a = row_of(
            "A",
            vec![
                vec![ep(true, 3.0, 0.1), ep(true, 4.0, 0.2), ep(false, 5.0, 0.3)],
                vec![ep(true, 2.0, 0.1), ep(false, 4.0, 0.2), ep(true, 6.0, 0.3)],
            ],
        );
        let push = row_of(
            "push",
            vec![vec![
                ep(false, 1.0, 0.0),
                ep(true, 5.0, 0.1),
                ep(false, 2.0, 0.2),
            ]],
        );
        // success pairs: 2 seeds × 3 episodes against the one baseline evaluation
        let t = paired(&a, &push, Metric::Success).test.unwrap();
        assert_eq!(t.n, 6);
        // differences (A − push): 100, 0, 0, 100, −100, 100 → mean 200/6
        assert!((t.mean_diff - 200.0 / 6.0).abs() < 1e-12);
        // procedure time only where both succeeded: seed 0 episode 1 (4 − 5) only → n = 1
        assert!(paired(&a, &push, Metric::ProcedureTime).test.is_none());
        // path ratio only where both failed: seed 0 ep 2 (50 − 20), seed 1 ep 0? no (A succeeded)
        let pr = pairs(&a.episodes[0], &push.episodes[0], Metric::PathRatio);
        assert_eq!(pr, (vec![50.0], vec![20.0]));
        // two seeds against two seeds pair seed by seed
        let b = row_of("B", a.episodes.clone());
        let t = paired(&a, &b, Metric::MeanForce).test.unwrap();
        assert_eq!((t.n, t.p), (6, 1.0));
    }

    #[test]
    fn metric_values_follow_the_papers_definitions() {
        let s = ep(true, 3.5, 0.2);
        let f = ep(false, 4.0, 0.3);
        assert_eq!(Metric::Success.value(&s), Some(100.0));
        assert_eq!(Metric::Success.value(&f), Some(0.0));
        assert_eq!(Metric::ProcedureTime.value(&s), Some(3.5));
        assert_eq!(Metric::ProcedureTime.value(&f), None);
        assert_eq!(Metric::PathRatio.value(&s), None);
        assert_eq!(Metric::PathRatio.value(&f), Some(40.0));
        assert_eq!(Metric::MeanForce.value(&f), Some(0.3));
    }
}
