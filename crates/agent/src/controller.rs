//! A trained policy as an `env::Controller`, so that `endonav eval --checkpoint` runs it
//! through the same episode loop, metrics and report as the scripted expert and the
//! baselines.
//!
//! Why an adapter and not a second evaluation loop: the paper's metrics (success, procedure
//! time, path ratio, tip forces) are computed once, by the env crate; a policy only has to
//! choose actions. The deterministic mean action is used (the paper's evaluation protocol).

use env::{Action, Controller, ControllerInput, ACTION_LEN, OBS_LEN};

use crate::error::AgentError;
use crate::policy::{LstmState, PolicySnapshot};

/// The deterministic policy of a checkpoint, acting on the observation only (no privileged
/// state). Its LSTM state is zeroed at every episode start.
#[derive(Clone, Debug)]
pub struct PolicyController {
    policy: PolicySnapshot,
    state: LstmState,
    name: String,
}

impl PolicyController {
    /// Wraps `policy`, reported as `name`. Errors if the policy was not trained on the
    /// navigation task's spaces (`env::OBS_LEN` observations, `env::ACTION_LEN` actions).
    pub fn new(policy: PolicySnapshot, name: impl Into<String>) -> Result<Self, AgentError> {
        if policy.obs_dim() != OBS_LEN || policy.action_dim() != ACTION_LEN {
            return Err(AgentError::Shape(format!(
                "the policy maps {} observations to {} actions; the navigation task has {OBS_LEN} \
                 and {ACTION_LEN} (was it trained on another task?)",
                policy.obs_dim(),
                policy.action_dim()
            )));
        }
        let state = policy.zero_state();
        Ok(Self {
            policy,
            state,
            name: name.into(),
        })
    }
}

impl Controller for PolicyController {
    fn name(&self) -> &str {
        &self.name
    }

    fn reset(&mut self, _seed: u64) {
        self.state = self.policy.zero_state();
    }

    fn act(&mut self, input: &ControllerInput<'_>) -> Action {
        let a = self.policy.act(&input.obs[..], &mut self.state, None);
        std::array::from_fn(|i| f64::from(a[i]))
    }
}
