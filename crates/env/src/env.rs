//! `Env`: the navigation task with Gymnasium semantics over any [`Simulator`].
//!
//! `reset(seed) -> (obs, info)` draws an episode (case, side, target, initial rotations,
//! scaling) from a seeded ChaCha8 stream and starts the devices; `step(action) ->
//! StepOutcome { obs, reward, terminated, truncated, info }` runs one control step. The
//! step lists its stages once, in order; each stage is a plain function of this step's
//! values (see `episode`, `observation`, `reward`).
//!
//! Sampling order at reset (fixed, so a seed reproduces an episode bit for bit): case index
//! (uniform), side (uniform among the case's usable configured sides), target (uniform
//! among the configured subset), catheter rotation and guidewire rotation (uniform in
//! [0, 2π), replaced by 0 when `random_initial_rotation` is off), height scale and width
//! scale (uniform in their ranges, replaced by 1 when augmentation is off). All six draws
//! happen whatever the settings, so changing one setting does not shift the others.
//!
//! Augmentation scales the episode's case with `anatomy::scale` (height = z, width = x,
//! about the centre of the centerlines' bounding box; radii unchanged) and re-indexes it;
//! insertion point and targets move with it.

use std::sync::Arc;

use anatomy::Side;
use glam::DVec3;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

use crate::action::{device_command, parse_action, Action, ACTION_LEN};
use crate::cases::{CaseData, CaseSet};
use crate::course::Course;
use crate::episode::{
    terminal, tip_force_readings, truncation, EpisodeSpec, ResetInfo, StepInfo, StepOutcome,
};
use crate::error::{EnvError, Result};
use crate::irl_model::IrlRewardModel;
use crate::metrics::{EpisodeMetrics, EpisodeRecorder, StepRecord};
use crate::observation::{
    action_space, observation, observation_space, tracking_2d, BoxSpace, ObsFrame, Observation,
    Tracking2d,
};
use crate::params::EnvParams;
use crate::reward::{reward, RewardInputs, RewardModel};
use crate::sim::{DeviceStart, SimSnapshot, Simulator};

/// The running episode's state (owned by the env; nothing outside holds references into it).
#[derive(Clone, Debug)]
struct Episode {
    spec: EpisodeSpec,
    case: Arc<CaseData>,
    course: Course,
    target_mm: DVec3,
    target_2d_mm: [f64; 2],
    frame: ObsFrame,
    snapshot: SimSnapshot,
    tracking: Tracking2d,
    obs: Observation,
    path_length_mm: f64,
    step: usize,
    wrong_branch_entered: bool,
    recorder: EpisodeRecorder,
    metrics: Option<EpisodeMetrics>,
    reset_info: ResetInfo,
}

/// The navigation environment.
pub struct Env<S: Simulator> {
    params: EnvParams,
    cases: Arc<CaseSet>,
    sim: S,
    reward_model: Option<Arc<dyn RewardModel>>,
    rng: ChaCha8Rng,
    target_indices: Vec<usize>,
    usable_sides: Vec<Vec<Side>>,
    episode: Option<Episode>,
}

impl<S: Simulator> Env<S> {
    /// An environment over `cases` (which must be the ones `params.cases` names, in order)
    /// stepping `sim`. R2, R3, R5 and R6 need a reward model: the ones `params.irl_models`
    /// names are loaded here, or give one with [`Env::with_reward_model`] before the first
    /// reset.
    pub fn new(params: EnvParams, cases: Arc<CaseSet>, sim: S) -> Result<Self> {
        params.validate()?;
        if cases.sources() != params.cases.as_slice() {
            return Err(EnvError::param(
                "cases",
                format!(
                    "the case set holds {:?} but the parameters name {:?}",
                    cases.sources(),
                    params.cases
                ),
            ));
        }
        let target_indices = params.targets.indices()?;
        let mut usable_sides = Vec::with_capacity(cases.len());
        for cd in (0..cases.len()).filter_map(|i| cases.get(i)) {
            let sides: Vec<Side> = params
                .sides
                .iter()
                .copied()
                .filter(|&s| cd.case.insertion(s).is_some() && params.targets.fits(&cd.case, s))
                .collect();
            if sides.is_empty() {
                return Err(EnvError::Case {
                    case: cd.case.name.clone(),
                    message: format!(
                        "no configured side ({:?}) has an insertion point and {} targets {:?}",
                        params.sides,
                        params.targets.set(),
                        target_indices
                    ),
                });
            }
            usable_sides.push(sides);
        }
        // The learned reward models the parameters name (loaded once per env; a missing model
        // for a configured side is an error only when the reward needs it).
        let reward_model: Option<Arc<dyn RewardModel>> = if params.irl_models.is_empty() {
            None
        } else {
            let needed: &[Side] = if params.reward.needs_model() {
                &params.sides
            } else {
                &[]
            };
            Some(Arc::new(IrlRewardModel::load(&params.irl_models, needed)?))
        };
        Ok(Env {
            params,
            cases,
            sim,
            reward_model,
            rng: ChaCha8Rng::seed_from_u64(0),
            target_indices,
            usable_sides,
            episode: None,
        })
    }

    /// Use `model` for the learned reward (R2, R3, R5, R6).
    pub fn with_reward_model(mut self, model: Arc<dyn RewardModel>) -> Self {
        self.reward_model = Some(model);
        self
    }

    /// The parameters.
    pub fn params(&self) -> &EnvParams {
        &self.params
    }

    /// The case set.
    pub fn cases(&self) -> &Arc<CaseSet> {
        &self.cases
    }

    /// `Box(−1, 1, (30,))`.
    pub fn observation_space(&self) -> BoxSpace {
        observation_space()
    }

    /// `Box(−1, 1, (4,))`.
    pub fn action_space(&self) -> BoxSpace {
        action_space()
    }

    /// Draw the next episode's definition from the env's random stream.
    pub fn sample_spec(&mut self) -> EpisodeSpec {
        let rng = &mut self.rng;
        let case_index = rng.random_range(0..self.cases.len());
        let sides = &self.usable_sides[case_index];
        let side = sides[rng.random_range(0..sides.len())];
        let target_index = self.target_indices[rng.random_range(0..self.target_indices.len())];
        let tau = std::f64::consts::TAU;
        let cath: f64 = rng.random_range(0.0..tau);
        let wire: f64 = rng.random_range(0.0..tau);
        let a = &self.params.augmentation;
        let h: f64 = rng.random_range(a.height_range[0]..=a.height_range[1]);
        let w: f64 = rng.random_range(a.width_range[0]..=a.width_range[1]);
        let rot = self.params.random_initial_rotation;
        EpisodeSpec {
            case_index,
            side,
            target_index,
            catheter_rotation_rad: if rot { cath } else { 0.0 },
            guidewire_rotation_rad: if rot { wire } else { 0.0 },
            height_scale: if a.enabled { h } else { 1.0 },
            width_scale: if a.enabled { w } else { 1.0 },
        }
    }

    /// Start an episode. With a seed, the env's random stream restarts from it; without,
    /// it continues (Gymnasium semantics).
    pub fn reset(&mut self, seed: Option<u64>) -> Result<(Observation, ResetInfo)> {
        if let Some(s) = seed {
            self.rng = ChaCha8Rng::seed_from_u64(s);
        }
        let spec = self.sample_spec();
        self.start(spec, seed)
    }

    /// Start the episode `spec` (for systematic evaluation over cases, sides and targets).
    pub fn reset_to(&mut self, spec: EpisodeSpec) -> Result<(Observation, ResetInfo)> {
        self.start(spec, None)
    }

    fn start(&mut self, spec: EpisodeSpec, seed: Option<u64>) -> Result<(Observation, ResetInfo)> {
        if self.params.reward.needs_model() && self.reward_model.is_none() {
            return Err(EnvError::MissingRewardModel(self.params.reward.name()));
        }
        let base = self
            .cases
            .get_arc(spec.case_index)
            .cloned()
            .ok_or_else(|| {
                EnvError::param(
                    "case_index",
                    format!(
                        "{} is beyond the {} cases",
                        spec.case_index,
                        self.cases.len()
                    ),
                )
            })?;
        // Augmentation: this episode's case is the base case scaled in height (z) and width
        // (x) about its centre (anatomy::scale), re-indexed.
        let case = if (spec.height_scale, spec.width_scale) == (1.0, 1.0) {
            base
        } else {
            Arc::new(CaseData::new(anatomy::scale(
                &base.case,
                spec.height_scale,
                spec.width_scale,
            )?)?)
        };
        let name = case.case.name.clone();
        let insertion = *case
            .case
            .insertion(spec.side)
            .ok_or_else(|| EnvError::Case {
                case: name.clone(),
                message: format!("no insertion point on side {:?}", spec.side),
            })?;
        let set = self.params.targets.set();
        let target = *case
            .case
            .targets_in(spec.side, set)
            .get(spec.target_index)
            .copied()
            .ok_or_else(|| EnvError::Case {
                case: name.clone(),
                message: format!(
                    "no {set} target {} on side {:?}",
                    spec.target_index, spec.side
                ),
            })?;
        let course = Course::new(&case.centerlines, &insertion, &target);
        let start = DeviceStart {
            insertion_point_mm: insertion.point_mm,
            insertion_direction: insertion.direction,
            catheter_rotation_rad: spec.catheter_rotation_rad,
            guidewire_rotation_rad: spec.guidewire_rotation_rad,
            tracking_spacing_mm: self.params.tracking_spacing_mm,
        };
        let snapshot =
            self.sim
                .reset(&case.centerlines, &start)
                .map_err(|e| EnvError::SimReset {
                    case: name.clone(),
                    message: e.message,
                })?;
        if !snapshot.is_finite() {
            return Err(EnvError::SimReset {
                case: name,
                message: "non-finite state after reset".into(),
            });
        }
        let proj = self.params.projection;
        let frame = ObsFrame::new(insertion.point_mm, &proj, self.params.position_scale_mm);
        let target_2d_mm = proj.project(target.point_mm);
        let tracking = tracking_2d(&snapshot, &proj);
        let obs = observation(
            &tracking,
            &tracking,
            target_2d_mm,
            &[0.0; ACTION_LEN],
            &frame,
        );
        let tip = snapshot.guidewire_tip_mm();
        let path_length_mm = course.path_length_mm(&case.centerlines.nearest(tip));
        let info = ResetInfo {
            spec,
            seed,
            case: name,
            case_key: self
                .cases
                .key(spec.case_index)
                .unwrap_or_default()
                .to_string(),
            target_mm: target.point_mm,
            target_2d_mm,
            insertion_mm: insertion.point_mm,
            initial_path_length_mm: path_length_mm,
        };
        self.episode = Some(Episode {
            spec,
            case,
            course,
            target_mm: target.point_mm,
            target_2d_mm,
            frame,
            snapshot,
            tracking,
            obs,
            path_length_mm,
            step: 0,
            wrong_branch_entered: false,
            recorder: EpisodeRecorder::new(self.params.control_rate_hz, path_length_mm, tip),
            metrics: None,
            reset_info: info.clone(),
        });
        Ok((obs, info))
    }

    /// Run one control step with a normalised action (elements clipped to [−1, 1]).
    pub fn step(&mut self, action: &[f64]) -> Result<StepOutcome> {
        let Env {
            params,
            sim,
            reward_model,
            episode,
            ..
        } = self;
        let ep = episode.as_mut().ok_or(EnvError::NotReset)?;
        if ep.metrics.is_some() {
            return Err(EnvError::EpisodeOver);
        }
        let action: Action = parse_action(action)?;
        let cl = &ep.case.centerlines;

        // 1. Physics: apply the scaled command; on failure hold the last valid state.
        let command = device_command(&action, params);
        let (snapshot, sim_error) = match sim.step(cl, &command) {
            Ok(s) if s.is_finite() => (s, None),
            Ok(_) => (ep.snapshot.clone(), Some("non-finite state".to_string())),
            Err(e) => (ep.snapshot.clone(), Some(e.message)),
        };
        let step = ep.step + 1;

        // 2. Geometry: where the tips are on the centerlines.
        let wire_loc = cl.nearest(snapshot.guidewire_tip_mm());
        let cath_loc = cl.nearest(snapshot.catheter.tip_mm());
        let path_length_mm = ep.course.path_length_mm(&wire_loc);
        let wrong_branch = ep
            .course
            .in_wrong_branch(&wire_loc, params.wrong_branch_margin_mm);
        let at_dead_end = [
            ep.course.at_dead_end(&cath_loc, params.dead_end_margin_mm),
            ep.course.at_dead_end(&wire_loc, params.dead_end_margin_mm),
        ];

        // 3. Observation.
        let tracking = tracking_2d(&snapshot, &params.projection);
        let obs = observation(&tracking, &ep.tracking, ep.target_2d_mm, &action, &ep.frame);

        // 4. Termination, then truncation.
        let terminated = sim_error.is_none()
            && terminal(
                snapshot.guidewire_tip_mm(),
                ep.target_mm,
                params.success_radius_mm,
            );
        let truncation = truncation(
            step,
            params.max_steps,
            terminated,
            at_dead_end,
            sim_error.is_some(),
        );

        // 5. Reward.
        let forces = tip_force_readings(&snapshot, params.force_sample);
        let tip_force_n = forces.guidewire_n;
        let learned = reward_model.as_ref().map(|m| m.reward(ep.spec.side, &obs));
        let terms = reward(
            params.reward,
            &RewardInputs {
                path_length_prev_mm: ep.path_length_mm,
                path_length_mm,
                target_reached: terminated,
                tip_force_n,
                learned,
            },
            params.force_threshold_n,
        )?;

        // 6. Info and metrics.
        let wrong_branch_entered = ep.wrong_branch_entered || wrong_branch;
        let info = StepInfo {
            step,
            success: terminated,
            tip_force_n,
            tip_force_max_n: snapshot.tip_force_max_n,
            catheter_tip_force_n: forces.catheter_n,
            catheter_tip_force_max_n: snapshot.catheter_tip_force_max_n,
            leading_device: snapshot.leading_device(),
            lead_tip_force_n: forces.lead_n,
            lead_tip_force_max_n: snapshot.lead_tip_force_max_n,
            residual_n: snapshot.residual_n,
            path_length_mm,
            distance_to_target_mm: snapshot.guidewire_tip_mm().distance(ep.target_mm),
            wrong_branch,
            wrong_branch_entered,
            truncation,
            sim_error,
            reward_terms: terms,
        };
        ep.recorder.record(&StepRecord {
            tip_mm: snapshot.guidewire_tip_mm(),
            tip_force_n,
            tip_force_max_n: snapshot.tip_force_max_n,
            catheter_tip_force_n: forces.catheter_n,
            lead_tip_force_n: forces.lead_n,
            force_penalty: terms.force_penalty,
            dense_reward: terms.dense,
            residual_n: snapshot.residual_n,
            path_length_mm,
            wrong_branch,
            in_siphon: ep.case.siphon.contains(&wire_loc),
            reward: terms.total,
        });
        let truncated = truncation.is_some();
        if terminated || truncated {
            ep.metrics = Some(ep.recorder.finish(terminated, truncation));
        }
        ep.step = step;
        ep.snapshot = snapshot;
        ep.tracking = tracking;
        ep.obs = obs;
        ep.path_length_mm = path_length_mm;
        ep.wrong_branch_entered = wrong_branch_entered;
        Ok(StepOutcome {
            obs,
            reward: terms.total,
            terminated,
            truncated,
            info,
        })
    }

    /// The finished episode's metrics (`None` while it runs or before a reset).
    pub fn episode_metrics(&self) -> Option<&EpisodeMetrics> {
        self.episode.as_ref().and_then(|e| e.metrics.as_ref())
    }

    /// The current episode's reset info.
    pub fn reset_info(&self) -> Option<&ResetInfo> {
        self.episode.as_ref().map(|e| &e.reset_info)
    }

    /// The latest observation.
    pub fn last_observation(&self) -> Option<&Observation> {
        self.episode.as_ref().map(|e| &e.obs)
    }

    /// The simulator (diagnostics: e.g. [`crate::PhysicsSim::sim`] for the rod's state).
    pub fn simulator(&self) -> &S {
        &self.sim
    }

    /// Privileged: the devices' latest state (3D, forces): for the scripted expert,
    /// demonstrations and pictures, never for the agent.
    pub fn snapshot(&self) -> Option<&SimSnapshot> {
        self.episode.as_ref().map(|e| &e.snapshot)
    }

    /// The latest tracking points in the image plane, mm.
    pub fn tracking(&self) -> Option<&Tracking2d> {
        self.episode.as_ref().map(|e| &e.tracking)
    }

    /// Privileged: the episode's route and path-length field.
    pub fn course(&self) -> Option<&Course> {
        self.episode.as_ref().map(|e| &e.course)
    }

    /// Privileged: the episode's case (scaled, when augmented) and its centerline index.
    pub fn case_data(&self) -> Option<&CaseData> {
        self.episode.as_ref().map(|e| e.case.as_ref())
    }

    /// Everything a [`Controller`](crate::Controller) may read now (observation and
    /// privileged state); `None` before the first reset.
    pub fn controller_input(&self) -> Option<crate::ControllerInput<'_>> {
        Some(crate::ControllerInput {
            obs: self.last_observation()?,
            snapshot: self.snapshot()?,
            course: self.course()?,
            centerlines: &self.case_data()?.centerlines,
            params: self.params(),
            step: self.steps(),
        })
    }

    /// The current path length from the guidewire tip to the target, mm.
    pub fn path_length_mm(&self) -> Option<f64> {
        self.episode.as_ref().map(|e| e.path_length_mm)
    }

    /// Steps taken in the current episode.
    pub fn steps(&self) -> usize {
        self.episode.as_ref().map_or(0, |e| e.step)
    }
}
