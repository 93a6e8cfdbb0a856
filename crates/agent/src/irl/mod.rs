//! Maximum-entropy inverse reinforcement learning (Ziebart et al. 2008): a reward network
//! `r_θ(observation)` fitted to demonstrations, exported for the env's R2, R3, R5 and R6.
//!
//! **Model.** Trajectories of one episode context (same vasculature, target and start) are
//! distributed as `p_θ(τ) ∝ q(τ)·exp(Σ_t r_θ(o_t)/α − λ·|τ|)`, with `o_t` the observation
//! after step `t`, α the temperature (the paper's entropy regularisation, 0.1), λ the length
//! penalty (0.01) and `q` the base measure: the trajectory distribution of a fixed
//! background sampler. With the uniform random controller as `q` this is exactly Ziebart's
//! MaxEnt distribution (dynamics × uniform action measure); the navigation sampler adds
//! push-only and perturbed-expert rollouts, since random actions never leave the insertion
//! region, which makes the reward relative to that sampler (the relative-entropy IRL view,
//! Boularias et al. 2011). The fit maximises the demonstrations' log-likelihood.
//! Every trajectory is scored over the same horizon `H` (the task's `max_steps`): one that
//! ended sooner (success) holds its final state for the remaining steps, absorbing, so
//! `Σ_t r_θ(o_t)` always has `H` terms and a constant reward cannot tell a short
//! demonstration from a long rollout; `λ·|τ|` counts the steps taken.
//!
//! **Reward network.** State-only: `r_θ` sees the observation, not the action. The paper's
//! R2 is queried with the observation alone; a state-only reward is also what MaxEnt IRL can
//! identify up to shaping, and it transfers to a policy that acts differently from the
//! demonstrator. By default the four previous-action slots of the observation are masked
//! too (see [`SamplerConfig::mask_previous_action`]). Layers: standardised input (mean and
//! scale from the training states), `hidden.len()` ReLU layers, one linear output,
//! `r = bound·tanh(·)`.
//!
//! **Partition function.** Estimated per group from the group's demonstrations and
//! background rollouts by importance sampling from their mixture, the demonstrator's density
//! taken to be the model's own ([`estimate_group`]). The demonstrations being in the sample
//! makes the fit self-limiting (a demonstration's push vanishes once the model puts its mass
//! on it), and the step descends a contrastive loss that is bounded below by 0.
//!
//! **Regularisation.** The output is bounded (`|r_θ| < bound`, default 1) whatever the
//! weights, and an L2 penalty `(c/2)·‖θ‖²` (default c = 1e-4) keeps the weights small.
//!
//! **Checks.** [`gridworld`] is the known-answer task (soft value iteration gives the true
//! MaxEnt answer); [`nav`] builds the navigation task's data and its separation checks.

mod config;
mod estimator;
pub mod gridworld;
pub mod nav;
mod train;

pub use config::{IrlConfig, SamplerConfig};
pub use estimator::{estimate_group, GroupEstimate};
pub use train::{
    nll, train, trajectory_log_weight, Group, IrlData, IrlOutcome, IterStats, Trajectory,
};
