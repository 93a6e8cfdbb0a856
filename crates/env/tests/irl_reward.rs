//! R2, R3, R5 and R6 with a reward model loaded from a file (`irl_models` in the env
//! parameters), against hand-computed values, over `StubSim` on the hand-made left T junction
//! of `task.rs` (fixtures copied from there: a straight ICA up z, the M1 along +x and the A1
//! along −x from its top; a full push advances a device 16/3 mm per step).

use std::sync::Arc;

use anatomy::{
    standard_insertion, standard_targets, Artery, Branch, BranchEnd, Case, Joint, Label,
    Provenance, Side, VesselTree, CASE_FORMAT_VERSION,
};
use env::{
    CaseSet, DenseLayer, Env, EnvParams, EpisodeSpec, IrlModelInfo, IrlModelPaths, IrlRewardNet,
    RewardKind, StubParams, StubSim, IRL_MODEL_FORMAT, IRL_MODEL_VERSION, OBS_GUIDEWIRE, OBS_LEN,
};
use glam::DVec3;

const STEP_MM: f64 = 16.0 / 3.0;
const TOP: DVec3 = DVec3::new(0.0, 0.0, 100.0);

fn line(a: DVec3, b: DVec3, n: usize) -> Vec<DVec3> {
    (0..=n).map(|i| a.lerp(b, i as f64 / n as f64)).collect()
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
        targets: standard_targets(&tree, Side::Left),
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

/// A one-layer model over the guidewire tip (x', y'):
/// `r = 0.5·tanh(2·(x' − 0.1)·2 + (y' − 0)·1 − 0.1)`; every other input has weight 0.
fn model(side: Side) -> IrlRewardNet {
    let mut mean = vec![0.0; OBS_LEN];
    let mut scale = vec![1.0; OBS_LEN];
    let mut weight = vec![0.0; OBS_LEN];
    mean[OBS_GUIDEWIRE] = 0.1;
    scale[OBS_GUIDEWIRE] = 2.0;
    weight[OBS_GUIDEWIRE] = 2.0;
    weight[OBS_GUIDEWIRE + 1] = 1.0;
    IrlRewardNet {
        format: IRL_MODEL_FORMAT.into(),
        version: IRL_MODEL_VERSION,
        side: Some(side),
        input_len: OBS_LEN,
        input_mean: mean,
        input_scale: scale,
        input_mask: vec![true; OBS_LEN],
        layers: vec![DenseLayer {
            inputs: OBS_LEN,
            outputs: 1,
            weight,
            bias: vec![-0.1],
        }],
        output_bound: 0.5,
        info: IrlModelInfo::default(),
    }
}

/// The model by hand for a tip at image point (x', y') mm (insertion at the origin).
fn by_hand(x_mm: f64, y_mm: f64) -> f64 {
    let (x, y) = (x_mm / 250.0, y_mm / 250.0);
    0.5 * (2.0 * (x - 0.1) * 2.0 + y - 0.1).tanh()
}

fn model_file(name: &str, side: Side) -> String {
    let dir = std::env::temp_dir().join(format!("endonav-irl-reward-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(name);
    model(side).save(&path).unwrap();
    path.display().to_string()
}

#[test]
fn learned_rewards_from_a_model_file_by_hand() {
    let left = model_file("left.json", Side::Left);
    // Pushing the wire alone into the A1 (route to_a1): step 1 puts the tip 16/3 mm up the ICA,
    // step 21 at 112 mm along the route, 32 mm into the A1 and 2 mm beyond its end, where the
    // stub's wall pushes back with 0.5 mm × 0.5 N/mm = 0.25 N.
    let dense_1 = -0.005 + 0.001 * STEP_MM;
    let r_1 = by_hand(0.0, STEP_MM);
    let prev_path_21 = (20.0 * STEP_MM - 80.0) + 10.0;
    let dense_21 = -0.005 - 0.001 * (40.0 - prev_path_21);
    let r_21 = by_hand(-32.0, 80.0);
    let penalty_21 = 0.01 * (0.25 - 0.1);
    for (kind, at_1, at_21) in [
        (RewardKind::R2, r_1, r_21),
        (
            RewardKind::R3,
            dense_1 + 0.001 * r_1,
            dense_21 + 0.001 * r_21,
        ),
        (RewardKind::R5, r_1, r_21 - penalty_21),
        (
            RewardKind::R6,
            dense_1 + 0.001 * r_1,
            dense_21 + 0.001 * r_21 - penalty_21,
        ),
        (RewardKind::R1, dense_1, dense_21),
    ] {
        let toml = format!(
            "cases = [\"tjunction\"]\nsides = [\"left\"]\nrandom_initial_rotation = false\n\
             reward = \"{}\"\nforce_threshold_n = 0.1\nirl_models = {{ left = {:?} }}\n",
            kind.name().to_lowercase(),
            left
        );
        let p = EnvParams::from_toml(&toml).unwrap();
        assert_eq!(p.irl_models.left.as_deref(), Some(left.as_str()));
        let mut env = env_with(p, stub(to_a1()));
        env.reset_to(spec(0)).unwrap();
        let mut outs = Vec::new();
        for _ in 0..21 {
            outs.push(env.step(&[0.0, 0.0, 1.0, 0.0]).unwrap());
        }
        let (o1, o21) = (&outs[0], &outs[20]);
        close(o1.reward, at_1, 1e-6);
        close(o21.reward, at_21, 1e-6);
        assert!(o21.truncated);
        // The learned part is reported whatever the kind (R1 too: a model is loaded).
        close(o1.info.reward_terms.learned.unwrap(), r_1, 1e-6);
        close(o21.info.reward_terms.learned.unwrap(), r_21, 1e-6);
        close(o21.info.reward_terms.force_penalty, penalty_21, 1e-9);
    }
}

#[test]
fn a_missing_or_mismatched_model_is_an_error_naming_the_setting() {
    let right = model_file("right.json", Side::Right);
    let cases = || Arc::new(CaseSet::from_cases(vec![t_case()]).unwrap());
    // R6 on the left side with only a right-side model.
    let p = EnvParams {
        reward: RewardKind::R6,
        irl_models: IrlModelPaths {
            right: Some(right.clone()),
            left: None,
        },
        ..params()
    };
    let msg = Env::new(p, cases(), StubSim::new(StubParams::default()))
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("irl_models.left"), "{msg}");
    // A right-side model given for the left side.
    let p = EnvParams {
        reward: RewardKind::R2,
        irl_models: IrlModelPaths {
            right: None,
            left: Some(right),
        },
        ..params()
    };
    let msg = Env::new(p, cases(), StubSim::new(StubParams::default()))
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("trained for the Right side"), "{msg}");
    // A file that is not there.
    let p = EnvParams {
        reward: RewardKind::R3,
        irl_models: IrlModelPaths {
            right: None,
            left: Some("no/such/model.json".into()),
        },
        ..params()
    };
    let msg = Env::new(p, cases(), StubSim::new(StubParams::default()))
        .err()
        .unwrap()
        .to_string();
    assert!(msg.contains("no/such/model.json"), "{msg}");
}
