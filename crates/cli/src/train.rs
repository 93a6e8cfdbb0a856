//! `endonav train` and `endonav eval`: Soft Actor-Critic runs and evaluation of checkpoints.
//!
//! Tasks (`--env`): the toy point-reaching task (`agent::PointReach`), its memory variant,
//! and the navigation task of the `env` crate with its kinematic stub simulator
//! (`nav-stub`, an end-to-end check: the guidewire slides along the route to one target).
//! Training on the navigation task with the device mechanics (`env`'s physics simulator)
//! is not wired in yet: that simulator adapter has not landed.
//!
//! The task a run uses is saved as `env.toml` in its folder, so `--resume` and `eval`
//! rebuild the same environments.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use agent::{
    EnvRole, Environment, EvalSummary, MeanSd, NavEnv, Outcome, PointReach, PointReachParams,
    PolicySnapshot, SacConfig, Trainer,
};
use anatomy::render::{Canvas, Rgb};
use anatomy::Side;
use anyhow::{anyhow, bail, Context, Result};
use env::{CaseSet, EnvParams, RewardKind, StubParams, StubSim, TargetSubset};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

/// Which task to train or evaluate on.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvKind {
    /// The toy point-reaching task (2-D point, random goal, 4-D action).
    Toy,
    /// The toy task with the goal shown only in the first observation: solving it needs
    /// the LSTM's memory (and windows that reach back to the episode start).
    ToyMemory,
    /// The navigation task (env crate: observations, reward, metrics) on --case, right side,
    /// target 0, with the kinematic stub simulator (no mechanics): an end-to-end check of
    /// the pipeline, not the paper's experiment.
    NavStub,
}

/// The task of a run, saved as `env.toml` in its folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvSpec {
    /// Which task.
    pub kind: EnvKind,
    /// The navigation task's definition (nav-* kinds only).
    pub nav: Option<EnvParams>,
}

impl EnvSpec {
    fn new(kind: EnvKind, case: &str, reward: RewardKind) -> Self {
        let nav = (kind == EnvKind::NavStub).then(|| EnvParams {
            cases: vec![case.to_string()],
            sides: vec![Side::Right],
            targets: TargetSubset::Indices(vec![0]),
            reward,
            ..EnvParams::default()
        });
        Self { kind, nav }
    }

    fn toy_params(&self) -> PointReachParams {
        match self.kind {
            EnvKind::ToyMemory => PointReachParams {
                goal_visible_steps: Some(1),
                ..Default::default()
            },
            _ => PointReachParams::default(),
        }
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let p = dir.join("env.toml");
        let text = toml::to_string(self).context("serialising env.toml")?;
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    }

    /// `env.toml` from a run folder, or from the parent of a checkpoint folder; a run without
    /// one (older runs) is the toy task.
    fn load_near(path: &Path) -> Result<Self> {
        for dir in [Some(path), path.parent()].into_iter().flatten() {
            let p = dir.join("env.toml");
            if p.exists() {
                let text = std::fs::read_to_string(&p)
                    .with_context(|| format!("reading {}", p.display()))?;
                return toml::from_str(&text).with_context(|| format!("parsing {}", p.display()));
            }
        }
        Ok(Self::new(EnvKind::Toy, "", RewardKind::R1))
    }
}

fn toy_factory(spec: &EnvSpec) -> impl FnMut(EnvRole) -> Result<PointReach, agent::EnvError> {
    let params = spec.toy_params();
    move |_role| Ok(PointReach::new(params.clone()))
}

/// The stub navigation task: every environment's stub follows the route to the one target.
fn nav_stub_factory(
    spec: &EnvSpec,
) -> Result<impl FnMut(EnvRole) -> Result<NavEnv<StubSim>, agent::EnvError>> {
    let params = spec
        .nav
        .clone()
        .ok_or_else(|| anyhow!("env.toml: kind nav-stub needs a [nav] table"))?;
    let cases = Arc::new(CaseSet::load(&params.cases)?);
    let mut probe = env::Env::new(
        params.clone(),
        cases.clone(),
        StubSim::new(StubParams::default()),
    )?;
    probe.reset(Some(0))?;
    let route = probe
        .course()
        .map(|c| c.route_mm().to_vec())
        .ok_or_else(|| anyhow!("no route"))?;
    Ok(move |_role| {
        let stub = StubParams {
            routes_mm: vec![route.clone()],
            ..StubParams::default()
        };
        NavEnv::build(params.clone(), cases.clone(), StubSim::new(stub))
    })
}

/// Arguments of `endonav train`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "NOTE: the navigation task with device mechanics is not wired in yet (the env \
crate's physics simulator adapter has not landed); --env nav-stub runs the real task logic \
with a kinematic stub.\n\
Examples:\n  endonav train --config configs/quick.toml --out runs/quick\n  \
endonav train --config configs/quick.toml --out runs/stub --env nav-stub --case vasc01\n  \
endonav train --resume runs/quick"
)]
pub struct TrainArgs {
    /// Hyperparameters (TOML, see configs/: paper, cpu, quick, toy).
    #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
    pub config: Option<PathBuf>,
    /// Run folder to create: config.toml, env.toml, metrics.csv, progress.csv, checkpoint/,
    /// best/, learning_curve.png.
    #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
    pub out: Option<PathBuf>,
    /// Continue the run in this folder from its last checkpoint (same numbers as an
    /// uninterrupted run).
    #[arg(long)]
    pub resume: Option<PathBuf>,
    /// Override the config's seed.
    #[arg(long, conflicts_with = "resume")]
    pub seed: Option<u64>,
    /// Override the config's total exploration steps.
    #[arg(long, conflicts_with = "resume")]
    pub total_steps: Option<u64>,
    /// Replace an existing --out folder.
    #[arg(long)]
    pub force: bool,
    /// The task.
    #[arg(long, value_enum, default_value_t = EnvKind::Toy, conflicts_with = "resume")]
    pub env: EnvKind,
    /// Vasculature of the navigation task (built-in name or case JSON).
    #[arg(long, default_value = "vasc01", conflicts_with = "resume")]
    pub case: String,
    /// Reward of the navigation task (r1 … r6; r2, r3, r5, r6 need a reward model).
    #[arg(long, default_value = "r1", value_parser = parse_reward, conflicts_with = "resume")]
    pub reward: RewardKind,
}

fn parse_reward(s: &str) -> Result<RewardKind, String> {
    toml::Value::String(s.to_lowercase())
        .try_into()
        .map_err(|_| format!("unknown reward `{s}` (r1 … r6)"))
}

/// Run `endonav train`.
pub fn run_train(args: TrainArgs) -> Result<ExitCode> {
    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                eprintln!("\nsecond Ctrl-C: exiting without a checkpoint");
                std::process::exit(130);
            }
            eprintln!(
                "\nCtrl-C: finishing the current phase, then writing a checkpoint (Ctrl-C again to abort)"
            );
        })
        .context("installing the Ctrl-C handler")?;
    }
    match (&args.resume, &args.config, &args.out) {
        (Some(dir), _, _) => {
            let spec = EnvSpec::load_near(dir)?;
            match spec.kind {
                EnvKind::Toy | EnvKind::ToyMemory => resume_with(dir, toy_factory(&spec), &stop),
                EnvKind::NavStub => resume_with(dir, nav_stub_factory(&spec)?, &stop),
            }
        }
        (None, Some(config), Some(out)) => {
            let mut c = SacConfig::from_toml_file(config)?;
            if let Some(s) = args.seed {
                c.seed = s;
            }
            if let Some(n) = args.total_steps {
                c.total_steps = n;
            }
            if out.exists() {
                if !args.force {
                    bail!(
                        "{} exists: pass --force to replace it, or --resume {} to continue it",
                        out.display(),
                        out.display()
                    );
                }
                std::fs::remove_dir_all(out)
                    .with_context(|| format!("removing {}", out.display()))?;
            }
            let spec = EnvSpec::new(args.env, &args.case, args.reward);
            match spec.kind {
                EnvKind::Toy | EnvKind::ToyMemory => {
                    start_with(&c, &spec, out, toy_factory(&spec), &stop)
                }
                EnvKind::NavStub => start_with(&c, &spec, out, nav_stub_factory(&spec)?, &stop),
            }
        }
        _ => bail!("give --config and --out, or --resume"),
    }
}

fn start_with<E: Environment>(
    config: &SacConfig,
    spec: &EnvSpec,
    out: &Path,
    make: impl FnMut(EnvRole) -> Result<E, agent::EnvError>,
    stop: &AtomicBool,
) -> Result<ExitCode> {
    let trainer = Trainer::new(config, make, Some(out))?;
    spec.save(out)?;
    drive(trainer, out, stop)
}

fn resume_with<E: Environment>(
    dir: &Path,
    make: impl FnMut(EnvRole) -> Result<E, agent::EnvError>,
    stop: &AtomicBool,
) -> Result<ExitCode> {
    let t = Trainer::resume(dir, make).with_context(|| format!("resuming {}", dir.display()))?;
    eprintln!(
        "resuming {} at {} exploration steps",
        dir.display(),
        t.steps()
    );
    drive(t, dir, stop)
}

/// Runs the trainer with a progress bar; redraws the learning curve after each evaluation.
fn drive<E: Environment>(
    mut trainer: Trainer<E>,
    dir: &Path,
    stop: &AtomicBool,
) -> Result<ExitCode> {
    let bar = ProgressBar::new(trainer.config.total_steps);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} steps ({eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_position(trainer.steps());
    let title = format!("{} (seed {})", dir.display(), trainer.config.seed);
    let outcome = trainer.run(stop, &mut |p| {
        bar.set_position(p.steps);
        let eval = p
            .last_eval_success
            .map_or("-".into(), |s| format!("{:.0} %", s * 100.0));
        bar.set_message(format!(
            "| {} episodes, {:.0} steps/s, {:.1} updates/s, eval success {eval}",
            p.episodes, p.steps_per_s, p.updates_per_s
        ));
        if let Some(e) = &p.eval {
            let line = format!("eval at {} steps: {}", p.steps, summary_line(e));
            if bar.is_hidden() {
                eprintln!("{line}");
            } else {
                bar.println(line);
            }
            if let Ok(points) = crate::curve::read_success(&dir.join("metrics.csv")) {
                if let Err(err) =
                    crate::curve::draw(&points, &title, &dir.join("learning_curve.png"))
                {
                    bar.println(format!("warning: learning curve not drawn: {err:#}"));
                }
            }
        }
    })?;
    bar.finish();
    match outcome {
        Outcome::Finished => {
            eprintln!("finished: {}", dir.display());
            Ok(ExitCode::SUCCESS)
        }
        Outcome::Interrupted => {
            eprintln!(
                "interrupted at {} steps; checkpoint written. Continue with: endonav train --resume {}",
                trainer.steps(),
                dir.display()
            );
            Ok(ExitCode::from(130))
        }
    }
}

fn ms(m: &Option<MeanSd>, unit: &str) -> String {
    m.map_or("-".into(), |m| format!("{:.3} ± {:.3}{unit}", m.mean, m.sd))
}

fn summary_line(e: &EvalSummary) -> String {
    format!(
        "success {:.1} % of {}, procedure time {}, path ratio {}",
        e.success_rate * 100.0,
        e.episodes,
        ms(&e.procedure_time_s, " s"),
        ms(&e.path_ratio, "")
    )
}

/// Arguments of `endonav eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// A checkpoint folder: a run's best/ or checkpoint/, or the run folder itself.
    #[arg(long)]
    pub checkpoint: PathBuf,
    /// Evaluation episodes (per case for the navigation task); episode i starts from seed
    /// --seed + i.
    #[arg(long, default_value_t = 80)]
    pub episodes: usize,
    /// Seed of the first episode (default: the run's eval_seed, i.e. its evaluation episodes).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Vasculatures to evaluate on (navigation task; default: the run's own).
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Print the report as JSON (navigation task: the env's metrics summary per case and
    /// overall, the format the scripted expert reports).
    #[arg(long)]
    pub json: bool,
    /// Write one picture per episode into this folder.
    #[arg(long)]
    pub render: Option<PathBuf>,
}

/// Run `endonav eval`.
pub fn run_eval(args: EvalArgs) -> Result<ExitCode> {
    let (config, policy) = agent::load_policy(&args.checkpoint)?;
    let seed = args.seed.unwrap_or(config.eval_seed);
    let spec = EnvSpec::load_near(&args.checkpoint)?;
    match spec.kind {
        EnvKind::Toy | EnvKind::ToyMemory => {
            if !args.cases.is_empty() {
                bail!("--cases applies to the navigation task; this run used the toy task");
            }
            let mut envs: Vec<PointReach> = (0..config.eval_envs())
                .map(|i| toy_factory(&spec)(EnvRole::Eval(i)))
                .collect::<Result<_, _>>()
                .map_err(|e| anyhow!("{e}"))?;
            let results = agent::evaluate(&mut envs, &policy, args.episodes, seed)?;
            let summary = EvalSummary::of(&results);
            if let Some(dir) = &args.render {
                std::fs::create_dir_all(dir)
                    .with_context(|| format!("creating {}", dir.display()))?;
                for i in 0..args.episodes {
                    let out = dir.join(format!("episode_{i:03}.png"));
                    render_toy_episode(&policy, spec.toy_params(), seed + i as u64, &out)?;
                }
            }
            if args.json {
                println!("{}", serde_json::to_string_pretty(&summary)?);
            } else {
                println!("{}: {}", args.checkpoint.display(), summary_line(&summary));
                println!("  mean return {}", ms(&summary.ret, ""));
            }
        }
        EnvKind::NavStub => {
            if args.render.is_some() {
                bail!("--render is not available for the navigation task yet");
            }
            let base = spec
                .nav
                .clone()
                .ok_or_else(|| anyhow!("env.toml lacks [nav]"))?;
            let cases = if args.cases.is_empty() {
                base.cases.clone()
            } else {
                args.cases.clone()
            };
            let mut per_case = serde_json::Map::new();
            let mut all = Vec::new();
            for case in &cases {
                let case_spec = EnvSpec {
                    nav: Some(EnvParams {
                        cases: vec![case.clone()],
                        ..base.clone()
                    }),
                    ..spec.clone()
                };
                let mut make = nav_stub_factory(&case_spec)?;
                let mut env = make(EnvRole::Eval(0)).map_err(|e| anyhow!("{e}"))?;
                let metrics = nav_episodes(&mut env, &policy, args.episodes, seed)?;
                let summary = env::summarise(&metrics);
                if !args.json {
                    println!(
                        "{case}: success {:.1} % of {}, procedure time {} s, path ratio {:.3}, mean tip force {:.3} N",
                        summary.success_rate * 100.0,
                        summary.episodes,
                        summary.procedure_time_s.map_or("-".into(), |t| format!("{t:.2}")),
                        summary.path_ratio,
                        summary.mean_tip_force_n
                    );
                }
                per_case.insert(case.clone(), serde_json::to_value(&summary)?);
                all.extend(metrics);
            }
            let overall = env::summarise(&all);
            if args.json {
                let report = serde_json::json!({ "checkpoint": args.checkpoint, "cases": per_case, "overall": overall });
                println!("{}", serde_json::to_string_pretty(&report)?);
            } else {
                println!(
                    "overall: success {:.1} % of {}",
                    overall.success_rate * 100.0,
                    overall.episodes
                );
            }
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Deterministic-policy episodes on the navigation task, episode i from seed `seed + i`.
fn nav_episodes<S: env::Simulator>(
    env: &mut NavEnv<S>,
    policy: &PolicySnapshot,
    episodes: usize,
    seed: u64,
) -> Result<Vec<env::EpisodeMetrics>> {
    let mut out = Vec::with_capacity(episodes);
    for i in 0..episodes {
        let mut obs = env.reset(seed + i as u64).map_err(|e| anyhow!("{e}"))?;
        let mut state = policy.zero_state();
        loop {
            let a = policy.act(&obs, &mut state, None);
            let s = env.step(&a).map_err(|e| anyhow!("{e}"))?;
            obs = s.obs;
            if s.terminated || s.truncated {
                break;
            }
        }
        out.push(
            env.metrics()
                .cloned()
                .ok_or_else(|| anyhow!("episode {i} has no metrics"))?,
        );
    }
    Ok(out)
}

/// The toy episode's path (blue), start (grey) and goal disc (green), 400 × 400 px.
fn render_toy_episode(
    policy: &PolicySnapshot,
    params: PointReachParams,
    seed: u64,
    out: &Path,
) -> Result<()> {
    let mut env = PointReach::new(params.clone());
    let mut obs = env.reset(seed).map_err(|e| anyhow!("{e}"))?;
    let goal = [obs[2], obs[3]];
    let mut path = vec![[obs[0], obs[1]]];
    let mut state = policy.zero_state();
    loop {
        let a = policy.act(&obs, &mut state, None);
        let s = env.step(&a).map_err(|e| anyhow!("{e}"))?;
        path.push([s.obs[0], s.obs[1]]);
        obs = s.obs.clone();
        if s.done() {
            break;
        }
    }
    let size = 400.0;
    let px = |p: [f32; 2]| {
        [
            (f64::from(p[0]) + 1.0) * size / 2.0,
            (1.0 - f64::from(p[1])) * size / 2.0,
        ]
    };
    let mut c = Canvas::new(size as u32, size as u32, Rgb::WHITE)?;
    c.disc(
        px(goal),
        f64::from(params.goal_radius) * size / 2.0,
        Rgb::new(0.6, 0.85, 0.6),
    );
    let pts: Vec<[f64; 2]> = path.iter().map(|&p| px(p)).collect();
    c.polyline(&pts, 2.0, Rgb::new(0.1, 0.35, 0.78));
    c.disc(pts[0], 5.0, Rgb::grey(0.4));
    c.save_png(out)?;
    Ok(())
}
