//! The `endonav` command-line tool: parses arguments, dispatches, prints errors.

use std::process::ExitCode;

use clap::{Parser, Subcommand};

mod anatomy;
mod bench;
mod bench_env;
mod common;
mod demo;
mod eval;
mod simulate;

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
    /// Benchmarks (device simulator speed).
    #[command(subcommand)]
    Bench(bench::BenchCmd),
    /// Evaluate a controller (expert, random, push) on the navigation task: the paper's metrics.
    Eval(eval::Args),
    /// Demonstrations: record with a controller, summarise a set.
    #[command(subcommand)]
    Demo(demo::DemoCmd),
}

fn run(cli: Cli) -> anyhow::Result<ExitCode> {
    match cli.command {
        Command::Anatomy(cmd) => anatomy::run(cmd),
        Command::Simulate(args) => simulate::run(args),
        Command::Bench(cmd) => bench::run(cmd),
        Command::Eval(args) => eval::run(args),
        Command::Demo(cmd) => demo::run(cmd),
    }
}

fn main() -> ExitCode {
    #[cfg(unix)]
    // SAFETY: called once at start-up, before any thread exists; SIG_DFL is always valid.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
    let cli = Cli::parse();
    match run(cli) {
        Ok(code) => code,
        Err(err) => {
            eprintln!("error: {err}");
            for cause in err.chain().skip(1) {
                eprintln!("  caused by: {cause}");
            }
            ExitCode::FAILURE
        }
    }
}
