//! Checkpoint and resume: an interrupted run continued with `Trainer::resume` ends with the
//! same networks and metrics, bit for bit, as an uninterrupted run; and the parallel rollout
//! (worker beside the learner, environments over several threads) gives the same numbers as
//! the sequential one.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};

use agent::{load_policy, EnvRole, Outcome, PointReach, PointReachParams, SacConfig, Trainer};

fn tiny() -> SacConfig {
    SacConfig {
        seed: 7,
        total_steps: 1_200,
        n_envs: 2,
        phase_steps: 100,
        heatup_steps: 200,
        updates_per_step: 0.1,
        lstm_units: 8,
        hidden: vec![16],
        batch_size: 8,
        sequence_steps: 4,
        burn_in_steps: 2,
        eval_every_steps: 400,
        eval_episodes: 6,
        checkpoint_every_steps: 0,
        ..Default::default()
    }
}

fn make(_: EnvRole) -> Result<PointReach, agent::EnvError> {
    Ok(PointReach::new(PointReachParams::default()))
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-resume-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

/// metrics.csv without the wall-time column (index 2).
fn metrics(d: &Path) -> Vec<String> {
    std::fs::read_to_string(d.join("metrics.csv"))
        .unwrap()
        .lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| *i != 2)
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}

fn run(config: &SacConfig, d: &Path, stop_at: Option<u64>) -> Outcome {
    let mut t = Trainer::new(config, make, Some(d)).unwrap();
    let stop = AtomicBool::new(false);
    t.run(&stop, &mut |p| {
        if stop_at.is_some_and(|s| p.steps >= s) {
            stop.store(true, Ordering::SeqCst);
        }
    })
    .unwrap()
}

#[test]
fn resumed_run_matches_uninterrupted_run_bit_for_bit() {
    let config = tiny();
    let a = dir("a");
    assert_eq!(run(&config, &a, None), Outcome::Finished);

    let b = dir("b");
    // the flag is seen at the boundary after 500 steps; the run stops at the next one
    assert_eq!(run(&config, &b, Some(500)), Outcome::Interrupted);
    let stopped = load_policy(&b).unwrap().1;
    let mut t = Trainer::resume(&b, make).unwrap();
    assert!(t.steps() > 0 && t.steps() < config.total_steps);
    assert_eq!(
        t.run(&AtomicBool::new(false), &mut |_| {}).unwrap(),
        Outcome::Finished
    );

    let (pa, pb) = (load_policy(&a).unwrap().1, load_policy(&b).unwrap().1);
    assert_eq!(pa, pb, "final policies differ");
    assert_ne!(pa, stopped, "the resumed run did train");
    assert_eq!(metrics(&a), metrics(&b));
    assert_eq!(
        metrics(&a).len(),
        1 + 3,
        "header + evaluations at 400, 800, 1200"
    );
    let best_a = load_policy(&a.join("best")).unwrap().1;
    assert_eq!(best_a, load_policy(&b.join("best")).unwrap().1);
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn parallel_and_sequential_rollouts_give_identical_runs() {
    let mut config = tiny();
    config.total_steps = 700;
    config.n_envs = 3;
    let p = dir("par");
    let s = dir("seq");
    run(
        &SacConfig {
            parallel: true,
            ..config.clone()
        },
        &p,
        None,
    );
    config.parallel = false;
    run(&config, &s, None);
    assert_eq!(load_policy(&p).unwrap().1, load_policy(&s).unwrap().1);
    assert_eq!(metrics(&p), metrics(&s));
    for d in [p, s] {
        std::fs::remove_dir_all(d).unwrap();
    }
}

#[test]
fn resume_rejects_a_missing_or_corrupt_checkpoint() {
    let d = dir("bad");
    assert!(Trainer::resume(&d, make).is_err());
    std::fs::create_dir_all(d.join("checkpoint")).unwrap();
    std::fs::write(
        d.join("checkpoint").join("checkpoint.bin"),
        b"ENCKPT01 nonsense",
    )
    .unwrap();
    let err = Trainer::resume(&d, make).err().unwrap();
    assert!(err.to_string().contains("checkpoint"), "{err}");
    std::fs::remove_dir_all(d).unwrap();
}
