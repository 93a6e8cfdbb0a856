//! The experiment spec: one TOML file that names a grid of training runs (rewards × seeds)
//! and everything they share (learner settings, the task, the train/evaluation split, the
//! baselines), validated up front so a grid never fails on a bad setting half way through.
//!
//! Layout (docs/experiments.md documents every key):
//!
//! ```toml
//! name = "exp1"
//! rewards = ["r1", "r4"]
//! seeds = [0, 1, 2]
//! [learner]              # `preset` (a SacConfig file, relative to this file) + any SacConfig key but `seed`
//! preset = "../configs/cpu.toml"
//! total_steps = 500_000
//! [task]                 # any EnvParams key but cases/targets/sides/augmentation/reward
//! [train]                # cases, targets, sides, augmentation of the training environments
//! cases = ["vasc01"]
//! targets = "experiment1_train"
//! [eval]                 # cases, targets, sides of the evaluation episodes
//! cases = ["vasc01"]
//! targets = "experiment1_eval"
//! ```
//!
//! The resolved spec ([`ExperimentSpec`]) is saved as `spec.toml` in the experiment folder;
//! `--resume` refuses a spec that resolves differently.

use std::path::{Path, PathBuf};

use anatomy::Side;
use env::{AugmentParams, EnvParams, RewardKind, TargetSubset};
use serde::{Deserialize, Serialize};

use crate::config::SacConfig;
use crate::error::AgentError;

/// The keys of the evaluation split that the `[task]` table may not hold.
const SPLIT_KEYS: [&str; 4] = ["cases", "targets", "sides", "augmentation"];

/// The spec file as written (before the learner preset and the task are resolved).
#[derive(Clone, Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSpec {
    name: String,
    #[serde(default)]
    description: String,
    #[serde(default)]
    wall_clock: String,
    rewards: Vec<RewardKind>,
    seeds: Vec<u64>,
    #[serde(default)]
    learner: toml::Table,
    #[serde(default)]
    task: toml::Table,
    train: TrainSplit,
    eval: EvalSplit,
    baselines: Option<Vec<String>>,
}

/// The training environments' share of the split.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainSplit {
    /// Cases (built-in names or case JSON paths, relative to the working directory).
    pub cases: Vec<String>,
    /// Targets drawn in training.
    pub targets: TargetSubset,
    /// Sides drawn in training (default both).
    #[serde(default = "both_sides")]
    pub sides: Vec<Side>,
    /// Height/width augmentation at every training reset (default off).
    #[serde(default)]
    pub augmentation: AugmentParams,
}

/// The evaluation episodes' share of the split (evaluations never augment).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EvalSplit {
    /// Cases evaluated on.
    pub cases: Vec<String>,
    /// Targets evaluated on.
    pub targets: TargetSubset,
    /// Sides evaluated on (default both).
    #[serde(default = "both_sides")]
    pub sides: Vec<Side>,
}

fn both_sides() -> Vec<Side> {
    Side::BOTH.to_vec()
}

/// A validated experiment: the grid and everything its runs share.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExperimentSpec {
    /// Short name (report titles).
    pub name: String,
    /// What the experiment is (free text, shown in the report).
    pub description: String,
    /// Measured or estimated wall-clock per run on a stated machine (free text, shown in the
    /// report).
    pub wall_clock: String,
    /// The rewards of the grid, in report order.
    pub rewards: Vec<RewardKind>,
    /// The seeds of the grid (each reward is trained once per seed).
    pub seeds: Vec<u64>,
    /// The scripted controllers run on the same evaluation episodes (report rows and
    /// reference lines). Default: `push`, the wire-lead push where this build has it, and
    /// `expert`.
    pub baselines: Vec<String>,
    /// The learner settings of every run (`seed` is replaced per run).
    pub learner: SacConfig,
    /// The training environments' task (`reward` replaced per run).
    pub train: EnvParams,
    /// The evaluation environments' task (`reward` replaced per run).
    pub eval: EnvParams,
}

/// One run of the grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct RunId {
    /// Its reward.
    pub reward: RewardKind,
    /// Its seed.
    pub seed: u64,
}

impl RunId {
    /// The run folder's name, e.g. `r1-seed0`.
    pub fn name(&self) -> String {
        format!("{}-seed{}", self.reward.name().to_lowercase(), self.seed)
    }
}

/// The default baselines: push-only, the wire-lead push if `env::evaluation` has it, the
/// scripted expert.
pub fn default_baselines() -> Vec<String> {
    let mut v = vec!["push".to_string()];
    for b in env::evaluation::BASELINES {
        if *b != "random" && !v.iter().any(|x| x == b) {
            v.push(b.to_string());
        }
    }
    v.push("expert".into());
    v
}

impl ExperimentSpec {
    /// Reads, resolves and validates a spec file; errors name the file and the field.
    pub fn load(path: &Path) -> Result<Self, AgentError> {
        let text = std::fs::read_to_string(path).map_err(|e| AgentError::io(path, e))?;
        Self::from_toml_str(&text, path)
    }

    /// Parses spec text; `origin` names it in errors and anchors the learner preset path.
    pub fn from_toml_str(text: &str, origin: &Path) -> Result<Self, AgentError> {
        let bad = |problem: String| AgentError::Config {
            path: origin.to_path_buf(),
            problem,
        };
        let raw: RawSpec = toml::from_str(text).map_err(|e| bad(e.to_string()))?;
        let learner = resolve_learner(&raw.learner, origin)?;
        for key in SPLIT_KEYS {
            if raw.task.contains_key(key) {
                return Err(bad(format!(
                    "task.{key}: give it in [train] and [eval] (the split), not in [task]"
                )));
            }
        }
        if raw.task.contains_key("reward") {
            return Err(bad(
                "task.reward: the rewards of the grid are the top-level `rewards` list".into(),
            ));
        }
        let base: EnvParams = raw
            .task
            .clone()
            .try_into()
            .map_err(|e: toml::de::Error| bad(format!("[task]: {e}")))?;
        let train = EnvParams {
            cases: raw.train.cases.clone(),
            targets: raw.train.targets.clone(),
            sides: raw.train.sides.clone(),
            augmentation: raw.train.augmentation.clone(),
            ..base.clone()
        };
        let eval = EnvParams {
            cases: raw.eval.cases.clone(),
            targets: raw.eval.targets.clone(),
            sides: raw.eval.sides.clone(),
            augmentation: AugmentParams::default(),
            ..base
        };
        let spec = ExperimentSpec {
            name: raw.name,
            description: raw.description,
            wall_clock: raw.wall_clock,
            rewards: raw.rewards,
            seeds: raw.seeds,
            baselines: raw.baselines.unwrap_or_else(default_baselines),
            learner,
            train,
            eval,
        };
        spec.validate(origin)?;
        Ok(spec)
    }

    /// The resolved spec as TOML (what `spec.toml` of an experiment folder holds).
    pub fn to_toml(&self) -> Result<String, AgentError> {
        toml::to_string(self).map_err(|e| AgentError::Config {
            path: "spec.toml".into(),
            problem: e.to_string(),
        })
    }

    /// Reads a resolved spec (`spec.toml` of an experiment folder).
    pub fn load_resolved(path: &Path) -> Result<Self, AgentError> {
        let text = std::fs::read_to_string(path).map_err(|e| AgentError::io(path, e))?;
        let spec: Self = toml::from_str(&text).map_err(|e| AgentError::Config {
            path: path.to_path_buf(),
            problem: e.to_string(),
        })?;
        spec.validate(path)?;
        Ok(spec)
    }

    /// Checks the grid, the learner, both tasks, the episode count and the baselines.
    pub fn validate(&self, origin: &Path) -> Result<(), AgentError> {
        let bad = |problem: String| {
            Err(AgentError::Config {
                path: origin.to_path_buf(),
                problem,
            })
        };
        if self.name.trim().is_empty() {
            return bad("name: must not be empty".into());
        }
        if self.rewards.is_empty() {
            return bad("rewards: needs at least one reward (r1 … r6)".into());
        }
        for (i, r) in self.rewards.iter().enumerate() {
            if self.rewards[..i].contains(r) {
                return bad(format!("rewards: {} is listed twice", r.name()));
            }
        }
        if self.seeds.is_empty() {
            return bad("seeds: needs at least one seed".into());
        }
        for (i, s) in self.seeds.iter().enumerate() {
            if self.seeds[..i].contains(s) {
                return bad(format!("seeds: {s} is listed twice"));
            }
        }
        self.learner.validate(origin)?;
        if self.learner.total_steps == 0 {
            return bad("learner.total_steps: must be at least 1".into());
        }
        if self.learner.eval_episodes == 0 {
            return bad("learner.eval_episodes: must be at least 1".into());
        }
        for (table, p) in [("train", &self.train), ("eval", &self.eval)] {
            if let Err(e) = p.validate() {
                return bad(format!("[{table}] / [task]: {e}"));
            }
        }
        let n_eval = self.eval.cases.len();
        if !self.learner.eval_episodes.is_multiple_of(n_eval) {
            return bad(format!(
                "learner.eval_episodes = {} is not a multiple of the {n_eval} evaluation cases: \
                 every case must get the same number of episodes, so that the baselines and the \
                 policies run exactly the same ones",
                self.learner.eval_episodes
            ));
        }
        if self.baselines.is_empty() {
            return bad(
                "baselines: list at least `push` (the report compares every reward with push-only)"
                    .into(),
            );
        }
        for b in &self.baselines {
            if env::evaluation::make_controller(b).is_err() {
                return bad(format!(
                    "baselines: unknown controller '{b}' ({})",
                    env::evaluation::CONTROLLERS.join(", ")
                ));
            }
        }
        if !self.baselines.iter().any(|b| b == "push") {
            return bad(
                "baselines: must include `push` (every reward is tested against push-only)".into(),
            );
        }
        Ok(())
    }

    /// Every run of the grid, seed by seed (all rewards of the first seed first, so a
    /// partial grid already compares every reward).
    pub fn runs(&self) -> Vec<RunId> {
        self.seeds
            .iter()
            .flat_map(|&seed| {
                self.rewards
                    .iter()
                    .map(move |&reward| RunId { reward, seed })
            })
            .collect()
    }

    /// The learner settings of one run.
    pub fn run_config(&self, id: RunId) -> SacConfig {
        SacConfig {
            seed: id.seed,
            ..self.learner.clone()
        }
    }

    /// The task of one run (training and evaluation environments).
    pub fn run_task(&self, id: RunId) -> crate::EnvSpec {
        crate::EnvSpec::nav(
            EnvParams {
                reward: id.reward,
                ..self.train.clone()
            },
            EnvParams {
                reward: id.reward,
                ..self.eval.clone()
            },
        )
    }

    /// Evaluation episodes per evaluation case.
    pub fn episodes_per_case(&self) -> usize {
        self.learner.eval_episodes / self.eval.cases.len().max(1)
    }

    /// Builds one training environment of every reward and resets it once, so that a reward
    /// that cannot run (R2/R3/R5/R6 without a learned reward model, a case that does not
    /// load) fails here, before any run starts, with the reward named.
    pub fn check_runnable(&self) -> Result<(), AgentError> {
        for &reward in &self.rewards {
            let id = RunId {
                reward,
                seed: self.seeds[0],
            };
            let task = self.run_task(id);
            let fail = |e: String| {
                let hint = if reward.needs_model() {
                    " (R2, R3, R5 and R6 need a learned reward model of each side: train one \
                     with the IRL learner and name it in the task; see docs/irl.md)"
                } else {
                    ""
                };
                AgentError::Config {
                    path: PathBuf::from(format!("rewards: {}", reward.name())),
                    problem: format!("{e}{hint}"),
                }
            };
            let mut make = crate::nav_factory(&task, self.learner.eval_seed)
                .map_err(|e| fail(e.to_string()))?;
            for role in [crate::EnvRole::Train(0), crate::EnvRole::Eval(0)] {
                let mut env = make(role).map_err(|e| fail(e.to_string()))?;
                crate::Environment::reset(&mut env, self.learner.eval_seed)
                    .map_err(|e| fail(e.to_string()))?;
            }
        }
        Ok(())
    }
}

/// The learner settings: the `preset` file (relative to the spec file), then the table's
/// other keys over it, then validation. `seed` is refused (the grid's `seeds` set it).
fn resolve_learner(table: &toml::Table, origin: &Path) -> Result<SacConfig, AgentError> {
    let bad = |problem: String| AgentError::Config {
        path: origin.to_path_buf(),
        problem,
    };
    let mut merged = toml::Table::new();
    if let Some(preset) = table.get("preset") {
        let Some(rel) = preset.as_str() else {
            return Err(bad(
                "learner.preset: must be a path (a SacConfig TOML file)".into(),
            ));
        };
        let path = origin.parent().unwrap_or(Path::new(".")).join(rel);
        let text = std::fs::read_to_string(&path).map_err(|e| {
            bad(format!(
                "learner.preset: cannot read {} ({e}); the path is relative to the spec file",
                path.display()
            ))
        })?;
        merged = toml::from_str(&text).map_err(|e| AgentError::Config {
            path: path.clone(),
            problem: e.to_string(),
        })?;
    }
    if table.contains_key("seed") {
        return Err(bad(
            "learner.seed: the grid's top-level `seeds` list sets every run's seed".into(),
        ));
    }
    for (k, v) in table {
        if k != "preset" {
            merged.insert(k.clone(), v.clone());
        }
    }
    merged.remove("seed");
    let config: SacConfig = merged
        .try_into()
        .map_err(|e: toml::de::Error| bad(format!("[learner]: {e}")))?;
    Ok(config)
}

#[cfg(test)]
mod tests {
    use super::*;

    const GOOD: &str = r#"
name = "t"
rewards = ["r1", "r4"]
seeds = [0, 1]
[learner]
total_steps = 1000
eval_episodes = 4
[train]
cases = ["vasc01"]
targets = "experiment1_train"
[eval]
cases = ["vasc01", "vasc02"]
targets = "experiment1_eval"
"#;

    fn err(text: &str) -> String {
        ExperimentSpec::from_toml_str(text, Path::new("spec.toml"))
            .unwrap_err()
            .to_string()
    }

    #[test]
    fn a_good_spec_resolves_and_round_trips() {
        let s = ExperimentSpec::from_toml_str(GOOD, Path::new("spec.toml")).unwrap();
        assert_eq!(s.learner.total_steps, 1000);
        assert_eq!(s.learner.batch_size, SacConfig::default().batch_size);
        assert_eq!(s.train.targets, TargetSubset::Experiment1Train);
        assert_eq!(s.eval.targets, TargetSubset::Experiment1Eval);
        assert_eq!(s.episodes_per_case(), 2);
        assert!(s.baselines.contains(&"push".to_string()));
        assert!(s.baselines.contains(&"expert".to_string()));
        let runs = s.runs();
        assert_eq!(runs.len(), 4);
        assert_eq!(runs[1].name(), "r4-seed0");
        assert_eq!(s.run_config(runs[2]).seed, 1);
        let back: ExperimentSpec = toml::from_str(&s.to_toml().unwrap()).unwrap();
        assert_eq!(back, s);
    }

    #[test]
    fn errors_name_the_file_and_the_field() {
        let cases = [
            (GOOD.replace("seeds = [0, 1]", "seeds = [0, 0]"), "seeds"),
            (GOOD.replace("[\"r1\", \"r4\"]", "[\"r1\", \"r9\"]"), "r9"),
            (GOOD.replace("[\"r1\", \"r4\"]", "[]"), "rewards"),
            (
                GOOD.replace("total_steps = 1000", "total_stepz = 1000"),
                "total_stepz",
            ),
            (
                GOOD.replace("total_steps = 1000", "seed = 3"),
                "learner.seed",
            ),
            (
                GOOD.replace("eval_episodes = 4", "eval_episodes = 5"),
                "eval_episodes",
            ),
            (
                GOOD.replace("[train]", "[task]\nreward = \"r1\"\n[train]"),
                "task.reward",
            ),
            (
                GOOD.replace("[train]", "[task]\ncases = [\"vasc02\"]\n[train]"),
                "task.cases",
            ),
            (
                GOOD.replace("[train]", "[task]\nmax_steps = 0\n[train]"),
                "max_steps",
            ),
            (
                GOOD.replace("[eval]\n", "[eval]\naugmentation = {}\n"),
                "augmentation",
            ),
            (
                GOOD.replace("seeds = [0, 1]", "seeds = [0, 1]\nbaselines = [\"expert\"]"),
                "push",
            ),
            (
                GOOD.replace(
                    "seeds = [0, 1]",
                    "seeds = [0, 1]\nbaselines = [\"push\", \"oracle\"]",
                ),
                "oracle",
            ),
            (
                GOOD.replace("[learner]", "[learner]\npreset = \"nowhere.toml\""),
                "learner.preset",
            ),
        ];
        for (text, field) in cases {
            let e = err(&text);
            assert!(e.contains("spec.toml") && e.contains(field), "{field}: {e}");
        }
    }

    #[test]
    fn the_committed_specs_load_at_the_papers_protocol() {
        let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../experiments");
        for (file, steps, cases) in [
            ("exp1.toml", 10_000_000, 1),
            ("exp2.toml", 10_000_000, 2),
            ("exp1-cpu.toml", 200_000, 1),
            ("exp2-cpu.toml", 200_000, 2),
        ] {
            let path = dir.join(file);
            let mut text = std::fs::read_to_string(&path).unwrap();
            let paper = file == "exp1.toml" || file == "exp2.toml";
            if paper && !cfg!(feature = "gpu") {
                // the paper-scale specs use the GPU learner: without the feature they are
                // refused up front, with the reason
                let e = ExperimentSpec::from_toml_str(&text, &path).unwrap_err();
                assert!(e.to_string().contains("gpu"), "{e}");
                text = text.replace("[learner]\n", "[learner]\ncompute = \"cpu\"\n");
            }
            let s = ExperimentSpec::from_toml_str(&text, &path).unwrap_or_else(|e| panic!("{e}"));
            assert_eq!(s.learner.total_steps, steps, "{file}");
            // the paper's protocol: 80 deterministic evaluation episodes
            assert_eq!(s.learner.eval_episodes, 80, "{file}");
            assert_eq!(s.eval.cases.len(), cases, "{file}");
            assert!(!s.eval.augmentation.enabled, "{file}");
            assert!(s.seeds.len() >= 3, "{file}");
        }
        let exp2 = ExperimentSpec::load(&dir.join("exp2-cpu.toml")).unwrap();
        assert!(exp2.train.augmentation.enabled);
        assert_eq!(exp2.train.cases.len(), 10);
        assert_eq!(exp2.eval.cases, ["vasc11", "vasc12"]);
    }

    #[test]
    fn the_learner_preset_is_read_relative_to_the_spec() {
        let dir = std::env::temp_dir().join(format!("endonav-spec-{}", std::process::id()));
        std::fs::create_dir_all(dir.join("sub")).unwrap();
        std::fs::write(dir.join("base.toml"), "lstm_units = 12\ntotal_steps = 5\n").unwrap();
        let text = GOOD.replace("[learner]", "[learner]\npreset = \"../base.toml\"");
        let s = ExperimentSpec::from_toml_str(&text, &dir.join("sub").join("spec.toml")).unwrap();
        assert_eq!(s.learner.lstm_units, 12);
        assert_eq!(s.learner.total_steps, 1000, "the spec's keys win");
        std::fs::remove_dir_all(dir).unwrap();
    }
}
