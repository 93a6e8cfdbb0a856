//! Episode metrics (the paper's definitions) and their aggregation over episodes.
//!
//! Definitions (paper, "Experimental design and evaluation" and Table 2's caption):
//! - **success**: the guidewire tip came within `success_radius_mm` of the target.
//! - **procedure time**: steps / control rate, s, for successful episodes only.
//! - **path ratio**: for unsuccessful episodes only, the share of the initial path length
//!   covered, 1 − pathlength(end) / pathlength(start) (as stEVE's `PathRatio`; negative when
//!   the tip ended farther away than it started).
//! - **tip force**: the guidewire tip force magnitude at each step (the reading chosen by
//!   `force_sample`; the wall force on the wire's distal 3 mm whether or not the catheter
//!   covers it); mean and maximum. The same for the catheter's tip and for whichever device
//!   leads (`*_catheter_tip_force_n`, `*_lead_tip_force_n`).
//! - **force penalty**: the steps on which the guidewire tip force exceeds
//!   `force_threshold_n`, and the penalty 0.01·(‖P‖ − threshold) that R4–R6 subtract there,
//!   counted whatever the reward kind (so an R1 evaluation shows what R4 would charge),
//!   next to R1's per-step terms (the constant −0.005, the progress term −0.001·Δpathlength
//!   and the success bonus).
//! - **trajectory length**: the 3D distance travelled by the guidewire tip, mm.
//! - **wrong branch**: the guidewire tip entered a branch off the route (e.g. the ACA).
//!
//! Aggregation ([`summarise`], the one summary every front end reports: `endonav eval`,
//! the learner's `metrics.csv`, Python and the experiment reports):
//! - success rate, procedure time, path ratio, trajectory length, steps and return: mean ±
//!   sample standard deviation (n − 1; 0 for one value) of the per-episode values;
//! - **tip force: pooled**, not per episode. The mean and SD are over every step of every
//!   episode (a long episode weighs more), as the paper's force column (SD larger than the
//!   mean: 0.29 ± 0.37 N) implies; the SD of per-episode means would be far smaller. The
//!   maximum is the largest reading of any episode (the paper's "maximum force reported
//!   across all evaluations").
//!
//! The summary depends only on the set of episodes, not on their order (sums run over
//! sorted values), so front ends that schedule the same episodes differently (case by case,
//! or interleaved over threads) report the same numbers bit for bit.

use serde::{Deserialize, Serialize};

use crate::episode::TruncationReason;

/// Metrics of one finished episode. `Default` is an episode of no steps that did not succeed.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EpisodeMetrics {
    /// The target was reached.
    pub success: bool,
    /// Control steps taken.
    pub steps: usize,
    /// Steps / control rate, s (`None` unless successful).
    pub procedure_time_s: Option<f64>,
    /// 1 − final / initial path length (`None` when successful).
    pub path_ratio: Option<f64>,
    /// Path length at reset, mm.
    pub initial_path_length_mm: f64,
    /// Path length at the end, mm.
    pub final_path_length_mm: f64,
    /// Mean guidewire tip force over the episode's steps, N (0 for an episode of no steps).
    pub mean_tip_force_n: f64,
    /// Sample SD of the tip force over the steps, N.
    pub tip_force_sd_n: f64,
    /// Largest tip force reading over the steps, N.
    pub max_tip_force_n: f64,
    /// Largest tip force over every solver substep of the episode, N (≥ `max_tip_force_n`
    /// when `force_sample` is end of step).
    pub peak_tip_force_n: f64,
    /// Mean catheter tip force reading over the steps, N.
    #[serde(default)]
    pub mean_catheter_tip_force_n: f64,
    /// Largest catheter tip force reading, N.
    #[serde(default)]
    pub max_catheter_tip_force_n: f64,
    /// Mean tip force reading of the leading device over the steps, N.
    #[serde(default)]
    pub mean_lead_tip_force_n: f64,
    /// Largest tip force reading of the leading device, N.
    #[serde(default)]
    pub max_lead_tip_force_n: f64,
    /// Steps whose guidewire tip force exceeded `force_threshold_n` (R4–R6 penalise them).
    #[serde(default)]
    pub force_penalised_steps: usize,
    /// Sum of the force penalty 0.01·(‖P‖ − threshold)⁺ over the steps (≥ 0; subtracted
    /// from the return by R4–R6 only).
    #[serde(default)]
    pub force_penalty_sum: f64,
    /// Largest single-step force penalty.
    #[serde(default)]
    pub max_force_penalty: f64,
    /// Sum of R1 over the steps (the episode's return under R1, whatever the reward kind).
    #[serde(default)]
    pub dense_return: f64,
    /// Steps that ended unconverged (unbalanced force above
    /// [`crate::UNCONVERGED_RESIDUAL_N`]): their force readings are not device forces.
    #[serde(default)]
    pub unconverged_steps: usize,
    /// Largest guidewire tip force reading over the converged steps, N (`max_tip_force_n`
    /// without the unconverged steps' readings).
    #[serde(default)]
    pub max_equilibrium_tip_force_n: f64,
    /// Distance travelled by the guidewire tip, mm.
    pub trajectory_length_mm: f64,
    /// The guidewire tip entered a wrong branch at some step.
    pub wrong_branch_entered: bool,
    /// Why the episode was truncated, if it was.
    pub truncation: Option<TruncationReason>,
    /// How an unsuccessful episode failed (see [`failure_class`]); `None` when successful.
    #[serde(default)]
    pub failure: Option<FailureClass>,
    /// Sum of the rewards, dimensionless.
    pub episode_return: f64,
}

/// How an unsuccessful episode failed, judged from where the guidewire tip ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum FailureClass {
    /// The simulator failed.
    SimError,
    /// The tip ended in a branch off the route (beyond the env's wrong-branch margin),
    /// whether the episode timed out there or hit its vessel end.
    WrongBranch,
    /// The tip ended in the carotid siphon (the ICA's cavernous or clinoid segment, C3–C5):
    /// the devices stalled in the loop.
    SiphonStall,
    /// The tip ended at a vessel end on the route (beyond the target).
    VesselEnd,
    /// The step limit ran out with the tip on the route past the siphon (or on an ICA
    /// without segment marks): too slow, or stuck elsewhere.
    TimeOut,
}

/// The failure class of an episode that ended with `truncation` (None: successful or not
/// yet over), its tip in a wrong branch or not and in the siphon or not at its last step.
/// Precedence: simulator error, wrong branch, siphon, vessel end, time-out.
pub fn failure_class(
    success: bool,
    truncation: Option<TruncationReason>,
    wrong_branch_at_end: bool,
    in_siphon_at_end: bool,
) -> Option<FailureClass> {
    if success {
        return None;
    }
    Some(match truncation {
        Some(TruncationReason::SimError) => FailureClass::SimError,
        _ if wrong_branch_at_end => FailureClass::WrongBranch,
        _ if in_siphon_at_end => FailureClass::SiphonStall,
        Some(TruncationReason::VesselEnd { .. }) => FailureClass::VesselEnd,
        _ => FailureClass::TimeOut,
    })
}

/// Accumulates one episode's metrics step by step.
#[derive(Clone, Debug)]
pub struct EpisodeRecorder {
    control_rate_hz: f64,
    initial_path_length_mm: f64,
    final_path_length_mm: f64,
    last_tip_mm: glam::DVec3,
    steps: usize,
    force_mean: f64,
    force_m2: f64,
    force_max: f64,
    force_peak: f64,
    catheter_force_sum: f64,
    catheter_force_max: f64,
    lead_force_sum: f64,
    lead_force_max: f64,
    penalised_steps: usize,
    penalty_sum: f64,
    penalty_max: f64,
    dense_return: f64,
    unconverged_steps: usize,
    equilibrium_force_max: f64,
    trajectory_mm: f64,
    wrong_branch: bool,
    wrong_branch_now: bool,
    in_siphon_now: bool,
    episode_return: f64,
}

/// What the recorder needs from a step.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepRecord {
    /// Guidewire tip after the step, mm.
    pub tip_mm: glam::DVec3,
    /// Tip force reading for the step, N.
    pub tip_force_n: f64,
    /// Largest tip force over the step's substeps, N.
    pub tip_force_max_n: f64,
    /// Catheter tip force reading for the step, N.
    pub catheter_tip_force_n: f64,
    /// Leading device's tip force reading for the step, N.
    pub lead_tip_force_n: f64,
    /// The step's force penalty 0.01·(‖P‖ − threshold)⁺ (≥ 0).
    pub force_penalty: f64,
    /// The step's R1.
    pub dense_reward: f64,
    /// The step's largest unbalanced nodal force, N.
    pub residual_n: f64,
    /// Path length after the step, mm.
    pub path_length_mm: f64,
    /// The tip is in a wrong branch after the step.
    pub wrong_branch: bool,
    /// The tip is in the carotid siphon after the step (ICA cavernous or clinoid segment).
    pub in_siphon: bool,
    /// The step's reward.
    pub reward: f64,
}

impl EpisodeRecorder {
    /// Start recording at reset.
    pub fn new(control_rate_hz: f64, initial_path_length_mm: f64, tip_mm: glam::DVec3) -> Self {
        EpisodeRecorder {
            control_rate_hz,
            initial_path_length_mm,
            final_path_length_mm: initial_path_length_mm,
            last_tip_mm: tip_mm,
            steps: 0,
            force_mean: 0.0,
            force_m2: 0.0,
            force_max: 0.0,
            force_peak: 0.0,
            catheter_force_sum: 0.0,
            catheter_force_max: 0.0,
            lead_force_sum: 0.0,
            lead_force_max: 0.0,
            penalised_steps: 0,
            penalty_sum: 0.0,
            penalty_max: 0.0,
            dense_return: 0.0,
            unconverged_steps: 0,
            equilibrium_force_max: 0.0,
            trajectory_mm: 0.0,
            wrong_branch: false,
            wrong_branch_now: false,
            in_siphon_now: false,
            episode_return: 0.0,
        }
    }

    /// Add one step.
    pub fn record(&mut self, s: &StepRecord) {
        self.steps += 1;
        // Welford's running mean and squared deviations.
        let d = s.tip_force_n - self.force_mean;
        self.force_mean += d / self.steps as f64;
        self.force_m2 += d * (s.tip_force_n - self.force_mean);
        self.force_max = self.force_max.max(s.tip_force_n);
        self.force_peak = self.force_peak.max(s.tip_force_max_n).max(s.tip_force_n);
        self.catheter_force_sum += s.catheter_tip_force_n;
        self.catheter_force_max = self.catheter_force_max.max(s.catheter_tip_force_n);
        self.lead_force_sum += s.lead_tip_force_n;
        self.lead_force_max = self.lead_force_max.max(s.lead_tip_force_n);
        if s.force_penalty > 0.0 {
            self.penalised_steps += 1;
        }
        self.penalty_sum += s.force_penalty;
        self.penalty_max = self.penalty_max.max(s.force_penalty);
        self.dense_return += s.dense_reward;
        if s.residual_n > crate::UNCONVERGED_RESIDUAL_N {
            self.unconverged_steps += 1;
        } else {
            self.equilibrium_force_max = self.equilibrium_force_max.max(s.tip_force_n);
        }
        self.trajectory_mm += s.tip_mm.distance(self.last_tip_mm);
        self.last_tip_mm = s.tip_mm;
        self.final_path_length_mm = s.path_length_mm;
        self.wrong_branch |= s.wrong_branch;
        self.wrong_branch_now = s.wrong_branch;
        self.in_siphon_now = s.in_siphon;
        self.episode_return += s.reward;
    }

    /// Steps recorded so far.
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// The episode's metrics, given how it ended.
    pub fn finish(&self, success: bool, truncation: Option<TruncationReason>) -> EpisodeMetrics {
        let path_ratio = (!success).then(|| {
            if self.initial_path_length_mm > 0.0 {
                1.0 - self.final_path_length_mm / self.initial_path_length_mm
            } else {
                0.0
            }
        });
        let per_step = |sum: f64| {
            if self.steps > 0 {
                sum / self.steps as f64
            } else {
                0.0
            }
        };
        EpisodeMetrics {
            success,
            steps: self.steps,
            procedure_time_s: success.then(|| self.steps as f64 / self.control_rate_hz),
            path_ratio,
            initial_path_length_mm: self.initial_path_length_mm,
            final_path_length_mm: self.final_path_length_mm,
            mean_tip_force_n: self.force_mean,
            tip_force_sd_n: if self.steps > 1 {
                (self.force_m2 / (self.steps - 1) as f64).sqrt()
            } else {
                0.0
            },
            max_tip_force_n: self.force_max,
            peak_tip_force_n: self.force_peak,
            mean_catheter_tip_force_n: per_step(self.catheter_force_sum),
            max_catheter_tip_force_n: self.catheter_force_max,
            mean_lead_tip_force_n: per_step(self.lead_force_sum),
            max_lead_tip_force_n: self.lead_force_max,
            force_penalised_steps: self.penalised_steps,
            force_penalty_sum: self.penalty_sum,
            max_force_penalty: self.penalty_max,
            dense_return: self.dense_return,
            unconverged_steps: self.unconverged_steps,
            max_equilibrium_tip_force_n: self.equilibrium_force_max,
            trajectory_length_mm: self.trajectory_mm,
            wrong_branch_entered: self.wrong_branch,
            truncation,
            failure: failure_class(
                success,
                truncation,
                self.wrong_branch_now,
                self.in_siphon_now,
            ),
            episode_return: self.episode_return,
        }
    }
}

/// Metrics over many episodes (what `endonav eval --json` prints per case and overall).
/// Every `*_sd` is a sample standard deviation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct MetricsSummary {
    /// Number of episodes.
    pub episodes: usize,
    /// Share of successful episodes, 0–1.
    pub success_rate: f64,
    /// SD of the per-episode success indicator (0/1).
    pub success_rate_sd: f64,
    /// Mean procedure time of successful episodes, s (`null` when none succeeded).
    pub procedure_time_s: Option<f64>,
    /// Its SD, s.
    pub procedure_time_s_sd: Option<f64>,
    /// Number of successful episodes.
    pub successful_episodes: usize,
    /// Mean path ratio of unsuccessful episodes, 0–1 (1.0 when every episode succeeded, as
    /// the paper's tables report 100 ± 0 at 100 % success).
    pub path_ratio: f64,
    /// Its SD.
    pub path_ratio_sd: f64,
    /// Number of unsuccessful episodes.
    pub unsuccessful_episodes: usize,
    /// Mean guidewire tip force over all steps of all episodes, N.
    pub mean_tip_force_n: f64,
    /// SD of the tip force over all steps of all episodes, N.
    pub mean_tip_force_n_sd: f64,
    /// Largest tip force reading in any episode, N.
    pub max_tip_force_n: f64,
    /// Largest tip force over any solver substep, N.
    pub peak_tip_force_n: f64,
    /// Mean catheter tip force over all steps of all episodes, N.
    pub mean_catheter_tip_force_n: f64,
    /// Largest catheter tip force reading in any episode, N.
    pub max_catheter_tip_force_n: f64,
    /// Mean tip force of the leading device over all steps of all episodes, N.
    pub mean_lead_tip_force_n: f64,
    /// Largest tip force reading of the leading device in any episode, N.
    pub max_lead_tip_force_n: f64,
    /// Share of all steps of all episodes whose guidewire tip force exceeded
    /// `force_threshold_n`, 0–1 (the steps R4–R6 penalise).
    pub force_penalised_step_share: f64,
    /// Mean force penalty 0.01·(‖P‖ − threshold)⁺ over all steps (what R4–R6 subtract per
    /// step on average; compare R1's −0.005 per step and `progress_reward_per_step`).
    pub force_penalty_per_step: f64,
    /// Largest single-step force penalty.
    pub max_force_penalty: f64,
    /// Mean R1 over all steps.
    pub dense_reward_per_step: f64,
    /// Mean of R1's progress term −0.001·Δpathlength over all steps.
    pub progress_reward_per_step: f64,
    /// Share of all steps that ended unconverged (see
    /// [`EpisodeMetrics::unconverged_steps`]), 0–1.
    pub unconverged_step_share: f64,
    /// Largest guidewire tip force reading over the converged steps of any episode, N.
    pub max_equilibrium_tip_force_n: f64,
    /// Mean trajectory length of the guidewire tip, mm.
    pub trajectory_length_mm: f64,
    /// Its SD, mm.
    pub trajectory_length_mm_sd: f64,
    /// Mean number of steps.
    pub steps: f64,
    /// Its SD.
    pub steps_sd: f64,
    /// Share of episodes in which a wrong branch was entered, 0–1.
    pub wrong_branch_rate: f64,
    /// Number of episodes truncated by a simulator error.
    pub sim_errors: usize,
    /// Number of episodes truncated at a vessel end.
    pub vessel_end_truncations: usize,
    /// Failed episodes whose tip ended in a wrong branch ([`FailureClass::WrongBranch`]).
    #[serde(default)]
    pub wrong_branch_failures: usize,
    /// Failed episodes whose tip ended in the siphon ([`FailureClass::SiphonStall`]).
    #[serde(default)]
    pub siphon_stall_failures: usize,
    /// Failed episodes that timed out on the route past the siphon
    /// ([`FailureClass::TimeOut`]).
    #[serde(default)]
    pub time_out_failures: usize,
    /// Mean episode return.
    pub episode_return: f64,
    /// Its SD.
    pub episode_return_sd: f64,
}

impl MetricsSummary {
    /// Every field, in declaration order, named as in JSON: the columns a table of summaries
    /// (the learner's `metrics.csv`) writes after its own.
    pub const FIELDS: [&'static str; 36] = [
        "episodes",
        "success_rate",
        "success_rate_sd",
        "procedure_time_s",
        "procedure_time_s_sd",
        "successful_episodes",
        "path_ratio",
        "path_ratio_sd",
        "unsuccessful_episodes",
        "mean_tip_force_n",
        "mean_tip_force_n_sd",
        "max_tip_force_n",
        "peak_tip_force_n",
        "mean_catheter_tip_force_n",
        "max_catheter_tip_force_n",
        "mean_lead_tip_force_n",
        "max_lead_tip_force_n",
        "force_penalised_step_share",
        "force_penalty_per_step",
        "max_force_penalty",
        "dense_reward_per_step",
        "progress_reward_per_step",
        "unconverged_step_share",
        "max_equilibrium_tip_force_n",
        "trajectory_length_mm",
        "trajectory_length_mm_sd",
        "steps",
        "steps_sd",
        "wrong_branch_rate",
        "sim_errors",
        "vessel_end_truncations",
        "wrong_branch_failures",
        "siphon_stall_failures",
        "time_out_failures",
        "episode_return",
        "episode_return_sd",
    ];

    /// The values of [`Self::FIELDS`] as text, each exactly as `serde_json` writes it (so a
    /// CSV cell parses to the same `f64` as the JSON number), an empty cell for `null`.
    pub fn field_values(&self) -> Vec<String> {
        let json = serde_json::to_value(self).unwrap_or_default();
        Self::FIELDS
            .iter()
            .map(|f| match &json[*f] {
                serde_json::Value::Null => String::new(),
                v => v.to_string(),
            })
            .collect()
    }
}

/// Mean and sample SD (n − 1; 0 for fewer than two values); `(0, 0)` for none. The sums run
/// over the values sorted, so the result does not depend on their order.
pub fn mean_sd(values: &[f64]) -> (f64, f64) {
    let n = values.len();
    if n == 0 {
        return (0.0, 0.0);
    }
    let mut sorted = values.to_vec();
    sorted.sort_by(f64::total_cmp);
    let mean = sorted.iter().sum::<f64>() / n as f64;
    if n < 2 {
        return (mean, 0.0);
    }
    let ss: f64 = sorted.iter().map(|v| (v - mean) * (v - mean)).sum();
    (mean, (ss / (n - 1) as f64).sqrt())
}

/// Pooled mean and sample SD of the tip force over every step of `eps` (Chan et al.'s
/// combination of per-episode means and squared deviations); episodes in a canonical order.
fn pooled_force(eps: &[EpisodeMetrics]) -> (f64, f64) {
    let mut parts: Vec<(f64, f64, usize)> = eps
        .iter()
        .map(|e| (e.mean_tip_force_n, e.tip_force_sd_n, e.steps))
        .collect();
    parts.sort_by(|a, b| {
        a.0.total_cmp(&b.0)
            .then(a.1.total_cmp(&b.1))
            .then(a.2.cmp(&b.2))
    });
    let total_steps: usize = parts.iter().map(|p| p.2).sum();
    if total_steps == 0 {
        return (0.0, 0.0);
    }
    let mean = parts.iter().map(|p| p.0 * p.2 as f64).sum::<f64>() / total_steps as f64;
    let ss: f64 = parts
        .iter()
        .map(|&(m, sd, n)| sd.powi(2) * n.saturating_sub(1) as f64 + n as f64 * (m - mean).powi(2))
        .sum();
    let sd = if total_steps > 1 {
        (ss / (total_steps - 1) as f64).sqrt()
    } else {
        0.0
    };
    (mean, sd)
}

/// Aggregate episode metrics.
pub fn summarise(eps: &[EpisodeMetrics]) -> MetricsSummary {
    let n = eps.len();
    let col = |f: &dyn Fn(&EpisodeMetrics) -> Option<f64>| -> Vec<f64> {
        eps.iter().filter_map(f).collect()
    };
    let (success_rate, success_rate_sd) =
        mean_sd(&col(&|e| Some(if e.success { 1.0 } else { 0.0 })));
    let times = col(&|e| e.procedure_time_s);
    let ratios = col(&|e| e.path_ratio);
    let (pt, pt_sd) = mean_sd(&times);
    let (pr, pr_sd) = if ratios.is_empty() {
        (1.0, 0.0)
    } else {
        mean_sd(&ratios)
    };
    let (force_mean, force_sd) = pooled_force(eps);
    let total_steps: usize = eps.iter().map(|e| e.steps).sum();
    // Sums over every step of every episode, divided by their number (episodes in a
    // canonical order, so the result does not depend on theirs).
    let per_step = |f: &dyn Fn(&EpisodeMetrics) -> f64| -> f64 {
        if total_steps == 0 {
            return 0.0;
        }
        let mut v: Vec<f64> = eps.iter().map(f).collect();
        v.sort_by(f64::total_cmp);
        v.iter().sum::<f64>() / total_steps as f64
    };
    let max_of = |f: &dyn Fn(&EpisodeMetrics) -> f64| eps.iter().map(f).fold(0.0, f64::max);
    let (traj, traj_sd) = mean_sd(&col(&|e| Some(e.trajectory_length_mm)));
    let (steps, steps_sd) = mean_sd(&col(&|e| Some(e.steps as f64)));
    let (ret, ret_sd) = mean_sd(&col(&|e| Some(e.episode_return)));
    let count_failures = |c: FailureClass| eps.iter().filter(|e| e.failure == Some(c)).count();
    MetricsSummary {
        episodes: n,
        success_rate,
        success_rate_sd,
        procedure_time_s: (!times.is_empty()).then_some(pt),
        procedure_time_s_sd: (!times.is_empty()).then_some(pt_sd),
        successful_episodes: times.len(),
        path_ratio: pr,
        path_ratio_sd: pr_sd,
        unsuccessful_episodes: n - eps.iter().filter(|e| e.success).count(),
        mean_tip_force_n: force_mean,
        mean_tip_force_n_sd: force_sd,
        max_tip_force_n: eps.iter().map(|e| e.max_tip_force_n).fold(0.0, f64::max),
        peak_tip_force_n: eps.iter().map(|e| e.peak_tip_force_n).fold(0.0, f64::max),
        mean_catheter_tip_force_n: per_step(&|e| e.mean_catheter_tip_force_n * e.steps as f64),
        max_catheter_tip_force_n: max_of(&|e| e.max_catheter_tip_force_n),
        mean_lead_tip_force_n: per_step(&|e| e.mean_lead_tip_force_n * e.steps as f64),
        max_lead_tip_force_n: max_of(&|e| e.max_lead_tip_force_n),
        force_penalised_step_share: per_step(&|e| e.force_penalised_steps as f64),
        force_penalty_per_step: per_step(&|e| e.force_penalty_sum),
        max_force_penalty: max_of(&|e| e.max_force_penalty),
        dense_reward_per_step: per_step(&|e| e.dense_return),
        progress_reward_per_step: per_step(&|e| {
            crate::reward::PATH_WEIGHT_PER_MM * (e.initial_path_length_mm - e.final_path_length_mm)
        }),
        unconverged_step_share: per_step(&|e| e.unconverged_steps as f64),
        max_equilibrium_tip_force_n: max_of(&|e| e.max_equilibrium_tip_force_n),
        trajectory_length_mm: traj,
        trajectory_length_mm_sd: traj_sd,
        steps,
        steps_sd,
        wrong_branch_rate: if n == 0 {
            0.0
        } else {
            eps.iter().filter(|e| e.wrong_branch_entered).count() as f64 / n as f64
        },
        sim_errors: eps
            .iter()
            .filter(|e| e.truncation == Some(TruncationReason::SimError))
            .count(),
        vessel_end_truncations: eps
            .iter()
            .filter(|e| matches!(e.truncation, Some(TruncationReason::VesselEnd { .. })))
            .count(),
        wrong_branch_failures: count_failures(FailureClass::WrongBranch),
        siphon_stall_failures: count_failures(FailureClass::SiphonStall),
        time_out_failures: count_failures(FailureClass::TimeOut),
        episode_return: ret,
        episode_return_sd: ret_sd,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec3;

    fn close(a: f64, b: f64) {
        assert!((a - b).abs() < 1e-12, "{a} vs {b}");
    }

    fn step(z: f64, f: f64, fmax: f64, path: f64, wrong: bool, r: f64) -> StepRecord {
        // The catheter reads 0.1 N more than the wire, the wire leads, the threshold is
        // 0.3 N, the reward is R1, and a step above 0.6 N is unconverged.
        StepRecord {
            tip_mm: DVec3::new(0.0, 0.0, z),
            tip_force_n: f,
            tip_force_max_n: fmax,
            catheter_tip_force_n: f + 0.1,
            lead_tip_force_n: f,
            force_penalty: crate::reward::force_penalty(f, 0.3),
            dense_reward: r,
            residual_n: if f > 0.6 { 0.05 } else { 0.001 },
            path_length_mm: path,
            wrong_branch: wrong,
            in_siphon: false,
            reward: r,
        }
    }

    /// Episode A: 3 steps, success. Tip moves 0 → 4 → 10 → 7 (trajectory 4 + 6 + 3 = 13 mm),
    /// forces 0.1, 0.4, 0.7 N (mean 0.4, SD 0.3), substep peak 0.9 N.
    fn episode_a() -> EpisodeMetrics {
        let mut r = EpisodeRecorder::new(7.5, 20.0, DVec3::ZERO);
        r.record(&step(4.0, 0.1, 0.2, 16.0, false, -0.001));
        r.record(&step(10.0, 0.4, 0.9, 10.0, true, 0.001));
        r.record(&step(7.0, 0.7, 0.7, 4.0, false, 1.001));
        r.finish(true, None)
    }

    /// Episode B: 2 steps, unsuccessful (max steps): path 50 → 40 → 30 mm (ratio 0.4),
    /// forces 0.2, 0.2 N.
    fn episode_b() -> EpisodeMetrics {
        let mut r = EpisodeRecorder::new(7.5, 50.0, DVec3::ZERO);
        r.record(&step(1.0, 0.2, 0.2, 40.0, false, 0.005));
        r.record(&step(2.0, 0.2, 0.3, 30.0, false, 0.005));
        r.finish(false, Some(TruncationReason::MaxSteps))
    }

    #[test]
    fn one_episode_by_hand() {
        let a = episode_a();
        assert!(a.success);
        assert_eq!(a.steps, 3);
        close(a.procedure_time_s.unwrap(), 0.4); // 3 / 7.5
        assert_eq!(a.path_ratio, None);
        close(a.mean_tip_force_n, 0.4);
        close(a.tip_force_sd_n, 0.3);
        close(a.max_tip_force_n, 0.7);
        close(a.peak_tip_force_n, 0.9);
        close(a.trajectory_length_mm, 13.0);
        assert!(a.wrong_branch_entered);
        close(a.episode_return, 1.001);
        let b = episode_b();
        assert_eq!(b.procedure_time_s, None);
        close(b.path_ratio.unwrap(), 0.4);
        close(b.final_path_length_mm, 30.0);
        close(b.tip_force_sd_n, 0.0);
        // catheter 0.2, 0.5, 0.8 N; penalties (threshold 0.3 N) 0, 0.001, 0.004
        close(a.mean_catheter_tip_force_n, 0.5);
        close(a.max_catheter_tip_force_n, 0.8);
        close(a.mean_lead_tip_force_n, 0.4);
        close(a.max_lead_tip_force_n, 0.7);
        assert_eq!(a.force_penalised_steps, 2);
        close(a.force_penalty_sum, 0.005);
        close(a.max_force_penalty, 0.004);
        close(a.dense_return, 1.001);
        assert_eq!(b.force_penalised_steps, 0);
        close(b.force_penalty_sum, 0.0);
        // the 0.7 N step is unconverged (residual 50 mN): not an equilibrium force
        assert_eq!(a.unconverged_steps, 1);
        close(a.max_equilibrium_tip_force_n, 0.4);
        assert_eq!(b.unconverged_steps, 0);
        close(b.max_equilibrium_tip_force_n, 0.2);
    }

    #[test]
    fn aggregate_by_hand() {
        let s = summarise(&[episode_a(), episode_b()]);
        assert_eq!(s.episodes, 2);
        close(s.success_rate, 0.5);
        close(s.success_rate_sd, 0.5f64.sqrt()); // values 1, 0: SD √0.5
        close(s.procedure_time_s.unwrap(), 0.4);
        close(s.procedure_time_s_sd.unwrap(), 0.0);
        close(s.path_ratio, 0.4);
        assert_eq!((s.successful_episodes, s.unsuccessful_episodes), (1, 1));
        // Pooled forces 0.1, 0.4, 0.7, 0.2, 0.2: mean 1.6 / 5 = 0.32;
        // squared deviations 0.0484 + 0.0064 + 0.1444 + 0.0144 + 0.0144 = 0.228; SD √(0.228/4).
        close(s.mean_tip_force_n, 0.32);
        assert!((s.mean_tip_force_n_sd - (0.228f64 / 4.0).sqrt()).abs() < 1e-12);
        close(s.max_tip_force_n, 0.7);
        close(s.peak_tip_force_n, 0.9);
        close(s.trajectory_length_mm, 7.5); // (13 + 2) / 2
        close(s.steps, 2.5);
        close(s.wrong_branch_rate, 0.5);
        assert_eq!(s.sim_errors, 0);
        // Per step over all 5 steps: catheter (0.2 + 0.5 + 0.8 + 0.3 + 0.3) / 5 = 0.42 N;
        // 2 of 5 steps penalised, penalties 0.005 / 5; R1 (1.001 + 0.01) / 5; progress
        // 0.001 · ((20 − 4) + (50 − 30)) / 5.
        close(s.mean_catheter_tip_force_n, 0.42);
        close(s.max_catheter_tip_force_n, 0.8);
        close(s.mean_lead_tip_force_n, 0.32);
        close(s.max_lead_tip_force_n, 0.7);
        close(s.force_penalised_step_share, 0.4);
        close(s.force_penalty_per_step, 0.001);
        close(s.max_force_penalty, 0.004);
        close(s.dense_reward_per_step, 1.011 / 5.0);
        close(s.progress_reward_per_step, 0.0072);
        close(s.unconverged_step_share, 0.2);
        close(s.max_equilibrium_tip_force_n, 0.4);
        let json = serde_json::to_value(&s).unwrap();
        for key in [
            "episodes",
            "success_rate",
            "procedure_time_s",
            "path_ratio",
            "mean_tip_force_n",
            "max_tip_force_n",
        ] {
            assert!(json.get(key).is_some(), "missing {key}");
        }
    }

    #[test]
    fn failures_are_classified_by_where_the_tip_ended() {
        use FailureClass::*;
        let t = Some(TruncationReason::MaxSteps);
        let end = Some(TruncationReason::VesselEnd {
            device: crate::sim::Device::Guidewire,
        });
        assert_eq!(failure_class(true, None, true, true), None);
        assert_eq!(failure_class(false, t, false, false), Some(TimeOut));
        assert_eq!(failure_class(false, t, false, true), Some(SiphonStall));
        assert_eq!(failure_class(false, t, true, true), Some(WrongBranch));
        assert_eq!(failure_class(false, end, true, false), Some(WrongBranch));
        assert_eq!(failure_class(false, end, false, false), Some(VesselEnd));
        let sim = Some(TruncationReason::SimError);
        assert_eq!(failure_class(false, sim, true, true), Some(SimError));
        // episode B ends on the route outside the siphon at the step limit
        assert_eq!(episode_b().failure, Some(TimeOut));
        assert_eq!(episode_a().failure, None);
        let mut r = EpisodeRecorder::new(7.5, 50.0, DVec3::ZERO);
        r.record(&StepRecord {
            in_siphon: true,
            ..step(1.0, 0.2, 0.2, 40.0, false, 0.0)
        });
        let siphon = r.finish(false, t);
        assert_eq!(siphon.failure, Some(SiphonStall));
        let s = summarise(&[episode_a(), episode_b(), siphon]);
        assert_eq!(
            (
                s.time_out_failures,
                s.siphon_stall_failures,
                s.wrong_branch_failures
            ),
            (1, 1, 0)
        );
    }

    #[test]
    fn summary_does_not_depend_on_episode_order() {
        let eps: Vec<EpisodeMetrics> = (0..7)
            .map(|k| {
                let mut r = EpisodeRecorder::new(7.5, 40.0 + k as f64, DVec3::ZERO);
                for s in 0..(3 + k % 4) {
                    let f = 0.1 * (k as f64 + 1.0) / (s as f64 + 3.0);
                    r.record(&step(
                        s as f64 * 0.7,
                        f,
                        f,
                        30.0 - s as f64,
                        false,
                        0.1 / 3.0,
                    ));
                }
                r.finish(k % 3 == 0, None)
            })
            .collect();
        let forward = summarise(&eps);
        let mut reversed = eps.clone();
        reversed.reverse();
        let mut shuffled = eps.clone();
        shuffled.swap(0, 5);
        shuffled.swap(2, 6);
        for other in [reversed, shuffled] {
            // bit for bit, every field
            assert_eq!(forward.field_values(), summarise(&other).field_values());
        }
    }

    #[test]
    fn fields_name_every_json_key_in_order() {
        let s = summarise(&[episode_a(), episode_b()]);
        let json = serde_json::to_value(&s).unwrap();
        let keys: Vec<&str> = json
            .as_object()
            .unwrap()
            .keys()
            .map(String::as_str)
            .collect();
        let mut fields = MetricsSummary::FIELDS.to_vec();
        fields.sort_unstable();
        let mut keys = keys.clone();
        keys.sort_unstable();
        assert_eq!(fields, keys);
        let values = s.field_values();
        for (f, v) in MetricsSummary::FIELDS.iter().zip(&values) {
            match &json[*f] {
                serde_json::Value::Null => assert!(v.is_empty(), "{f}"),
                j => assert_eq!(v.parse::<f64>().unwrap(), j.as_f64().unwrap(), "{f}"),
            }
        }
        // an episode set without successes has no procedure time: an empty cell
        let none = summarise(&[episode_b()]).field_values();
        assert_eq!(none[3], "");
    }

    #[test]
    fn all_successful_gives_path_ratio_one_and_none_gives_null_time() {
        let s = summarise(&[episode_a(), episode_a()]);
        close(s.path_ratio, 1.0);
        close(s.success_rate_sd, 0.0);
        let s = summarise(&[episode_b()]);
        assert_eq!(s.procedure_time_s, None);
        let json = serde_json::to_value(&s).unwrap();
        assert!(json["procedure_time_s"].is_null());
        let empty = summarise(&[]);
        assert_eq!(empty.episodes, 0);
        close(empty.success_rate, 0.0);
    }
}
