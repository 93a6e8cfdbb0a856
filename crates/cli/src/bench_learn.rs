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
    /// Threads of the learner's kernels (default: the preset's `learner_threads`).
    #[arg(long)]
    pub learner_threads: Option<usize>,
}

/// The 1-minute load average (Linux /proc/loadavg; `?` elsewhere).
pub fn load_average() -> String {
    std::fs::read_to_string("/proc/loadavg")
        .ok()
        .and_then(|s| s.split_whitespace().next().map(str::to_string))
        .unwrap_or_else(|| "?".into())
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
        "updates per second (burn-flex on one thread, the fused LSTM kernels on the preset's \
         learner_threads), obs_dim {}, action_dim 4; load {}",
        args.obs_dim,
        load_average()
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
                learner_threads: args.learner_threads.unwrap_or(base.learner_threads),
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
    /// Override the preset's update-to-data ratio (`updates_per_step`).
    #[arg(long)]
    pub updates_per_step: Option<f64>,
    /// Override the preset's batch size (sequences per update).
    #[arg(long)]
    pub batch_size: Option<usize>,
    /// Override the preset's trained steps per sequence.
    #[arg(long)]
    pub sequence_steps: Option<usize>,
    /// Override the preset's burn-in steps per sequence.
    #[arg(long)]
    pub burn_in_steps: Option<usize>,
    /// Override the preset's number of training environments.
    #[arg(long)]
    pub n_envs: Option<usize>,
    /// Override the preset's exploration steps per phase.
    #[arg(long)]
    pub phase_steps: Option<u64>,
    /// Override the preset's rollout threads.
    #[arg(long)]
    pub rollout_threads: Option<usize>,
    /// Override the preset's learner kernel threads.
    #[arg(long)]
    pub learner_threads: Option<usize>,
}

impl TrainArgs {
    /// The preset with this command's overrides, shortened for timing.
    fn config(&self) -> Result<SacConfig> {
        let mut c = preset(&self.preset)?;
        macro_rules! set {
            ($($field:ident),*) => {$(if let Some(v) = self.$field { c.$field = v; })*};
        }
        set!(
            updates_per_step,
            batch_size,
            sequence_steps,
            burn_in_steps,
            n_envs,
            phase_steps,
            rollout_threads,
            learner_threads
        );
        c.heatup_steps = c.heatup_steps.min(2_000);
        c.total_steps = c.heatup_steps + self.steps;
        c.eval_every_steps = 0;
        c.eval_episodes = 1;
        c.checkpoint_every_steps = 0;
        c.validate("bench train".as_ref())?;
        Ok(c)
    }
}

/// Run `endonav bench train`: end-to-end exploration steps per second with the rollout worker
/// and the learner both busy (on the toy task the simulator costs nothing, so that figure is
/// the learner's ceiling).
pub fn run_train(args: TrainArgs) -> Result<ExitCode> {
    let config = args.config()?;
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
            let make = agent::nav_factory(&spec, config.eval_seed)?;
            bench_train_with(&args, &config, make, "navigation task, vasc01, physics")
        }
        _ => {
            let make = |_: EnvRole| -> Result<PointReach, agent::EnvError> {
                Ok(PointReach::new(PointReachParams::default()))
            };
            bench_train_with(&args, &config, make, "toy task")
        }
    }
}

fn bench_train_with<E: agent::Environment>(
    args: &TrainArgs,
    config: &SacConfig,
    make: impl FnMut(EnvRole) -> Result<E, agent::EnvError>,
    task: &str,
) -> Result<ExitCode> {
    let mut trainer = Trainer::new(config, make, None)?;
    let mut mark: Option<(Instant, Option<f64>, agent::Progress)> = None;
    let mut last = agent::Progress::default();
    trainer.run(&AtomicBool::new(false), &mut |p| {
        if mark.is_none() && p.steps >= config.heatup_steps {
            mark = Some((Instant::now(), process_cpu_s(), p.clone()));
        }
        last = p.clone();
    })?;
    let Some((t0, cpu0, p0)) = mark else {
        bail!("no steps after heatup")
    };
    let dt = t0.elapsed().as_secs_f64();
    let process_cpu = cpu0.zip(process_cpu_s()).map(|(a, b)| b - a);
    let (steps, updates) = (last.steps - p0.steps, last.updates - p0.updates);
    let per_k = |s: f64| s * 1e3 / steps.max(1) as f64;
    let (t1, t0s) = (&last.times, &p0.times);
    let rollout_cpu = t1.rollout_cpu_s - t0s.rollout_cpu_s;
    let window = if config.whole_episodes {
        "whole episodes".to_string()
    } else {
        format!("{}+{}", config.burn_in_steps, config.sequence_steps)
    };
    println!(
        "bench train (preset {}, {task}; {:.3} updates/step, batch {} x {window}, {} envs, \
         phase {} steps, rollout threads {}, learner threads {}, parallel {}; load {}):",
        args.preset,
        config.updates_per_step,
        config.batch_size,
        config.n_envs,
        config.phase_steps,
        config.rollout_threads,
        config.learner_threads,
        config.parallel,
        load_average()
    );
    println!(
        "  {:.0} exploration steps/s, {:.1} updates/s after heatup ({steps} steps, {updates} \
         updates in {dt:.1} s, {} cores busy)",
        steps as f64 / dt,
        updates as f64 / dt,
        process_cpu.map_or("?".into(), |c| format!("{:.2}", c / dt)),
    );
    println!(
        "  per 1 000 steps, wall: rollout {:.2} s, learner {:.2} s, phase {:.2} s, boundaries \
         {:.2} s",
        per_k(t1.rollout_s - t0s.rollout_s),
        per_k(t1.learn_s - t0s.learn_s),
        per_k(t1.phase_s - t0s.phase_s),
        per_k(t1.boundary_s - t0s.boundary_s),
    );
    if let Some(cpu) = process_cpu.filter(|_| rollout_cpu > 0.0) {
        let learner_main = t1.learn_cpu_s - t0s.learn_cpu_s;
        let kernels = cpu - rollout_cpu - learner_main;
        // with two free cores: all the CPU work over two cores, and at least the learner's
        // own thread (its burn operations run there, one after the other)
        let ceiling = (2.0 * steps as f64 / cpu).min(steps as f64 / learner_main.max(1e-9));
        println!(
            "  per 1 000 steps, CPU: rollout {:.2} s, learner thread {:.2} s, its kernel threads \
             and the rest {:.2} s ({:.1} ms CPU per update); two free cores would allow at most \
             {ceiling:.0} steps/s",
            per_k(rollout_cpu),
            per_k(learner_main),
            per_k(kernels),
            (cpu - rollout_cpu) * 1e3 / updates.max(1) as f64,
        );
    }
    Ok(ExitCode::SUCCESS)
}
