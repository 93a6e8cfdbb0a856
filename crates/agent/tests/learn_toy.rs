//! Evidence that the learner learns: SAC with LSTM embedders solves the toy point-reaching
//! task (4-D action) to at least 95 % deterministic evaluation success.
//! Runs in well under a minute in release (`cargo test --release`); much slower in debug.

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use agent::{EnvRole, Outcome, PointReach, PointReachParams, SacConfig, Trainer};

#[test]
fn sac_learns_point_reaching_to_95_percent() {
    let config = SacConfig::from_toml_str(
        include_str!("../../../configs/toy.toml"),
        "configs/toy.toml".as_ref(),
    )
    .unwrap();
    let make = |_: EnvRole| -> Result<PointReach, agent::EnvError> {
        Ok(PointReach::new(PointReachParams::default()))
    };
    let t0 = Instant::now();
    let mut trainer = Trainer::new(&config, make, None).unwrap();
    let mut best = 0.0f64;
    let mut curve = Vec::new();
    let outcome = trainer
        .run(&AtomicBool::new(false), &mut |p| {
            if let Some(e) = &p.eval {
                best = best.max(e.success_rate);
                curve.push((p.steps, e.success_rate));
            }
        })
        .unwrap();
    assert_eq!(outcome, Outcome::Finished);
    eprintln!(
        "toy learning curve (steps, success): {curve:?}; {:.1} s",
        t0.elapsed().as_secs_f64()
    );
    assert!(
        best >= 0.95,
        "best evaluation success {best} < 0.95; curve {curve:?}"
    );
}

/// The LSTM carries memory: with the goal shown only in the first observation, training on
/// whole episodes (histories back to the episode start) solves the task, which no memoryless
/// policy can (measured: 90 % at 36k steps; short 4+4 windows stay below 30 %). About 40 s in
/// release, so not part of the default suite: `cargo test --release -- --ignored`.
#[test]
#[ignore]
fn lstm_remembers_a_goal_seen_once() {
    let text = "total_steps = 40_000\nn_envs = 4\nphase_steps = 400\nheatup_steps = 2_000\n\
                updates_per_step = 0.1\nlstm_units = 32\nhidden = [64, 64]\nbatch_size = 16\n\
                whole_episodes = true\nlr = 1e-3\nalpha_lr = 1e-3\neval_every_steps = 4_000\n\
                eval_episodes = 80\ncheckpoint_every_steps = 0\n";
    let config = SacConfig::from_toml_str(text, "memory.toml".as_ref()).unwrap();
    let make = |_: EnvRole| -> Result<PointReach, agent::EnvError> {
        Ok(PointReach::new(PointReachParams {
            goal_visible_steps: Some(1),
            ..Default::default()
        }))
    };
    let mut trainer = Trainer::new(&config, make, None).unwrap();
    let mut best = 0.0f64;
    trainer
        .run(&AtomicBool::new(false), &mut |p| {
            if let Some(e) = &p.eval {
                best = best.max(e.success_rate);
            }
        })
        .unwrap();
    assert!(best >= 0.8, "best evaluation success {best}");
}
