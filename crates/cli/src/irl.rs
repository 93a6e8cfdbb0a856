//! `endonav irl ...`: fit a reward network to demonstrations by maximum-entropy IRL
//! (`agent::irl::train`, docs/irl.md) and check what it learned.
//!
//! `irl train` reads a demonstration set (docs/demonstrations.md), rolls out the fixed
//! background sampler from every demonstration's own episode (`agent::irl::nav`), fits the
//! network with a progress bar and writes the run folder:
//!
//! ```text
//! OUT/model.json       the reward network (env::IrlRewardNet, what `irl_models` points at)
//! OUT/config.toml      the resolved trainer configuration (every field)
//! OUT/loss.csv         the loss curve, one row per `log_every` iterations
//! OUT/loss_curve.png   the same, drawn
//! ```
//!
//! `irl eval` rolls the sampler out from the episodes of a (held-out) set with a fresh seed
//! and prints the separation checks of docs/irl.md: stratified AUCs at equal distance to go
//! and the scale of R3's learned term next to R1's per-step terms.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use agent::irl::nav::{background_params, build_nav_data, separation, NavData, SeparationReport};
use agent::irl::{IrlConfig, IterStats};
use anatomy::Side;
use anyhow::{bail, Context, Result};
use clap::Subcommand;
use env::evaluation::make_env;
use env::{read_demonstrations, CaseSet, Demonstrations, IrlRewardNet};
use indicatif::{ProgressBar, ProgressStyle};

/// IRL subcommands.
#[derive(Subcommand, Debug)]
pub enum IrlCmd {
    /// Fit one side's reward network to a demonstration set (MaxEnt IRL).
    #[command(after_help = "Examples:\n  \
endonav demo record --out demos/\n  \
endonav irl train --demos demos/ --side right --out models/irl-right\n  \
endonav irl train --demos demos/ --side left --out models/irl-left --config configs/irl-paper.toml\n  \
endonav irl eval models/irl-right --demos demos-heldout/")]
    Train(TrainArgs),
    /// Separation checks of a trained reward network on a demonstration set (best a
    /// held-out one): AUCs at equal distance to go, and the scale of R3's learned term.
    Eval(EvalArgs),
}

/// Arguments of `endonav irl train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// The demonstration directory (`endonav demo record --out DIR`).
    #[arg(long)]
    pub demos: PathBuf,
    /// The side whose episodes the model learns from: `right` (RICA → RMCA) or `left`.
    #[arg(long, value_parser = parse_side)]
    pub side: Side,
    /// Run folder to create: model.json, config.toml, loss.csv, loss_curve.png.
    #[arg(long)]
    pub out: PathBuf,
    /// Trainer configuration (`IrlConfig` TOML). Default: the built-in defaults, which are
    /// the fast CPU preset configs/irl.toml; the paper's settings are configs/irl-paper.toml.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Override the configuration's iteration count.
    #[arg(long)]
    pub iterations: Option<u64>,
    /// Override the configuration's seed.
    #[arg(long)]
    pub seed: Option<u64>,
    /// Learn from unsuccessful episodes too (default: successful ones only).
    #[arg(long)]
    pub include_failures: bool,
    /// Threads for the background rollouts (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Replace an existing --out folder.
    #[arg(long)]
    pub force: bool,
}

/// Arguments of `endonav irl eval`.
#[derive(clap::Args, Debug)]
pub struct EvalArgs {
    /// The model: a run folder of `irl train` or a model.json.
    pub model: PathBuf,
    /// The demonstration directory to check on (best: episodes the model was not trained on).
    #[arg(long)]
    pub demos: PathBuf,
    /// The side to check (default: the model's).
    #[arg(long, value_parser = parse_side)]
    pub side: Option<Side>,
    /// Trainer configuration whose `[sampler]` makes the background rollouts. Default: the
    /// one saved in the model (its training sampler).
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// Seed of the background rollouts (different from training's 0 by default, so the
    /// rollouts are new ones).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Width of the distance-to-go bins within which states are compared, mm.
    #[arg(long, default_value_t = 5.0)]
    pub bin_mm: f64,
    /// Check unsuccessful episodes too.
    #[arg(long)]
    pub include_failures: bool,
    /// Threads for the background rollouts (default: all cores).
    #[arg(long)]
    pub threads: Option<usize>,
    /// Print the report as JSON instead of a table.
    #[arg(long)]
    pub json: bool,
}

/// `right` / `left` (or `r` / `l`, any case).
pub fn parse_side(s: &str) -> Result<Side, String> {
    match s.trim().to_lowercase().as_str() {
        "right" | "r" => Ok(Side::Right),
        "left" | "l" => Ok(Side::Left),
        _ => Err(format!("unknown side `{s}` (right or left)")),
    }
}

/// Run an irl subcommand.
pub fn run(cmd: IrlCmd) -> Result<ExitCode> {
    match cmd {
        IrlCmd::Train(a) => train(a),
        IrlCmd::Eval(a) => eval(a),
    }
}

fn threads(n: Option<usize>) -> usize {
    n.filter(|&n| n > 0).unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    })
}

fn bar(len: u64, unit: &str) -> ProgressBar {
    let b = ProgressBar::new(len);
    b.set_style(
        ProgressStyle::with_template(&format!(
            "{{elapsed_precise}} [{{bar:30}}] {{pos}}/{{len}} {unit} ({{eta}}) {{msg}}"
        ))
        .unwrap_or_else(|_| ProgressStyle::default_bar())
        .progress_chars("=> "),
    );
    b
}

/// The background rollouts of `side` from every selected episode of `d`, with a progress bar.
fn nav_data(
    d: &Demonstrations,
    dir: &Path,
    side: Side,
    include_failures: bool,
    config: &IrlConfig,
    seed: u64,
    threads: usize,
) -> Result<NavData> {
    let params = background_params(d);
    let cases = Arc::new(CaseSet::load(&params.cases).context("loading the set's cases")?);
    let b = bar(0, "rollouts");
    b.set_message("background sampler");
    let data = build_nav_data(
        d,
        side,
        include_failures,
        &config.sampler,
        seed,
        threads,
        &|| make_env(&params, &cases),
        &|done, total| {
            b.set_length(total as u64);
            b.set_position(done as u64);
        },
        &dir.display().to_string(),
    )
    .with_context(|| format!("building the IRL data from {}", dir.display()))?;
    b.finish_and_clear();
    Ok(data)
}

fn train(a: TrainArgs) -> Result<ExitCode> {
    let mut config = match &a.config {
        Some(p) => IrlConfig::from_toml_file(p)?,
        None => IrlConfig::default(),
    };
    if let Some(n) = a.iterations {
        config.iterations = n;
    }
    if let Some(s) = a.seed {
        config.seed = s;
    }
    config.validate(a.config.as_deref().unwrap_or(Path::new("<defaults>")))?;
    if a.out.exists() {
        if !a.force {
            bail!("{} exists: pass --force to replace it", a.out.display());
        }
        std::fs::remove_dir_all(&a.out).with_context(|| format!("removing {}", a.out.display()))?;
    }
    let d = read_demonstrations(&a.demos)?;
    let t0 = std::time::Instant::now();
    let nav = nav_data(
        &d,
        &a.demos,
        a.side,
        a.include_failures,
        &config,
        config.seed,
        threads(a.threads),
    )?;
    let (nd, nb, ns) = nav.counts();
    eprintln!(
        "{} side: {nd} demonstrations, {nb} background rollouts, {ns} states ({:.1} s)",
        side_name(a.side),
        t0.elapsed().as_secs_f64()
    );
    let data = nav.irl_data(config.sampler.mask_previous_action);

    let stop = Arc::new(AtomicBool::new(false));
    {
        let stop = stop.clone();
        ctrlc::set_handler(move || {
            if stop.swap(true, Ordering::SeqCst) {
                std::process::exit(130);
            }
            eprintln!("\nCtrl-C: stopping and saving the model so far (Ctrl-C again to abort)");
        })
        .context("installing the Ctrl-C handler")?;
    }
    let b = bar(config.iterations, "iterations");
    let mut last_line = std::time::Instant::now();
    let outcome = agent::irl::train(&data, &config, &mut |s: &IterStats| {
        b.set_position(s.iteration);
        let msg = format!(
            "| loss {:.4}, NLL {:.3}, r demo {:.3} / background {:.3}, ESS {:.1}",
            s.loss, s.nll, s.demo_reward, s.background_reward, s.ess
        );
        if b.is_hidden() && last_line.elapsed().as_secs() >= 60 {
            last_line = std::time::Instant::now();
            eprintln!("{}/{} iterations {msg}", s.iteration, config.iterations);
        }
        b.set_message(msg);
        !stop.load(Ordering::SeqCst)
    })?;
    b.finish_and_clear();

    std::fs::create_dir_all(&a.out).with_context(|| format!("creating {}", a.out.display()))?;
    outcome.net.save(a.out.join("model.json"))?;
    write_atomic(&a.out.join("config.toml"), &config.to_toml())?;
    write_atomic(&a.out.join("loss.csv"), &loss_csv(&outcome.history))?;
    let points: Vec<(f64, f64)> = outcome
        .history
        .iter()
        .map(|s| (s.iteration as f64, s.loss))
        .collect();
    let title = format!(
        "IRL reward, {} side: {}",
        side_name(a.side),
        a.out.display()
    );
    if let Err(e) = crate::curve::draw_loss(
        &points,
        &title,
        "contrastive loss (MaxEnt, per group)",
        &a.out.join("loss_curve.png"),
    ) {
        eprintln!("warning: loss curve not drawn: {e:#}");
    }
    let last = outcome.history.last();
    eprintln!(
        "{} iterations in {:.1} s ({:.1} iterations/s); final loss {}, NLL {}",
        outcome.iterations,
        outcome.seconds,
        outcome.iterations as f64 / outcome.seconds.max(1e-9),
        last.map_or("-".into(), |s| format!("{:.4}", s.loss)),
        last.map_or("-".into(), |s| format!("{:.3}", s.nll)),
    );
    let report = separation(&outcome.net, &nav, 5.0);
    println!("on the training episodes (not held out; `endonav irl eval` checks a held-out set):");
    print_report(&report);
    println!("wrote {}", a.out.join("model.json").display());
    Ok(if stop.load(Ordering::SeqCst) {
        ExitCode::from(130)
    } else {
        ExitCode::SUCCESS
    })
}

fn eval(a: EvalArgs) -> Result<ExitCode> {
    if !(a.bin_mm > 0.0 && a.bin_mm.is_finite()) {
        bail!("--bin-mm must be a positive number of millimetres");
    }
    let net = IrlRewardNet::load(&a.model)?;
    let Some(side) = a.side.or(net.side) else {
        bail!(
            "{} names no side: pass --side right or --side left",
            a.model.display()
        );
    };
    let config = match &a.config {
        Some(p) => IrlConfig::from_toml_file(p)?,
        None if net.info.config.is_empty() => IrlConfig::default(),
        None => IrlConfig::from_toml_str(&net.info.config, &a.model)
            .context("the trainer configuration saved in the model")?,
    };
    let d = read_demonstrations(&a.demos)?;
    let nav = nav_data(
        &d,
        &a.demos,
        side,
        a.include_failures,
        &config,
        a.seed,
        threads(a.threads),
    )?;
    let report = separation(&net, &nav, a.bin_mm);
    if a.json {
        let (nd, nb, ns) = nav.counts();
        let v = serde_json::json!({
            "model": a.model.display().to_string(),
            "demos": a.demos.display().to_string(),
            "side": side_name(side),
            "seed": a.seed,
            "demonstrations": nd,
            "background": nb,
            "states": ns,
            "report": report,
        });
        println!("{}", serde_json::to_string_pretty(&v)?);
    } else {
        let (nd, nb, ns) = nav.counts();
        println!(
            "{} on {} ({} side): {nd} demonstrations, {nb} background rollouts (seed {}), {ns} states",
            a.model.display(),
            a.demos.display(),
            side_name(side),
            a.seed
        );
        print_report(&report);
    }
    Ok(ExitCode::SUCCESS)
}

fn side_name(s: Side) -> &'static str {
    match s {
        Side::Right => "right",
        Side::Left => "left",
    }
}

fn auc_line(name: &str, a: &agent::irl::nav::Auc) -> String {
    format!(
        "  {name:<34} {:>6}   ({} vs {} states, {:.0} pairs)",
        a.auc.map_or("n/a".into(), |v| format!("{v:.3}")),
        a.positives,
        a.negatives,
        a.pairs
    )
}

fn print_report(r: &SeparationReport) {
    println!(
        "separation at equal distance to go ({} mm bins; AUC 0.5 = none, 1 = complete):",
        r.bin_mm
    );
    println!(
        "{}",
        auc_line("on-route vs wrong-branch states", &r.route_vs_wrong_branch)
    );
    println!(
        "{}",
        auc_line("demonstration vs random states", &r.demo_vs_random)
    );
    println!(
        "{}",
        auc_line("demonstration vs push-only states", &r.demo_vs_push)
    );
    println!("mean r_θ per state, by source (share of episodes scoring below the demonstration):");
    for s in &r.per_source {
        let below = if s.below_demo_share.is_nan() {
            String::new()
        } else {
            format!(
                ", {:.0} % below the demonstration",
                100.0 * s.below_demo_share
            )
        };
        println!(
            "  {:<22} {:>8.4}   ({} trajectories, {} states{below})",
            s.source, s.mean_reward, s.trajectories, s.states
        );
    }
    println!(
        "R3's learned term 0.001·r_θ on demonstration states: mean {:.2e}, SD {:.2e}, mean |change| per step {:.2e}; R1's mean |per-step term| {:.2e}",
        r.learned_term_mean, r.learned_term_sd, r.learned_term_step_change, r.dense_term_mean_abs
    );
}

fn loss_csv(h: &[IterStats]) -> String {
    let mut s =
        String::from("iteration,loss,nll,demo_reward,background_reward,ess,demo_share,seconds\n");
    for p in h {
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{}\n",
            p.iteration,
            p.loss,
            p.nll,
            p.demo_reward,
            p.background_reward,
            p.ess,
            p.demo_share,
            p.seconds
        ));
    }
    s
}

fn write_atomic(path: &Path, text: &str) -> Result<()> {
    let tmp = path.with_extension("tmp");
    std::fs::write(&tmp, text).with_context(|| format!("writing {}", tmp.display()))?;
    std::fs::rename(&tmp, path).with_context(|| format!("writing {}", path.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sides_parse() {
        assert_eq!(parse_side("Right").unwrap(), Side::Right);
        assert_eq!(parse_side("l").unwrap(), Side::Left);
        assert!(parse_side("both").unwrap_err().contains("right or left"));
    }
}
