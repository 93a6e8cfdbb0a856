//! The learner on the real navigation task (`env` crate) through the `NavEnv` adapter, with
//! the kinematic `StubSim` (the guidewire slides along the route to one target): the
//! interface works end to end, an interrupted run resumes bit for bit (the env rebuilds its
//! in-flight episodes from seeds and actions), and SAC learns to push to the target.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;

use agent::{load_policy, EnvRole, NavEnv, Outcome, SacConfig, Trainer};
use anatomy::Side;
use env::{CaseSet, EnvParams, StubParams, StubSim, TargetSubset};

/// vasc01, right side, target 0 only; the stub's route is the centerline path to it.
fn factory() -> impl FnMut(EnvRole) -> Result<NavEnv<StubSim>, agent::EnvError> {
    let params = EnvParams {
        cases: vec!["vasc01".into()],
        sides: vec![Side::Right],
        targets: TargetSubset::Indices(vec![0]),
        ..EnvParams::default()
    };
    let cases = Arc::new(CaseSet::load(&params.cases).unwrap());
    let mut probe = env::Env::new(
        params.clone(),
        cases.clone(),
        StubSim::new(StubParams::default()),
    )
    .unwrap();
    probe.reset(Some(0)).unwrap();
    let route = probe.course().unwrap().route_mm().to_vec();
    move |_| {
        let stub = StubParams {
            routes_mm: vec![route.clone()],
            ..StubParams::default()
        };
        NavEnv::build(params.clone(), cases.clone(), StubSim::new(stub))
    }
}

fn config() -> SacConfig {
    SacConfig {
        seed: 3,
        total_steps: 3_000,
        n_envs: 2,
        phase_steps: 100,
        heatup_steps: 400,
        updates_per_step: 0.5,
        lstm_units: 16,
        hidden: vec![64, 64],
        batch_size: 16,
        sequence_steps: 4,
        burn_in_steps: 4,
        lr: 1e-3,
        eval_every_steps: 1_000,
        eval_episodes: 4,
        checkpoint_every_steps: 0,
        ..Default::default()
    }
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-nav-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn sac_on_the_navigation_env_learns_to_push_and_resumes_exactly() {
    let c = config();
    let a = dir("a");
    let mut best = 0.0f64;
    let mut t = Trainer::new(&c, factory(), Some(&a)).unwrap();
    let out = t
        .run(&AtomicBool::new(false), &mut |p| {
            if let Some(e) = &p.eval {
                best = best.max(e.success_rate);
            }
        })
        .unwrap();
    assert_eq!(out, Outcome::Finished);
    assert!(best >= 0.75, "best evaluation success {best}");

    let b = dir("b");
    let stop = AtomicBool::new(false);
    let mut t = Trainer::new(&c, factory(), Some(&b)).unwrap();
    let out = t
        .run(&stop, &mut |p| {
            if p.steps >= 1_500 {
                stop.store(true, Ordering::SeqCst);
            }
        })
        .unwrap();
    assert_eq!(out, Outcome::Interrupted);
    let mut t = Trainer::resume(&b, factory()).unwrap();
    assert_eq!(
        t.run(&AtomicBool::new(false), &mut |_| {}).unwrap(),
        Outcome::Finished
    );
    assert_eq!(load_policy(&a).unwrap().1, load_policy(&b).unwrap().1);
    let strip = |d: &PathBuf| -> Vec<String> {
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
    };
    assert_eq!(strip(&a), strip(&b));
    // tip forces reach metrics.csv from the env's episode metrics
    let rows = strip(&a);
    let col = rows[0]
        .split(',')
        .position(|h| h == "mean_tip_force_n")
        .unwrap();
    assert!(rows[1].split(',').nth(col).is_some_and(|c| !c.is_empty()));
    for d in [a, b] {
        std::fs::remove_dir_all(d).unwrap();
    }
}
