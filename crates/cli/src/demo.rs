//! `endonav demo ...`: record demonstrations with a controller, and summarise a set.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use clap::Subcommand;
use env::evaluation::{episode_seed, episode_spec, make_controller, make_env};
use env::{
    derive_seed, force_threshold_from_demonstrations, read_demonstrations, run_episode,
    tip_force_stats, CaseSet, DemoWriter,
};
use rand::seq::SliceRandom;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;

use crate::common::task_params;

/// Demonstration subcommands.
#[derive(Subcommand, Debug)]
pub enum DemoCmd {
    /// Record demonstrations (format: docs/demonstrations.md).
    Record(RecordArgs),
    /// Print a set's episodes and its tip force distribution, and the force threshold the
    /// paper's rule gives (just above the largest tip force).
    Stats(StatsArgs),
}

/// Arguments of `endonav demo record`.
#[derive(clap::Args, Debug)]
pub struct RecordArgs {
    /// Who demonstrates: `expert` (or `random`, `push` for tests).
    #[arg(long, default_value = "expert")]
    pub controller: String,
    /// Demonstrations per case and side, each to a different target of the side (the paper: 2
    /// per side, 4 per vasculature).
    #[arg(long, default_value_t = 2)]
    pub per_case: usize,
    /// Cases, comma-separated: built-in names or case files. Default: vasc01…vasc10.
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Task file (TOML with `EnvParams` fields, physics in a `[physics]` table); `--cases`
    /// overrides its cases.
    #[arg(long)]
    pub task: Option<PathBuf>,
    /// Renamed: the task file is `--task`.
    #[arg(long, hide = true)]
    pub config: Option<PathBuf>,
    /// Output directory (must not hold a set already).
    #[arg(long)]
    pub out: PathBuf,
    /// Base seed (targets, rotations).
    #[arg(long, default_value_t = 0)]
    pub seed: u64,
    /// Keep unsuccessful episodes too (default: retry with a new seed, up to 5 times).
    #[arg(long)]
    pub keep_failures: bool,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
}

/// Arguments of `endonav demo stats`.
#[derive(clap::Args, Debug)]
pub struct StatsArgs {
    /// The demonstration directory.
    pub dir: PathBuf,
}

/// Run a demo subcommand.
pub fn run(cmd: DemoCmd) -> Result<ExitCode> {
    match cmd {
        DemoCmd::Record(a) => record(a),
        DemoCmd::Stats(a) => stats(a),
    }
}

fn record(a: RecordArgs) -> Result<ExitCode> {
    if a.config.is_some() {
        bail!("demo record takes the task file as --task FILE");
    }
    if a.per_case == 0 {
        bail!("--per-case must be ≥ 1");
    }
    let mut params = task_params(a.task.as_deref(), &a.cases, None, None)?;
    if a.cases.is_empty() && a.task.is_none() {
        params.cases = anatomy::BUILTIN_NAMES[..10]
            .iter()
            .map(|s| s.to_string())
            .collect();
    }
    let cases = Arc::new(CaseSet::load(&params.cases).context("loading cases")?);
    make_controller(&a.controller)?;
    let sides = params.sides.len();
    let per = a.per_case * sides;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(a.threads.unwrap_or(0))
        .build()?;
    let jobs: Vec<(usize, usize)> = (0..cases.len())
        .flat_map(|c| (0..per).map(move |k| (c, k)))
        .collect();
    let targets = params.targets.indices()?;
    let logs = pool.install(|| {
        jobs.par_iter()
            .map(|&(c, k)| -> Result<_> {
                let tries = if a.keep_failures { 1 } else { 5 };
                let name = &cases.get(c).expect("index in range").case.name;
                // Sides alternate with k; the j-th demonstration of a side takes the j-th target
                // of a per-(case, side) shuffle, so a side's targets differ (the paper: two random
                // targets per MCA); a retry takes the next unused one.
                let (side_slot, j) = (k % sides, k / sides);
                let mut order = targets.clone();
                order.shuffle(&mut ChaCha8Rng::seed_from_u64(episode_seed(
                    a.seed,
                    name,
                    usize::MAX - side_slot,
                )));
                let mut last = None;
                for attempt in 0..tries {
                    let seed = derive_seed(episode_seed(a.seed, name, k), attempt as u64);
                    let mut spec = episode_spec(&params, &cases, c, k, seed)?;
                    spec.target_index = order[(j + attempt * a.per_case) % order.len()];
                    let mut env = make_env(&params, &cases)?;
                    let mut ctrl = make_controller(&a.controller)?;
                    let log = run_episode(&mut env, ctrl.as_mut(), Some(spec), seed)?;
                    let ok = log.metrics.success;
                    last = Some(log);
                    if ok {
                        break;
                    }
                }
                Ok(last.expect("at least one attempt"))
            })
            .collect::<Result<Vec<_>>>()
    })?;
    let mut w = DemoWriter::create(&a.out, &params)?;
    let mut kept = 0;
    for log in &logs {
        if log.metrics.success || a.keep_failures {
            w.write_episode(log.meta(), &log.steps)?;
            kept += 1;
        }
    }
    let failed = logs.len() - logs.iter().filter(|l| l.metrics.success).count();
    println!(
        "wrote {kept} demonstrations to {} ({} unsuccessful after retries{})",
        a.out.display(),
        failed,
        if a.keep_failures {
            ", kept"
        } else {
            ", dropped"
        }
    );
    let d = read_demonstrations(&a.out)?;
    print_force_stats(&d);
    Ok(ExitCode::SUCCESS)
}

fn print_force_stats(d: &env::Demonstrations) {
    if let Some(s) = tip_force_stats(d) {
        println!(
            "guidewire tip force over {} steps: mean {:.5} N, median {:.5} N, p95 {:.5} N, p99 {:.5} N, max {:.5} N",
            s.samples, s.mean_n, s.median_n, s.p95_n, s.p99_n, s.max_n
        );
        if s.unconverged_steps > 0 {
            println!(
                "  (over converged steps; {} unconverged steps left out, their largest reading {:.5} N is no device force)",
                s.unconverged_steps, s.max_all_n
            );
        }
        if let Some(t) = force_threshold_from_demonstrations(d) {
            println!(
                "force threshold by the paper's rule (max × 17/16): {t:.5} N = {:.2} mN",
                1e3 * t
            );
        }
    }
}

fn stats(a: StatsArgs) -> Result<ExitCode> {
    let d = read_demonstrations(&a.dir)?;
    println!(
        "{} episodes ({} successful), reward {:?}",
        d.episodes.len(),
        d.episodes.iter().filter(|e| e.meta.success).count(),
        d.manifest.env.reward
    );
    for e in &d.episodes {
        println!(
            "  {} {} {} target {}: {} steps, success {}, max tip force {:.5} N",
            e.meta.file,
            e.meta.case,
            e.meta.side.letter(),
            e.meta.target_index,
            e.meta.steps,
            e.meta.success,
            e.meta.metrics.max_tip_force_n
        );
    }
    print_force_stats(&d);
    Ok(ExitCode::SUCCESS)
}
