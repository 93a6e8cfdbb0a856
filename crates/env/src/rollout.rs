//! Running whole episodes with a controller: what evaluation, demonstration recording and
//! pictures share.

use crate::controller::Controller;
use crate::demo::{DemoEpisodeMeta, DemoStep};
use crate::env::Env;
use crate::episode::{EpisodeSpec, ResetInfo, StepOutcome};
use crate::error::{EnvError, Result};
use crate::metrics::EpisodeMetrics;
use crate::sim::Simulator;
use crate::vec_env::derive_seed;

/// A finished episode: how it started, every state (t = 0 is the reset), its metrics.
#[derive(Clone, Debug, PartialEq)]
pub struct EpisodeLog {
    /// The reset info.
    pub reset: ResetInfo,
    /// One record per state, t = 0 first.
    pub steps: Vec<DemoStep>,
    /// The metrics.
    pub metrics: EpisodeMetrics,
    /// The controller's name.
    pub controller: String,
}

impl EpisodeLog {
    /// The manifest entry for this episode (the file name is assigned by the writer).
    pub fn meta(&self) -> DemoEpisodeMeta {
        DemoEpisodeMeta {
            file: String::new(),
            case: self.reset.case.clone(),
            side: self.reset.spec.side,
            target_index: self.reset.spec.target_index,
            seed: self.reset.seed,
            spec: Some(self.reset.spec),
            controller: self.controller.clone(),
            steps: self.metrics.steps,
            success: self.metrics.success,
            metrics: self.metrics.clone(),
        }
    }
}

/// The demonstration record of `env`'s current state: after `out`, the outcome of the step
/// with `action`, or the reset state when both are `None`. What [`run_episode`] records
/// each step, public so that front ends stepping an episode themselves (the viewer's
/// keyboard tele-operation) write the same records. Errors when no episode is running.
pub fn demo_step<S: Simulator>(
    env: &Env<S>,
    action: Option<[f64; 4]>,
    out: Option<&StepOutcome>,
) -> Result<DemoStep> {
    let (Some(snap), Some(tr), Some(info), Some(obs), Some(path_length_mm)) = (
        env.snapshot(),
        env.tracking(),
        env.reset_info(),
        env.last_observation(),
        env.path_length_mm(),
    ) else {
        return Err(EnvError::NotReset);
    };
    let wrong_branch = match out {
        Some(o) => o.info.wrong_branch,
        None => {
            let (Some(course), Some(cd)) = (env.course(), env.case_data()) else {
                return Err(EnvError::NotReset);
            };
            let loc = cd.centerlines.nearest(snap.guidewire_tip_mm());
            course.in_wrong_branch(&loc, env.params().wrong_branch_margin_mm)
        }
    };
    Ok(DemoStep {
        t: env.steps(),
        action: action.map(|a| a.map(|x| x.clamp(-1.0, 1.0))),
        obs: obs.to_vec(),
        catheter_mm: snap.catheter.tracking_mm,
        guidewire_mm: snap.guidewire.tracking_mm,
        catheter_2d_mm: tr.catheter_mm,
        guidewire_2d_mm: tr.guidewire_mm,
        target_mm: info.target_mm,
        target_2d_mm: info.target_2d_mm,
        tip_force_n: out.map_or(
            crate::episode::tip_force_reading(snap, env.params().force_sample),
            |o| o.info.tip_force_n,
        ),
        tip_force_max_n: snap.tip_force_max_n,
        residual_n: Some(snap.residual_n),
        path_length_mm,
        wrong_branch: Some(wrong_branch),
        reward: out.map(|o| o.info.reward_terms),
        terminated: out.is_some_and(|o| o.terminated),
        truncated: out.is_some_and(|o| o.truncated),
    })
}

/// The stream a controller's seed is derived from: an episode of seed `s` resets its
/// controller with `derive_seed(s, CONTROLLER_SEED_STREAM)` (in [`run_episode`] and in the
/// Python bindings' expert), so the controller's randomness is independent of the episode's.
pub const CONTROLLER_SEED_STREAM: u64 = 0x00c0_0117_0113;

/// Run one episode to its end. With `spec`, the episode is `spec`; otherwise it is drawn
/// from `seed`. The controller is reset with a seed derived from `seed`.
pub fn run_episode<S: Simulator>(
    env: &mut Env<S>,
    controller: &mut dyn Controller,
    spec: Option<EpisodeSpec>,
    seed: u64,
) -> Result<EpisodeLog> {
    let (_, reset) = match spec {
        Some(s) => env.reset_to(s)?,
        None => env.reset(Some(seed))?,
    };
    controller.reset(derive_seed(seed, CONTROLLER_SEED_STREAM));
    let mut steps = vec![demo_step(env, None, None)?];
    loop {
        let action = {
            let input = env.controller_input().ok_or(EnvError::NotReset)?;
            controller.act(&input)
        };
        let out = env.step(&action)?;
        steps.push(demo_step(env, Some(action), Some(&out))?);
        if out.done() {
            break;
        }
    }
    let metrics = env
        .episode_metrics()
        .cloned()
        .expect("a finished episode has metrics");
    Ok(EpisodeLog {
        reset,
        steps,
        metrics,
        controller: controller.name().to_string(),
    })
}
