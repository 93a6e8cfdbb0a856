//! `endonav eval`: run controllers on the navigation task and report the paper's metrics.
//!
//! A controller is a scripted one (`--controller expert|random|push|wire-lead`) or the deterministic
//! policy of a training checkpoint (`--checkpoint DIR`, [`agent::PolicyController`]); both
//! run the episodes of `env::evaluation`'s schedule and get its per-case report. A
//! checkpoint's run is first checked against its `provenance.toml` (`agent::check_run`):
//! changed case geometry or task settings are an error unless `--allow-changed-provenance`.
//! This file only parses, dispatches and prints.

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use env::evaluation::{
    make_controller, report_json, run_schedule, EvalEpisode, EvalReport, BASELINES,
};
use env::{CaseSet, Controller, EnvParams};

use crate::common::{check_provenance, parse_targets, task_params, TargetsArg};
use crate::report::{policy_controller, print_case_sources, print_table};

/// Arguments of `endonav eval`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "Reports are keyed by case: a case's name, or name#1, name#2, … \
when several evaluated cases share a name (the JSON's `cases` list gives each key's name \
and source file).\n\nExamples:\n  \
endonav eval --controller expert --baselines --cases vasc11,vasc12 --episodes 80 --json\n  \
endonav eval --checkpoint runs/quick/best --baselines\n  \
endonav eval --task my_task.toml --cases hard1.json,hard2.json --episodes 20"
)]
pub struct Args {
    /// Controller to evaluate: `expert`, `random`, `push` or `wire-lead`.
    #[arg(long, default_value = "expert")]
    pub controller: String,
    /// Evaluate the deterministic policy of a training checkpoint instead (a run's `best/`
    /// or `checkpoint/`, or the run folder). Defaults then come from the run: its evaluation
    /// task (cases, targets, physics, …), and its `eval_seed` as `--seed`, so that
    /// `--episodes` equal to the run's `eval_episodes` per case repeats its evaluations
    /// exactly.
    #[arg(long, conflicts_with = "controller")]
    pub checkpoint: Option<PathBuf>,
    /// Also run the baselines on the same episodes: `random`, `push` (both devices pushed
    /// together, never rotated) and `wire-lead` (the wire advanced 10 mm ahead of the
    /// catheter first, then both pushed); `env::evaluation::BASELINES`.
    #[arg(long)]
    pub baselines: bool,
    /// Cases, comma-separated: built-in names (`hard` for hard01…hard20) or case files. Default: the task file's, the
    /// run's with --checkpoint, else vasc01…vasc12.
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Episodes per case (sides alternate, targets cycle through the configured subset).
    #[arg(long, default_value_t = 80)]
    pub episodes: usize,
    /// Task file (TOML with `EnvParams` fields, physics in a `[physics]` table); `--cases`
    /// and `--targets` override it. Replaces the run's task with --checkpoint.
    #[arg(long)]
    pub task: Option<PathBuf>,
    /// Renamed: the task file is `--task` (`--config` is the learner file of `train`).
    #[arg(long, hide = true)]
    pub config: Option<PathBuf>,
    /// Targets: `exp1` or `exp1-eval` (1, 3, 5, 7, 9), `exp1-train` (0, 2, 4, 6, 8), `all`,
    /// indices like `1,3,5`, or a beyond-paper target set: `m2-superior`, `m2-inferior`
    /// (ten points on that M2 trunk), `aca` (ten along the A1 and A2).
    #[arg(long, value_parser = parse_targets)]
    pub targets: Option<TargetsArg>,
    /// Base seed (initial rotations and controller randomness). Default: 0, or the run's
    /// `eval_seed` with `--checkpoint`.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the report as JSON (`overall`, `per_case` by case key, `cases`, and
    /// `baselines` when asked).
    #[arg(long)]
    pub json: bool,
    /// Write one PNG per episode (lumen projection, tip trajectory coloured by force) here.
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// Write every episode (controller, case key, spec, metrics) as one JSON line to this
    /// file.
    #[arg(long)]
    pub episodes_out: Option<PathBuf>,
    /// With --checkpoint: evaluate even if the run's cases (geometry) or task settings
    /// changed since it was made (its provenance.toml); otherwise that is an error naming
    /// them.
    #[arg(long, requires = "checkpoint")]
    pub allow_changed_provenance: bool,
}

/// What chooses the actions: a scripted controller by name, or a trained policy.
enum Source {
    /// `expert`, `random` or `push`.
    Named(String),
    /// A checkpoint's policy, reported as `sac`.
    Policy(agent::PolicySnapshot),
}

impl Source {
    fn name(&self) -> &str {
        match self {
            Source::Named(n) => n,
            Source::Policy(_) => "sac",
        }
    }

    fn make(&self) -> env::Result<Box<dyn Controller>> {
        match self {
            Source::Named(n) => make_controller(n),
            Source::Policy(p) => policy_controller(p),
        }
    }
}

/// Run `endonav eval`.
pub fn run(args: Args) -> Result<ExitCode> {
    if args.config.is_some() {
        bail!("eval takes the task file as --task FILE (--config is the learner file of `endonav train`)");
    }
    if args.episodes == 0 {
        bail!("--episodes must be ≥ 1");
    }
    let (main_source, run_params, seed) = match &args.checkpoint {
        Some(dir) => {
            let spec = agent::EnvSpec::load_near(dir)?;
            if spec.is_toy() {
                if !args.cases.is_empty() || args.task.is_some() || args.targets.is_some() {
                    bail!("--cases, --task and --targets apply to the navigation task; {} is a toy-task run", dir.display());
                }
                check_provenance(
                    dir,
                    &spec,
                    &[],
                    true,
                    args.allow_changed_provenance,
                    "evaluate",
                )?;
                crate::toy::eval_toy(
                    dir,
                    args.episodes,
                    args.seed,
                    args.render.as_deref(),
                    args.json,
                )?;
                return Ok(ExitCode::SUCCESS);
            }
            let (config, policy) = agent::load_policy(dir)?;
            let (_, eval_params) = spec.nav_params()?;
            (
                Source::Policy(policy),
                Some((spec, eval_params)),
                args.seed.unwrap_or(config.eval_seed),
            )
        }
        None => (
            Source::Named(args.controller.clone()),
            None,
            args.seed.unwrap_or(0),
        ),
    };
    let params = task_params(
        args.task.as_deref(),
        &args.cases,
        args.targets.as_ref(),
        run_params.as_ref().map(|(_, p)| p),
    )?;
    if let (Some(dir), Some((spec, _))) = (&args.checkpoint, &run_params) {
        // The cases evaluated on (those the run also had) and, unless --task replaces it,
        // the run's task settings must be what the run ran on.
        check_provenance(
            dir,
            spec,
            &params.cases,
            args.task.is_none(),
            args.allow_changed_provenance,
            "evaluate",
        )?;
    }
    let cases = Arc::new(CaseSet::load(&params.cases).context("loading cases")?);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    let mut sources = vec![main_source];
    if args.baselines {
        for b in BASELINES {
            if !sources.iter().any(|s| s.name() == *b) {
                sources.push(Source::Named(b.to_string()));
            }
        }
    }
    let mut reports = Vec::new();
    for source in &sources {
        let name = source.name();
        let make = || source.make();
        let runs = pool.install(|| {
            run_schedule(
                &make,
                &params,
                &cases,
                args.episodes,
                seed,
                args.render.is_some(),
            )
        })?;
        if let Some(dir) = &args.render {
            render_episodes(&dir.join(name), &params, &cases, &runs)?;
        }
        if let Some(path) = &args.episodes_out {
            write_episodes(path, name, &cases, &runs)?;
        }
        reports.push(EvalReport::new(name, &cases, &runs));
    }
    if args.json {
        let mut main = report_json(&reports, &cases, args.episodes, seed, &params);
        if let Some(dir) = &args.checkpoint {
            main["checkpoint"] = serde_json::to_value(dir)?;
        }
        println!("{}", serde_json::to_string_pretty(&main)?);
    } else {
        for r in &reports {
            print_table(r);
            println!();
        }
        println!(
            "forces in mN; eq max: the wire's largest reading on converged steps; unconv: \
             share of steps whose unbalanced force exceeds {:.0} mN (their readings are no \
             device forces). Force threshold {:.2} mN (F>thr: share of steps above it; \
             pen/step: the mean penalty 0.01·(‖P‖ − threshold)⁺ that R4–R6 subtract per step, \
             whatever the reward; R1/step: R1's mean per step, its constant part −0.005)",
            1e3 * env::UNCONVERGED_RESIDUAL_N,
            1e3 * params.force_threshold_n
        );
        print_case_sources(&cases);
    }
    Ok(ExitCode::SUCCESS)
}

/// One PNG per episode in `dir`, named `<case key>_<k>_<side>_t<target>.png`.
fn render_episodes(
    dir: &std::path::Path,
    params: &EnvParams,
    cases: &CaseSet,
    runs: &[EvalEpisode],
) -> Result<()> {
    std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
    for run in runs {
        let Some(log) = &run.log else { continue };
        let c = run.episode.case_index;
        let case = &cases.get(c).context("case index in range")?.case;
        let file = dir.join(format!(
            "{}_{:03}_{}_t{}.png",
            cases.keys()[c],
            run.episode.k,
            log.reset.spec.side.letter(),
            log.reset.spec.target_index
        ));
        let canvas = env::episode_picture(&env::episode_case(case, log)?, params, log, 900)?;
        canvas
            .save_png(&file)
            .with_context(|| format!("writing {}", file.display()))?;
    }
    Ok(())
}

/// Append one JSON line per episode to `path`.
fn write_episodes(
    path: &std::path::Path,
    controller: &str,
    cases: &CaseSet,
    runs: &[EvalEpisode],
) -> Result<()> {
    use std::io::Write;
    let mut f = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(path)
        .with_context(|| format!("opening {}", path.display()))?;
    for run in runs {
        let c = run.episode.case_index;
        let line = serde_json::json!({
            "controller": controller,
            "case": cases.get(c).context("case index in range")?.case.name,
            "case_key": cases.keys()[c],
            "source": cases.sources()[c],
            "episode": run.episode.k,
            "seed": run.episode.seed,
            "spec": run.episode.spec,
            "metrics": run.metrics,
        });
        writeln!(f, "{line}").with_context(|| format!("writing {}", path.display()))?;
    }
    Ok(())
}
