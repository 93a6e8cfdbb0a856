//! Termination, truncation and the per-step info: small explicit functions.
//!
//! Why separate functions: each decision is a pure function of this step's values, so it
//! is tested on its own and `Env::step` lists them once, in order, with nothing depending
//! on hidden state or call order. `terminated` (the target was reached: a true end of the
//! task, no bootstrapping) is kept apart from `truncated` (time limit, vessel end, simulator
//! error: the episode was cut off; a learner bootstraps from the final observation).

use anatomy::Side;
use glam::DVec3;
use serde::{Deserialize, Serialize};

use crate::observation::Observation;
use crate::params::TipForceSample;
use crate::reward::RewardTerms;
use crate::sim::{Device, SimSnapshot};

/// Why an episode was truncated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case", tag = "reason")]
pub enum TruncationReason {
    /// `max_steps` steps were taken without reaching the target.
    MaxSteps,
    /// A device tip reached a vessel end it cannot pass.
    VesselEnd {
        /// Which device.
        device: Device,
    },
    /// The simulator failed on this step (its message is in [`StepInfo::sim_error`]).
    SimError,
}

/// Success: the guidewire tip is within `radius_mm` (3D) of the target.
pub fn terminal(guidewire_tip_mm: DVec3, target_mm: DVec3, radius_mm: f64) -> bool {
    guidewire_tip_mm.distance(target_mm) <= radius_mm
}

/// Why to truncate after step number `step` (1-based), if at all. Precedence: a simulator
/// error first (the state did not advance), then success wins over every other reason
/// (`terminated` is returned, not truncated), then a vessel end (guidewire before catheter),
/// then the step limit.
pub fn truncation(
    step: usize,
    max_steps: usize,
    terminated: bool,
    at_dead_end: [bool; 2],
    sim_failed: bool,
) -> Option<TruncationReason> {
    if sim_failed {
        Some(TruncationReason::SimError)
    } else if terminated {
        None
    } else if at_dead_end[1] {
        Some(TruncationReason::VesselEnd {
            device: Device::Guidewire,
        })
    } else if at_dead_end[0] {
        Some(TruncationReason::VesselEnd {
            device: Device::Catheter,
        })
    } else if step >= max_steps {
        Some(TruncationReason::MaxSteps)
    } else {
        None
    }
}

/// True when `loc` lies in the carotid siphon: on an ICA, between the start of its cavernous
/// segment (C3–C4) and the start of its supraclinoid segment (C6), by the branch's segment
/// marks. False on an ICA without those marks (most imports) and on every other artery.
///
/// This computes the branch's arc lengths on every call; the env asks [`SiphonSpans`],
/// built once per case, instead (the same answer).
pub fn in_siphon(tree: &anatomy::VesselTree, loc: &anatomy::CenterlineLocation) -> bool {
    tree.branches
        .get(loc.branch)
        .and_then(siphon_span_mm)
        .is_some_and(|(from, to)| loc.arc_mm >= from && loc.arc_mm < to)
}

/// The siphon's arc-length span on a branch, [from, to) mm, if the branch is an ICA with
/// both segment marks.
fn siphon_span_mm(b: &anatomy::Branch) -> Option<(f64, f64)> {
    use anatomy::{Artery, IcaSegment};
    if b.label.artery != Artery::Ica {
        return None;
    }
    let arcs = b.arc_lengths_mm();
    let start = |seg: IcaSegment| {
        b.segments
            .iter()
            .find(|m| m.segment == seg)
            .and_then(|m| arcs.get(m.start_point).copied())
    };
    Some((
        start(IcaSegment::Cavernous)?,
        start(IcaSegment::Supraclinoid)?,
    ))
}

/// The carotid siphon's arc-length span on each branch of a tree, computed once (when a case
/// is indexed), so that the per-step [`in_siphon`] test does not rebuild a branch's arc
/// lengths every step.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SiphonSpans {
    /// Per branch: [from, to) mm along it, or `None` (not an ICA, or no segment marks).
    spans_mm: Vec<Option<(f64, f64)>>,
}

impl SiphonSpans {
    /// The spans of every branch of `tree`.
    pub fn new(tree: &anatomy::VesselTree) -> Self {
        SiphonSpans {
            spans_mm: tree.branches.iter().map(siphon_span_mm).collect(),
        }
    }

    /// As [`in_siphon`] on the tree these spans were built from.
    pub fn contains(&self, loc: &anatomy::CenterlineLocation) -> bool {
        self.spans_mm
            .get(loc.branch)
            .copied()
            .flatten()
            .is_some_and(|(from, to)| loc.arc_mm >= from && loc.arc_mm < to)
    }
}

/// The guidewire tip force reading a step uses (the reward's and the metrics' ‖P‖), N.
pub fn tip_force_reading(s: &SimSnapshot, sample: TipForceSample) -> f64 {
    tip_force_readings(s, sample).guidewire_n
}

/// A step's tip force readings of both devices and of the leading one, N, each taken the
/// way `sample` says (end of step, or the largest over the step's substeps).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct TipForceReadings {
    /// The guidewire's (what R4–R6 penalise and the paper's force metrics report), N.
    pub guidewire_n: f64,
    /// The catheter's, N.
    pub catheter_n: f64,
    /// The leading device's (the one whose tip is distal; the guidewire when level), N.
    pub lead_n: f64,
}

/// The tip force readings of a step (see [`TipForceReadings`]).
pub fn tip_force_readings(s: &SimSnapshot, sample: TipForceSample) -> TipForceReadings {
    let pick = |end: f64, max: f64| match sample {
        TipForceSample::EndOfStep => end,
        TipForceSample::MaxOverStep => max.max(end),
    };
    TipForceReadings {
        guidewire_n: pick(s.tip_force_n, s.tip_force_max_n),
        catheter_n: pick(s.catheter_tip_force_n, s.catheter_tip_force_max_n),
        lead_n: pick(s.lead_tip_force_n, s.lead_tip_force_max_n),
    }
}

/// Everything known about a step beyond (obs, reward, terminated, truncated).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepInfo {
    /// Steps taken in this episode, including this one.
    pub step: usize,
    /// The target was reached on this step.
    pub success: bool,
    /// Guidewire tip force reading used for the reward, N (per `force_sample`).
    pub tip_force_n: f64,
    /// Largest guidewire tip force over this step's substeps, N.
    pub tip_force_max_n: f64,
    /// Catheter tip force reading (per `force_sample`; the wall force on the catheter's
    /// distal 3 mm, whether or not the wire covers it), N.
    #[serde(default)]
    pub catheter_tip_force_n: f64,
    /// Largest catheter tip force over this step's substeps, N.
    #[serde(default)]
    pub catheter_tip_force_max_n: f64,
    /// Which device leads (its tip distal; the guidewire when level) after the step.
    #[serde(default = "guidewire")]
    pub leading_device: Device,
    /// Tip force reading of the leading device (per `force_sample`), N.
    #[serde(default)]
    pub lead_tip_force_n: f64,
    /// Largest tip force of the leading device over this step's substeps, N.
    #[serde(default)]
    pub lead_tip_force_max_n: f64,
    /// Largest unbalanced nodal force at the end of the step, N; above
    /// [`crate::UNCONVERGED_RESIDUAL_N`] the step is unconverged and its force readings are
    /// not device forces.
    #[serde(default)]
    pub residual_n: f64,
    /// Shortest centerline distance from the guidewire tip to the target, mm.
    pub path_length_mm: f64,
    /// Straight-line distance from the guidewire tip to the target, mm.
    pub distance_to_target_mm: f64,
    /// The guidewire tip is in a branch off the route now.
    pub wrong_branch: bool,
    /// The guidewire tip has been in a wrong branch at some step of this episode.
    pub wrong_branch_entered: bool,
    /// Why the episode was truncated on this step, if it was.
    pub truncation: Option<TruncationReason>,
    /// The simulator's message when it failed on this step.
    pub sim_error: Option<String>,
    /// The reward's parts.
    pub reward_terms: RewardTerms,
}

fn guidewire() -> Device {
    Device::Guidewire
}

/// What `step` returns (Gymnasium's 5-tuple).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StepOutcome {
    /// The observation after the step (on truncation: the final observation to bootstrap from).
    pub obs: Observation,
    /// The step's reward.
    pub reward: f64,
    /// The target was reached (the episode is over; do not bootstrap).
    pub terminated: bool,
    /// The episode was cut off (time limit, vessel end, simulator error).
    pub truncated: bool,
    /// Details.
    pub info: StepInfo,
}

impl StepOutcome {
    /// `terminated || truncated`.
    pub fn done(&self) -> bool {
        self.terminated || self.truncated
    }
}

/// What one episode is: which case, side, target, rotations and scaling. Drawn from the
/// seed by `reset`, or given directly to `reset_to` for systematic evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct EpisodeSpec {
    /// Index into the env's case list.
    pub case_index: usize,
    /// Side of the start ICA and target MCA.
    pub side: Side,
    /// Target index among the side's ten (0 = most proximal).
    pub target_index: usize,
    /// Initial catheter rotation, rad.
    pub catheter_rotation_rad: f64,
    /// Initial guidewire rotation, rad.
    pub guidewire_rotation_rad: f64,
    /// Height (z) scale factor applied to the case (1 = none).
    pub height_scale: f64,
    /// Width (x) scale factor applied to the case (1 = none).
    pub width_scale: f64,
}

/// What `reset` returns besides the observation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ResetInfo {
    /// The episode's definition.
    pub spec: EpisodeSpec,
    /// The seed given to `reset`, if any.
    pub seed: Option<u64>,
    /// The case's name.
    pub case: String,
    /// The case's unique key in its case set (its name unless another case of the set has
    /// the same name: see [`crate::case_keys`]); what per-case reports are keyed by.
    #[serde(default)]
    pub case_key: String,
    /// The target, mm (world frame).
    pub target_mm: DVec3,
    /// The target in the image plane, mm.
    pub target_2d_mm: [f64; 2],
    /// The insertion point (guide catheter tip), mm.
    pub insertion_mm: DVec3,
    /// Shortest centerline distance from the guidewire tip to the target at reset, mm.
    pub initial_path_length_mm: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn success_is_within_five_mm_in_3d() {
        let t = DVec3::new(10.0, 20.0, 30.0);
        assert!(terminal(t + DVec3::new(3.0, 0.0, 4.0), t, 5.0)); // exactly 5 mm
        assert!(!terminal(t + DVec3::new(3.0, 0.1, 4.0), t, 5.0));
        // A point 4 mm away in the image plane but 6 mm away in depth is not a success.
        assert!(!terminal(t + DVec3::new(4.0, 6.0, 0.0), t, 5.0));
    }

    #[test]
    fn the_siphon_is_the_icas_cavernous_and_clinoid_segments() {
        use anatomy::{Artery, CenterlineLocation, IcaSegment};
        let case = anatomy::builtin_case("vasc01").unwrap();
        let tree = &case.tree;
        let (id, ica) = tree
            .branches
            .iter()
            .enumerate()
            .find(|(_, b)| b.label.artery == Artery::Ica)
            .unwrap();
        let arcs = ica.arc_lengths_mm();
        let mark = |seg| {
            let m = ica.segments.iter().find(|m| m.segment == seg).unwrap();
            arcs[m.start_point]
        };
        let (from, to) = (mark(IcaSegment::Cavernous), mark(IcaSegment::Supraclinoid));
        assert!(from < to);
        let at = |branch, arc_mm| CenterlineLocation {
            branch,
            arc_mm,
            point_mm: DVec3::ZERO,
            distance_mm: 0.0,
        };
        assert!(in_siphon(tree, &at(id, 0.5 * (from + to))));
        assert!(in_siphon(tree, &at(id, from)));
        assert!(!in_siphon(tree, &at(id, from - 0.5)));
        assert!(!in_siphon(tree, &at(id, to)));
        let m1 = tree
            .branches
            .iter()
            .position(|b| b.label.artery != Artery::Ica)
            .unwrap();
        assert!(!in_siphon(tree, &at(m1, 0.5 * (from + to))));
        assert!(!in_siphon(tree, &at(tree.branches.len() + 3, 1.0)));
        // the spans built once per case give the same answer everywhere, on every case
        for name in ["vasc01", "vasc02", "vasc03"] {
            let case = anatomy::builtin_case(name).unwrap();
            let tree = &case.tree;
            let spans = SiphonSpans::new(tree);
            for (b, br) in tree.branches.iter().enumerate() {
                let len = br.arc_lengths_mm().last().copied().unwrap_or(0.0);
                for k in 0..=400 {
                    let loc = at(b, len * k as f64 / 400.0);
                    assert_eq!(
                        spans.contains(&loc),
                        in_siphon(tree, &loc),
                        "{name} {b} {k}"
                    );
                }
            }
            assert_eq!(
                spans.contains(&at(tree.branches.len() + 3, 1.0)),
                in_siphon(tree, &at(tree.branches.len() + 3, 1.0))
            );
        }
        let spans = SiphonSpans::new(&anatomy::builtin_case("vasc01").unwrap().tree);
        assert!(spans.contains(&at(id, from)) && !spans.contains(&at(id, to)));
    }

    #[test]
    fn truncation_precedence() {
        use TruncationReason::*;
        assert_eq!(truncation(5, 200, false, [false; 2], false), None);
        assert_eq!(
            truncation(200, 200, false, [false; 2], false),
            Some(MaxSteps)
        );
        assert_eq!(truncation(200, 200, true, [true; 2], false), None);
        assert_eq!(
            truncation(200, 200, false, [true, true], false),
            Some(VesselEnd {
                device: Device::Guidewire
            })
        );
        assert_eq!(
            truncation(3, 200, false, [true, false], false),
            Some(VesselEnd {
                device: Device::Catheter
            })
        );
        assert_eq!(truncation(3, 200, true, [false; 2], true), Some(SimError));
    }
}
