//! `endonav train`: Soft Actor-Critic runs with a progress bar, evaluations, checkpoints,
//! `--resume`, and a closing evaluation table.
//!
//! Tasks (`--env`): the navigation task of the `env` crate on the device mechanics
//! (`env::Env<env::PhysicsSim>`, the default), and the toy point-reaching task
//! (`agent::PointReach`) with its memory variant, which learn in seconds.
//!
//! The task a run uses is saved as `env.toml` in its folder, so `--resume` and
//! `endonav eval --checkpoint` rebuild the same environments. The navigation task's
//! evaluations during training run exactly the episodes `endonav eval --checkpoint DIR`
//! runs by default (same specs and seeds, see [`ScheduledNav`]), so that command
//! reproduces `metrics.csv`'s figures.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use agent::{
    EnvRole, Environment, NavEnv, Outcome, PointReach, PointReachParams, PolicySnapshot, SacConfig,
    Step, Trainer,
};
use anatomy::render::{Canvas, Rgb};
use anyhow::{anyhow, bail, Context, Result};
use env::{
    CaseSet, EnvParams, EpisodeMetrics, MetricsSummary, PhysicsSim, RewardKind, TargetSubset,
};
use indicatif::{ProgressBar, ProgressStyle};
use serde::{Deserialize, Serialize};

/// Which task to train or evaluate on.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum EnvKind {
    /// The navigation task (env crate) on the device mechanics (physics crate).
    Nav,
    /// The toy point-reaching task (2-D point, random goal, 4-D action).
    Toy,
    /// The toy task with the goal shown only in the first observation: solving it needs
    /// the LSTM's memory (and windows that reach back to the episode start).
    ToyMemory,
}

/// Which targets a navigation run trains and evaluates on.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum TargetsArg {
    /// The paper's experiment 1: train on targets 0, 2, 4, 6, 8 of each side, evaluate on
    /// targets 1, 3, 5, 7, 9.
    Exp1,
    /// All ten targets per side, for training and evaluation (experiment 2).
    All,
}

/// The task of a run, saved as `env.toml` in its folder.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EnvSpec {
    /// Which task.
    pub kind: EnvKind,
    /// The navigation task of the training environments (`nav` only).
    pub nav: Option<EnvParams>,
    /// The navigation task of the evaluation environments (`nav` only).
    pub nav_eval: Option<EnvParams>,
}

impl EnvSpec {
    /// The task of `kind`; for `nav`, on `cases` with `targets` and `reward`.
    pub fn new(kind: EnvKind, cases: &[String], targets: TargetsArg, reward: RewardKind) -> Self {
        if kind != EnvKind::Nav {
            return Self {
                kind,
                nav: None,
                nav_eval: None,
            };
        }
        let (train, eval) = match targets {
            TargetsArg::Exp1 => (
                TargetSubset::Experiment1Train,
                TargetSubset::Experiment1Eval,
            ),
            TargetsArg::All => (TargetSubset::All, TargetSubset::All),
        };
        let base = EnvParams {
            cases: cases.to_vec(),
            reward,
            ..EnvParams::default()
        };
        Self {
            kind,
            nav: Some(EnvParams {
                targets: train,
                ..base.clone()
            }),
            nav_eval: Some(EnvParams {
                targets: eval,
                ..base
            }),
        }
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

    /// The training and evaluation task parameters of a navigation run.
    pub fn nav_params(&self) -> Result<(EnvParams, EnvParams)> {
        match (&self.nav, &self.nav_eval) {
            (Some(t), Some(e)) => {
                t.validate()?;
                e.validate()?;
                Ok((t.clone(), e.clone()))
            }
            _ => bail!("env.toml: kind nav needs [nav] and [nav_eval] tables"),
        }
    }

    fn save(&self, dir: &Path) -> Result<()> {
        let p = dir.join("env.toml");
        let text = toml::to_string(self).context("serialising env.toml")?;
        std::fs::write(&p, text).with_context(|| format!("writing {}", p.display()))
    }

    /// `env.toml` from a run folder, or from the parent of a checkpoint folder.
    pub fn load_near(path: &Path) -> Result<Self> {
        for dir in [Some(path), path.parent()].into_iter().flatten() {
            let p = dir.join("env.toml");
            if p.exists() {
                let text = std::fs::read_to_string(&p)
                    .with_context(|| format!("reading {}", p.display()))?;
                return toml::from_str(&text).with_context(|| format!("parsing {}", p.display()));
            }
        }
        bail!(
            "no env.toml in {} or its parent folder: is it a run folder or a checkpoint in one?",
            path.display()
        )
    }

    /// Whether this is a toy task.
    pub fn is_toy(&self) -> bool {
        self.kind != EnvKind::Nav
    }
}

fn toy_factory(spec: &EnvSpec) -> impl FnMut(EnvRole) -> Result<PointReach, agent::EnvError> {
    let params = spec.toy_params();
    move |_role| Ok(PointReach::new(params.clone()))
}

/// A navigation environment of a run: training environments draw their episodes from the
/// seed ([`env::Env::reset`]); evaluation environments run the fixed schedule of
/// `endonav eval` ([`ScheduledNav`]).
pub enum NavRunEnv {
    /// A training environment.
    Train(NavEnv<PhysicsSim>),
    /// An evaluation environment.
    Eval(ScheduledNav),
}

/// An evaluation environment whose episode `i` (reset with seed `base_seed + i`) is episode
/// `k = i / n_cases` of case `i % n_cases` of `endonav eval` with `--seed base_seed`
/// (`crate::eval::episode_spec`: sides alternate, targets cycle, rotations from the episode
/// seed).
pub struct ScheduledNav {
    env: NavEnv<PhysicsSim>,
    base_seed: u64,
}

impl Environment for NavRunEnv {
    fn obs_dim(&self) -> usize {
        env::OBS_LEN
    }
    fn action_dim(&self) -> usize {
        env::ACTION_LEN
    }
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, agent::EnvError> {
        match self {
            NavRunEnv::Train(e) => e.reset(seed),
            NavRunEnv::Eval(s) => {
                let i = seed.wrapping_sub(s.base_seed) as usize;
                let inner = s.env.inner_mut();
                let cases = inner.cases().clone();
                let n = cases.len().max(1);
                let (c, k) = (i % n, i / n);
                let name = &cases.get(c).ok_or("case index out of range")?.case.name;
                let ep_seed = crate::eval::episode_seed(s.base_seed, name, k);
                let spec = crate::eval::episode_spec(inner.params(), &cases, c, k, ep_seed)?;
                let (obs, _) = inner.reset_to(spec)?;
                Ok(obs.to_vec())
            }
        }
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, agent::EnvError> {
        match self {
            NavRunEnv::Train(e) => e.step(action),
            NavRunEnv::Eval(s) => s.env.step(action),
        }
    }
    fn episode_metrics(&self) -> EpisodeMetrics {
        match self {
            NavRunEnv::Train(e) => e.episode_metrics(),
            NavRunEnv::Eval(s) => s.env.episode_metrics(),
        }
    }
}

/// Environments of a navigation run (the cases are loaded once and shared).
pub fn nav_factory(
    spec: &EnvSpec,
    eval_seed: u64,
) -> Result<impl FnMut(EnvRole) -> Result<NavRunEnv, agent::EnvError>> {
    let (train, eval) = spec.nav_params()?;
    let train_cases = Arc::new(CaseSet::load(&train.cases).context("loading the cases")?);
    let eval_cases = if eval.cases == train.cases {
        train_cases.clone()
    } else {
        Arc::new(CaseSet::load(&eval.cases).context("loading the evaluation cases")?)
    };
    Ok(move |role| {
        let (p, cases) = match role {
            EnvRole::Train(_) => (&train, &train_cases),
            EnvRole::Eval(_) => (&eval, &eval_cases),
        };
        let sim = PhysicsSim::new(physics::SimParams::default(), p)?;
        let env = NavEnv::build(p.clone(), cases.clone(), sim)?;
        Ok(match role {
            EnvRole::Train(_) => NavRunEnv::Train(env),
            EnvRole::Eval(_) => NavRunEnv::Eval(ScheduledNav {
                env,
                base_seed: eval_seed,
            }),
        })
    })
}

/// Arguments of `endonav train`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
endonav train --config configs/quick.toml --out runs/quick\n  \
endonav train --config configs/cpu.toml --out runs/exp1-vasc01-r1 --cases vasc01 --targets exp1 --reward r1\n  \
endonav train --resume runs/exp1-vasc01-r1\n  \
endonav eval --checkpoint runs/exp1-vasc01-r1/best --json")]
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
    #[arg(long, value_enum, default_value_t = EnvKind::Nav, conflicts_with = "resume")]
    pub env: EnvKind,
    /// Vasculatures of the navigation task, comma-separated (built-in names or case JSON).
    #[arg(
        long,
        value_delimiter = ',',
        default_value = "vasc01",
        conflicts_with = "resume"
    )]
    pub cases: Vec<String>,
    /// Targets of the navigation task (exp1: train on the even, evaluate on the odd ones).
    #[arg(long, value_enum, default_value_t = TargetsArg::Exp1, conflicts_with = "resume")]
    pub targets: TargetsArg,
    /// Reward of the navigation task (r1 … r6; r2, r3, r5, r6 need a reward model).
    #[arg(long, default_value = "r1", value_parser = parse_reward, conflicts_with = "resume")]
    pub reward: RewardKind,
    /// Do not evaluate best/ at the end (the closing table).
    #[arg(long)]
    pub no_final_table: bool,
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
    let (dir, outcome) = match (&args.resume, &args.config, &args.out) {
        (Some(dir), _, _) => {
            let spec = EnvSpec::load_near(dir)?;
            let outcome = if spec.is_toy() {
                resume_with(dir, toy_factory(&spec), &stop)?
            } else {
                let config = agent::SacConfig::from_toml_file(&dir.join("config.toml"))?;
                resume_with(dir, nav_factory(&spec, config.eval_seed)?, &stop)?
            };
            (dir.clone(), outcome)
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
            let spec = EnvSpec::new(args.env, &args.cases, args.targets, args.reward);
            let outcome = if spec.is_toy() {
                start_with(&c, &spec, out, toy_factory(&spec), &stop)?
            } else {
                start_with(&c, &spec, out, nav_factory(&spec, c.eval_seed)?, &stop)?
            };
            (out.clone(), outcome)
        }
        _ => bail!("give --config and --out, or --resume"),
    };
    if outcome == Outcome::Interrupted {
        return Ok(ExitCode::from(130));
    }
    let best = dir.join("best");
    if !args.no_final_table && best.join("checkpoint.bin").exists() {
        eprintln!(
            "evaluating {} on the episodes of the run's evaluations:",
            best.display()
        );
        crate::eval::print_checkpoint_table(&best)?;
    }
    Ok(ExitCode::SUCCESS)
}

fn start_with<E: Environment>(
    config: &SacConfig,
    spec: &EnvSpec,
    out: &Path,
    make: impl FnMut(EnvRole) -> Result<E, agent::EnvError>,
    stop: &AtomicBool,
) -> Result<Outcome> {
    let trainer = Trainer::new(config, make, Some(out))?;
    spec.save(out)?;
    drive(trainer, out, stop)
}

fn resume_with<E: Environment>(
    dir: &Path,
    make: impl FnMut(EnvRole) -> Result<E, agent::EnvError>,
    stop: &AtomicBool,
) -> Result<Outcome> {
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
) -> Result<Outcome> {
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
    let mut last_line = std::time::Instant::now();
    let outcome = trainer.run(stop, &mut |p| {
        bar.set_position(p.steps);
        let eval = p
            .last_eval_success
            .map_or("-".into(), |s| format!("{:.0} %", s * 100.0));
        let recent = p
            .recent_success
            .map_or("-".into(), |s| format!("{:.0} %", s * 100.0));
        let msg = format!(
            "| {} episodes, {:.0} steps/s, {:.1} updates/s, eval success {eval}, last 100 training episodes {recent}",
            p.episodes, p.steps_per_s, p.updates_per_s
        );
        // Without a terminal (a log file), a plain progress line every minute.
        if bar.is_hidden() && last_line.elapsed().as_secs() >= 60 {
            last_line = std::time::Instant::now();
            eprintln!("{}/{} steps {msg}", p.steps, p.total_steps);
        }
        bar.set_message(msg);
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
        }
        Outcome::Interrupted => {
            eprintln!(
                "interrupted at {} steps; checkpoint written. Continue with: endonav train --resume {}",
                trainer.steps(),
                dir.display()
            );
        }
    }
    Ok(outcome)
}

fn summary_line(e: &MetricsSummary) -> String {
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

/// `endonav eval --checkpoint` of a toy-task run: the deterministic policy on `episodes`
/// episodes from seeds `seed`, `seed + 1`, …; prints a line or JSON (`overall`).
pub fn eval_toy(
    checkpoint: &Path,
    episodes: usize,
    seed: Option<u64>,
    render: Option<&Path>,
    json: bool,
) -> Result<()> {
    let (config, policy) = agent::load_policy(checkpoint)?;
    let seed = seed.unwrap_or(config.eval_seed);
    let spec = EnvSpec::load_near(checkpoint)?;
    let mut envs: Vec<PointReach> = (0..config.eval_envs())
        .map(|i| toy_factory(&spec)(EnvRole::Eval(i)))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow!("{e}"))?;
    let summary = env::summarise(&agent::evaluate(&mut envs, &policy, episodes, seed)?);
    if let Some(dir) = render {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for i in 0..episodes {
            let out = dir.join(format!("episode_{i:03}.png"));
            render_toy_episode(&policy, spec.toy_params(), seed + i as u64, &out)?;
        }
    }
    if json {
        let report = serde_json::json!({
            "controller": "sac",
            "checkpoint": checkpoint,
            "task": spec.kind,
            "overall": summary,
            "seed": seed,
        });
        println!("{}", serde_json::to_string_pretty(&report)?);
    } else {
        println!("{}: {}", checkpoint.display(), summary_line(&summary));
        println!(
            "  mean return {:.3} ± {:.3}",
            summary.episode_return, summary.episode_return_sd
        );
    }
    Ok(())
}
