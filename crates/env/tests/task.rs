//! The task end to end over `StubSim`: episodes whose every number is known in advance.
//!
//! The case is a hand-made left-side T junction: a straight ICA up the z axis (0 → 100 mm,
//! radius 2 mm), the M1 going +x from its top (40 mm), the A1 going −x (30 mm), and the
//! ophthalmic artery leaving the ICA at z = 60 mm toward −y (10 mm). The insertion point is
//! the standard one, 20 mm up the ICA; the ten targets are the paper's placement along the
//! M1, from a quarter of its length to its end (arc 10 mm … 40 mm). A full push advances a device 40 / 7.5 = 16/3 mm per step.

use std::sync::Arc;

use anatomy::{
    standard_insertion, Artery, Branch, BranchEnd, Case, Joint, Label, Provenance, Side, Target,
    TargetSet, VesselTree, CASE_FORMAT_VERSION, TARGETS_PER_SIDE,
};
use env::{
    run_episode, summarise, CaseSet, Controller, DemoWriter, Env, EnvError, EnvParams, EpisodeSpec,
    PushOnly, RandomController, RewardKind, RewardModel, StubParams, StubSim, TargetSubset,
    TruncationReason, VecEnv, WireLeadPush, OBS_GUIDEWIRE, OBS_PREV_ACTION, OBS_TARGET,
};
use glam::DVec3;
use rand::{RngExt, SeedableRng};

const STEP_MM: f64 = 16.0 / 3.0;
const TOP: DVec3 = DVec3::new(0.0, 0.0, 100.0);

fn line(a: DVec3, b: DVec3, n: usize) -> Vec<DVec3> {
    (0..=n).map(|i| a.lerp(b, i as f64 / n as f64)).collect()
}

/// Ten targets on the M1 from a quarter of its length to its end (10, 13.3, …, 40 mm): the
/// hand-computed rewards below are for these; `anatomy::standard_targets` (the target rule)
/// would start at 10.25 mm here.
fn quarter_targets(tree: &VesselTree) -> Vec<Target> {
    let m1 = tree.find_one(Artery::M1, Side::Left).unwrap();
    let b = &tree.branches[m1];
    let len = b.length_mm();
    (0..TARGETS_PER_SIDE)
        .map(|i| {
            let arc_mm = len * (0.25 + 0.75 * i as f64 / (TARGETS_PER_SIDE - 1) as f64);
            Target {
                side: Side::Left,
                set: TargetSet::Mca,
                point_mm: b.sample(arc_mm).0,
                branch: m1,
                arc_mm,
            }
        })
        .collect()
}

fn t_case() -> Case {
    let branch = |name: &str, artery, pts: Vec<DVec3>, r: f64| Branch {
        name: name.into(),
        label: Label::new(artery, Side::Left),
        radii_mm: vec![r; pts.len()],
        points_mm: pts,
        segments: Vec::new(),
    };
    let tree = VesselTree {
        branches: vec![
            branch("L ICA", Artery::Ica, line(DVec3::ZERO, TOP, 50), 2.0),
            branch(
                "L M1",
                Artery::M1,
                line(TOP, TOP + 40.0 * DVec3::X, 20),
                1.5,
            ),
            branch(
                "L A1",
                Artery::A1,
                line(TOP, TOP - 30.0 * DVec3::X, 15),
                1.5,
            ),
            branch(
                "L OphA",
                Artery::Ophthalmic,
                line(DVec3::new(0.0, 0.0, 60.0), DVec3::new(0.0, -10.0, 60.0), 5),
                1.0,
            ),
        ],
        joints: [(1, 50), (2, 50), (3, 30)]
            .map(|(b, p)| Joint {
                branch: b,
                end: BranchEnd::Start,
                host: 0,
                host_point: p,
            })
            .to_vec(),
    };
    Case {
        format_version: CASE_FORMAT_VERSION,
        name: "tjunction".into(),
        provenance: Provenance::default(),
        insertions: vec![standard_insertion(&tree, Side::Left).unwrap()],
        targets: quarter_targets(&tree),
        tree,
        wall_mesh: None,
    }
}

fn params() -> EnvParams {
    EnvParams {
        cases: vec!["tjunction".into()],
        sides: vec![Side::Left],
        random_initial_rotation: false,
        ..EnvParams::default()
    }
}

fn to_m1() -> Vec<DVec3> {
    vec![DVec3::new(0.0, 0.0, 20.0), TOP, TOP + 60.0 * DVec3::X]
}

fn to_a1() -> Vec<DVec3> {
    vec![DVec3::new(0.0, 0.0, 20.0), TOP, TOP - 60.0 * DVec3::X]
}

fn env_with(p: EnvParams, stub: StubParams) -> Env<StubSim> {
    let cases = Arc::new(CaseSet::from_cases(vec![t_case()]).unwrap());
    Env::new(p, cases, StubSim::new(stub)).unwrap()
}

fn stub(route: Vec<DVec3>) -> StubParams {
    StubParams {
        routes_mm: vec![route],
        ..StubParams::default()
    }
}

fn spec(target_index: usize) -> EpisodeSpec {
    EpisodeSpec {
        case_index: 0,
        side: Side::Left,
        target_index,
        catheter_rotation_rad: 0.0,
        guidewire_rotation_rad: 0.0,
        height_scale: 1.0,
        width_scale: 1.0,
    }
}

fn close(a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() < tol, "{a} vs {b}");
}

#[test]
fn pushing_along_the_route_reaches_target_0_in_16_steps_with_hand_computed_rewards() {
    let mut env = env_with(params(), stub(to_m1()));
    let (obs, info) = env.reset_to(spec(0)).unwrap();
    // Target 0 lies 10 mm along the M1: path 80 + 10 = 90 mm from the insertion point.
    close(info.initial_path_length_mm, 90.0, 1e-9);
    assert_eq!(info.target_mm, DVec3::new(10.0, 0.0, 100.0));
    // At reset the tip sits at the insertion point (observation origin); the target is
    // (10, 80) mm from it in the AP image, / 250 mm.
    assert_eq!(obs[OBS_GUIDEWIRE], 0.0);
    assert_eq!(obs[OBS_GUIDEWIRE + 1], 0.0);
    close(obs[OBS_TARGET] as f64, 10.0 / 250.0, 1e-7);
    close(obs[OBS_TARGET + 1] as f64, 80.0 / 250.0, 1e-7);

    let mut total = 0.0;
    for n in 1..=16 {
        let out = env.step(&[1.0, 0.0, 1.0, 0.0]).unwrap();
        total += out.reward;
        close(out.info.path_length_mm, 90.0 - n as f64 * STEP_MM, 1e-9);
        assert_eq!(out.obs[OBS_PREV_ACTION + 2], 1.0);
        assert!(!out.truncated);
        if n < 16 {
            // −0.005 + 0.001 · 16/3 per step.
            close(out.reward, -0.005 + 0.001 * STEP_MM, 1e-12);
            assert!(!out.terminated);
        } else {
            // Tip at 85.33 mm along the route: 4.67 mm from the target.
            assert!(out.terminated && out.info.success);
            close(out.info.distance_to_target_mm, 90.0 - 16.0 * STEP_MM, 1e-9);
            close(out.reward, -0.005 + 0.001 * STEP_MM + 1.0, 1e-12);
        }
    }
    close(total, -0.08 + 0.001 * 16.0 * STEP_MM + 1.0, 1e-12);
    let m = env.episode_metrics().unwrap().clone();
    assert!(m.success);
    assert_eq!(m.steps, 16);
    close(m.procedure_time_s.unwrap(), 16.0 / 7.5, 1e-12);
    assert_eq!(m.path_ratio, None);
    close(m.trajectory_length_mm, 16.0 * STEP_MM, 1e-9);
    close(m.episode_return, total, 1e-12);
    assert_eq!(m.max_tip_force_n, 0.0);
    assert!(!m.wrong_branch_entered);
    assert!(matches!(env.step(&[0.0; 4]), Err(EnvError::EpisodeOver)));
}

#[test]
fn entering_the_a1_flags_the_wrong_branch_and_its_end_truncates_with_a_force_penalty() {
    let p = EnvParams {
        reward: RewardKind::R4,
        force_threshold_n: 0.1,
        ..params()
    };
    let mut env = env_with(p, stub(to_a1()));
    env.reset_to(spec(0)).unwrap();
    let mut first_wrong = None;
    let mut last = None;
    for n in 1..=25 {
        let out = env.step(&[0.0, 0.0, 1.0, 0.0]).unwrap();
        if out.info.wrong_branch && first_wrong.is_none() {
            first_wrong = Some(n);
        }
        if out.done() {
            last = Some((n, out));
            break;
        }
    }
    // Step 16 puts the tip 5.33 mm into the A1 (≥ 3 mm margin); step 15 is at the terminus.
    assert_eq!(first_wrong, Some(16));
    let (n, out) = last.unwrap();
    // Step 21 puts the tip at 112 mm: 2 mm beyond the A1's end (arc 30 mm, dead-end margin 1 mm).
    assert_eq!(n, 21);
    assert!(out.truncated && !out.terminated);
    assert_eq!(
        out.info.truncation,
        Some(TruncationReason::VesselEnd {
            device: env::Device::Guidewire
        })
    );
    // Nearest centerline point is the A1's end: 30 mm back to the terminus + 10 mm to the target.
    close(out.info.path_length_mm, 40.0, 1e-9);
    // 2 mm past the end cap of a 1.5 mm tube: 0.5 mm outside, × 0.5 N/mm = 0.25 N.
    close(out.info.tip_force_n, 0.25, 1e-9);
    close(
        out.info.reward_terms.force_penalty,
        0.01 * (0.25 - 0.1),
        1e-12,
    );
    // The wire alone was pushed: it leads, and the lead's force is its force; the stub
    // resolves no catheter force.
    assert_eq!(out.info.leading_device, env::Device::Guidewire);
    assert_eq!(out.info.lead_tip_force_n, out.info.tip_force_n);
    assert_eq!(out.info.catheter_tip_force_n, 0.0);
    // Δpath: from 26.67 mm into the A1 (26.67 + 10 = 36.67 mm) to 40 mm.
    let prev_path = (20.0 * STEP_MM - 80.0) + 10.0;
    close(
        out.reward,
        -0.005 - 0.001 * (40.0 - prev_path) - 0.01 * (0.25 - 0.1),
        1e-12,
    );
    let m = env.episode_metrics().unwrap();
    assert!(m.wrong_branch_entered && !m.success);
    close(m.path_ratio.unwrap(), 1.0 - 40.0 / 90.0, 1e-12);
    close(m.max_tip_force_n, 0.25, 1e-9);
    close(m.max_lead_tip_force_n, 0.25, 1e-9);
    // Only the last step pressed the end cap (step 20 ends 1.33 mm short of it): one
    // penalised step of 0.0015, R1 summed apart from it.
    assert_eq!(m.force_penalised_steps, 1);
    close(m.force_penalty_sum, 0.0015, 1e-12);
    close(m.max_force_penalty, 0.0015, 1e-12);
    close(m.dense_return, m.episode_return + 0.0015, 1e-12);
    let s = summarise(std::slice::from_ref(m));
    close(s.force_penalised_step_share, 1.0 / 21.0, 1e-12);
    close(s.force_penalty_per_step, 0.0015 / 21.0, 1e-12);
    // progress term: 0.001 · (initial − final path length) / 21 steps
    close(
        s.progress_reward_per_step,
        0.001 * (m.initial_path_length_mm - 40.0) / 21.0,
        1e-12,
    );
}

#[test]
fn wire_lead_push_leads_with_the_wire_by_10_mm_then_pushes_both() {
    let mut env = env_with(params(), stub(to_m1()));
    env.reset_to(spec(9)).unwrap();
    let mut c = WireLeadPush::default();
    assert_eq!(c.name(), "wire-lead");
    let mut inserted = Vec::new();
    for _ in 0..4 {
        let a = c.act(&env.controller_input().unwrap());
        env.step(&a).unwrap();
        let s = env.snapshot().unwrap();
        inserted.push((s.catheter.inserted_mm, s.guidewire.inserted_mm));
    }
    // 16/3 mm, then the 4.67 mm that makes the lead exactly 10 mm, then both at full speed.
    close(inserted[0].0, 0.0, 1e-12);
    close(inserted[0].1, STEP_MM, 1e-12);
    close(inserted[1].0, 0.0, 1e-12);
    close(inserted[1].1, 10.0, 1e-12);
    close(inserted[2].0, STEP_MM, 1e-12);
    close(inserted[2].1, 10.0 + STEP_MM, 1e-12);
    close(inserted[3].0, 2.0 * STEP_MM, 1e-12);
    close(inserted[3].1, 10.0 + 2.0 * STEP_MM, 1e-12);
    // ... and it reaches the M1's farthest target on this straight route.
    let log = run_episode(&mut env, &mut c, Some(spec(9)), 0).unwrap();
    assert!(log.metrics.success);
}

#[test]
fn standing_still_truncates_at_max_steps_with_the_step_penalty_only() {
    let mut env = env_with(
        EnvParams {
            max_steps: 10,
            ..params()
        },
        stub(to_m1()),
    );
    env.reset_to(spec(4)).unwrap();
    let mut outs = Vec::new();
    for _ in 0..10 {
        outs.push(env.step(&[0.0; 4]).unwrap());
    }
    assert!(outs[..9].iter().all(|o| !o.done() && o.reward == -0.005));
    let last = outs.last().unwrap();
    assert!(last.truncated && !last.terminated);
    assert_eq!(last.info.truncation, Some(TruncationReason::MaxSteps));
    let m = env.episode_metrics().unwrap();
    close(m.episode_return, -0.05, 1e-12);
    close(m.path_ratio.unwrap(), 0.0, 1e-12);
}

#[test]
fn a_simulator_failure_truncates_and_is_counted_never_panics() {
    let mut env = env_with(
        params(),
        StubParams {
            fail_at_step: Some(3),
            ..stub(to_m1())
        },
    );
    env.reset_to(spec(0)).unwrap();
    env.step(&[0.0, 0.0, 1.0, 0.0]).unwrap();
    let before = env.step(&[0.0, 0.0, 1.0, 0.0]).unwrap();
    let out = env.step(&[0.0, 0.0, 1.0, 0.0]).unwrap();
    assert!(out.truncated && !out.terminated);
    assert_eq!(out.info.truncation, Some(TruncationReason::SimError));
    assert!(out.info.sim_error.as_deref().unwrap().contains("step 3"));
    // The state is held: no progress, the step penalty only.
    close(out.info.path_length_mm, before.info.path_length_mm, 1e-12);
    close(out.reward, -0.005, 1e-12);
    let s = summarise(&[env.episode_metrics().unwrap().clone()]);
    assert_eq!(s.sim_errors, 1);
}

#[test]
fn misuse_is_an_error() {
    let mut env = env_with(params(), stub(to_m1()));
    assert!(matches!(env.step(&[0.0; 4]), Err(EnvError::NotReset)));
    env.reset(Some(1)).unwrap();
    assert!(matches!(env.step(&[0.0; 3]), Err(EnvError::Action(_))));
    assert!(matches!(
        env.step(&[f64::NAN, 0.0, 0.0, 0.0]),
        Err(EnvError::Action(_))
    ));
    // A learned reward without a model.
    let mut env = env_with(
        EnvParams {
            reward: RewardKind::R3,
            ..params()
        },
        stub(to_m1()),
    );
    assert!(matches!(
        env.reset(Some(1)),
        Err(EnvError::MissingRewardModel("R3"))
    ));
    // A case set that is not the one the parameters name.
    let cases = Arc::new(CaseSet::from_cases(vec![t_case()]).unwrap());
    assert!(Env::new(
        EnvParams::default(),
        cases,
        StubSim::new(StubParams::default())
    )
    .is_err());
}

struct ConstantModel(f64);
impl RewardModel for ConstantModel {
    fn reward(&self, side: Side, obs: &[f32]) -> f64 {
        assert_eq!(side, Side::Left);
        assert_eq!(obs.len(), 30);
        self.0
    }
}

#[test]
fn learned_rewards_plug_in_through_the_hook() {
    for (kind, expect) in [
        (RewardKind::R2, 2.0),
        (RewardKind::R3, -0.005 + 0.001 * STEP_MM + 0.001 * 2.0),
        (RewardKind::R6, -0.005 + 0.001 * STEP_MM + 0.001 * 2.0),
    ] {
        let mut env = env_with(
            EnvParams {
                reward: kind,
                ..params()
            },
            stub(to_m1()),
        )
        .with_reward_model(Arc::new(ConstantModel(2.0)));
        env.reset_to(spec(9)).unwrap();
        let out = env.step(&[0.0, 0.0, 1.0, 0.0]).unwrap();
        close(out.reward, expect, 1e-12);
        assert_eq!(out.info.reward_terms.learned, Some(2.0));
    }
}

#[test]
fn reset_draws_are_reproducible_from_the_seed() {
    let p = EnvParams {
        random_initial_rotation: true,
        targets: TargetSubset::Experiment1Eval,
        ..params()
    };
    let mut a = env_with(p.clone(), stub(to_m1()));
    let mut b = env_with(p, stub(to_m1()));
    let (oa, ia) = a.reset(Some(99)).unwrap();
    let (ob, ib) = b.reset(Some(99)).unwrap();
    assert_eq!(oa, ob);
    assert_eq!(ia, ib);
    let mut targets = std::collections::BTreeSet::new();
    for s in 0..40 {
        let (_, i) = a.reset(Some(s)).unwrap();
        assert!(
            i.spec.target_index % 2 == 1,
            "experiment 1 eval targets are odd"
        );
        assert!((0.0..std::f64::consts::TAU).contains(&i.spec.guidewire_rotation_rad));
        targets.insert(i.spec.target_index);
    }
    assert_eq!(
        targets.len(),
        5,
        "40 draws should hit all five eval targets"
    );
}

#[test]
fn rollouts_round_trip_through_the_demonstration_format() {
    let mut env = env_with(params(), stub(to_m1()));
    let mut push = PushOnly::default();
    let log = run_episode(&mut env, &mut push, Some(spec(9)), 5).unwrap();
    assert!(log.metrics.success);
    assert_eq!(log.steps.len(), log.metrics.steps + 1);
    let dir = std::env::temp_dir().join(format!("endonav-env-rollout-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let mut w = DemoWriter::create(&dir, env.params()).unwrap();
    w.write_episode(log.meta(), &log.steps).unwrap();
    let mut random = RandomController::new();
    let log2 = run_episode(&mut env, &mut random, None, 6).unwrap();
    w.write_episode(log2.meta(), &log2.steps).unwrap();
    let d = env::read_demonstrations(&dir).unwrap();
    assert_eq!(d.episodes[0].steps, log.steps);
    assert_eq!(d.episodes[1].steps, log2.steps);
    assert_eq!(d.episodes[1].meta.controller, "random");
    assert_eq!(d.episodes[0].meta.metrics, log.metrics);
    // Observations in the file are the env's observations.
    assert_eq!(d.episodes[0].steps[3].obs.len(), 30);
    let _ = std::fs::remove_dir_all(&dir);
}

fn run_vec(threads: usize) -> Vec<env::VecStep> {
    let p = EnvParams {
        random_initial_rotation: true,
        max_steps: 30,
        ..params()
    };
    let envs = (0..5).map(|_| env_with(p.clone(), stub(to_m1()))).collect();
    let mut v = VecEnv::new(envs, threads).unwrap();
    v.reset(11).unwrap();
    let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
    let mut all = Vec::new();
    for _ in 0..80 {
        let actions: Vec<[f64; 4]> = (0..5)
            .map(|_| std::array::from_fn(|_| rng.random_range(-0.2..=1.0)))
            .collect();
        all.extend(v.step(&actions).unwrap());
    }
    all
}

#[test]
fn vectorised_stepping_is_identical_for_any_thread_count() {
    let one = run_vec(1);
    let three = run_vec(3);
    assert_eq!(one, three);
    assert!(
        one.iter().filter(|s| s.ended.is_some()).count() >= 5,
        "episodes should end and reset"
    );
}

#[test]
fn controllers_are_seeded() {
    let mut env = env_with(params(), stub(to_m1()));
    let mut a = RandomController::new();
    let la = run_episode(&mut env, &mut a, Some(spec(2)), 8).unwrap();
    let lb = run_episode(&mut env, &mut a, Some(spec(2)), 8).unwrap();
    let lc = run_episode(&mut env, &mut a, Some(spec(2)), 9).unwrap();
    assert_eq!(la.steps, lb.steps);
    assert_ne!(la.steps, lc.steps);
    assert_eq!(a.name(), "random");
}
