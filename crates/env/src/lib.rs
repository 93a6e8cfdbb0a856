//! The endonav navigation task: steer a micro-catheter and micro-guidewire from the internal
//! carotid artery (ICA) to a target in the middle cerebral artery (MCA), as in Robertshaw et
//! al. 2025, with Gymnasium semantics.
//!
//! # Episode
//! [`Env::reset`]`(seed)` draws a case from [`EnvParams::cases`], a side, a target among the
//! side's ten MCA centerline points ([`TargetSubset`]), and random initial device rotations;
//! both devices start at the side's insertion point (the guide catheter tip in the
//! cervical ICA). [`Env::step`]`(action)` holds the action for 1/7.5 s. The episode
//! *terminates* when the guidewire tip is within 5 mm (3D) of the target, and is
//! *truncated* after 200 steps, when a device tip reaches a vessel end it cannot pass, or
//! when the simulator fails (flagged in [`StepInfo`], counted in the metrics, never a panic).
//!
//! # Action space: `Box(−1, 1, (4,), float32)`
//! | index | meaning | scaling |
//! |---|---|---|
//! | 0 | catheter translation | × 40 mm/s (+ = push) |
//! | 1 | catheter rotation | × 180 °/s |
//! | 2 | guidewire translation | × 40 mm/s (+ = push) |
//! | 3 | guidewire rotation | × 180 °/s |
//!
//! Elements outside [−1, 1] are clipped; a non-finite element is an error.
//!
//! # Observation space: `Box(−1, 1, (30,), float32)`
//! No geometry and no force, as in the clinic: only what fluoroscopy and tracking show.
//! Positions are the 3D tracking points projected by [`EnvParams::projection`] (default
//! anterior–posterior: x' = x, y' = z), then normalised as
//! `clip((x' − x'_ins) / position_scale_mm, −1, 1)` where x'_ins is the projected insertion
//! point and `position_scale_mm` = 250 mm by default. p1 is the tip, p2 and p3 lie 2 mm and
//! 4 mm proximal along the device.
//!
//! | index | meaning | unit before normalisation |
//! |---|---|---|
//! | 0–5 | catheter p1 x', p1 y', p2 x', p2 y', p3 x', p3 y' (current) | mm |
//! | 6–11 | guidewire p1 x', p1 y', p2 x', p2 y', p3 x', p3 y' (current) | mm |
//! | 12–17 | catheter points, previous step | mm |
//! | 18–23 | guidewire points, previous step | mm |
//! | 24–25 | target x', y' | mm |
//! | 26–29 | previous action (as in the action table) | normalised, not rescaled |
//!
//! At reset the "previous" points equal the current ones and the previous action is zero.
//! [`observation_layout`] gives the same table per element.
//!
//! # Rewards ([`RewardKind`], the [`reward`](mod@reward) module)
//! R1 = −0.005 − 0.001·Δpathlength + 1.0 on success; R2 = learned ([`RewardModel`]);
//! R3 = R1 + 0.001·R2; R4/R5/R6 = R1/R2/R3 − 0.01·(‖P‖ − threshold) when ‖P‖ > threshold
//! (default [`DEFAULT_FORCE_THRESHOLD_N`], 29.6 mN: the paper's rule on our demonstrations).
//!
//! # Parts
//! Each stage of a step is a plain function ([`observation`], [`terminal`], [`truncation`],
//! [`reward()`]); [`Env::step`] lists them once. The env talks to devices through the
//! [`Simulator`] trait: [`PhysicsSim`] runs the `physics` crate's device mechanics,
//! [`StubSim`] is a kinematic stand-in for tests. [`EpisodeRecorder`] and [`summarise`] give
//! the paper's metrics; [`DemoWriter`] and [`read_demonstrations`] the on-disk
//! demonstrations; [`VecEnv`] parallel stepping.
//!
//! # Cases and evaluation
//! [`load_case`] is the one rule for "a built-in name or a case file"; a [`CaseSet`] indexes
//! the cases once and gives each a unique report key ([`case_keys`]). [`geometry_sha256`] is a
//! case's content hash (what a run's `provenance.toml` records). The
//! [`evaluation`](mod@evaluation) module is the evaluation protocol every front end runs:
//! the episode schedule ([`evaluation::episode_spec`], [`evaluation::episode_seed`]), the
//! named controllers and baselines, running a controller over the schedule in parallel, and
//! the per-case report.
#![warn(missing_docs)]

mod action;
mod cases;
mod controller;
mod course;
mod demo;
mod env;
mod episode;
mod error;
pub mod evaluation;
mod expert;
mod fingerprint;
mod irl_model;
mod metrics;
mod observation;
mod params;
mod physics_sim;
mod picture;
mod projection;
pub mod reward;
mod rollout;
mod sim;
mod stub;
mod vec_env;

pub use action::{
    device_command, parse_action, Action, ACTION_LEN, CATHETER_ROTATION, CATHETER_TRANSLATION,
    GUIDEWIRE_ROTATION, GUIDEWIRE_TRANSLATION,
};
pub use anatomy::CenterlineLocation;
pub use cases::{case_keys, is_case_path, load_case, CaseData, CaseEntry, CaseSet};
pub use controller::{Controller, ControllerInput, PushOnly, RandomController, WireLeadPush};
pub use course::{Centerlines, Course, SideBranch};
pub use demo::{
    force_threshold_from_demonstrations, read_demonstrations, tip_force_stats, DemoEpisode,
    DemoEpisodeMeta, DemoManifest, DemoStep, DemoWriter, Demonstrations, TipForceStats,
    DEMO_FORMAT, DEMO_FORMAT_MIN_VERSION, DEMO_FORMAT_VERSION, MANIFEST_FILE,
};
pub use env::Env;
pub use episode::{
    in_siphon, terminal, tip_force_reading, tip_force_readings, truncation, EpisodeSpec, ResetInfo,
    SiphonSpans, StepInfo, StepOutcome, TipForceReadings, TruncationReason,
};
pub use error::{EnvError, Result};
pub use expert::{point_at, project_on_route, Expert, ExpertParams};
pub use fingerprint::{geometry_sha256, sha256_hex};
pub use irl_model::{
    DenseLayer, IrlModelInfo, IrlModelPaths, IrlRewardModel, IrlRewardNet, IRL_MODEL_FILE,
    IRL_MODEL_FORMAT, IRL_MODEL_VERSION,
};
pub use metrics::{
    failure_class, mean_sd, summarise, EpisodeMetrics, EpisodeRecorder, FailureClass,
    MetricsSummary, StepRecord,
};
pub use observation::{
    action_space, observation, observation_layout, observation_space, tracking_2d, BoxSpace,
    ObsField, ObsFrame, Observation, Tracking2d, OBS_CATHETER, OBS_CATHETER_PREV, OBS_GUIDEWIRE,
    OBS_GUIDEWIRE_PREV, OBS_LEN, OBS_PREV_ACTION, OBS_TARGET,
};
pub use params::{AugmentParams, EnvParams, TargetSubset, TipForceSample};
pub use physics_sim::PhysicsSim;
pub use picture::{episode_case, episode_picture};
pub use projection::ProjectionParams;
pub use reward::{
    reward, RewardInputs, RewardKind, RewardModel, RewardTerms, DEFAULT_FORCE_THRESHOLD_N,
};
pub use rollout::{demo_step, run_episode, EpisodeLog, CONTROLLER_SEED_STREAM};
pub use sim::{
    Device, DeviceCommand, DeviceStart, DeviceState, DeviceVelocity, SimFailure, SimSnapshot,
    Simulator, UNCONVERGED_RESIDUAL_N,
};
pub use stub::{StubParams, StubSim};
pub use vec_env::{derive_seed, VecEnv, VecStep};
