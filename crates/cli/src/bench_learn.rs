//! `endonav bench learn` and `endonav bench train`: learner speed figures for BENCHMARKS.md.
//!
//! These are benchmarks, not tests: they print what they measure with the machine's load.

use std::process::ExitCode;
use std::sync::atomic::AtomicBool;
use std::time::Instant;

use agent::{
    Compute, EnvRole, Episode, Learner, PointReach, PointReachParams, Replay, SacConfig, Trainer,
};
use anyhow::{bail, Result};
use rand::{RngExt, SeedableRng};

/// The presets built into the binary (the files under configs/).
pub fn preset(name: &str) -> Result<SacConfig> {
    let text = match name {
        "cpu" => include_str!("../../../configs/cpu.toml"),
        "paper" => include_str!("../../../configs/paper.toml"),
        "quick" => include_str!("../../../configs/quick.toml"),
        "toy" => include_str!("../../../configs/toy.toml"),
        other => bail!("unknown preset `{other}` (cpu, paper, quick, toy)"),
    };
    let mut text = text.to_string();
    if !cfg!(feature = "gpu") {
        // a CPU-only build times the GPU preset on the CPU
        text = text.replace("compute = \"gpu\"", "compute = \"cpu\"");
    }
    Ok(SacConfig::from_toml_str(
        &text,
        format!("configs/{name}.toml").as_ref(),
    )?)
}

/// Arguments of `endonav bench learn`.
#[derive(clap::Args, Debug)]
pub struct LearnArgs {
    /// Presets to time (configs/<name>.toml, built into the binary).
    #[arg(long, value_delimiter = ',', default_value = "toy,cpu,paper")]
    pub presets: Vec<String>,
    /// Timed updates per preset (the paper preset on a CPU does at most 3).
    #[arg(long, default_value_t = 60)]
    pub updates: usize,
    /// Observation values per step (the navigation task's are about 30).
    #[arg(long, default_value_t = 30)]
    pub obs_dim: usize,
    /// Length of the synthetic episodes in the replay (steps).
    #[arg(long, default_value_t = 100)]
    pub episode_steps: usize,
    /// Also time each preset with burn's tensor-operation LSTM instead of the fused kernel.
    #[arg(long)]
    pub compare_burn_lstm: bool,
}

/// CPU seconds used by this process so far (Linux /proc; `None` elsewhere).
fn process_cpu_s() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = after.split_whitespace().collect();
    let ticks: f64 = f.get(11)?.parse::<f64>().ok()? + f.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// Run `endonav bench learn`.
pub fn run_learn(args: LearnArgs) -> Result<ExitCode> {
    println!(
        "updates per second, one learner thread (burn-flex), obs_dim {}, action_dim 4",
        args.obs_dim
    );
    println!(
        "{:<7} {:<6} {:>5} {:>14} {:>6} {:>9} {:>10} {:>10} {:>9}",
        "preset",
        "lstm",
        "units",
        "hidden",
        "batch",
        "window",
        "ms/update",
        "updates/s",
        "cpu ms/up"
    );
    for name in &args.presets {
        let base = preset(name)?;
        let variants: Vec<bool> = if args.compare_burn_lstm {
            vec![true, false]
        } else {
            vec![true]
        };
        for fused in variants {
            let config = SacConfig {
                fused_lstm: fused,
                ..base.clone()
            };
            let n = if config.lstm_units >= 256 && config.compute == Compute::Cpu {
                args.updates.min(3)
            } else {
                args.updates
            };
            let (ms, cpu_ms) = time_updates(&config, args.obs_dim, args.episode_steps, n)?;
            let window = if config.whole_episodes {
                format!("ep {}", args.episode_steps)
            } else {
                format!("{}+{}", config.burn_in_steps, config.sequence_steps)
            };
            let kind = match (config.compute, fused) {
                (Compute::Gpu, _) => "gpu",
                (Compute::Cpu, true) => "fused",
                (Compute::Cpu, false) => "burn",
            };
            println!(
                "{:<7} {:<6} {:>5} {:>14} {:>6} {:>9} {:>10.1} {:>10.1} {:>9}",
                name,
                kind,
                config.lstm_units,
                format!("{:?}", config.hidden),
                config.batch_size,
                window,
                ms,
                1e3 / ms,
                cpu_ms.map_or("-".into(), |c| format!("{c:.1}"))
            );
        }
    }
    Ok(ExitCode::SUCCESS)
}

/// Mean wall ms (and process CPU ms) per update after warm-up updates.
fn time_updates(
    config: &SacConfig,
    obs_dim: usize,
    episode_steps: usize,
    n: usize,
) -> Result<(f64, Option<f64>)> {
    let mut learner = Learner::new(config, obs_dim, 4)?;
    let mut replay = Replay::new(obs_dim, 4, 1000);
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0);
    for _ in 0..64 {
        let len = episode_steps;
        replay.push(Episode {
            obs: (0..(len + 1) * obs_dim)
                .map(|_| rng.random_range(-1.0..1.0))
                .collect(),
            actions: (0..len * 4).map(|_| rng.random_range(-1.0..1.0)).collect(),
            rewards: (0..len).map(|_| rng.random_range(-0.01..0.01)).collect(),
            terminated: false,
        })?;
    }
    for _ in 0..2 {
        learner.update(&replay, config.lr)?;
    }
    let cpu0 = process_cpu_s();
    let t = Instant::now();
    for _ in 0..n.max(1) {
        learner.update(&replay, config.lr)?;
    }
    let ms = t.elapsed().as_secs_f64() * 1e3 / n.max(1) as f64;
    let cpu = cpu0
        .zip(process_cpu_s())
        .map(|(a, b)| (b - a) * 1e3 / n.max(1) as f64);
    Ok((ms, cpu))
}

/// Arguments of `endonav bench train`.
#[derive(clap::Args, Debug)]
pub struct TrainArgs {
    /// Preset to run (configs/<name>.toml, built into the binary).
    #[arg(long, default_value = "cpu")]
    pub preset: String,
    /// Exploration steps to time after heatup.
    #[arg(long, default_value_t = 4_000)]
    pub steps: u64,
    /// The task: `nav` (vasc01, experiment-1 training targets, reward R1, device mechanics)
    /// or `toy` (no simulator cost: the learner's ceiling).
    #[arg(long, default_value = "nav", value_parser = crate::common::parse_env_kind)]
    pub task: agent::EnvKind,
}

/// Run `endonav bench train`: end-to-end exploration steps per second with the rollout worker
/// and the learner both busy (on the toy task the simulator costs nothing, so that figure is
/// the learner's ceiling).
pub fn run_train(args: TrainArgs) -> Result<ExitCode> {
    match args.task {
        agent::EnvKind::Nav => {
            let (train, eval) = crate::common::TargetsArg::Exp1.train_and_eval();
            let base = env::EnvParams {
                cases: vec!["vasc01".to_string()],
                reward: env::RewardKind::R1,
                ..env::EnvParams::default()
            };
            let spec = agent::EnvSpec::nav(
                env::EnvParams {
                    targets: train,
                    ..base.clone()
                },
                env::EnvParams {
                    targets: eval,
                    ..base
                },
            );
            let config = preset(&args.preset)?;
            let make = agent::nav_factory(&spec, config.eval_seed)?;
            bench_train_with(&args, make, "navigation task, vasc01, physics")
        }
        _ => {
            let make = |_: EnvRole| -> Result<PointReach, agent::EnvError> {
                Ok(PointReach::new(PointReachParams::default()))
            };
            bench_train_with(&args, make, "toy task")
        }
    }
}

fn bench_train_with<E: agent::Environment>(
    args: &TrainArgs,
    make: impl FnMut(EnvRole) -> Result<E, agent::EnvError>,
    task: &str,
) -> Result<ExitCode> {
    let mut config = preset(&args.preset)?;
    config.heatup_steps = config.heatup_steps.min(2_000);
    config.total_steps = config.heatup_steps + args.steps;
    config.eval_every_steps = 0;
    config.eval_episodes = 1;
    config.checkpoint_every_steps = 0;
    let mut trainer = Trainer::new(&config, make, None)?;
    let mut mark: Option<(Instant, u64, u64)> = None;
    let mut last = (0u64, 0u64);
    trainer.run(&AtomicBool::new(false), &mut |p| {
        if mark.is_none() && p.steps >= config.heatup_steps {
            mark = Some((Instant::now(), p.steps, p.updates));
        }
        last = (p.steps, p.updates);
    })?;
    let Some((t0, s0, u0)) = mark else {
        bail!("no steps after heatup")
    };
    let dt = t0.elapsed().as_secs_f64();
    println!(
        "bench train (preset {}, {task}, parallel {}, {} envs): {:.0} exploration steps/s, {:.1} updates/s after heatup",
        args.preset,
        config.parallel,
        config.n_envs,
        (last.0 - s0) as f64 / dt,
        (last.1 - u0) as f64 / dt
    );
    Ok(ExitCode::SUCCESS)
}
