//! `EnvParams`: everything that defines the task, in one serde struct (the device mechanics
//! included, as its `physics` table).
//!
//! Why one struct: an experiment is reproducible only if its whole task definition can be
//! saved next to its results and read back. Every field has a unit and a default (the
//! paper's value); files are read with `deny_unknown_fields`, so a misspelt key is an
//! error instead of a silently ignored setting.

use anatomy::{Side, TargetSet, BUILTIN_NAMES, TARGETS_PER_SIDE};
use serde::{Deserialize, Serialize};

use crate::error::{EnvError, Result};
use crate::irl_model::IrlModelPaths;
use crate::projection::ProjectionParams;
use crate::reward::RewardKind;

/// The navigation task's definition. Defaults are the paper's experiment 2 training setup
/// (vasc01–vasc10, all ten targets per side, both sides) with reward R1 and augmentation off
/// (switch it on with [`AugmentParams::enabled`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct EnvParams {
    /// Cases to sample from, uniformly: built-in names (`vasc01` … `vasc12`) or paths to
    /// case JSON files. Default: `vasc01` … `vasc10` (the paper's training vasculatures).
    pub cases: Vec<String>,
    /// Random height/width scaling of the case at every reset. Default: off.
    pub augmentation: AugmentParams,
    /// Sides to sample from, uniformly (the start ICA and the target MCA are on the same
    /// side). Default: both.
    pub sides: Vec<Side>,
    /// Which of the ten MCA targets per side may be drawn. Default: all ten.
    pub targets: TargetSubset,
    /// Reward function R1 … R6. Default: R1.
    pub reward: RewardKind,
    /// The learned reward model of each side, for R2, R3, R5 and R6 (`irl_models = {right =
    /// "models/irl-right", left = "models/irl-left"}`: model files or directories written by
    /// `endonav irl train`, relative to the working directory, like case paths). When given,
    /// the env loads them at construction; R2/R3/R5/R6 need one for every configured side
    /// (the error names the missing `irl_models.<side>`). Default: none.
    pub irl_models: IrlModelPaths,
    /// Guidewire tip force above which R4–R6 penalise, N. Default: 0.0296
    /// ([`crate::DEFAULT_FORCE_THRESHOLD_N`]: the paper's rule, just above the largest tip
    /// force in the demonstrations, applied to the expert's demonstrations on these devices;
    /// the paper's own 0.85 N is never reached here). Recompute it for other devices or
    /// anatomy with `endonav demo stats` ([`crate::force_threshold_from_demonstrations`]).
    pub force_threshold_n: f64,
    /// Which tip force reading a step's force penalty and force metrics use.
    /// Default: end of step.
    pub force_sample: TipForceSample,
    /// Success when the guidewire tip is within this 3D distance of the target, mm. Default: 5.
    pub success_radius_mm: f64,
    /// Truncate after this many steps. Default: 200 (≈ 27 s at 7.5 Hz).
    pub max_steps: usize,
    /// Control rate, Hz: each action is held for 1/rate s. Default: 7.5.
    pub control_rate_hz: f64,
    /// Translation speed at action ±1, mm/s. Default: 40.
    pub max_translation_mm_s: f64,
    /// Rotation speed at action ±1, degrees/s. Default: 180.
    pub max_rotation_deg_s: f64,
    /// Draw each device's initial rotation uniformly in [0, 2π) rad at reset (otherwise 0).
    /// Default: true.
    pub random_initial_rotation: bool,
    /// Spacing of the three tracking points along each device, from the tip, mm. Default: 2.
    pub tracking_spacing_mm: f64,
    /// The fluoroscopy projection that turns 3D tracking points into image coordinates.
    /// Default: anterior–posterior.
    pub projection: ProjectionParams,
    /// Image-plane distance that maps to 1.0 in the observation, mm (positions are taken
    /// relative to the projected insertion point, divided by this, and clipped to [−1, 1]).
    /// Default: 250 (targets of the built-in cases lie 90–165 mm from the insertion point in
    /// the AP image, up to 212 mm when scaled by 1.3, so nothing on the route is clipped).
    pub position_scale_mm: f64,
    /// The guidewire tip counts as being in a wrong branch when its nearest centerline point
    /// lies on a branch off the route to the target, at least this far (arc length) from
    /// where that branch leaves the route, mm. Default: 3.
    pub wrong_branch_margin_mm: f64,
    /// A device tip within this distance (arc length) of a vessel end that has no
    /// continuation truncates the episode, mm. Default: 1.
    pub dead_end_margin_mm: f64,
    /// The device mechanics: the `[physics]` table of a task file, any field of
    /// [`physics::SimParams`] with its names, units and validation (a `preset` key names a
    /// scene, devices may be given by preset name; missing fields come from the preset,
    /// `paper` by default; see docs/devices.md). The control period and the speed limits are
    /// not physics settings: they are `control_rate_hz`, `max_translation_mm_s` and
    /// `max_rotation_deg_s` above, the one copy the simulator's drive is built from.
    /// Default: [`physics::SimParams::default`].
    pub physics: physics::SimParams,
}

impl Default for EnvParams {
    fn default() -> Self {
        EnvParams {
            cases: BUILTIN_NAMES[..10].iter().map(|s| s.to_string()).collect(),
            augmentation: AugmentParams::default(),
            sides: Side::BOTH.to_vec(),
            targets: TargetSubset::All,
            reward: RewardKind::R1,
            irl_models: IrlModelPaths::default(),
            force_threshold_n: crate::reward::DEFAULT_FORCE_THRESHOLD_N,
            force_sample: TipForceSample::EndOfStep,
            success_radius_mm: 5.0,
            max_steps: 200,
            control_rate_hz: 7.5,
            max_translation_mm_s: 40.0,
            max_rotation_deg_s: 180.0,
            random_initial_rotation: true,
            tracking_spacing_mm: 2.0,
            projection: ProjectionParams::default(),
            position_scale_mm: 250.0,
            wrong_branch_margin_mm: 3.0,
            dead_end_margin_mm: 1.0,
            physics: physics::SimParams::default(),
        }
    }
}

impl EnvParams {
    /// Experiment 1, training: one vasculature, targets 0, 2, 4, 6, 8 of each side.
    pub fn experiment1_train(case: &str) -> Self {
        EnvParams {
            cases: vec![case.to_string()],
            targets: TargetSubset::Experiment1Train,
            ..EnvParams::default()
        }
    }

    /// Experiment 1, evaluation: the same vasculature, the other five targets (1, 3, 5, 7, 9).
    pub fn experiment1_eval(case: &str) -> Self {
        EnvParams {
            cases: vec![case.to_string()],
            targets: TargetSubset::Experiment1Eval,
            ..EnvParams::default()
        }
    }

    /// Experiment 2, training: vasc01–vasc10 with height/width augmentation 0.7–1.3, all targets.
    pub fn experiment2_train() -> Self {
        EnvParams {
            augmentation: AugmentParams {
                enabled: true,
                ..AugmentParams::default()
            },
            ..EnvParams::default()
        }
    }

    /// Experiment 2, testing: the unseen vasc11 and vasc12, no augmentation, all targets.
    pub fn experiment2_test() -> Self {
        EnvParams {
            cases: BUILTIN_NAMES[10..].iter().map(|s| s.to_string()).collect(),
            ..EnvParams::default()
        }
    }

    /// Control step duration, s (1 / `control_rate_hz`).
    pub fn dt_s(&self) -> f64 {
        1.0 / self.control_rate_hz
    }

    /// Rotation speed at action ±1, rad/s.
    pub fn max_rotation_rad_s(&self) -> f64 {
        self.max_rotation_deg_s.to_radians()
    }

    /// Parse from TOML text (unknown keys are errors) and validate.
    pub fn from_toml(text: &str) -> Result<Self> {
        let p: EnvParams =
            toml::from_str(text).map_err(|e| EnvError::param("env config", e.to_string()))?;
        p.validate()?;
        Ok(p)
    }

    /// Serialise to TOML.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("EnvParams always serialises")
    }

    /// Check ranges and consistency.
    pub fn validate(&self) -> Result<()> {
        fn positive(name: &'static str, v: f64) -> Result<()> {
            if v.is_finite() && v > 0.0 {
                Ok(())
            } else {
                Err(EnvError::param(
                    name,
                    format!("must be finite and > 0, is {v}"),
                ))
            }
        }
        if self.cases.is_empty() {
            return Err(EnvError::param("cases", "needs at least one case"));
        }
        if self.sides.is_empty() {
            return Err(EnvError::param("sides", "needs at least one side"));
        }
        if self.sides.len() == 2 && self.sides[0] == self.sides[1] {
            return Err(EnvError::param("sides", "lists the same side twice"));
        }
        if self.sides.len() > 2 {
            return Err(EnvError::param("sides", "lists more than two sides"));
        }
        self.targets.indices()?;
        if !(self.force_threshold_n.is_finite() && self.force_threshold_n >= 0.0) {
            return Err(EnvError::param(
                "force_threshold_n",
                format!("must be finite and ≥ 0, is {}", self.force_threshold_n),
            ));
        }
        positive("success_radius_mm", self.success_radius_mm)?;
        if self.max_steps == 0 {
            return Err(EnvError::param("max_steps", "must be ≥ 1"));
        }
        positive("control_rate_hz", self.control_rate_hz)?;
        positive("max_translation_mm_s", self.max_translation_mm_s)?;
        positive("max_rotation_deg_s", self.max_rotation_deg_s)?;
        positive("tracking_spacing_mm", self.tracking_spacing_mm)?;
        positive("position_scale_mm", self.position_scale_mm)?;
        if !(self.wrong_branch_margin_mm.is_finite() && self.wrong_branch_margin_mm >= 0.0) {
            return Err(EnvError::param(
                "wrong_branch_margin_mm",
                "must be finite and ≥ 0",
            ));
        }
        if !(self.dead_end_margin_mm.is_finite() && self.dead_end_margin_mm >= 0.0) {
            return Err(EnvError::param(
                "dead_end_margin_mm",
                "must be finite and ≥ 0",
            ));
        }
        self.augmentation.validate()?;
        self.projection.validate()?;
        self.physics
            .validate()
            .map_err(|e| EnvError::param("physics", e.to_string()))?;
        Ok(())
    }
}

/// Random scaling of a case at every reset (the paper's augmentation: height and width
/// each scaled by a factor drawn uniformly from 0.7–1.3).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AugmentParams {
    /// Apply augmentation at reset. Default: false.
    pub enabled: bool,
    /// Range of the height (superior–inferior, z) scale factor, dimensionless. Default: [0.7, 1.3].
    pub height_range: [f64; 2],
    /// Range of the width (left–right, x) scale factor, dimensionless. Default: [0.7, 1.3].
    pub width_range: [f64; 2],
}

impl Default for AugmentParams {
    fn default() -> Self {
        AugmentParams {
            enabled: false,
            height_range: [0.7, 1.3],
            width_range: [0.7, 1.3],
        }
    }
}

impl AugmentParams {
    fn validate(&self) -> Result<()> {
        for (name, r) in [
            ("augmentation.height_range", self.height_range),
            ("augmentation.width_range", self.width_range),
        ] {
            if !(r[0].is_finite() && r[1].is_finite() && r[0] > 0.0 && r[0] <= r[1]) {
                return Err(EnvError::param(
                    name,
                    format!("must satisfy 0 < low ≤ high, is [{}, {}]", r[0], r[1]),
                ));
            }
        }
        Ok(())
    }
}

/// Which targets may be drawn: which of the paper's ten MCA targets per side (index 0 = most
/// proximal along the M1), or one of the beyond-paper target sets (`anatomy::TargetSet`,
/// `docs/anatomy.md`). A side is used only when it holds every index of the subset.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TargetSubset {
    /// All ten (experiment 2).
    All,
    /// Experiment 1 training half: indices 0, 2, 4, 6, 8 (interleaved, so both halves span
    /// the whole M1).
    Experiment1Train,
    /// Experiment 1 evaluation half: indices 1, 3, 5, 7, 9.
    Experiment1Eval,
    /// Explicit indices in 0..10, each at most once.
    Indices(Vec<usize>),
    /// Beyond the paper: the ten targets on the superior M2 trunk, clear of the M1 and the
    /// inferior trunk (`anatomy::TargetSet::M2Superior`).
    M2Superior,
    /// Beyond the paper: the ten targets on the inferior M2 trunk.
    M2Inferior,
    /// Beyond the paper: the ten targets along the A1 and A2 (`anatomy::TargetSet::Aca`).
    Aca,
}

impl TargetSubset {
    /// The target set the indices refer to.
    pub fn set(&self) -> TargetSet {
        match self {
            TargetSubset::All
            | TargetSubset::Experiment1Train
            | TargetSubset::Experiment1Eval
            | TargetSubset::Indices(_) => TargetSet::Mca,
            TargetSubset::M2Superior => TargetSet::M2Superior,
            TargetSubset::M2Inferior => TargetSet::M2Inferior,
            TargetSubset::Aca => TargetSet::Aca,
        }
    }

    /// True when `side` of `case` holds every target this subset allows.
    pub fn fits(&self, case: &anatomy::Case, side: Side) -> bool {
        let n = case.targets_in(side, self.set()).len();
        self.indices().is_ok_and(|ix| ix.iter().all(|&i| i < n))
    }

    /// The target indices (within [`TargetSubset::set`]) this subset allows, ascending.
    pub fn indices(&self) -> Result<Vec<usize>> {
        let v: Vec<usize> = match self {
            TargetSubset::All
            | TargetSubset::M2Superior
            | TargetSubset::M2Inferior
            | TargetSubset::Aca => (0..TARGETS_PER_SIDE).collect(),
            TargetSubset::Experiment1Train => (0..TARGETS_PER_SIDE).step_by(2).collect(),
            TargetSubset::Experiment1Eval => (1..TARGETS_PER_SIDE).step_by(2).collect(),
            TargetSubset::Indices(ix) => {
                let mut v = ix.clone();
                v.sort_unstable();
                if v.is_empty() {
                    return Err(EnvError::param("targets", "the index list is empty"));
                }
                if v.windows(2).any(|w| w[0] == w[1]) {
                    return Err(EnvError::param("targets", "an index appears twice"));
                }
                if let Some(bad) = v.iter().find(|&&i| i >= TARGETS_PER_SIDE) {
                    return Err(EnvError::param(
                        "targets",
                        format!("index {bad} is out of range 0..{TARGETS_PER_SIDE}"),
                    ));
                }
                v
            }
        };
        Ok(v)
    }
}

/// Which guidewire tip force reading counts for a step.
///
/// The paper reads the tip force from a collision monitor "at each simulation step", and
/// computes each reward once per control step from it, i.e. from the force at the end of
/// the step; that is the default here, and the same reading feeds the force metrics and the
/// demonstration-derived threshold, so all three agree. `MaxOverStep` takes the largest
/// resultant over the solver substeps of the control step instead: a stricter safety signal
/// that no force peak inside a step escapes (useful if the solver takes many substeps and
/// forces spike at snap-through events).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum TipForceSample {
    /// The resultant at the end of the control step.
    EndOfStep,
    /// The largest resultant over the control step's solver substeps.
    MaxOverStep,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_the_papers_values_and_validate() {
        let p = EnvParams::default();
        p.validate().unwrap();
        assert_eq!(p.cases.len(), 10);
        assert_eq!(p.cases[0], "vasc01");
        assert_eq!(p.max_steps, 200);
        assert!((p.dt_s() - 1.0 / 7.5).abs() < 1e-15);
        assert!((p.max_rotation_rad_s() - std::f64::consts::PI).abs() < 1e-12);
        assert_eq!(p.force_threshold_n, 0.0296);
        assert_eq!(p.success_radius_mm, 5.0);
    }

    #[test]
    fn target_presets_split_the_ten_targets() {
        let train = TargetSubset::Experiment1Train.indices().unwrap();
        let eval = TargetSubset::Experiment1Eval.indices().unwrap();
        assert_eq!(train, vec![0, 2, 4, 6, 8]);
        assert_eq!(eval, vec![1, 3, 5, 7, 9]);
        let mut all: Vec<usize> = train.iter().chain(&eval).copied().collect();
        all.sort_unstable();
        assert_eq!(all, TargetSubset::All.indices().unwrap());
        assert!(TargetSubset::Indices(vec![3, 3]).indices().is_err());
        assert!(TargetSubset::Indices(vec![10]).indices().is_err());
        assert!(TargetSubset::Indices(vec![]).indices().is_err());
        assert_eq!(
            TargetSubset::Indices(vec![7, 2]).indices().unwrap(),
            vec![2, 7]
        );
    }

    #[test]
    fn beyond_paper_target_sets_parse_and_select_their_set() {
        for (text, sub, set) in [
            (
                "m2_superior",
                TargetSubset::M2Superior,
                TargetSet::M2Superior,
            ),
            (
                "m2_inferior",
                TargetSubset::M2Inferior,
                TargetSet::M2Inferior,
            ),
            ("aca", TargetSubset::Aca, TargetSet::Aca),
        ] {
            let p = EnvParams::from_toml(&format!("targets = \"{text}\"\n")).unwrap();
            assert_eq!(p.targets, sub);
            assert_eq!(sub.set(), set);
            assert_eq!(
                sub.indices().unwrap(),
                (0..TARGETS_PER_SIDE).collect::<Vec<_>>()
            );
            assert_eq!(EnvParams::from_toml(&p.to_toml()).unwrap(), p);
        }
        assert_eq!(TargetSubset::Experiment1Train.set(), TargetSet::Mca);
        assert!(EnvParams::from_toml("targets = \"m2_sup\"\n").is_err());
        // A side is used only when it holds the whole subset: vasc05's left superior M2
        // trunk has room for fewer than ten targets, its right one for ten.
        let case = anatomy::builtin_case("vasc05").unwrap();
        assert!(TargetSubset::M2Superior.fits(&case, Side::Right));
        assert!(!TargetSubset::M2Superior.fits(&case, Side::Left));
        assert!(TargetSubset::Aca.fits(&case, Side::Left));
        assert!(TargetSubset::All.fits(&case, Side::Left));
    }

    #[test]
    fn toml_round_trips_and_rejects_unknown_keys() {
        let p = EnvParams {
            targets: TargetSubset::Indices(vec![1, 4]),
            reward: RewardKind::R6,
            ..EnvParams::experiment2_train()
        };
        let text = p.to_toml();
        assert_eq!(EnvParams::from_toml(&text).unwrap(), p);
        let partial = "reward = \"r4\"\nforce_threshold_n = 0.5\n";
        let q = EnvParams::from_toml(partial).unwrap();
        assert_eq!(q.reward, RewardKind::R4);
        assert_eq!(q.force_threshold_n, 0.5);
        assert_eq!(q.max_steps, 200);
        assert!(EnvParams::from_toml("max_stepz = 3\n").is_err());
        assert!(EnvParams::from_toml("[augmentation]\nenable = true\n").is_err());
    }

    #[test]
    fn physics_table_is_partial_validated_and_round_trips() {
        let p = EnvParams::from_toml("[physics]\nfriction = 0.2\n[physics.solver]\nsubsteps = 3\n")
            .unwrap();
        assert_eq!(p.physics.friction, 0.2);
        assert_eq!(p.physics.solver.substeps, 3);
        let d = physics::SimParams::default();
        assert_eq!(
            p.physics.guidewire, d.guidewire,
            "the rest from the defaults"
        );
        assert_eq!(p.physics.solver.iterations, d.solver.iterations);
        assert_eq!(EnvParams::from_toml(&p.to_toml()).unwrap(), p);
        assert_eq!(EnvParams::from_toml("").unwrap().physics, d);
        let e = EnvParams::from_toml("[physics]\nfrction = 0.2\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("frction"), "{e}");
        let e = EnvParams::from_toml("[physics]\nfriction = -1.0\n")
            .unwrap_err()
            .to_string();
        assert!(e.contains("physics") && e.contains("friction"), "{e}");
        // The drive is the env's: a control period in the physics table is unknown.
        assert!(EnvParams::from_toml("[physics]\ncontrol_dt_s = 0.1\n").is_err());
    }

    #[test]
    fn validation_names_the_bad_field() {
        let bad = EnvParams {
            control_rate_hz: 0.0,
            ..EnvParams::default()
        };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(msg.contains("control_rate_hz"), "{msg}");
        let bad = EnvParams {
            augmentation: AugmentParams {
                enabled: true,
                height_range: [1.3, 0.7],
                ..AugmentParams::default()
            },
            ..EnvParams::default()
        };
        let msg = bad.validate().unwrap_err().to_string();
        assert!(msg.contains("height_range"), "{msg}");
        let bad = EnvParams {
            sides: vec![Side::Left, Side::Left],
            ..EnvParams::default()
        };
        assert!(bad.validate().is_err());
    }
}
