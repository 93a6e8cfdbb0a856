//! `endonav train` and `endonav eval`: Soft Actor-Critic runs and evaluation of checkpoints.
//!
//! For now the task is the toy point-reaching task (`agent::PointReach`): the real navigation
//! task (the `env` crate) is not in the workspace yet; `--env` will gain `nav` when it lands.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use agent::{
    EnvRole, Environment, EvalSummary, MeanSd, Outcome, PointReach, PointReachParams, SacConfig,
    Trainer,
};
use anatomy::render::{Canvas, Rgb};
use anyhow::{bail, Context, Result};
use indicatif::{ProgressBar, ProgressStyle};

/// Which task to train or evaluate on.
#[derive(clap::ValueEnum, Clone, Copy, Debug, PartialEq, Eq)]
pub enum EnvKind {
    /// The toy point-reaching task (2-D point, random goal, 4-D action). The real
    /// navigation task is not available yet (it arrives with the `env` crate).
    Toy,
}

fn make_env(kind: EnvKind) -> impl FnMut(EnvRole) -> Result<PointReach, agent::EnvError> {
    move |_role| match kind {
        EnvKind::Toy => Ok(PointReach::new(PointReachParams::default())),
    }
}

/// Arguments of `endonav train`.
#[derive(clap::Args, Debug)]
#[command(
    after_help = "NOTE: until the env crate lands, training runs on the toy point-reaching task \
(--env toy); the configs/*.toml presets apply unchanged.\n\
Examples:\n  endonav train --config configs/quick.toml --out runs/quick\n  endonav train --resume runs/quick"
)]
pub struct TrainArgs {
    /// Hyperparameters (TOML, see configs/: paper, cpu, quick, toy).
    #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
    pub config: Option<PathBuf>,
    /// Run folder to create: config.toml, metrics.csv, progress.csv, checkpoint/, best/,
    /// learning_curve.png.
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
    #[arg(long, value_enum, default_value_t = EnvKind::Toy)]
    pub env: EnvKind,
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
            eprintln!("\nCtrl-C: finishing the current phase, then writing a checkpoint (Ctrl-C again to abort)");
        })
        .context("installing the Ctrl-C handler")?;
    }
    let (mut trainer, dir) = match (&args.resume, &args.config, &args.out) {
        (Some(dir), _, _) => {
            let t = Trainer::resume(dir, make_env(args.env))
                .with_context(|| format!("resuming {}", dir.display()))?;
            eprintln!(
                "resuming {} at {} exploration steps",
                dir.display(),
                t.steps()
            );
            (t, dir.clone())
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
            (
                Trainer::new(&c, make_env(args.env), Some(out))?,
                out.clone(),
            )
        }
        _ => bail!("give --config and --out, or --resume"),
    };
    let total = trainer.config.total_steps;
    let bar = ProgressBar::new(total);
    bar.set_style(
        ProgressStyle::with_template(
            "{elapsed_precise} [{bar:30}] {pos}/{len} steps ({eta}) {msg}",
        )
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    bar.set_position(trainer.steps());
    let title = format!("{} (seed {})", dir.display(), trainer.config.seed);
    let outcome = trainer.run(&stop, &mut |p| {
        bar.set_position(p.steps);
        let eval = p
            .last_eval_success
            .map_or("-".into(), |s| format!("{:.0} %", s * 100.0));
        bar.set_message(format!(
            "| {} episodes, {:.0} steps/s, {:.1} updates/s, eval success {eval}",
            p.episodes, p.steps_per_s, p.updates_per_s
        ));
        if let Some(e) = &p.eval {
            bar.println(format!("eval at {} steps: {}", p.steps, summary_line(e)));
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
    /// Evaluation episodes; episode i starts from seed --seed + i.
    #[arg(long, default_value_t = 80)]
    pub episodes: usize,
    /// Seed of the first episode (default: the run's eval_seed, i.e. its evaluation episodes).
    #[arg(long)]
    pub seed: Option<u64>,
    /// Vasculatures to evaluate on (real task only; not available until the env crate lands).
    #[arg(long, value_delimiter = ',')]
    pub cases: Vec<String>,
    /// Print the report as JSON.
    #[arg(long)]
    pub json: bool,
    /// Write one picture per episode into this folder.
    #[arg(long)]
    pub render: Option<PathBuf>,
    /// The task.
    #[arg(long, value_enum, default_value_t = EnvKind::Toy)]
    pub env: EnvKind,
}

/// Run `endonav eval`.
pub fn run_eval(args: EvalArgs) -> Result<ExitCode> {
    if !args.cases.is_empty() {
        bail!("--cases needs the real navigation task, which is not available yet (the toy task has no vasculature)");
    }
    let (config, policy) = agent::load_policy(&args.checkpoint)?;
    let seed = args.seed.unwrap_or(config.eval_seed);
    let mut envs: Vec<PointReach> = (0..config.eval_envs())
        .map(|i| make_env(args.env)(EnvRole::Eval(i)))
        .collect::<Result<_, _>>()
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let results = agent::evaluate(&mut envs, &policy, args.episodes, seed)?;
    let summary = EvalSummary::of(&results);
    if let Some(dir) = &args.render {
        std::fs::create_dir_all(dir).with_context(|| format!("creating {}", dir.display()))?;
        for i in 0..args.episodes {
            render_toy_episode(
                &policy,
                seed + i as u64,
                &dir.join(format!("episode_{i:03}.png")),
            )?;
        }
    }
    if args.json {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!("{}: {}", args.checkpoint.display(), summary_line(&summary));
        println!("  mean return {}", ms(&summary.ret, ""));
    }
    Ok(ExitCode::SUCCESS)
}

/// The toy episode's path (blue), start (grey) and goal disc (green), 400 × 400 px.
fn render_toy_episode(policy: &agent::PolicySnapshot, seed: u64, out: &Path) -> Result<()> {
    let params = PointReachParams::default();
    let mut env = PointReach::new(params.clone());
    let mut obs = env.reset(seed).map_err(|e| anyhow::anyhow!("{e}"))?;
    let goal = [obs[2], obs[3]];
    let mut path = vec![[obs[0], obs[1]]];
    let mut state = policy.zero_state();
    loop {
        let a = policy.act(&obs, &mut state, None);
        let s = env.step(&a).map_err(|e| anyhow::anyhow!("{e}"))?;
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
