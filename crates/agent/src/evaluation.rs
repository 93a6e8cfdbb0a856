//! Evaluation of a policy: deterministic episodes from fixed seeds, spread over environments on
//! parallel threads, summarised by the env's [`env::summarise`] (the one summary every front
//! end reports, so `metrics.csv`, `endonav eval --json` and the experiment tables agree).

use env::EpisodeMetrics;

use crate::error::AgentError;
use crate::policy::PolicySnapshot;
use crate::task::Environment;

/// Runs `episodes` deterministic-policy episodes, episode i from seed `seed + i`, spread over
/// `envs` (episode i on env `i % envs.len()`, the envs on parallel threads). Returns each
/// episode's metrics in episode order; which thread ran an episode does not change it.
pub fn evaluate<E: Environment>(
    envs: &mut [E],
    policy: &PolicySnapshot,
    episodes: usize,
    seed: u64,
) -> Result<Vec<EpisodeMetrics>, AgentError> {
    let n_envs = envs.len().max(1);
    let run_one = |env: &mut E, i: usize| -> Result<EpisodeMetrics, AgentError> {
        let mut obs = env.reset(seed + i as u64).map_err(AgentError::Env)?;
        let mut state = policy.zero_state();
        loop {
            let a = policy.act(&obs, &mut state, None);
            let step = env.step(&a).map_err(AgentError::Env)?;
            if step.done() {
                return Ok(env.episode_metrics());
            }
            obs = step.obs;
        }
    };
    type Numbered = Vec<(usize, EpisodeMetrics)>;
    let per_env: Vec<Result<Numbered, AgentError>> = std::thread::scope(|scope| {
        let handles: Vec<_> = envs
            .iter_mut()
            .enumerate()
            .map(|(k, env)| {
                scope.spawn(move || {
                    (k..episodes)
                        .step_by(n_envs)
                        .map(|i| run_one(env, i).map(|r| (i, r)))
                        .collect::<Result<Vec<_>, _>>()
                })
            })
            .collect();
        handles
            .into_iter()
            .map(|h| {
                h.join()
                    .unwrap_or_else(|p| Err(AgentError::panicked("evaluation", p)))
            })
            .collect()
    });
    let mut all = Vec::with_capacity(episodes);
    for r in per_env {
        all.extend(r?);
    }
    all.sort_by_key(|(i, _)| *i);
    Ok(all.into_iter().map(|(_, r)| r).collect())
}
