//! The `endonav` command-line tool: parses arguments, dispatches, prints errors.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod anatomy;
mod bench;
mod bench_draw;
mod bench_env;
mod bench_irl;
mod bench_learn;
mod bench_soak;
mod common;
mod curve;
mod demo;
mod eval;
mod experiment;
mod experiment_fig;
mod irl;
mod report;
mod run_lock;
mod serve;
mod simulate;
mod toy;
mod train;

/// endonav: train and evaluate agents that steer a micro-catheter and micro-guidewire
/// from the internal carotid artery to the middle cerebral artery.
#[derive(Parser, Debug)]
#[command(name = "endonav", version, about, propagate_version = true)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Vessel anatomy: built-in cases, generator, import/export, pictures.
    #[command(subcommand)]
    Anatomy(anatomy::AnatomyCmd),
    /// Run the device simulator on a case with scripted actions (or a pilot); write
    /// fluoroscopy-like frames and a GIF.
    Simulate(simulate::Args),
    /// Train a Soft Actor-Critic agent (navigation task on the device mechanics, or the toy
    /// task); progress bar, evaluations, checkpoints, --resume.
    Train(train::TrainArgs),
    /// Evaluate a controller (expert, random, push) or a trained checkpoint on the navigation
    /// task: the paper's metrics.
    Eval(eval::Args),
    /// Experiments: a grid of training runs (rewards × seeds) from one spec, and its report
    /// (the paper's tables, paired t-tests, ANOVA, learning curves against the baselines).
    #[command(subcommand)]
    Experiment(experiment::ExperimentCmd),
    /// Demonstrations: record with a controller, summarise a set.
    #[command(subcommand)]
    Demo(demo::DemoCmd),
    /// Learned rewards (R2, R3, R5, R6): fit a reward network to demonstrations by
    /// maximum-entropy IRL, and check what it learned.
    #[command(subcommand)]
    Irl(irl::IrlCmd),
    /// Benchmarks (figures for BENCHMARKS.md).
    #[command(subcommand)]
    Bench(BenchCmd),
    /// The browser viewer: watch controllers live, replay episodes, drive both devices by
    /// keyboard and record demonstrations (docs/viewer.md).
    Serve(serve::Args),
}

/// `endonav bench ...`: the simulator's benchmarks (bench.rs) and the learner's (bench_learn.rs).
#[derive(Subcommand, Debug)]
enum BenchCmd {
    #[command(flatten)]
    Sim(bench::BenchCmd),
    /// Gradient updates per second of the learner for the presets.
    Learn(bench_learn::LearnArgs),
    /// End-to-end exploration steps per second while training (worker and learner busy).
    Train(bench_learn::TrainArgs),
    /// The learned reward's costs: reward-network updates/s, reward queries/s, and the env
    /// step with an R3 model against R1.
    Irl(bench_irl::IrlArgs),
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Anatomy(cmd) => anatomy::run(cmd),
        Command::Simulate(args) => simulate::run(args),
        Command::Train(args) => train::run_train(args),
        Command::Eval(args) => eval::run(args),
        Command::Experiment(cmd) => experiment::run(cmd),
        Command::Demo(cmd) => demo::run(cmd),
        Command::Irl(cmd) => irl::run(cmd),
        Command::Serve(args) => serve::run(args),
        Command::Bench(BenchCmd::Sim(cmd)) => bench::run(cmd),
        Command::Bench(BenchCmd::Learn(args)) => bench_learn::run_learn(args),
        Command::Bench(BenchCmd::Train(args)) => bench_learn::run_train(args),
        Command::Bench(BenchCmd::Irl(args)) => bench_irl::run(args),
    }
}

/// `ENDONAV_EXIT_WITH_PARENT=<pid>` (set by `python -m endonav.ray` for its trainers): die
/// with the parent process, so a trainer never outlives the Ray worker that started it and
/// keeps writing a run folder that a retried trial is about to take over (Linux; elsewhere
/// the run folder's lock alone keeps the writers apart).
fn exit_with_parent() {
    let Some(parent) = std::env::var("ENDONAV_EXIT_WITH_PARENT")
        .ok()
        .and_then(|v| v.parse::<i32>().ok())
    else {
        return;
    };
    #[cfg(target_os = "linux")]
    // SAFETY: prctl(PR_SET_PDEATHSIG) takes a signal number and has no memory effects;
    // getppid cannot fail.
    unsafe {
        libc::prctl(libc::PR_SET_PDEATHSIG, libc::SIGKILL as libc::c_ulong);
        // The parent may have died before the prctl took effect.
        if libc::getppid() != parent {
            eprintln!("error: the parent process {parent} is gone (ENDONAV_EXIT_WITH_PARENT)");
            std::process::exit(1);
        }
    }
    #[cfg(not(target_os = "linux"))]
    let _ = parent;
}

fn main() -> ExitCode {
    #[cfg(unix)]
    // SAFETY: called once at start-up, before any thread exists; SIG_DFL is always valid.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    exit_with_parent();
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            for cause in err.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            if err.chain().any(|c| c.is::<run_lock::Locked>()) {
                return ExitCode::from(run_lock::LOCKED_EXIT);
            }
            ExitCode::FAILURE
        }
    }
}
