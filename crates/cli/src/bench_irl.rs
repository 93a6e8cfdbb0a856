//! `endonav bench irl`: the learned reward's costs (issue 14).
//!
//! Three figures:
//! 1. reward-network updates per second of `agent::irl::train` (one Adam step on a batch of
//!    groups per iteration) on synthetic data of the navigation task's shape: `--groups`
//!    groups of one demonstration of `--demo-steps` states and the CPU preset's 9 background
//!    rollouts of `--background-steps` states, 30-value observations;
//! 2. reward queries per second of the plain-array forward `env::IrlRewardNet::forward` (what
//!    `Env::step` calls once per step under R2, R3, R5, R6), on one thread;
//! 3. env steps per second on vasc01 with the expert acting, reward R1 against R3 with a
//!    reward model of the same shape on both sides, rounds interleaved; the slowdown
//!    (issue target: ≤ 10 %) also follows directly from 1 / queries/s against the step time.

use std::process::ExitCode;
use std::sync::Arc;
use std::time::Instant;

use agent::irl::{Group, IrlConfig, IrlData, Trajectory};
use anyhow::{bail, Context, Result};
use env::evaluation::{make_controller, make_env};
use env::{CaseSet, IrlRewardNet, RewardKind, OBS_LEN};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Arguments of `endonav bench irl`.
#[derive(clap::Args, Debug)]
pub struct IrlArgs {
    /// Trainer configuration (`IrlConfig` TOML); default: the CPU preset (configs/irl.toml).
    #[arg(long)]
    pub config: Option<std::path::PathBuf>,
    /// Timed training iterations.
    #[arg(long, default_value_t = 100)]
    pub iterations: u64,
    /// Groups (episodes) of the synthetic training data.
    #[arg(long, default_value_t = 20)]
    pub groups: usize,
    /// States per synthetic demonstration (the expert's ≈ 70–80 per episode).
    #[arg(long, default_value_t = 80)]
    pub demo_steps: usize,
    /// States per synthetic background rollout.
    #[arg(long, default_value_t = 150)]
    pub background_steps: usize,
    /// Timed reward queries.
    #[arg(long, default_value_t = 200_000)]
    pub queries: usize,
    /// Env steps per round and reward (R1, R3).
    #[arg(long, default_value_t = 1_000)]
    pub env_steps: usize,
    /// Interleaved rounds of the env measurement.
    #[arg(long, default_value_t = 3)]
    pub rounds: usize,
    /// Case of the env measurement.
    #[arg(long, default_value = "vasc01")]
    pub case: String,
}

/// Seconds of CPU the calling thread has run (Linux: `/proc/thread-self/schedstat`), or
/// `None` elsewhere: on a loaded machine the CPU time of a one-thread loop is its cost, the
/// wall clock also counts the time other processes held the core.
fn thread_cpu_s() -> Option<f64> {
    let text = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    let ns: u64 = text.split_whitespace().next()?.parse().ok()?;
    Some(ns as f64 * 1e-9)
}

fn cpu_since(t0: Option<f64>) -> Option<f64> {
    t0.zip(thread_cpu_s()).map(|(a, b)| b - a)
}

fn synthetic(a: &IrlArgs, config: &IrlConfig) -> IrlData {
    let mut rng = ChaCha8Rng::seed_from_u64(7);
    let mut traj = |len: usize| {
        let states: Vec<Vec<f32>> = (0..len)
            .map(|_| (0..OBS_LEN).map(|_| rng.random_range(-1.0..1.0)).collect())
            .collect();
        Trajectory::from_states(&states)
    };
    let s = &config.sampler;
    let per_group = s.random + s.push + s.perturbed_noise.len() * s.perturbed_per_noise;
    IrlData {
        dim: OBS_LEN,
        horizon: a.demo_steps.max(a.background_steps),
        input_mask: vec![true; OBS_LEN],
        groups: (0..a.groups)
            .map(|_| Group {
                demos: vec![traj(a.demo_steps)],
                background: (0..per_group).map(|_| traj(a.background_steps)).collect(),
            })
            .collect(),
        side: Some(anatomy::Side::Right),
        source: "synthetic (bench irl)".into(),
    }
}

/// Run `endonav bench irl`.
pub fn run(a: IrlArgs) -> Result<ExitCode> {
    if a.iterations == 0
        || a.groups == 0
        || a.demo_steps == 0
        || a.background_steps == 0
        || a.queries == 0
        || a.env_steps == 0
        || a.rounds == 0
    {
        bail!("every count must be ≥ 1");
    }
    let mut config = match &a.config {
        Some(p) => IrlConfig::from_toml_file(p)?,
        None => IrlConfig::default(),
    };
    config.iterations = a.iterations;
    config.log_every = a.iterations;
    let data = synthetic(&a, &config);
    let states: usize = data
        .groups
        .iter()
        .flat_map(|g| g.demos.iter().chain(&g.background))
        .map(|t| t.len)
        .sum();
    let batch_groups = if config.groups_per_batch == 0 {
        a.groups
    } else {
        config.groups_per_batch.min(a.groups)
    };
    let out = agent::irl::train(&data, &config, &mut |_| true)?;
    println!(
        "reward-network updates: {:.1} iterations/s ({} iterations in {:.2} s; hidden {:?}, {} of {} groups per batch, ≈ {} states per batch of {} in the data)",
        out.iterations as f64 / out.seconds,
        out.iterations,
        out.seconds,
        config.hidden,
        batch_groups,
        a.groups,
        states * batch_groups / a.groups,
        states
    );

    // Reward queries on one thread.
    let net = out.net;
    let mut rng = ChaCha8Rng::seed_from_u64(11);
    let obs: Vec<Vec<f32>> = (0..1024)
        .map(|_| (0..OBS_LEN).map(|_| rng.random_range(-1.0..1.0)).collect())
        .collect();
    let start = Instant::now();
    let cpu0 = thread_cpu_s();
    let mut sink = 0.0f32;
    for k in 0..a.queries {
        sink += net.forward(std::hint::black_box(&obs[k % obs.len()]));
    }
    let q_wall = start.elapsed().as_secs_f64();
    let q_secs = cpu_since(cpu0).unwrap_or(q_wall);
    std::hint::black_box(sink);
    let per_query_us = 1e6 * q_secs / a.queries as f64;
    println!(
        "reward queries (IrlRewardNet::forward, 1 thread): {:.0} queries per CPU second ({:.2} µs each; wall clock {:.0} queries/s)",
        a.queries as f64 / q_secs,
        per_query_us,
        a.queries as f64 / q_wall
    );

    // Env steps, R1 against R3 with the network above on both sides.
    let dir = std::env::temp_dir().join(format!("endonav-bench-irl-{}", std::process::id()));
    std::fs::create_dir_all(&dir).with_context(|| format!("creating {}", dir.display()))?;
    let model = dir.join("model.json");
    let mut left = net.clone();
    left.side = Some(anatomy::Side::Left);
    let model_left = dir.join("model-left.json");
    net.save(&model)?;
    left.save(&model_left)?;
    let p1 = env::EnvParams {
        cases: vec![a.case.clone()],
        ..env::EnvParams::default()
    };
    p1.validate()?;
    let cases = Arc::new(CaseSet::load(&p1.cases).context("loading the case")?);
    let mut p3 = p1.clone();
    p3.reward = RewardKind::R3;
    p3.irl_models = env::IrlModelPaths {
        right: Some(model.display().to_string()),
        left: Some(model_left.display().to_string()),
    };
    p3.validate()?;
    let _ = IrlRewardNet::load(&model)?;
    // Per reward: (steps per CPU second, steps per wall second) of each round.
    let mut rates = [Vec::new(), Vec::new()];
    let mut walls = [Vec::new(), Vec::new()];
    for round in 0..a.rounds {
        for (k, p) in [&p1, &p3].into_iter().enumerate() {
            let mut e = make_env(p, &cases)?;
            let mut ctrl = make_controller("expert")?;
            let mut episode = 0u64;
            e.reset(Some(env::derive_seed(round as u64, episode)))?;
            ctrl.reset(episode);
            let start = Instant::now();
            let cpu0 = thread_cpu_s();
            for _ in 0..a.env_steps {
                let action = {
                    let input = e.controller_input().context("environment not reset")?;
                    ctrl.act(&input)
                };
                let s = e.step(&action)?;
                if s.terminated || s.truncated {
                    episode += 1;
                    e.reset(Some(env::derive_seed(round as u64, episode)))?;
                    ctrl.reset(episode);
                }
            }
            let wall = start.elapsed().as_secs_f64();
            rates[k].push(a.env_steps as f64 / cpu_since(cpu0).unwrap_or(wall));
            walls[k].push(a.env_steps as f64 / wall);
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let (r1, r3) = (median(&mut rates[0]), median(&mut rates[1]));
    let (w1, w3) = (median(&mut walls[0]), median(&mut walls[1]));
    println!(
        "env steps per CPU second on {} (expert, 1 thread, median of {} rounds of {} steps): R1 {:.0}, R3 {:.0} → R3 is {:+.1} % slower (wall clock: R1 {:.0}, R3 {:.0} steps/s); the query alone is {:.2} % of an R1 step ({:.2} µs of {:.1} µs)",
        a.case,
        a.rounds,
        a.env_steps,
        r1,
        r3,
        100.0 * (r1 / r3 - 1.0),
        w1,
        w3,
        100.0 * per_query_us * r1 / 1e6,
        per_query_us,
        1e6 / r1
    );
    Ok(ExitCode::SUCCESS)
}
