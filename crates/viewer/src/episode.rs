//! Stepping one episode, shared by live sessions and re-simulated replays: who acts, one
//! guarded step, and the page's view of a state.
//!
//! Why guarded: a simulator error must end that episode, not the server. The env already
//! turns a diverged solver into a truncated step (`TruncationReason::SimError`); a panic
//! anywhere below (physics, controller) is caught here and reported as an error that ends
//! the episode, and the environment is dropped with it.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Arc;

use env::evaluation::{make_controller, make_env, scheduled_episode};
use env::{
    derive_seed, Action, CaseSet, Controller, Env, EnvParams, EpisodeMetrics, EpisodeSpec,
    PhysicsSim, ResetInfo, StepOutcome, TruncationReason, CONTROLLER_SEED_STREAM,
};

use crate::error::{Result, ViewerError};
use crate::protocol::{flat_mm, round2, EpisodePick, Frame, Outcome};
use crate::shared::Shared;

/// An environment with a running episode.
pub(crate) struct Live {
    pub env: Env<PhysicsSim>,
    pub reset: ResetInfo,
    /// The schedule's episode number and seed.
    pub episode: usize,
    pub seed: u64,
    pub episode_return: f64,
}

/// The episode `pick` names under `params`: the schedule's, with the side or target
/// replaced when asked.
pub(crate) fn start(params: &EnvParams, cases: &Arc<CaseSet>, pick: &EpisodePick) -> Result<Live> {
    if pick.case >= cases.len() {
        return Err(ViewerError::request(format!(
            "case {} does not exist (there are {})",
            pick.case,
            cases.len()
        )));
    }
    let cd = cases.get(pick.case).expect("checked above");
    let mut sched = scheduled_episode(params, cases, pick.seed, pick.case, pick.episode)?;
    if let Some(side) = pick.side {
        if cd.case.insertion(side).is_none() {
            return Err(ViewerError::request(format!(
                "case {} has no insertion point on the {side:?} side",
                cd.case.name
            )));
        }
        sched.spec.side = side;
    }
    if let Some(t) = pick.target {
        let n = cd.case.targets_on(sched.spec.side).len();
        if t >= n {
            return Err(ViewerError::request(format!(
                "target {t} does not exist ({} has {n} on the {:?} side)",
                cd.case.name, sched.spec.side
            )));
        }
        sched.spec.target_index = t;
    }
    start_spec(params, cases, sched.spec, pick.episode, sched.seed)
}

/// The episode `spec` (episode number `episode` of the schedule, of seed `seed`).
pub(crate) fn start_spec(
    params: &EnvParams,
    cases: &Arc<CaseSet>,
    spec: EpisodeSpec,
    episode: usize,
    seed: u64,
) -> Result<Live> {
    let mut env = make_env(params, cases)?;
    let (_, reset) = guarded(|| env.reset_to(spec))??;
    Ok(Live {
        env,
        reset,
        episode,
        seed,
        episode_return: 0.0,
    })
}

/// A fresh controller by name (`expert`, `random`, `push`), or a checkpoint's policy
/// (`policy`, or `sac` as `eval` reports it) with the task it runs on; its label.
pub(crate) fn controller(
    shared: &Shared,
    name: &str,
    checkpoint: Option<&str>,
) -> Result<(Box<dyn Controller>, String, Option<EnvParams>)> {
    Ok(if name == "policy" || name == "sac" {
        let rel = checkpoint.ok_or_else(|| {
            ViewerError::request(
                "a policy needs its checkpoint folder (`checkpoint`, relative to the runs folder)",
            )
        })?;
        let p = shared.policy(rel)?;
        (
            Box::new(agent::PolicyController::new(p.snapshot.clone(), "policy")?)
                as Box<dyn Controller>,
            format!("policy:{rel}"),
            Some(p.params.clone()),
        )
    } else {
        (make_controller(name)?, name.to_string(), None)
    })
}

/// Reset `c` for the episode of seed `seed` exactly as `env::run_episode` does, so that a
/// watched or replayed episode is the episode `endonav eval` ran.
pub(crate) fn reset_controller(c: &mut dyn Controller, seed: u64) {
    c.reset(derive_seed(seed, CONTROLLER_SEED_STREAM));
}

/// Run `f`, turning a panic into an error.
pub(crate) fn guarded<T>(f: impl FnOnce() -> T) -> Result<T> {
    catch_unwind(AssertUnwindSafe(f)).map_err(|p| {
        let msg = p
            .downcast_ref::<String>()
            .map(String::as_str)
            .or_else(|| p.downcast_ref::<&str>().copied())
            .unwrap_or("unknown panic");
        ViewerError::request(format!("the simulator failed: {msg}"))
    })
}

impl Live {
    /// One step with `action` (or, without one, the controller's).
    pub fn step(
        &mut self,
        controller: Option<&mut dyn Controller>,
        action: Option<Action>,
    ) -> Result<(Action, StepOutcome)> {
        let env = &mut self.env;
        let (a, out) = guarded(|| -> Result<(Action, StepOutcome)> {
            let a = match (action, controller) {
                (Some(a), _) => a,
                (None, Some(c)) => {
                    let input = env.controller_input().ok_or(env::EnvError::NotReset)?;
                    c.act(&input)
                }
                (None, None) => [0.0; 4],
            };
            let out = env.step(&a)?;
            Ok((a, out))
        })??;
        self.episode_return += out.reward;
        Ok((a, out))
    }

    /// The page's view of the current state (after `out`, or the reset state).
    pub fn frame(&self, action: Option<Action>, out: Option<&StepOutcome>) -> Frame {
        let env = &self.env;
        let snap = env.snapshot().expect("a live episode has a state");
        let shape = |s: &Vec<glam::DVec3>, tracking: &[glam::DVec3; 3]| {
            if s.len() >= 2 {
                flat_mm(s)
            } else {
                flat_mm(tracking)
            }
        };
        let tip = snap.guidewire_tip_mm();
        Frame {
            t: env.steps(),
            time_s: env.steps() as f64 * env.params().dt_s(),
            catheter_mm: Some(shape(&snap.catheter_shape_mm, &snap.catheter.tracking_mm)),
            guidewire_mm: Some(shape(&snap.guidewire_shape_mm, &snap.guidewire.tracking_mm)),
            tip_mm: [round2(tip.x), round2(tip.y), round2(tip.z)],
            tip_force_n: out.map_or(
                env::tip_force_reading(snap, env.params().force_sample),
                |o| o.info.tip_force_n,
            ),
            tip_force_max_n: snap.tip_force_max_n,
            path_length_mm: env.path_length_mm().unwrap_or(0.0),
            reward: out.map(|o| o.reward),
            episode_return: self.episode_return,
            action,
            inserted_mm: Some([snap.catheter.inserted_mm, snap.guidewire.inserted_mm]),
            rotation_deg: Some([
                snap.catheter.rotation_rad.to_degrees(),
                snap.guidewire.rotation_rad.to_degrees(),
            ]),
            wrong_branch: out.is_some_and(|o| o.info.wrong_branch),
        }
    }
}

/// How a finished episode ended, in words.
pub(crate) fn outcome(m: &EpisodeMetrics, sim_error: Option<&str>) -> Outcome {
    let reason = if m.success {
        "success".to_string()
    } else {
        match m.truncation {
            Some(TruncationReason::MaxSteps) => "time limit".into(),
            Some(TruncationReason::VesselEnd { device }) => {
                format!("vessel end ({})", format!("{device:?}").to_lowercase())
            }
            Some(TruncationReason::SimError) => format!(
                "simulator error: {}",
                sim_error.unwrap_or("the solver failed")
            ),
            None => "unfinished".into(),
        }
    };
    Outcome {
        success: m.success,
        reason,
        metrics: Some(m.clone()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panic_below_becomes_an_error_that_ends_only_the_episode() {
        let e = guarded(|| -> u32 { panic!("solver blew up") }).unwrap_err();
        assert!(e.to_string().contains("solver blew up"), "{e}");
        let e = guarded(|| -> u32 { panic!("{}", String::from("owned message")) }).unwrap_err();
        assert!(e.to_string().contains("owned message"), "{e}");
        assert_eq!(guarded(|| 7).unwrap(), 7);
    }
}
