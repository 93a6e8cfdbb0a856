//! Printing evaluation results (`endonav eval`'s table, `endonav train`'s closing table and
//! its evaluation lines) and building the controller of a checkpoint's policy.
//!
//! Why a module of its own: `eval.rs` and `train.rs` both print evaluations; neither imports
//! the other, both import this.

use std::path::Path;
use std::sync::Arc;

use agent::PolicySnapshot;
use anyhow::{Context, Result};
use env::evaluation::{run_schedule, EvalReport};
use env::{CaseSet, Controller, MetricsSummary};

/// A fresh controller per episode for a checkpoint's deterministic policy, reported as `sac`.
pub fn policy_controller(policy: &PolicySnapshot) -> env::Result<Box<dyn Controller>> {
    agent::PolicyController::new(policy.clone(), "sac")
        .map(|c| Box::new(c) as Box<dyn Controller>)
        .map_err(|e| env::EnvError::param("controller", e.to_string()))
}

/// `endonav eval`'s table: one row per case (by its unique key), then the overall row.
/// Forces in mN: the guidewire's mean ± SD and max, its max over converged steps, the
/// catheter's and the leading device's max; the share of unconverged steps (their readings
/// are no device forces); then the share of steps over the force threshold and the mean
/// force penalty per step (what R4–R6 subtract) next to R1's mean per step.
pub fn print_table(r: &EvalReport) {
    println!("controller: {}", r.controller);
    let width = r
        .per_case
        .keys()
        .map(|k| k.chars().count())
        .max()
        .unwrap_or(0)
        .max(10);
    println!(
        "{:<width$} {:>5} {:>8} {:>12} {:>11} {:>15} {:>9} {:>8} {:>9} {:>9} {:>7} {:>7} {:>9} {:>9}",
        "case",
        "eps",
        "success",
        "time s",
        "path ratio",
        "wire F mN",
        "max mN",
        "eq max",
        "cath max",
        "lead max",
        "unconv",
        "F>thr",
        "pen/step",
        "R1/step"
    );
    let row = |name: &str, m: &MetricsSummary| {
        let time = m
            .procedure_time_s
            .map(|t| format!("{t:.1} ± {:.1}", m.procedure_time_s_sd.unwrap_or(0.0)))
            .unwrap_or_else(|| "–".into());
        println!(
            "{:<width$} {:>5} {:>7.1}% {:>12} {:>11} {:>15} {:>9.2} {:>8.2} {:>9.2} {:>9.2} {:>6.1}% {:>6.2}% {:>9.2e} {:>9.2e}",
            name,
            m.episodes,
            100.0 * m.success_rate,
            time,
            format!("{:.2} ± {:.2}", m.path_ratio, m.path_ratio_sd),
            format!(
                "{:.3} ± {:.3}",
                1e3 * m.mean_tip_force_n,
                1e3 * m.mean_tip_force_n_sd
            ),
            1e3 * m.max_tip_force_n,
            1e3 * m.max_equilibrium_tip_force_n,
            1e3 * m.max_catheter_tip_force_n,
            1e3 * m.max_lead_tip_force_n,
            100.0 * m.unconverged_step_share,
            100.0 * m.force_penalised_step_share,
            m.force_penalty_per_step,
            m.dense_reward_per_step
        );
    };
    for (key, m) in &r.per_case {
        row(key, m);
    }
    row("overall", &r.overall);
}

/// Where each case key of `cases` came from, printed when a key is not simply the case's
/// name (two cases of the same name).
pub fn print_case_sources(cases: &CaseSet) {
    let entries = cases.entries();
    if entries.iter().all(|e| e.key == e.name) {
        return;
    }
    println!("cases (several share a name, so rows are keyed name#k):");
    for e in entries {
        println!("  {:<14} {} (name '{}')", e.key, e.source, e.name);
    }
}

/// One line of a learner's evaluation (training progress, the toy task's `eval`).
pub fn summary_line(e: &MetricsSummary) -> String {
    let time = e.procedure_time_s.map_or("-".into(), |t| {
        format!("{t:.3} ± {:.3} s", e.procedure_time_s_sd.unwrap_or(0.0))
    });
    format!(
        "success {:.1} % of {}, procedure time {time}, path ratio {:.3} ± {:.3}",
        e.success_rate * 100.0,
        e.episodes,
        e.path_ratio,
        e.path_ratio_sd
    )
}

/// The mean return of a learner's evaluation.
pub fn return_line(e: &MetricsSummary) -> String {
    format!(
        "mean return {:.3} ± {:.3}",
        e.episode_return, e.episode_return_sd
    )
}

/// The closing table of `endonav train`: the checkpoint's policy on its run's evaluation
/// episodes (as `endonav eval --checkpoint DIR` with the run's `eval_episodes`).
pub fn print_checkpoint_table(dir: &Path) -> Result<()> {
    let spec = agent::EnvSpec::load_near(dir)?;
    let (config, policy) = agent::load_policy(dir)?;
    if spec.is_toy() {
        return crate::toy::eval_toy(dir, config.eval_episodes, None, None, false);
    }
    let (_, params) = spec.nav_params()?;
    let cases = Arc::new(CaseSet::load(&params.cases).context("loading cases")?);
    let per_case = config.eval_episodes.div_ceil(cases.len().max(1)).max(1);
    let make = || policy_controller(&policy);
    let runs = run_schedule(&make, &params, &cases, per_case, config.eval_seed, false)?;
    print_table(&EvalReport::new("sac", &cases, &runs));
    print_case_sources(&cases);
    Ok(())
}
