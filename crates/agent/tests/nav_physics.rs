//! The learner on the navigation task with the device mechanics (`env::PhysicsSim`): a run
//! interrupted in the middle of its episodes resumes bit for bit (the physics rebuilds the
//! in-flight episodes from their seeds and actions), and the run's evaluation reports the
//! env's tip forces.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use agent::{load_policy, EnvRole, NavEnv, Outcome, SacConfig, Trainer};
use env::{CaseSet, EnvParams, PhysicsSim, TargetSubset};

/// vasc01, both sides, the experiment-1 training targets (evaluation on the others).
fn factory() -> impl FnMut(EnvRole) -> Result<NavEnv<PhysicsSim>, agent::EnvError> {
    let train = EnvParams {
        cases: vec!["vasc01".into()],
        targets: TargetSubset::Experiment1Train,
        ..EnvParams::default()
    };
    let eval = EnvParams {
        targets: TargetSubset::Experiment1Eval,
        ..train.clone()
    };
    let cases = Arc::new(CaseSet::load(&train.cases).unwrap());
    move |role| {
        let p = match role {
            EnvRole::Train(_) => &train,
            EnvRole::Eval(_) => &eval,
        };
        let sim = PhysicsSim::new(physics::SimParams::default(), p)?;
        NavEnv::build(p.clone(), cases.clone(), sim)
    }
}

fn config() -> SacConfig {
    SacConfig {
        seed: 5,
        total_steps: 600,
        n_envs: 2,
        phase_steps: 100,
        heatup_steps: 200,
        updates_per_step: 0.1,
        lstm_units: 8,
        hidden: vec![16],
        batch_size: 4,
        sequence_steps: 4,
        burn_in_steps: 2,
        eval_every_steps: 0,
        eval_episodes: 2,
        checkpoint_every_steps: 0,
        ..Default::default()
    }
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-phys-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn interrupted_run_on_the_mechanics_resumes_bit_for_bit() {
    let c = config();
    let a = dir("a");
    let mut t = Trainer::new(&c, factory(), Some(&a)).unwrap();
    assert_eq!(
        t.run(&AtomicBool::new(false), &mut |_| {}).unwrap(),
        Outcome::Finished
    );

    let b = dir("b");
    let stop = AtomicBool::new(false);
    let mut t = Trainer::new(&c, factory(), Some(&b)).unwrap();
    // The flag is seen at the boundary after the one that sets it: stopped at 300 steps over
    // 2 environments, both 150 steps into their first episodes (an episode lasts up to 200
    // steps) unless one already ended, so resuming replays them.
    let out = t
        .run(&stop, &mut |p| {
            if p.steps >= 200 {
                stop.store(true, Ordering::SeqCst);
            }
        })
        .unwrap();
    assert_eq!(out, Outcome::Interrupted);
    let mut t = Trainer::resume(&b, factory()).unwrap();
    assert_eq!(t.steps(), 300);
    assert_eq!(
        t.run(&AtomicBool::new(false), &mut |_| {}).unwrap(),
        Outcome::Finished
    );
    assert_eq!(load_policy(&a).unwrap().1, load_policy(&b).unwrap().1);
    let rows = |d: &PathBuf| -> Vec<Vec<String>> {
        std::fs::read_to_string(d.join("metrics.csv"))
            .unwrap()
            .lines()
            .map(|l| {
                l.split(',')
                    .enumerate()
                    .filter(|(i, _)| *i != 2) // wall time
                    .map(|(_, c)| c.to_string())
                    .collect()
            })
            .collect()
    };
    let (ra, rb) = (rows(&a), rows(&b));
    assert_eq!(ra, rb);
    assert_eq!(ra.len(), 2, "header and the final evaluation");
    // the env's tip forces reach metrics.csv
    let col = ra[0].iter().position(|h| h == "mean_tip_force_n").unwrap();
    let force: f64 = ra[1][col].parse().unwrap();
    assert!(force.is_finite() && force >= 0.0, "mean tip force {force}");
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
