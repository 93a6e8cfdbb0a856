//! Helpers shared by subcommands: the case loader, the task file and the typed options that
//! several subcommands take (`--targets`, `--reward`).
//!
//! Two kinds of settings file, two option names, the same on every subcommand:
//! `--config FILE` is a learner file (`SacConfig`, `configs/*.toml`, `train` only) and
//! `--task FILE` a task file (`EnvParams`: cases, targets, reward, … and the `[physics]`
//! table), read by `train`, `eval`, `simulate`, `demo record`, `bench env` and `bench sim`.

use std::path::Path;

use anyhow::{bail, Context, Result};
use env::{EnvParams, RewardKind, TargetSubset};

/// The commit this binary was built from (`git describe --always --dirty`, see build.rs),
/// recorded in the run folders' `provenance.toml`.
pub const COMMIT: &str = env!("ENDONAV_COMMIT");

/// Check the run at `run` against its `provenance.toml` before `verb`ing it (`evaluate`,
/// `resume`): its task `spec` as this build reads it (unless `check_settings` is false) and
/// the geometry of `cases`. A change is an error naming it unless `allow` (then a warning);
/// a run without provenance is a warning.
pub fn check_provenance(
    run: &Path,
    spec: &agent::EnvSpec,
    cases: &[String],
    check_settings: bool,
    allow: bool,
    verb: &str,
) -> Result<()> {
    let check = agent::check_run(run, spec, cases, check_settings)?;
    match check.enforce(run, allow) {
        Ok(warnings) => {
            for w in warnings {
                eprintln!("warning: {w}");
            }
            Ok(())
        }
        Err(e) => {
            let made_by = match &check {
                agent::RunCheck::Checked {
                    recorded_commit, ..
                } => format!(" (the run was made by endonav {recorded_commit}; this is {COMMIT})"),
                agent::RunCheck::Unrecorded => String::new(),
            };
            bail!(
                "{e}\nrefusing to {verb} it{made_by}: its numbers would not be comparable with the run's. \
                 Pass --allow-changed-provenance to {verb} it anyway."
            )
        }
    }
}

/// A built-in case name (e.g. `vasc01`) or a path to a case JSON file (`env::load_case`:
/// the same rule as every other front end).
pub fn load_case(name_or_path: &str) -> Result<anatomy::Case> {
    env::load_case(name_or_path).with_context(|| format!("loading case {name_or_path}"))
}

/// The task file `path` (TOML with `EnvParams` fields; missing ones take their defaults,
/// unknown ones are errors), or the defaults without one.
pub fn read_task(path: Option<&Path>) -> Result<EnvParams> {
    let Some(path) = path else {
        return Ok(EnvParams::default());
    };
    let text =
        std::fs::read_to_string(path).with_context(|| format!("reading {}", path.display()))?;
    EnvParams::from_toml(&text).map_err(|e| {
        let hint = if toml::from_str::<physics::SimParams>(&text).is_ok() {
            " (it looks like physics settings alone: put them under a [physics] table)"
        } else {
            ""
        };
        anyhow::anyhow!(e).context(format!("in task file {}{hint}", path.display()))
    })
}

/// `--cases` with `hard` expanded to the hard set `hard01` … `hard20` (docs/anatomy.md).
pub fn expand_case_names(cases: &[String]) -> Vec<String> {
    cases
        .iter()
        .flat_map(|n| {
            if n == "hard" {
                anatomy::HARD_NAMES.iter().map(|h| h.to_string()).collect()
            } else {
                vec![n.clone()]
            }
        })
        .collect()
}

/// Task parameters from `--task`, `--cases` and `--targets`; `run` (a checkpoint's
/// evaluation task) replaces the defaults when there is no `--task`. Without either, the
/// cases are vasc01…vasc12.
pub fn task_params(
    task: Option<&Path>,
    cases: &[String],
    targets: Option<&TargetsArg>,
    run: Option<&EnvParams>,
) -> Result<EnvParams> {
    let mut p = match (task, run) {
        (Some(_), _) => read_task(task)?,
        (None, Some(run)) => run.clone(),
        (None, None) => EnvParams::default(),
    };
    if !cases.is_empty() {
        p.cases = expand_case_names(cases);
    } else if task.is_none() && run.is_none() {
        p.cases = anatomy::BUILTIN_NAMES
            .iter()
            .map(|s| s.to_string())
            .collect();
    }
    if let Some(t) = targets {
        p.targets = t.evaluated();
    }
    p.validate()?;
    Ok(p)
}

/// `--targets`: the same option on `train` and `eval`.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum TargetsArg {
    /// `exp1`: the paper's experiment 1, training on targets 0, 2, 4, 6, 8 of each side and
    /// evaluating on 1, 3, 5, 7, 9 (`eval` evaluates on the latter).
    Exp1,
    /// `exp1-train`: targets 0, 2, 4, 6, 8 only.
    Exp1Train,
    /// `exp1-eval`: targets 1, 3, 5, 7, 9 only.
    Exp1Eval,
    /// `all`: all ten targets per side (experiment 2).
    All,
    /// A comma-separated list of target indices 0–9.
    Indices(Vec<usize>),
    /// `m2-superior`: beyond the paper, the ten targets on the superior M2 trunk.
    M2Superior,
    /// `m2-inferior`: beyond the paper, the ten targets on the inferior M2 trunk.
    M2Inferior,
    /// `aca`: beyond the paper, the ten targets along the A1 and A2.
    Aca,
}

impl TargetsArg {
    /// The (training, evaluation) targets of a run.
    pub fn train_and_eval(&self) -> (TargetSubset, TargetSubset) {
        match self {
            TargetsArg::Exp1 => (
                TargetSubset::Experiment1Train,
                TargetSubset::Experiment1Eval,
            ),
            other => (other.evaluated(), other.evaluated()),
        }
    }

    /// The targets an evaluation runs on (for `exp1`: its evaluation half).
    pub fn evaluated(&self) -> TargetSubset {
        match self {
            TargetsArg::Exp1 | TargetsArg::Exp1Eval => TargetSubset::Experiment1Eval,
            TargetsArg::Exp1Train => TargetSubset::Experiment1Train,
            TargetsArg::All => TargetSubset::All,
            TargetsArg::Indices(ix) => TargetSubset::Indices(ix.clone()),
            TargetsArg::M2Superior => TargetSubset::M2Superior,
            TargetsArg::M2Inferior => TargetSubset::M2Inferior,
            TargetsArg::Aca => TargetSubset::Aca,
        }
    }
}

/// Parse `--targets`: `exp1`, `exp1-train`, `exp1-eval`, `all`, indices like `1,3,5`, or a
/// beyond-paper set `m2-superior`, `m2-inferior`, `aca`.
pub fn parse_targets(s: &str) -> Result<TargetsArg, String> {
    let t = match s.trim() {
        "exp1" => TargetsArg::Exp1,
        "exp1-train" => TargetsArg::Exp1Train,
        "exp1-eval" => TargetsArg::Exp1Eval,
        "all" => TargetsArg::All,
        "m2-superior" => TargetsArg::M2Superior,
        "m2-inferior" => TargetsArg::M2Inferior,
        "aca" => TargetsArg::Aca,
        list => {
            let ix = list
                .split(',')
                .map(|x| x.trim().parse::<usize>())
                .collect::<Result<Vec<_>, _>>()
                .map_err(|_| {
                    format!(
                        "unknown targets '{s}' (exp1, exp1-train, exp1-eval, all, indices like 1,3,5, m2-superior, m2-inferior or aca)"
                    )
                })?;
            TargetsArg::Indices(ix)
        }
    };
    t.evaluated().indices().map_err(|e| e.to_string())?;
    Ok(t)
}

/// Parse `--env` (`train`) / `--task` (`bench train`): `nav`, `toy` or `toy-memory`.
pub fn parse_env_kind(s: &str) -> Result<agent::EnvKind, String> {
    s.parse()
}

/// Parse `--reward`: `r1` … `r6` (any case).
pub fn parse_reward(s: &str) -> Result<RewardKind, String> {
    toml::Value::String(s.to_lowercase())
        .try_into()
        .map_err(|_| format!("unknown reward `{s}` (r1 … r6)"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hard_expands_to_the_hard_set_in_place() {
        let names = expand_case_names(&["vasc01".into(), "hard".into(), "x.json".into()]);
        assert_eq!(names.len(), 22);
        assert_eq!(names[0], "vasc01");
        assert_eq!(names[1], "hard01");
        assert_eq!(names[20], "hard20");
        assert_eq!(names[21], "x.json");
    }

    #[test]
    fn beyond_paper_target_sets_parse() {
        for (text, sub) in [
            ("m2-superior", TargetSubset::M2Superior),
            ("m2-inferior", TargetSubset::M2Inferior),
            ("aca", TargetSubset::Aca),
        ] {
            let t = parse_targets(text).unwrap();
            assert_eq!(t.evaluated(), sub);
            assert_eq!(t.train_and_eval(), (sub.clone(), sub));
        }
        let e = parse_targets("m2").unwrap_err();
        assert!(e.contains("m2-superior") && e.contains("aca"), "{e}");
    }

    #[test]
    fn targets_parse_to_the_same_subsets_on_train_and_eval() {
        assert_eq!(
            parse_targets("exp1").unwrap().train_and_eval(),
            (
                TargetSubset::Experiment1Train,
                TargetSubset::Experiment1Eval
            )
        );
        assert_eq!(
            parse_targets("exp1").unwrap().evaluated(),
            TargetSubset::Experiment1Eval
        );
        assert_eq!(
            parse_targets("3, 1").unwrap().evaluated(),
            TargetSubset::Indices(vec![3, 1])
        );
        assert!(parse_targets("exp2").is_err());
        assert!(parse_targets("1,1").is_err());
        assert!(parse_targets("10").is_err());
    }
}
