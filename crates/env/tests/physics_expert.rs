//! The task on the real mechanics: the scripted expert navigates built-in cases through
//! `PhysicsSim`, the baselines do worse on the same episodes, and episodes replay bit for bit.
//!
//! The full ≥ 90 %-per-case check is `endonav eval --controller expert --json` (80 episodes
//! on each of the 12 built-in cases, about a minute on 2 cores); here a few episodes per case
//! keep CI fast while still failing if the physics or the expert regresses badly.

use std::sync::Arc;

use anatomy::Side;
use env::{
    run_episode, CaseSet, Controller, Env, EnvParams, EpisodeSpec, Expert, PhysicsSim, PushOnly,
    RandomController,
};

fn env_on(cases: &[&str]) -> Env<PhysicsSim> {
    let params = EnvParams {
        cases: cases.iter().map(|s| s.to_string()).collect(),
        ..EnvParams::default()
    };
    let set = Arc::new(CaseSet::load(&params.cases).unwrap());
    let sim = PhysicsSim::new(physics::SimParams::default(), &params).unwrap();
    Env::new(params, set, sim).unwrap()
}

fn spec(case_index: usize, k: usize) -> EpisodeSpec {
    EpisodeSpec {
        case_index,
        side: if k.is_multiple_of(2) {
            Side::Right
        } else {
            Side::Left
        },
        target_index: (3 * k + 1) % 10,
        catheter_rotation_rad: 0.4 * k as f64,
        guidewire_rotation_rad: 1.9 * k as f64,
        height_scale: 1.0,
        width_scale: 1.0,
    }
}

fn successes(env: &mut Env<PhysicsSim>, c: &mut dyn Controller, case: usize, n: usize) -> usize {
    (0..n)
        .filter(|&k| {
            let log = run_episode(env, c, Some(spec(case, k)), k as u64).unwrap();
            assert!(
                log.metrics.truncation != Some(env::TruncationReason::SimError),
                "simulator error in case {case} episode {k}"
            );
            log.metrics.success
        })
        .count()
}

#[test]
fn expert_reaches_mca_targets_on_the_real_mechanics() {
    let names = ["vasc01", "vasc04", "vasc08", "vasc11"];
    let mut env = env_on(&names);
    let mut expert = Expert::default();
    for (i, name) in names.iter().enumerate() {
        let ok = successes(&mut env, &mut expert, i, 4);
        assert!(ok >= 3, "expert reached only {ok}/4 targets in {name}");
    }
}

#[test]
fn baselines_do_worse_than_the_expert() {
    let mut env = env_on(&["vasc02"]);
    let expert = successes(&mut env, &mut Expert::default(), 0, 4);
    let push = successes(&mut env, &mut PushOnly::default(), 0, 4);
    let random = successes(&mut env, &mut RandomController::new(), 0, 4);
    assert!(expert >= 3, "expert {expert}/4");
    assert!(
        push < expert && random < expert,
        "push {push}, random {random}, expert {expert}"
    );
}

#[test]
fn physics_episodes_replay_bit_for_bit() {
    let mut a = env_on(&["vasc05"]);
    let mut b = env_on(&["vasc05"]);
    let la = run_episode(&mut a, &mut RandomController::new(), None, 17).unwrap();
    let lb = run_episode(&mut b, &mut RandomController::new(), None, 17).unwrap();
    assert_eq!(la.steps.len(), lb.steps.len());
    for (x, y) in la.steps.iter().zip(&lb.steps) {
        assert_eq!(x.guidewire_mm, y.guidewire_mm);
        assert_eq!(x.tip_force_n.to_bits(), y.tip_force_n.to_bits());
    }
    // Tip forces are finite, non-negative newtons; the max over a step bounds its end value.
    let snap = a.snapshot().unwrap();
    assert!(snap.tip_force_n >= 0.0 && snap.tip_force_max_n >= snap.tip_force_n);
}

/// Issue 12: R4–R6's default threshold is the paper's rule (just above the largest
/// demonstrated tip force) applied to the expert on these devices. Demonstrations recorded
/// here the way `endonav demo record` does must give a threshold at or below the default
/// (else the default is stale: recompute it, docs/demonstrations.md), and of its order (a
/// tenth of it at least: else the default no longer follows the devices' forces).
#[test]
fn default_force_threshold_follows_the_experts_demonstrated_forces() {
    let names = ["vasc01", "vasc03", "vasc07", "vasc09"];
    let mut env = env_on(&names);
    let dir = std::env::temp_dir().join(format!("endonav-threshold-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut w = env::DemoWriter::create(&dir, env.params()).unwrap();
    for i in 0..names.len() {
        for k in 0..2 {
            let log =
                run_episode(&mut env, &mut Expert::default(), Some(spec(i, k)), k as u64).unwrap();
            w.write_episode(log.meta(), &log.steps).unwrap();
        }
    }
    let d = env::read_demonstrations(&dir).unwrap();
    let rule = env::force_threshold_from_demonstrations(&d).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    let default = env::DEFAULT_FORCE_THRESHOLD_N;
    assert_eq!(EnvParams::default().force_threshold_n, default);
    assert!(
        rule <= default && rule >= 0.1 * default,
        "the rule gives {:.2} mN on 8 demonstrations, the default is {:.2} mN",
        1e3 * rule,
        1e3 * default
    );
}
