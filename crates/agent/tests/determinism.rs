//! A run's numbers depend on its configuration and task only, never on thread timing: two
//! runs of the same short configuration agree bit for bit — policies, `metrics.csv` and
//! `progress.csv` (wall-clock columns aside) — even when one of them runs its rollout and
//! learner on other thread counts, with environments that stall for random, clock-drawn
//! times and busy threads competing for the cores.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::Duration;

use agent::{
    load_policy, EnvRole, Environment, PointReach, PointReachParams, SacConfig, Step, Trainer,
};

fn config() -> SacConfig {
    SacConfig {
        seed: 11,
        total_steps: 1_000,
        n_envs: 3,
        phase_steps: 100,
        heatup_steps: 200,
        updates_per_step: 0.2,
        lstm_units: 8,
        hidden: vec![16],
        batch_size: 8,
        sequence_steps: 4,
        burn_in_steps: 2,
        eval_every_steps: 300,
        eval_episodes: 5,
        checkpoint_every_steps: 400,
        ..Default::default()
    }
}

/// The toy task with a stall of up to 200 µs before some steps, its length drawn from the
/// wall clock (not from any seed), so that threads finish their work in a different order
/// from run to run.
struct Jittery(PointReach);

fn stall() {
    let nanos = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| u64::from(d.subsec_nanos()));
    if nanos.is_multiple_of(3) {
        std::thread::sleep(Duration::from_micros(nanos % 200));
    }
}

impl Environment for Jittery {
    fn obs_dim(&self) -> usize {
        self.0.obs_dim()
    }
    fn action_dim(&self) -> usize {
        self.0.action_dim()
    }
    fn reset(&mut self, seed: u64) -> Result<Vec<f32>, agent::EnvError> {
        stall();
        self.0.reset(seed)
    }
    fn step(&mut self, action: &[f32]) -> Result<Step, agent::EnvError> {
        stall();
        self.0.step(action)
    }
    fn episode_metrics(&self) -> env::EpisodeMetrics {
        self.0.episode_metrics()
    }
}

fn make(_: EnvRole) -> Result<Jittery, agent::EnvError> {
    Ok(Jittery(PointReach::new(PointReachParams::default())))
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-determinism-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// A CSV file without its wall-clock column (`wall_s`).
fn without_wall(path: &Path) -> Vec<String> {
    let text = std::fs::read_to_string(path).unwrap();
    let wall = text
        .lines()
        .next()
        .unwrap()
        .split(',')
        .position(|h| h == "wall_s")
        .unwrap();
    text.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != wall)
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

fn train(config: &SacConfig, d: &Path) {
    let mut t = Trainer::new(config, make, Some(d)).unwrap();
    t.run(&AtomicBool::new(false), &mut |_| {}).unwrap();
}

#[test]
fn runs_agree_bit_for_bit_whatever_the_threads_and_the_load() {
    let base = config();
    let a = dir("a");
    train(&base, &a);

    // the same configuration on other thread counts, under load: busy threads on every core
    let busy = Arc::new(AtomicBool::new(true));
    let hogs: Vec<_> = (0..std::thread::available_parallelism().map_or(2, |n| n.get()))
        .map(|_| {
            let busy = busy.clone();
            std::thread::spawn(move || {
                let mut x = 0u64;
                while busy.load(Ordering::Relaxed) {
                    x = x.wrapping_mul(6364136223846793005).wrapping_add(1);
                    std::hint::black_box(x);
                }
            })
        })
        .collect();
    let b = dir("b");
    train(
        &SacConfig {
            rollout_threads: 3,
            learner_threads: 3,
            ..base.clone()
        },
        &b,
    );
    let c = dir("c");
    train(
        &SacConfig {
            parallel: false,
            learner_threads: 1,
            ..base.clone()
        },
        &c,
    );
    busy.store(false, Ordering::Relaxed);
    for h in hogs {
        h.join().unwrap();
    }

    for other in [&b, &c] {
        assert_eq!(
            load_policy(&a).unwrap().1,
            load_policy(other).unwrap().1,
            "final policies differ"
        );
        assert_eq!(
            load_policy(&a.join("best")).unwrap().1,
            load_policy(&other.join("best")).unwrap().1
        );
        for f in ["metrics.csv", "progress.csv"] {
            assert_eq!(
                without_wall(&a.join(f)),
                without_wall(&other.join(f)),
                "{f}"
            );
        }
    }
    // the run did learn and log (not a vacuous comparison)
    assert_eq!(without_wall(&a.join("metrics.csv")).len(), 1 + 4);
    assert!(without_wall(&a.join("progress.csv")).len() > 5);
    for d in [a, b, c] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
