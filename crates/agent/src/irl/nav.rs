//! The navigation task's IRL data and its checks: groups built from a demonstration set
//! (each demonstration with the fixed sampler's rollouts started from its own episode), and
//! the separation checks `endonav irl eval` prints.
//!
//! A group is one demonstration's episode (`DemoEpisodeMeta::spec`: case, side, target,
//! initial rotations, scaling). Its background rollouts start from exactly that episode:
//! uniform random actions, push-only, and the expert with Gaussian action noise
//! ([`SamplerConfig`]). Each rollout keeps, per state, the observation (what the reward sees)
//! and two privileged labels used only by the checks: the distance to go along the
//! centerlines and whether the guidewire tip is in a wrong branch.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use anatomy::Side;
use env::{
    derive_seed, run_episode, Action, Controller, ControllerInput, DemoEpisode, DemoStep,
    Demonstrations, Env, EnvParams, EpisodeSpec, Expert, IrlRewardNet, PushOnly, RandomController,
    RewardKind, Simulator, OBS_LEN, OBS_PREV_ACTION,
};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, Normal};

use super::config::SamplerConfig;
use super::train::{Group, IrlData, Trajectory};
use crate::error::AgentError;

/// Who produced a trajectory.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Source {
    /// A demonstration.
    Demo,
    /// Uniform random actions.
    Random,
    /// Both devices pushed, no rotation.
    Push,
    /// The expert with Gaussian action noise of this standard deviation.
    Noisy(f64),
}

impl Source {
    /// "demo", "random", "push", "noisy(0.5)".
    pub fn name(&self) -> String {
        match self {
            Source::Demo => "demo".into(),
            Source::Random => "random".into(),
            Source::Push => "push".into(),
            Source::Noisy(s) => format!("noisy-expert({s})"),
        }
    }
}

/// One trajectory of the navigation task: the states after each step (t ≥ 1).
#[derive(Clone, Debug, PartialEq)]
pub struct NavTrajectory {
    /// Who produced it.
    pub source: Source,
    /// Observations (30 values each).
    pub obs: Vec<Vec<f32>>,
    /// Distance to go (guidewire tip to target along the centerlines) per state, mm.
    pub path_length_mm: Vec<f64>,
    /// The guidewire tip is in a wrong branch, per state.
    pub wrong_branch: Vec<bool>,
    /// The episode reached its target.
    pub success: bool,
}

impl NavTrajectory {
    fn from_steps(source: Source, steps: &[DemoStep], success: bool) -> Self {
        let s = &steps[1.min(steps.len())..];
        NavTrajectory {
            source,
            obs: s.iter().map(|x| x.obs.clone()).collect(),
            path_length_mm: s.iter().map(|x| x.path_length_mm).collect(),
            wrong_branch: s.iter().map(|x| x.wrong_branch.unwrap_or(false)).collect(),
            success,
        }
    }
}

/// One episode context: its demonstration(s) and the background rollouts from its start.
#[derive(Clone, Debug, PartialEq)]
pub struct NavGroup {
    /// The case's name.
    pub case: String,
    /// The episode.
    pub spec: EpisodeSpec,
    /// Demonstrations.
    pub demos: Vec<NavTrajectory>,
    /// Background rollouts.
    pub background: Vec<NavTrajectory>,
}

/// The navigation task's IRL data for one side.
#[derive(Clone, Debug, PartialEq)]
pub struct NavData {
    /// The side.
    pub side: Side,
    /// The task's `max_steps`: the horizon every trajectory is scored over (an episode that
    /// ended sooner holds its final state; [`IrlData::horizon`]).
    pub horizon: usize,
    /// The groups.
    pub groups: Vec<NavGroup>,
    /// What it was built from (the demonstration directory).
    pub source: String,
}

/// The task the background rollouts run: the demonstrations' own, with reward R1 and no
/// reward models (a set recorded under R3 need not carry its models along).
pub fn background_params(d: &Demonstrations) -> EnvParams {
    EnvParams {
        reward: RewardKind::R1,
        irl_models: Default::default(),
        ..d.manifest.env.clone()
    }
}

/// The episodes of `side` that IRL learns from (successful ones unless `include_failures`),
/// checked: each has its episode `spec` (format version 2), 30-value observations and at
/// least one step. The error names the episode file.
pub fn select_demos(
    d: &Demonstrations,
    side: Side,
    include_failures: bool,
) -> Result<Vec<&DemoEpisode>, AgentError> {
    let mut out = Vec::new();
    for e in &d.episodes {
        let m = &e.meta;
        if m.side != side || !(m.success || include_failures) {
            continue;
        }
        let bad = |msg: String| AgentError::Shape(format!("demonstration {}: {msg}", m.file));
        let spec = m.spec.ok_or_else(|| {
            bad("no episode spec (a version-1 set): record it again with `endonav demo record` so the background rollouts can start from the same episode".into())
        })?;
        if spec.case_index >= d.manifest.env.cases.len() || spec.side != side {
            return Err(bad(format!(
                "its spec names case {} on the {:?} side; the set has {} cases",
                spec.case_index,
                spec.side,
                d.manifest.env.cases.len()
            )));
        }
        if e.steps.len() < 2 {
            return Err(bad("has no step after the reset".into()));
        }
        if let Some(s) = e.steps.iter().find(|s| s.obs.len() != OBS_LEN) {
            return Err(bad(format!(
                "step {} has {} observation values, not {OBS_LEN}",
                s.t,
                s.obs.len()
            )));
        }
        out.push(e);
    }
    if out.is_empty() {
        return Err(AgentError::Shape(format!(
            "no {}demonstrations on the {side:?} side",
            if include_failures { "" } else { "successful " }
        )));
    }
    Ok(out)
}

/// The expert with Gaussian noise of SD `sd` on each action element, clipped to [−1, 1].
struct NoisyExpert {
    expert: Expert,
    noise: Normal<f64>,
    rng: ChaCha8Rng,
}

impl Controller for NoisyExpert {
    fn name(&self) -> &str {
        "noisy-expert"
    }
    fn reset(&mut self, seed: u64) {
        self.expert.reset(seed);
        self.rng = ChaCha8Rng::seed_from_u64(derive_seed(seed, 0x0015e));
    }
    fn act(&mut self, input: &ControllerInput<'_>) -> Action {
        let a = self.expert.act(input);
        a.map(|x| (x + self.noise.sample(&mut self.rng)).clamp(-1.0, 1.0))
    }
}

fn controller(source: Source) -> Box<dyn Controller> {
    match source {
        Source::Random | Source::Demo => Box::new(RandomController::new()),
        Source::Push => Box::new(PushOnly::default()),
        Source::Noisy(sd) => Box::new(NoisyExpert {
            expert: Expert::default(),
            noise: Normal::new(0.0, sd).expect("sd validated > 0"),
            rng: ChaCha8Rng::seed_from_u64(0),
        }),
    }
}

/// The background sources of one group, in order.
fn sources(s: &SamplerConfig) -> Vec<Source> {
    let mut v = vec![Source::Random; s.random];
    v.extend(std::iter::repeat_n(Source::Push, s.push));
    for &sd in &s.perturbed_noise {
        v.extend(std::iter::repeat_n(
            Source::Noisy(sd),
            s.perturbed_per_noise,
        ));
    }
    v
}

/// Build one side's data: every selected demonstration becomes a group with the sampler's
/// rollouts from its own episode, run on environments from `make_env` (one per worker
/// thread; `threads` ≥ 1). Rollout `k` of group `g` is seeded `derive_seed(seed, g·1000 + k)`,
/// so the data do not depend on the number of threads. `progress(done, total)` is called
/// after each rollout.
#[allow(clippy::too_many_arguments)]
pub fn build_nav_data<S: Simulator>(
    d: &Demonstrations,
    side: Side,
    include_failures: bool,
    sampler: &SamplerConfig,
    seed: u64,
    threads: usize,
    make_env: &(dyn Fn() -> env::Result<Env<S>> + Sync),
    progress: &(dyn Fn(usize, usize) + Sync),
    source: &str,
) -> Result<NavData, AgentError> {
    let demos = select_demos(d, side, include_failures)?;
    let srcs = sources(sampler);
    let jobs: Vec<(usize, usize)> = (0..demos.len())
        .flat_map(|g| (0..srcs.len()).map(move |k| (g, k)))
        .collect();
    let results: Vec<Mutex<Option<NavTrajectory>>> =
        jobs.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let first_error: Mutex<Option<AgentError>> = Mutex::new(None);
    let env_err = |e: env::EnvError| AgentError::Env(Box::new(e));
    std::thread::scope(|scope| {
        for _ in 0..threads.max(1) {
            scope.spawn(|| {
                let mut env = match make_env() {
                    Ok(e) => e,
                    Err(e) => {
                        first_error.lock().unwrap().get_or_insert(env_err(e));
                        return;
                    }
                };
                loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    if i >= jobs.len() || first_error.lock().unwrap().is_some() {
                        return;
                    }
                    let (g, k) = jobs[i];
                    let spec = demos[g].meta.spec.expect("checked by select_demos");
                    let mut ctrl = controller(srcs[k]);
                    let s = derive_seed(seed, (g * 1000 + k) as u64);
                    match run_episode(&mut env, ctrl.as_mut(), Some(spec), s) {
                        Ok(log) => {
                            let t =
                                NavTrajectory::from_steps(srcs[k], &log.steps, log.metrics.success);
                            *results[i].lock().unwrap() = Some(t);
                        }
                        Err(e) => {
                            first_error.lock().unwrap().get_or_insert(env_err(e));
                            return;
                        }
                    }
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, jobs.len());
                }
            });
        }
    });
    if let Some(e) = first_error.into_inner().unwrap() {
        return Err(e);
    }
    let mut results = results.into_iter().map(|m| m.into_inner().unwrap());
    let groups = demos
        .iter()
        .map(|e| NavGroup {
            case: e.meta.case.clone(),
            spec: e.meta.spec.expect("checked"),
            demos: vec![NavTrajectory::from_steps(
                Source::Demo,
                &e.steps,
                e.meta.success,
            )],
            background: (0..srcs.len())
                .map(|_| results.next().flatten().expect("every job ran"))
                .filter(|t| !t.obs.is_empty())
                .collect(),
        })
        .collect();
    Ok(NavData {
        side,
        horizon: d.manifest.env.max_steps,
        groups,
        source: source.to_string(),
    })
}

impl NavData {
    /// The learner's view: observations as features, the previous-action slots masked when
    /// `mask_previous_action`.
    pub fn irl_data(&self, mask_previous_action: bool) -> IrlData {
        let mut mask = vec![true; OBS_LEN];
        if mask_previous_action {
            for m in &mut mask[OBS_PREV_ACTION..OBS_PREV_ACTION + 4] {
                *m = false;
            }
        }
        let traj = |t: &NavTrajectory| Trajectory::from_states(&t.obs);
        IrlData {
            dim: OBS_LEN,
            horizon: self.horizon,
            input_mask: mask,
            groups: self
                .groups
                .iter()
                .map(|g| Group {
                    demos: g.demos.iter().map(traj).collect(),
                    background: g.background.iter().map(traj).collect(),
                })
                .collect(),
            side: Some(self.side),
            source: self.source.clone(),
        }
    }

    /// Numbers of (demonstrations, background rollouts, states).
    pub fn counts(&self) -> (usize, usize, usize) {
        let states: usize = self
            .groups
            .iter()
            .flat_map(|g| g.demos.iter().chain(&g.background))
            .map(|t| t.obs.len())
            .sum();
        let (d, b) = self.groups.iter().fold((0, 0), |(d, b), g| {
            (d + g.demos.len(), b + g.background.len())
        });
        (d, b, states)
    }
}

// ---------------------------------------------------------------------------------------------
// Checks

/// Area under the ROC curve of `pos` against `neg` scores, counted only between pairs in the
/// same stratum (`(stratum, score)`): the probability that a positive outscores a negative of
/// the same stratum, ties counting ½. Returns `(auc, pairs)`; `None` without a pair.
pub fn stratified_auc(pos: &[(i64, f64)], neg: &[(i64, f64)]) -> Option<(f64, f64)> {
    let mut strata: Vec<i64> = pos.iter().map(|p| p.0).collect();
    strata.sort_unstable();
    strata.dedup();
    let (mut wins, mut pairs) = (0.0, 0.0);
    for s in strata {
        let mut n: Vec<f64> = neg.iter().filter(|x| x.0 == s).map(|x| x.1).collect();
        if n.is_empty() {
            continue;
        }
        n.sort_by(f64::total_cmp);
        for p in pos.iter().filter(|x| x.0 == s) {
            // negatives strictly below, and tied
            let below = n.partition_point(|&v| v < p.1);
            let not_above = n.partition_point(|&v| v <= p.1);
            wins += below as f64 + 0.5 * (not_above - below) as f64;
            pairs += n.len() as f64;
        }
    }
    (pairs > 0.0).then(|| (wins / pairs, pairs))
}

/// One AUC of the checks.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct Auc {
    /// The AUC (0.5 = no separation, 1 = every positive above every negative).
    pub auc: Option<f64>,
    /// Positive states.
    pub positives: usize,
    /// Negative states.
    pub negatives: usize,
    /// Pairs compared (same distance-to-go bin).
    pub pairs: f64,
}

/// Mean reward per state of one source.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SourceReward {
    /// The source's name.
    pub source: String,
    /// Trajectories.
    pub trajectories: usize,
    /// States.
    pub states: usize,
    /// Mean `r_θ` over its states.
    pub mean_reward: f64,
    /// Share of groups where this source's mean per-state reward is below the demonstration's.
    pub below_demo_share: f64,
}

/// What `endonav irl eval` reports.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SeparationReport {
    /// Width of the distance-to-go bins, mm.
    pub bin_mm: f64,
    /// On-route states (any source, not in a wrong branch) against wrong-branch states at equal
    /// distance to go (issue target: ≥ 0.8).
    pub route_vs_wrong_branch: Auc,
    /// Demonstration states against random-policy states at equal distance to go.
    pub demo_vs_random: Auc,
    /// Demonstration states against push-only states at equal distance to go.
    pub demo_vs_push: Auc,
    /// Mean reward per source.
    pub per_source: Vec<SourceReward>,
    /// Mean and SD of 0.001·r_θ over demonstration states (R3's learned term).
    pub learned_term_mean: f64,
    /// SD of 0.001·r_θ over demonstration states.
    pub learned_term_sd: f64,
    /// Mean |0.001·Δr_θ| between consecutive demonstration states (what shapes R3 per step).
    pub learned_term_step_change: f64,
    /// Mean |R1| per demonstration step (−0.005 − 0.001·Δpathlength, success bonus left out).
    pub dense_term_mean_abs: f64,
}

fn mean_sd(v: &[f64]) -> (f64, f64) {
    let n = v.len().max(1) as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / n;
    (m, var.sqrt())
}

/// The separation checks of `net` on `data` (best on held-out demonstrations), with
/// distance-to-go bins of `bin_mm`.
pub fn separation(net: &IrlRewardNet, data: &NavData, bin_mm: f64) -> SeparationReport {
    let bin = |mm: f64| (mm / bin_mm).floor() as i64;
    let scored = |t: &NavTrajectory| -> Vec<f64> {
        t.obs.iter().map(|o| f64::from(net.forward(o))).collect()
    };
    let (mut on_route, mut wrong) = (Vec::new(), Vec::new());
    let (mut demo, mut random, mut push) = (Vec::new(), Vec::new(), Vec::new());
    let mut per_source: Vec<(String, usize, Vec<f64>, usize, usize)> = Vec::new();
    let (mut learned, mut steps_change, mut dense) = (Vec::new(), Vec::new(), Vec::new());
    for g in &data.groups {
        let demo_mean = g.demos.iter().map(|t| mean_sd(&scored(t)).0).sum::<f64>()
            / g.demos.len().max(1) as f64;
        for t in g.demos.iter().chain(&g.background) {
            let r = scored(t);
            for ((&rv, &mm), &w) in r.iter().zip(&t.path_length_mm).zip(&t.wrong_branch) {
                let item = (bin(mm), rv);
                if w {
                    wrong.push(item)
                } else {
                    on_route.push(item)
                }
                match t.source {
                    Source::Demo => demo.push(item),
                    Source::Random => random.push(item),
                    Source::Push => push.push(item),
                    Source::Noisy(_) => {}
                }
            }
            let name = t.source.name();
            let k = match per_source.iter().position(|p| p.0 == name) {
                Some(k) => k,
                None => {
                    per_source.push((name, 0, Vec::new(), 0, 0));
                    per_source.len() - 1
                }
            };
            let m = mean_sd(&r).0;
            let e = &mut per_source[k];
            e.1 += 1;
            e.2.extend_from_slice(&r);
            if t.source != Source::Demo {
                e.3 += 1;
                e.4 += usize::from(m < demo_mean);
            }
            if t.source == Source::Demo {
                learned.extend(r.iter().map(|v| 0.001 * v));
                steps_change.extend(r.windows(2).map(|w| 0.001 * (w[1] - w[0]).abs()));
                let mut prev: Option<f64> = None;
                for &mm in &t.path_length_mm {
                    if let Some(p) = prev {
                        dense.push((-0.005 - 0.001 * (mm - p)).abs());
                    }
                    prev = Some(mm);
                }
            }
        }
    }
    let auc = |p: &[(i64, f64)], n: &[(i64, f64)]| {
        let a = stratified_auc(p, n);
        Auc {
            auc: a.map(|x| x.0),
            positives: p.len(),
            negatives: n.len(),
            pairs: a.map_or(0.0, |x| x.1),
        }
    };
    let (lm, lsd) = mean_sd(&learned);
    SeparationReport {
        bin_mm,
        route_vs_wrong_branch: auc(&on_route, &wrong),
        demo_vs_random: auc(&demo, &random),
        demo_vs_push: auc(&demo, &push),
        per_source: per_source
            .into_iter()
            .map(|(source, n, r, groups, below)| SourceReward {
                source,
                trajectories: n,
                states: r.len(),
                mean_reward: mean_sd(&r).0,
                below_demo_share: if groups == 0 {
                    f64::NAN
                } else {
                    below as f64 / groups as f64
                },
            })
            .collect(),
        learned_term_mean: lm,
        learned_term_sd: lsd,
        learned_term_step_change: mean_sd(&steps_change).0,
        dense_term_mean_abs: mean_sd(&dense).0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stratified_auc_by_hand() {
        // Stratum 0: positives 3, 1 against negatives 2 → (1 + 0)/2; stratum 1: positive 5
        // against 5 (tie, ½) and 4 (1); stratum 2 has no negative and is left out.
        let pos = [(0, 3.0), (0, 1.0), (1, 5.0), (2, 9.0)];
        let neg = [(0, 2.0), (1, 5.0), (1, 4.0)];
        let (auc, pairs) = stratified_auc(&pos, &neg).unwrap();
        assert_eq!(pairs, 4.0);
        assert!((auc - (1.0 + 0.0 + 0.5 + 1.0) / 4.0).abs() < 1e-12);
        assert!(stratified_auc(&pos[3..], &neg).is_none());
    }
}
