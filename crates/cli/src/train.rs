//! `endonav train`: Soft Actor-Critic runs with a progress bar, evaluations, checkpoints,
//! `--resume`, and a closing evaluation table.
//!
//! Tasks (`--env`): the navigation task of the `env` crate on the device mechanics
//! (`env::Env<env::PhysicsSim>`, the default), and the toy point-reaching task
//! (`agent::PointReach`) with its memory variant, which learn in seconds.
//!
//! The task a run uses is saved as `env.toml` in its folder (`agent::EnvSpec`), so
//! `--resume` and `endonav eval --checkpoint` rebuild the same environments; what it ran on
//! (each case's geometry hash, the settings hash, the commit) as `provenance.toml`
//! (`agent::Provenance`), which both check before they run (`--allow-changed-provenance`
//! overrides). The navigation
//! task's evaluations during training run exactly the episodes `endonav eval --checkpoint
//! DIR` runs by default (same specs and seeds, `agent::ScheduledNav` on
//! `env::evaluation`'s schedule), so that command reproduces `metrics.csv`'s figures.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use agent::{
    nav_factory, toy_factory, EnvKind, EnvRole, EnvSpec, Environment, Outcome, SacConfig, Trainer,
};
use anyhow::{bail, Context, Result};
use env::RewardKind;
use indicatif::{ProgressBar, ProgressStyle};

use crate::common::{
    check_provenance, parse_env_kind, parse_reward, parse_targets, read_task, TargetsArg, COMMIT,
};
use crate::report::summary_line;

/// Arguments of `endonav train`.
#[derive(clap::Args, Debug)]
#[command(after_help = "Examples:\n  \
endonav train --config configs/quick.toml --out runs/quick\n  \
endonav train --config configs/cpu.toml --out runs/exp1-vasc01-r1 --cases vasc01 --targets exp1 --reward r1\n  \
endonav train --resume runs/exp1-vasc01-r1\n  \
endonav eval --checkpoint runs/exp1-vasc01-r1/best --json")]
pub struct TrainArgs {
    /// Learner file: the hyperparameters (`SacConfig` TOML, see configs/: paper, cpu, quick,
    /// toy). The task is `--task`.
    #[arg(long, required_unless_present = "resume", conflicts_with = "resume")]
    pub config: Option<PathBuf>,
    /// Run folder to create: config.toml, env.toml, provenance.toml, metrics.csv,
    /// progress.csv, checkpoint/, best/, learning_curve.png.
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
    /// The task: `nav` (the navigation task on the device mechanics), `toy` or
    /// `toy-memory` (the point-reaching test tasks).
    #[arg(long, default_value = "nav", value_parser = parse_env_kind, conflicts_with = "resume")]
    pub env: EnvKind,
    /// Task file of the navigation task (TOML with `EnvParams` fields: cases, targets,
    /// reward, … and a `[physics]` table; docs/task.md). `--cases`,
    /// `--targets` and `--reward` override it. Default: the built-in task defaults.
    #[arg(long, conflicts_with = "resume")]
    pub task: Option<PathBuf>,
    /// Vasculatures of the navigation task, comma-separated (built-in names or case JSON).
    /// Default: the task file's, or vasc01.
    #[arg(long, value_delimiter = ',', conflicts_with = "resume")]
    pub cases: Vec<String>,
    /// Targets of the navigation task: `exp1` (train on targets 0, 2, 4, 6, 8 of each side,
    /// evaluate on 1, 3, 5, 7, 9), `all`, `exp1-train`, `exp1-eval`, indices like
    /// `1,3,5`, or a beyond-paper target set `m2-superior`, `m2-inferior`, `aca` (train and
    /// evaluate on those). Default: the task file's targets for both, or exp1.
    #[arg(long, value_parser = parse_targets, conflicts_with = "resume")]
    pub targets: Option<TargetsArg>,
    /// Reward of the navigation task (r1 … r6; r2, r3, r5, r6 need a reward model).
    /// Default: the task file's, or r1.
    #[arg(long, value_parser = parse_reward, conflicts_with = "resume")]
    pub reward: Option<RewardKind>,
    /// Do not evaluate best/ at the end (the closing table).
    #[arg(long)]
    pub no_final_table: bool,
    /// With --resume: continue even if the run's cases (geometry) or task settings changed
    /// since it was made (its provenance.toml); otherwise that is an error naming them.
    #[arg(long, requires = "resume")]
    pub allow_changed_provenance: bool,
}

/// The task of a new run from `--env`, `--task`, `--cases`, `--targets` and `--reward`.
fn run_spec(args: &TrainArgs) -> Result<EnvSpec> {
    if args.env != EnvKind::Nav {
        if args.task.is_some()
            || !args.cases.is_empty()
            || args.targets.is_some()
            || args.reward.is_some()
        {
            bail!("--task, --cases, --targets and --reward apply to the navigation task (--env nav), not to --env {}", args.env.name());
        }
        return Ok(EnvSpec::toy(args.env));
    }
    let mut base = read_task(args.task.as_deref())?;
    if !args.cases.is_empty() {
        base.cases = crate::common::expand_case_names(&args.cases);
    } else if args.task.is_none() {
        base.cases = vec!["vasc01".into()];
    }
    if let Some(r) = args.reward {
        base.reward = r;
    }
    let (train, eval) = match (&args.targets, &args.task) {
        (Some(t), _) => t.train_and_eval(),
        (None, Some(_)) => (base.targets.clone(), base.targets.clone()),
        (None, None) => TargetsArg::Exp1.train_and_eval(),
    };
    let train = env::EnvParams {
        targets: train,
        ..base.clone()
    };
    let eval = env::EnvParams {
        targets: eval,
        ..base
    };
    train.validate()?;
    eval.validate()?;
    Ok(EnvSpec::nav(train, eval))
}

/// A flag set by the first Ctrl-C (the trainer then finishes its phase and writes a
/// checkpoint); a second Ctrl-C exits at once. Installed once per process.
pub fn stop_on_ctrl_c() -> Result<Arc<AtomicBool>> {
    let stop = Arc::new(AtomicBool::new(false));
    let flag = stop.clone();
    ctrlc::set_handler(move || {
        if flag.swap(true, Ordering::SeqCst) {
            eprintln!("\nsecond Ctrl-C: exiting without a checkpoint");
            std::process::exit(130);
        }
        eprintln!(
            "\nCtrl-C: finishing the current phase, then writing a checkpoint (Ctrl-C again to abort)"
        );
    })
    .context("installing the Ctrl-C handler")?;
    Ok(stop)
}

/// Run `endonav train`.
pub fn run_train(args: TrainArgs) -> Result<ExitCode> {
    let stop = stop_on_ctrl_c()?;
    // One writer per run folder, taken before the folder is read, replaced or staged.
    let _lock = match (&args.resume, &args.out) {
        (Some(dir), _) | (None, Some(dir)) => Some(crate::run_lock::RunLock::acquire(dir)?),
        _ => None,
    };
    let (dir, outcome) = match (&args.resume, &args.config, &args.out) {
        (Some(dir), _, _) => {
            let spec = EnvSpec::load_near(dir)?;
            check_provenance(
                dir,
                &spec,
                &agent::case_sources(&spec),
                true,
                args.allow_changed_provenance,
                "resume",
            )?;
            let outcome = if !dir.join("checkpoint").join("checkpoint.bin").exists() {
                // Stopped (or killed) before its first checkpoint: the folder holds its own
                // settings, and a fresh start from them is the same run (runs are seeded).
                let c = SacConfig::from_toml_file(&dir.join("config.toml"))?;
                eprintln!(
                    "{}: no checkpoint yet (the run stopped before its first one): starting it over from its own settings",
                    dir.display()
                );
                if spec.is_toy() {
                    start_with(&c, &spec, dir, toy_factory(&spec), &stop)?
                } else {
                    start_with(&c, &spec, dir, nav_factory(&spec, c.eval_seed)?, &stop)?
                }
            } else if spec.is_toy() {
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
            let spec = run_spec(&args)?;
            stage_run_folder(&c, &spec, out)?;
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
        crate::report::print_checkpoint_table(&best)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// Creates the run folder with its settings (`env.toml`, `provenance.toml`, `config.toml`) in one step: they
/// are written into `<out>.partial` and the folder is renamed to `out`, so a process killed
/// at any moment leaves either no folder or one that `--resume` can continue.
fn stage_run_folder(config: &SacConfig, spec: &EnvSpec, out: &Path) -> Result<()> {
    // Without a trailing separator, so that `runs/x/` stages in `runs/x.partial`.
    let out: PathBuf = out.components().collect();
    let mut staging = out.as_os_str().to_owned();
    staging.push(".partial");
    let staging = PathBuf::from(staging);
    if staging.exists() {
        std::fs::remove_dir_all(&staging)
            .with_context(|| format!("removing the stale {}", staging.display()))?;
    }
    std::fs::create_dir_all(&staging).with_context(|| format!("creating {}", staging.display()))?;
    spec.save(&staging)?;
    agent::Provenance::of(spec, COMMIT)?.save(&staging)?;
    let p = staging.join("config.toml");
    std::fs::write(&p, config.to_toml()).with_context(|| format!("writing {}", p.display()))?;
    std::fs::rename(&staging, &out)
        .with_context(|| format!("renaming {} to {}", staging.display(), out.display()))?;
    Ok(())
}

/// Starts a new run in `out` (its `config.toml`, `env.toml`, …) and drives it.
pub(crate) fn start_with<E: Environment>(
    config: &SacConfig,
    spec: &EnvSpec,
    out: &Path,
    make: impl FnMut(EnvRole) -> Result<E, agent::EnvError>,
    stop: &AtomicBool,
) -> Result<Outcome> {
    let trainer = Trainer::new(config, make, Some(out))?;
    spec.save(out)?;
    agent::Provenance::of(spec, COMMIT)?.save(out)?;
    drive(trainer, out, stop)
}

/// Resumes the run in `dir` from its checkpoint and drives it.
pub(crate) fn resume_with<E: Environment>(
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
