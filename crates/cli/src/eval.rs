//! `endonav eval`: run controllers on the navigation task and report the paper's metrics.
//!
//! A controller is a scripted one (`--controller expert|random|push`) or the deterministic
//! policy of a training checkpoint (`--checkpoint DIR`, [`agent::PolicyController`]); both
//! go through the same episodes, metrics and report.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use anyhow::{bail, Context, Result};
use env::{
    derive_seed, run_episode, summarise, CaseSet, Controller, Env, EnvParams, EpisodeLog,
    EpisodeMetrics, EpisodeSpec, Expert, MetricsSummary, PhysicsSim, PushOnly, RandomController,
    TargetSubset,
};
use rand::{RngExt, SeedableRng};
use rayon::prelude::*;
use serde::Serialize;

/// Arguments of `endonav eval`.
#[derive(clap::Args, Debug)]
pub struct Args {
    /// Controller to evaluate: `expert`, `random` or `push`.
    #[arg(long, default_value = "expert")]
    pub controller: String,
    /// Evaluate the deterministic policy of a training checkpoint instead (a run's `best/`
    /// or `checkpoint/`, or the run folder). Defaults then come from the run: its evaluation
    /// cases and targets, and its `eval_seed` as `--seed`, so that `--episodes` equal to the
    /// run's `eval_episodes` per case repeats its evaluations exactly.
    #[arg(long, conflicts_with = "controller")]
    pub checkpoint: Option<PathBuf>,
    /// Also run the random and push-only baselines on the same episodes.
    #[arg(long)]
    pub baselines: bool,
    /// Cases, comma-separated: built-in names or case files. Default: vasc01…vasc12.
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Episodes per case (sides alternate, targets cycle through the configured subset).
    #[arg(long, default_value_t = 80)]
    pub episodes: usize,
    /// Task parameters (TOML with `EnvParams` fields); `--cases` and `--targets` override it.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Target subset: `all`, `exp1-train` or `exp1-eval`.
    #[arg(long)]
    pub targets: Option<String>,
    /// Base seed (initial rotations and controller randomness). Default: 0, or the run's
    /// `eval_seed` with `--checkpoint`.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Worker threads (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the report as JSON (`overall`, `per_case`, and `baselines` when asked).
    #[arg(long)]
    pub json: bool,
    /// Write one PNG per episode (lumen projection, tip trajectory coloured by force) here.
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// Write every episode (controller, case, spec, metrics) as one JSON line to this file.
    #[arg(long)]
    pub episodes_out: Option<PathBuf>,
}

/// Task parameters from `--config`, `--cases` and `--targets`; `run` (a checkpoint's
/// evaluation task) replaces the defaults when there is no `--config`.
pub fn env_params(
    config: Option<&PathBuf>,
    cases: &[String],
    targets: Option<&str>,
    run: Option<&EnvParams>,
) -> Result<EnvParams> {
    let mut p = match (config, run) {
        (Some(path), _) => {
            let text = std::fs::read_to_string(path)
                .with_context(|| format!("reading {}", path.display()))?;
            EnvParams::from_toml(&text).with_context(|| format!("in {}", path.display()))?
        }
        (None, Some(run)) => run.clone(),
        (None, None) => EnvParams::default(),
    };
    if !cases.is_empty() {
        p.cases = cases.to_vec();
    } else if config.is_none() && run.is_none() {
        p.cases = anatomy::BUILTIN_NAMES
            .iter()
            .map(|s| s.to_string())
            .collect();
    }
    if let Some(t) = targets {
        p.targets = match t {
            "all" => TargetSubset::All,
            "exp1-train" => TargetSubset::Experiment1Train,
            "exp1-eval" => TargetSubset::Experiment1Eval,
            other => bail!("unknown target subset '{other}' (all, exp1-train, exp1-eval)"),
        };
    }
    p.validate()?;
    Ok(p)
}

/// What chooses the actions: a scripted controller by name, or a trained policy.
pub enum Source {
    /// `expert`, `random` or `push`.
    Named(String),
    /// A checkpoint's policy, reported as `sac`.
    Policy(agent::PolicySnapshot),
}

impl Source {
    /// The name in reports.
    pub fn name(&self) -> &str {
        match self {
            Source::Named(n) => n,
            Source::Policy(_) => "sac",
        }
    }

    /// A fresh controller for one episode.
    pub fn make(&self) -> Result<Box<dyn Controller>> {
        match self {
            Source::Named(n) => make_controller(n),
            Source::Policy(p) => Ok(Box::new(agent::PolicyController::new(p.clone(), "sac")?)),
        }
    }
}

/// A controller by name.
pub fn make_controller(name: &str) -> Result<Box<dyn Controller>> {
    Ok(match name {
        "expert" => Box::new(Expert::default()),
        "random" => Box::new(RandomController::new()),
        "push" => Box::new(PushOnly::default()),
        other => bail!("unknown controller '{other}' (expert, random, push)"),
    })
}

/// A fresh environment on the physics simulator.
pub fn make_env(params: &EnvParams, cases: &Arc<CaseSet>) -> Result<Env<PhysicsSim>> {
    let sim = PhysicsSim::new(physics::SimParams::default(), params)?;
    Ok(Env::new(params.clone(), cases.clone(), sim)?)
}

/// Episode `k` of case `case_index`: sides alternate, targets cycle, rotations are drawn
/// from the episode's seed.
pub fn episode_spec(
    params: &EnvParams,
    cases: &CaseSet,
    case_index: usize,
    k: usize,
    seed: u64,
) -> Result<EpisodeSpec> {
    let case = &cases.get(case_index).expect("index in range").case;
    let sides: Vec<_> = params
        .sides
        .iter()
        .copied()
        .filter(|s| case.insertion(*s).is_some())
        .collect();
    if sides.is_empty() {
        bail!(
            "case '{}' has no insertion point on the configured sides",
            case.name
        );
    }
    let targets = params.targets.indices()?;
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(seed);
    let tau = std::f64::consts::TAU;
    let (c, w): (f64, f64) = (rng.random_range(0.0..tau), rng.random_range(0.0..tau));
    let rot = params.random_initial_rotation;
    Ok(EpisodeSpec {
        case_index,
        side: sides[k % sides.len()],
        target_index: targets[(k / sides.len()) % targets.len()],
        catheter_rotation_rad: if rot { c } else { 0.0 },
        guidewire_rotation_rad: if rot { w } else { 0.0 },
        height_scale: 1.0,
        width_scale: 1.0,
    })
}

/// The seed of episode `k` of the case named `case`: the same whichever other cases are
/// evaluated alongside (FNV-1a of the name, then SplitMix).
pub fn episode_seed(seed: u64, case: &str, k: usize) -> u64 {
    let name = case.bytes().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ b as u64).wrapping_mul(0x0100_0000_01b3)
    });
    derive_seed(derive_seed(seed, name), k as u64)
}

/// Run `episodes` episodes per case with the controller of `source`, in parallel.
pub fn run_controller(
    source: &Source,
    params: &EnvParams,
    cases: &Arc<CaseSet>,
    episodes: usize,
    seed: u64,
    keep_logs: bool,
) -> Result<Vec<(usize, EpisodeMetrics, Option<EpisodeLog>)>> {
    source.make()?;
    let jobs: Vec<(usize, usize)> = (0..cases.len())
        .flat_map(|c| (0..episodes).map(move |k| (c, k)))
        .collect();
    jobs.par_iter()
        .map(|&(c, k)| {
            let ep_seed = episode_seed(seed, &cases.get(c).expect("index in range").case.name, k);
            let spec = episode_spec(params, cases, c, k, ep_seed)?;
            let mut env = make_env(params, cases)?;
            let mut ctrl = source.make()?;
            let log = run_episode(&mut env, ctrl.as_mut(), Some(spec), ep_seed)?;
            Ok((c, log.metrics.clone(), keep_logs.then_some(log)))
        })
        .collect()
}

/// Metrics overall and per case.
#[derive(Serialize)]
pub struct Report {
    /// The controller's name.
    pub controller: String,
    /// All episodes together.
    pub overall: MetricsSummary,
    /// Case name → metrics.
    pub per_case: BTreeMap<String, MetricsSummary>,
}

fn report(
    name: &str,
    cases: &CaseSet,
    runs: &[(usize, EpisodeMetrics, Option<EpisodeLog>)],
) -> Report {
    let all: Vec<EpisodeMetrics> = runs.iter().map(|r| r.1.clone()).collect();
    let mut per_case = BTreeMap::new();
    for c in 0..cases.len() {
        let m: Vec<EpisodeMetrics> = runs
            .iter()
            .filter(|r| r.0 == c)
            .map(|r| r.1.clone())
            .collect();
        per_case.insert(cases.get(c).unwrap().case.name.clone(), summarise(&m));
    }
    Report {
        controller: name.to_string(),
        overall: summarise(&all),
        per_case,
    }
}

fn print_table(r: &Report) {
    println!("controller: {}", r.controller);
    println!(
        "{:<10} {:>5} {:>8} {:>12} {:>11} {:>14} {:>9}",
        "case", "eps", "success", "time s", "path ratio", "mean F N", "max F N"
    );
    let row = |name: &str, m: &MetricsSummary| {
        let time = m
            .procedure_time_s
            .map(|t| format!("{t:.1} ± {:.1}", m.procedure_time_s_sd.unwrap_or(0.0)))
            .unwrap_or_else(|| "–".into());
        println!(
            "{:<10} {:>5} {:>7.1}% {:>12} {:>11} {:>14} {:>9.4}",
            name,
            m.episodes,
            100.0 * m.success_rate,
            time,
            format!("{:.2} ± {:.2}", m.path_ratio, m.path_ratio_sd),
            format!("{:.4} ± {:.4}", m.mean_tip_force_n, m.mean_tip_force_n_sd),
            m.max_tip_force_n
        );
    };
    for (name, m) in &r.per_case {
        row(name, m);
    }
    row("overall", &r.overall);
}

/// Run `endonav eval`.
pub fn run(args: Args) -> Result<ExitCode> {
    if args.episodes == 0 {
        bail!("--episodes must be ≥ 1");
    }
    let (main_source, run_params, seed) = match &args.checkpoint {
        Some(dir) => {
            let spec = crate::train::EnvSpec::load_near(dir)?;
            if spec.is_toy() {
                if !args.cases.is_empty() || args.config.is_some() || args.targets.is_some() {
                    bail!("--cases, --config and --targets apply to the navigation task; {} is a toy-task run", dir.display());
                }
                crate::train::eval_toy(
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
                Some(eval_params),
                args.seed.unwrap_or(config.eval_seed),
            )
        }
        None => (
            Source::Named(args.controller.clone()),
            None,
            args.seed.unwrap_or(0),
        ),
    };
    let params = env_params(
        args.config.as_ref(),
        &args.cases,
        args.targets.as_deref(),
        run_params.as_ref(),
    )?;
    let cases = Arc::new(CaseSet::load(&params.cases).context("loading cases")?);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(args.threads.unwrap_or(0))
        .build()?;
    let mut sources = vec![main_source];
    if args.baselines {
        for b in ["random", "push"] {
            if !sources.iter().any(|s| s.name() == b) {
                sources.push(Source::Named(b.to_string()));
            }
        }
    }
    let mut reports = Vec::new();
    for source in &sources {
        let name = source.name();
        let runs = pool.install(|| {
            run_controller(
                source,
                &params,
                &cases,
                args.episodes,
                seed,
                args.render.is_some(),
            )
        })?;
        if let Some(dir) = &args.render {
            let dir = dir.join(name);
            std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
            for (i, (_, _, log)) in runs.iter().enumerate() {
                if let Some(log) = log {
                    let case = &cases.get(log.reset.spec.case_index).unwrap().case;
                    let file = dir.join(format!(
                        "{}_{:03}_{}_t{}.png",
                        log.reset.case,
                        i % args.episodes,
                        log.reset.spec.side.letter(),
                        log.reset.spec.target_index
                    ));
                    let canvas =
                        env::episode_picture(&env::episode_case(case, log)?, &params, log, 900)?;
                    canvas
                        .save_png(&file)
                        .with_context(|| format!("writing {}", file.display()))?;
                }
            }
        }
        if let Some(path) = &args.episodes_out {
            use std::io::Write;
            let mut f = std::fs::OpenOptions::new()
                .create(true)
                .append(true)
                .open(path)
                .with_context(|| format!("opening {}", path.display()))?;
            for (i, (c, m, _)) in runs.iter().enumerate() {
                let ep_seed =
                    episode_seed(seed, &cases.get(*c).unwrap().case.name, i % args.episodes);
                let spec = episode_spec(&params, &cases, *c, i % args.episodes, ep_seed)?;
                let line = serde_json::json!({
                    "controller": name,
                    "case": cases.get(*c).unwrap().case.name,
                    "episode": i % args.episodes,
                    "spec": spec,
                    "metrics": m,
                });
                writeln!(f, "{line}").with_context(|| format!("writing {}", path.display()))?;
            }
        }
        reports.push(report(name, &cases, &runs));
    }
    if args.json {
        let mut main = serde_json::to_value(&reports[0])?;
        if reports.len() > 1 {
            let base: BTreeMap<String, &Report> = reports[1..]
                .iter()
                .map(|r| (r.controller.clone(), r))
                .collect();
            main["baselines"] = serde_json::to_value(base)?;
        }
        main["episodes_per_case"] = args.episodes.into();
        main["seed"] = seed.into();
        if let Some(dir) = &args.checkpoint {
            main["checkpoint"] = serde_json::to_value(dir)?;
        }
        main["env"] = serde_json::to_value(&params)?;
        println!("{}", serde_json::to_string_pretty(&main)?);
    } else {
        for r in &reports {
            print_table(r);
            println!();
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// The closing table of `endonav train`: the checkpoint's policy on its run's evaluation
/// episodes (as `endonav eval --checkpoint DIR` with the run's `eval_episodes`).
pub fn print_checkpoint_table(dir: &std::path::Path) -> Result<()> {
    let spec = crate::train::EnvSpec::load_near(dir)?;
    let (config, policy) = agent::load_policy(dir)?;
    if spec.is_toy() {
        return crate::train::eval_toy(dir, config.eval_episodes, None, None, false);
    }
    let (_, params) = spec.nav_params()?;
    let cases = Arc::new(CaseSet::load(&params.cases).context("loading cases")?);
    let per_case = config.eval_episodes.div_ceil(cases.len().max(1)).max(1);
    let source = Source::Policy(policy);
    let runs = run_controller(&source, &params, &cases, per_case, config.eval_seed, false)?;
    print_table(&report(source.name(), &cases, &runs));
    Ok(())
}
