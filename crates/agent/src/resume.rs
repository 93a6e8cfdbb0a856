//! A training run's resumable checkpoint (`run/checkpoint/checkpoint.bin`): everything that
//! changes during training — networks, optimisers, temperature, RNG positions, counters, the
//! replay and the episodes in flight — so that `Trainer::resume` continues bit for bit.
//!
//! Episodes in flight are not snapshotted from the environment (its simulator state is not
//! serialisable in general); the environment is rebuilt, reset to the episode's seed and
//! replayed action by action, and must reproduce the stored observations and rewards exactly.

use std::fs;
use std::path::Path;

use burn::module::Module;
use burn::optim::ModuleOptimizer;
use burn::tensor::Bytes;
use serde::{Deserialize, Serialize};

use crate::checkpoint::{
    bytes_to_f32s, f32s_to_bytes, in_file, load_module, record_bytes, Bundle, RngState,
};
use crate::config::SacConfig;
use crate::error::AgentError;
use crate::logbook::truncate_rows;
use crate::policy::LstmState;
use crate::replay::Replay;
use crate::rollout::{Rollout, Slot};
use crate::sac::{Learner, ScalarAdam};
use crate::task::{EnvError, Environment};
use crate::train::{Counters, EnvRole, Recent, Trainer};

/// JSON part of a checkpoint.
#[derive(Clone, Debug, Serialize, Deserialize)]
struct SavedState {
    counters: Counters,
    updates: u64,
    log_alpha: f64,
    alpha_opt: ScalarAdam,
    learn_rng: RngState,
    act_rngs: Vec<RngState>,
    seed_rngs: Vec<RngState>,
    slot_seeds: Vec<u64>,
    slot_lengths: Vec<usize>,
    recent: Vec<(f64, bool, usize)>,
    obs_dim: usize,
    action_dim: usize,
}

fn optimiser_bytes(o: &ModuleOptimizer, what: &str) -> Result<Vec<u8>, AgentError> {
    o.into_bytes()
        .map(|b| b.to_vec())
        .map_err(|e| AgentError::Checkpoint(format!("cannot serialise {what}: {e}")))
}

fn load_optimiser(
    o: ModuleOptimizer,
    bytes: &[u8],
    what: &str,
) -> Result<ModuleOptimizer, AgentError> {
    o.from_bytes(Bytes::from_bytes_vec(bytes.to_vec()))
        .map_err(|e| AgentError::Checkpoint(format!("{what}: {e}")))
}

impl<E: Environment> Trainer<E> {
    /// Writes `run_dir/checkpoint/checkpoint.bin` (nothing without a run folder).
    pub(crate) fn write_checkpoint(&self) -> Result<(), AgentError> {
        let Some(dir) = &self.run_dir else {
            return Ok(());
        };
        let dir = dir.join("checkpoint");
        fs::create_dir_all(&dir).map_err(|e| AgentError::io(&dir, e))?;
        let l = &self.learner;
        let r = &self.rollout;
        let state = SavedState {
            counters: self.counters.clone(),
            updates: l.updates,
            log_alpha: l.log_alpha,
            alpha_opt: l.alpha_opt.clone(),
            learn_rng: RngState::of(&l.rng),
            act_rngs: r.slots.iter().map(|s| RngState::of(&s.act_rng)).collect(),
            seed_rngs: r.slots.iter().map(|s| RngState::of(&s.seed_rng)).collect(),
            slot_seeds: r.slots.iter().map(|s| s.seed).collect(),
            slot_lengths: r.slots.iter().map(|s| s.rewards.len()).collect(),
            recent: self.recent.0.iter().cloned().collect(),
            obs_dim: l.sizes.obs_dim,
            action_dim: l.sizes.action_dim,
        };
        let mut b = Bundle::default();
        b.put("config.toml", self.config.to_toml().into_bytes());
        b.put(
            "state.json",
            serde_json::to_vec_pretty(&state).unwrap_or_default(),
        );
        let info = serde_json::json!({
            "exploration_steps": self.counters.steps, "obs_dim": l.sizes.obs_dim,
            "action_dim": l.sizes.action_dim, "lstm_units": l.sizes.lstm_units });
        b.put(
            "info.json",
            serde_json::to_vec_pretty(&info).unwrap_or_default(),
        );
        b.put("actor", record_bytes(&l.actor)?);
        b.put("critics", record_bytes(&l.critics)?);
        b.put("target", record_bytes(&l.target)?);
        b.put(
            "actor_opt",
            optimiser_bytes(&l.actor_opt, "policy optimiser")?,
        );
        b.put(
            "critic_opt",
            optimiser_bytes(&l.critic_opt, "critic optimiser")?,
        );
        let mut slots = Vec::new();
        for s in &r.slots {
            slots.extend(f32s_to_bytes(&s.obs));
            slots.extend(f32s_to_bytes(&s.actions));
            slots.extend(f32s_to_bytes(&s.rewards));
            slots.extend(f32s_to_bytes(&s.state.h));
            slots.extend(f32s_to_bytes(&s.state.c));
        }
        b.put("slots", slots);
        // checkpoints are written at a boundary, after the last phase's episodes entered the
        // replay, so nothing is pending
        debug_assert!(self.pending.is_empty());
        let mut bytes = Vec::new();
        self.replay
            .write_to(&mut bytes)
            .map_err(|e| AgentError::io(&dir, e))?;
        b.put("replay", bytes);
        b.write_atomic(&dir.join("checkpoint.bin"))
    }

    /// Continues the run saved in `run_dir/checkpoint/`. The environments are rebuilt with
    /// `make_env`; episodes that were in progress are replayed action by action from their
    /// seeds (an error if an environment does not reproduce its observations exactly).
    pub fn resume(
        run_dir: &Path,
        mut make_env: impl FnMut(EnvRole) -> Result<E, EnvError>,
    ) -> Result<Self, AgentError> {
        let file = run_dir.join("checkpoint").join("checkpoint.bin");
        let b = Bundle::read(&file)?;
        let config =
            SacConfig::from_toml_str(&String::from_utf8_lossy(b.get("config.toml")?), &file)?;
        let st: SavedState = in_file(
            &file,
            serde_json::from_slice(b.get("state.json")?)
                .map_err(|e| AgentError::Checkpoint(format!("state.json: {e}"))),
        )?;
        let learner = in_file(&file, restore_learner(&b, &config, &st))?;
        let slots = replay_slots(&b, &config, &st, &mut make_env)?;
        let eval_envs = (0..config.eval_envs())
            .map(|i| make_env(EnvRole::Eval(i)).map_err(AgentError::Env))
            .collect::<Result<Vec<_>, _>>()?;
        let rollout = Rollout {
            slots,
            threads: config.rollout_threads.max(1),
        };
        let replay = in_file(&file, Replay::read_from(&mut b.get("replay")?))?;
        for f in ["metrics.csv", "progress.csv"] {
            truncate_rows(&run_dir.join(f), st.counters.steps)?;
        }
        Ok(Self {
            config,
            learner,
            replay,
            rollout,
            eval_envs,
            counters: st.counters,
            pending: Vec::new(),
            recent: Recent(st.recent.into_iter().collect()),
            run_dir: Some(run_dir.to_path_buf()),
            times: Default::default(),
        })
    }
}

/// Networks, optimisers, temperature and sampling RNG from a checkpoint.
fn restore_learner(b: &Bundle, config: &SacConfig, st: &SavedState) -> Result<Learner, AgentError> {
    let mut learner = Learner::new(config, st.obs_dim, st.action_dim)?;
    learner.actor = load_module(learner.actor, b.get("actor")?, "actor")?;
    learner.critics = load_module(learner.critics, b.get("critics")?, "critics")?;
    learner.target = load_module(learner.target, b.get("target")?, "target")?.no_grad();
    learner.actor_opt = load_optimiser(learner.actor_opt, b.get("actor_opt")?, "policy optimiser")?;
    learner.critic_opt =
        load_optimiser(learner.critic_opt, b.get("critic_opt")?, "critic optimiser")?;
    learner.log_alpha = st.log_alpha;
    learner.alpha_opt = st.alpha_opt.clone();
    learner.rng = st.learn_rng.restore()?;
    learner.updates = st.updates;
    Ok(learner)
}

/// Rebuilds the training environments with their episodes in flight, replaying each from its
/// seed and stored actions; an error if an environment does not reproduce it exactly.
fn replay_slots<E: Environment>(
    b: &Bundle,
    config: &SacConfig,
    st: &SavedState,
    make_env: &mut impl FnMut(EnvRole) -> Result<E, EnvError>,
) -> Result<Vec<Slot<E>>, AgentError> {
    let (od, ad, hu) = (st.obs_dim, st.action_dim, config.lstm_units);
    let floats = bytes_to_f32s(b.get("slots")?)?;
    let mut at = 0;
    let mut take = |n: usize| -> Result<Vec<f32>, AgentError> {
        let v = floats
            .get(at..at + n)
            .ok_or_else(|| AgentError::Checkpoint("slots truncated".into()))?
            .to_vec();
        at += n;
        Ok(v)
    };
    if [st.slot_lengths.len(), st.act_rngs.len(), st.seed_rngs.len()] != [st.slot_seeds.len(); 3] {
        return Err(AgentError::Checkpoint(
            "state.json: per-environment lists differ in length".into(),
        ));
    }
    let mut slots = Vec::with_capacity(config.n_envs);
    for (i, (&seed, &len)) in st.slot_seeds.iter().zip(&st.slot_lengths).enumerate() {
        let mut env = make_env(EnvRole::Train(i)).map_err(AgentError::Env)?;
        let slot_obs = take((len + 1) * od)?;
        let slot_actions = take(len * ad)?;
        let slot_rewards = take(len)?;
        let first = env.reset(seed).map_err(AgentError::Env)?;
        let mismatch = || {
            AgentError::Checkpoint(format!(
                "training env {i} does not reproduce its episode from seed {seed}: \
                 the environment is not deterministic"
            ))
        };
        if first != slot_obs[..od] {
            return Err(mismatch());
        }
        for k in 0..len {
            let step = env
                .step(&slot_actions[k * ad..(k + 1) * ad])
                .map_err(AgentError::Env)?;
            if step.obs != slot_obs[(k + 1) * od..(k + 2) * od]
                || step.reward.to_bits() != slot_rewards[k].to_bits()
            {
                return Err(mismatch());
            }
        }
        slots.push(Slot {
            env,
            seed,
            obs: slot_obs,
            actions: slot_actions,
            rewards: slot_rewards,
            state: LstmState {
                h: take(hu)?,
                c: take(hu)?,
            },
            act_rng: st.act_rngs[i].restore()?,
            seed_rng: st.seed_rngs[i].restore()?,
        });
    }
    Ok(slots)
}
