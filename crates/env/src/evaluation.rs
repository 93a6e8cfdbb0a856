//! The evaluation protocol: which episodes an evaluation runs, the controllers it compares,
//! and running one controller over the episodes in parallel.
//!
//! Why in the library: `endonav eval`, the learner's periodic evaluations (the agent crate's
//! `ScheduledNav`), `endonav demo record`, Python's `Core.evaluate` and the experiment
//! runner must run *the same* episodes, or their figures cannot be compared. Everything here
//! is a function of the task parameters, the case set and a base seed.
//!
//! **The schedule.** Episode `k` (0, 1, …) of case `c`: the side alternates over the case's
//! usable configured sides (`k mod sides`), the target cycles through the configured subset
//! (`(k / sides) mod targets`), and the initial device rotations are drawn from the episode
//! seed [`episode_seed`]`(seed, case name, k)`, which depends on the case's name and `k` only,
//! so a case's episodes are the same whichever other cases are evaluated alongside (two
//! cases with the same name and geometry get the same episodes, as they should; two with the
//! same name but different geometry are still reported apart, by their keys).
//!
//! **Controllers.** [`make_controller`] builds the named ones ([`CONTROLLERS`]); every report
//! of a controller's success rate stands next to the [`BASELINES`] on the same episodes.

use std::collections::BTreeMap;
use std::sync::Arc;

use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::cases::CaseSet;
use crate::controller::{Controller, PushOnly, RandomController, WireLeadPush};
use crate::env::Env;
use crate::episode::EpisodeSpec;
use crate::error::{EnvError, Result};
use crate::expert::Expert;
use crate::metrics::{summarise, EpisodeMetrics, MetricsSummary};
use crate::params::EnvParams;
use crate::physics_sim::PhysicsSim;
use crate::rollout::{run_episode, EpisodeLog};
use crate::vec_env::derive_seed;

/// The scripted controllers [`make_controller`] knows, by report name.
pub const CONTROLLERS: &[&str] = &["expert", "random", "push", "wire-lead"];

/// The baselines every evaluated controller is reported next to (`endonav eval --baselines`):
/// uniform random actions (`random`), pushing both devices together without rotating
/// (`push`, the wire inside the catheter), and the wire-lead push (`wire-lead`: the wire
/// advanced 10 mm ahead of the catheter first, then both pushed, never rotating). This is
/// the one list of them; a new baseline is added here and in [`make_controller`].
pub const BASELINES: &[&str] = &["random", "push", "wire-lead"];

/// A fresh scripted controller by name (one of [`CONTROLLERS`]).
pub fn make_controller(name: &str) -> Result<Box<dyn Controller>> {
    Ok(match name {
        "expert" => Box::new(Expert::default()),
        "random" => Box::new(RandomController::new()),
        "push" => Box::new(PushOnly::default()),
        "wire-lead" => Box::new(WireLeadPush::default()),
        other => {
            return Err(EnvError::param(
                "controller",
                format!("unknown controller '{other}' ({})", CONTROLLERS.join(", ")),
            ))
        }
    })
}

/// A fresh environment of `params` over `cases` on the device mechanics of `params.physics`.
pub fn make_env(params: &EnvParams, cases: &Arc<CaseSet>) -> Result<Env<PhysicsSim>> {
    let sim = PhysicsSim::for_task(params)?;
    Env::new(params.clone(), cases.clone(), sim)
}

/// The seed of episode `k` of the case named `case_name`: the same whichever other cases are
/// evaluated alongside (FNV-1a of the name, then SplitMix via [`derive_seed`]).
pub fn episode_seed(seed: u64, case_name: &str, k: usize) -> u64 {
    let name = case_name.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    derive_seed(derive_seed(seed, name), k as u64)
}

/// Case `case_index` of `cases`, or an error naming the index and the number of cases.
fn case_at(cases: &CaseSet, case_index: usize) -> Result<&crate::CaseData> {
    cases.get(case_index).ok_or_else(|| {
        EnvError::param(
            "case_index",
            format!("{case_index} is beyond the {} cases", cases.len()),
        )
    })
}

/// Episode `k` of case `case_index` drawn from `seed` (normally [`episode_seed`]): sides
/// alternate, targets cycle, rotations come from `seed` (see the module doc).
pub fn episode_spec(
    params: &EnvParams,
    cases: &CaseSet,
    case_index: usize,
    k: usize,
    seed: u64,
) -> Result<EpisodeSpec> {
    let case = &case_at(cases, case_index)?.case;
    let sides: Vec<_> = params
        .sides
        .iter()
        .copied()
        .filter(|s| case.insertion(*s).is_some() && params.targets.fits(case, *s))
        .collect();
    if sides.is_empty() {
        return Err(EnvError::Case {
            case: case.name.clone(),
            message: format!(
                "no configured side has an insertion point and the {} targets {:?}",
                params.targets.set(),
                params.targets.indices()?
            ),
        });
    }
    let targets = params.targets.indices()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let tau = std::f64::consts::TAU;
    let (c, w): (f64, f64) = (rng.random_range(0.0..tau), rng.random_range(0.0..tau));
    let rot = params.random_initial_rotation;
    Ok(EpisodeSpec {
        case_index,
        side: sides[k % sides.len()],
        target_index: targets[(k / sides.len()) % targets.len()],
        catheter_rotation_rad: if rot { c } else { 0.0 },
        guidewire_rotation_rad: if rot { w } else { 0.0 },
        height_scale: 1.0,
        width_scale: 1.0,
    })
}

/// One episode of the schedule.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScheduledEpisode {
    /// Which case (index into the case set).
    pub case_index: usize,
    /// The episode's number within its case.
    pub k: usize,
    /// Its seed ([`episode_seed`]): the controller's randomness is derived from it.
    pub seed: u64,
    /// The episode.
    pub spec: EpisodeSpec,
}

/// Episode `k` of case `case_index` of the schedule from base seed `seed`.
pub fn scheduled_episode(
    params: &EnvParams,
    cases: &CaseSet,
    seed: u64,
    case_index: usize,
    k: usize,
) -> Result<ScheduledEpisode> {
    let name = &case_at(cases, case_index)?.case.name;
    let ep_seed = episode_seed(seed, name, k);
    Ok(ScheduledEpisode {
        case_index,
        k,
        seed: ep_seed,
        spec: episode_spec(params, cases, case_index, k, ep_seed)?,
    })
}

/// The `i`-th episode when the cases take turns: episode `i / n` of case `i mod n` (n cases).
/// The learner's evaluations run episodes 0, 1, … in this order, so that `eval_episodes = m·n`
/// of them are exactly the first `m` episodes of every case.
pub fn interleaved_episode(
    params: &EnvParams,
    cases: &CaseSet,
    seed: u64,
    i: usize,
) -> Result<ScheduledEpisode> {
    let n = cases.len().max(1);
    scheduled_episode(params, cases, seed, i % n, i / n)
}

/// The whole schedule: `episodes` episodes per case, case by case.
pub fn schedule(
    params: &EnvParams,
    cases: &CaseSet,
    episodes: usize,
    seed: u64,
) -> Result<Vec<ScheduledEpisode>> {
    (0..cases.len())
        .flat_map(|c| (0..episodes).map(move |k| (c, k)))
        .map(|(c, k)| scheduled_episode(params, cases, seed, c, k))
        .collect()
}

/// One evaluated episode.
#[derive(Clone, Debug)]
pub struct EvalEpisode {
    /// Which episode of the schedule.
    pub episode: ScheduledEpisode,
    /// Its metrics.
    pub metrics: EpisodeMetrics,
    /// The whole episode, when asked for (pictures).
    pub log: Option<EpisodeLog>,
}

/// Run the schedule (`episodes` per case from `seed`) with a fresh controller from `make` per
/// episode, on the device mechanics, in parallel on the current rayon pool. Results are in
/// schedule order (case by case), whatever the thread count.
pub fn run_schedule(
    make: &(dyn Fn() -> Result<Box<dyn Controller>> + Sync),
    params: &EnvParams,
    cases: &Arc<CaseSet>,
    episodes: usize,
    seed: u64,
    keep_logs: bool,
) -> Result<Vec<EvalEpisode>> {
    make()?;
    let jobs = schedule(params, cases, episodes, seed)?;
    jobs.par_iter()
        .map(|ep| {
            let mut env = make_env(params, cases)?;
            let mut ctrl = make()?;
            let log = run_episode(&mut env, ctrl.as_mut(), Some(ep.spec), ep.seed)?;
            Ok(EvalEpisode {
                episode: *ep,
                metrics: log.metrics.clone(),
                log: keep_logs.then_some(log),
            })
        })
        .collect()
}

/// One controller's metrics, overall and per case.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EvalReport {
    /// The controller's name.
    pub controller: String,
    /// All episodes together.
    pub overall: MetricsSummary,
    /// Case key ([`crate::case_keys`]) → that case's metrics.
    pub per_case: BTreeMap<String, MetricsSummary>,
}

impl EvalReport {
    /// The report of `controller`'s `runs` over `cases` (every case gets a row, keyed by its
    /// unique key, so no two cases merge).
    pub fn new(controller: &str, cases: &CaseSet, runs: &[EvalEpisode]) -> Self {
        let all: Vec<EpisodeMetrics> = runs.iter().map(|r| r.metrics.clone()).collect();
        let per_case = (0..cases.len())
            .map(|c| {
                let m: Vec<EpisodeMetrics> = runs
                    .iter()
                    .filter(|r| r.episode.case_index == c)
                    .map(|r| r.metrics.clone())
                    .collect();
                (cases.keys()[c].clone(), summarise(&m))
            })
            .collect();
        EvalReport {
            controller: controller.to_string(),
            overall: summarise(&all),
            per_case,
        }
    }
}

/// The JSON report of an evaluation, as `endonav eval --json` prints it and Python's
/// `evaluate` returns it: the first report's fields (`controller`, `overall`, `per_case`),
/// the others under `baselines` (by controller name), the cases (`key`, `name`, `source`),
/// `episodes_per_case`, `seed` and the task (`env`).
pub fn report_json(
    reports: &[EvalReport],
    cases: &CaseSet,
    episodes_per_case: usize,
    seed: u64,
    params: &EnvParams,
) -> serde_json::Value {
    let mut main = match reports.first() {
        Some(r) => serde_json::to_value(r).unwrap_or_default(),
        None => serde_json::json!({}),
    };
    if reports.len() > 1 {
        let base: BTreeMap<&str, &EvalReport> = reports[1..]
            .iter()
            .map(|r| (r.controller.as_str(), r))
            .collect();
        main["baselines"] = serde_json::to_value(base).unwrap_or_default();
    }
    main["cases"] = serde_json::to_value(cases.entries()).unwrap_or_default();
    main["episodes_per_case"] = episodes_per_case.into();
    main["seed"] = seed.into();
    main["env"] = serde_json::to_value(params).unwrap_or_default();
    main
}
