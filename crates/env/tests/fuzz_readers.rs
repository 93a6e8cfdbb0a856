//! Fuzzing the env's readers with structure-aware mutants of valid files (fuzzkit): the task
//! TOML (env settings and `[physics]`, then the env built and stepped when it validates),
//! demonstration sets (manifest and episode file) and IRL reward-model files. Properties per
//! input: no panic, bounded time, bounded heap; file readers' errors name the file.
//! `ENDONAV_FUZZ_CASES=N` runs N cases per target (scripts/fuzz.sh).

use std::fs;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use env::{
    evaluation::make_env, read_demonstrations, run_episode, CaseSet, DemoWriter, DenseLayer,
    EnvParams, IrlRewardNet, PushOnly, RandomController, IRL_MODEL_FORMAT, IRL_MODEL_VERSION,
};
use fuzzkit::{run, Target};

#[global_allocator]
static ALLOC: fuzzkit::CountingAlloc = fuzzkit::CountingAlloc;

const SUITE: fuzzkit::Suite = fuzzkit::Suite {
    crate_name: "env",
    manifest_dir: env!("CARGO_MANIFEST_DIR"),
    tmp_dir: env!("CARGO_TARGET_TMPDIR"),
};

fn target(name: &'static str, seeds: Vec<Vec<u8>>, cases: usize, names: &str) -> Target {
    SUITE.target(name, seeds, cases, names, Duration::from_secs(20))
}

/// A task file with every table a user writes: env keys and a `[physics]` table.
fn task_toml() -> String {
    let mut p = EnvParams {
        cases: vec!["vasc01".into()],
        max_steps: 6,
        ..EnvParams::default()
    };
    p.physics.friction = 0.05;
    p.to_toml()
}

#[test]
fn task_toml_survives_mutation() {
    let cases = Arc::new(CaseSet::load(&["vasc01".to_string()]).unwrap());
    let seed = task_toml();
    assert!(
        EnvParams::from_toml(&seed).is_ok(),
        "the seed itself must be valid"
    );
    let mut stepped = 0usize;
    let steps = Arc::new(std::sync::atomic::AtomicUsize::new(0));
    let counter = Arc::clone(&steps);
    let t = target("task-toml", vec![seed.into_bytes()], 1500, "");
    let r = run(
        &t,
        move |b| {
            let text = std::str::from_utf8(b).map_err(|e| e.to_string())?;
            let mut p = EnvParams::from_toml(text).map_err(|e| e.to_string())?;
            // A valid task must also build and step (1 case in 8, to bound the run time):
            // validation is what stands between a file and the solver.
            if b.len().is_multiple_of(8) {
                p.cases = vec!["vasc01".into()];
                let mut env = make_env(&p, &cases).map_err(|e| e.to_string())?;
                env.reset(Some(1)).map_err(|e| e.to_string())?;
                for _ in 0..3 {
                    let s = env.step(&[1.0, 0.0, 1.0, 0.0]).map_err(|e| e.to_string())?;
                    if s.terminated || s.truncated {
                        break;
                    }
                }
                counter.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
            }
            Ok(())
        },
        fuzzkit::is_toml,
    );
    stepped += steps.load(std::sync::atomic::Ordering::Relaxed);
    println!("task-toml: {stepped} valid mutants built and stepped");
    SUITE.check(&r, "task-toml");
}

/// A small demonstration set: one push-only and one random episode on vasc01.
fn demo_seed(dir: &Path) {
    let p = EnvParams {
        cases: vec!["vasc01".into()],
        max_steps: 8,
        ..EnvParams::default()
    };
    let cases = Arc::new(CaseSet::load(&p.cases).unwrap());
    let mut env = make_env(&p, &cases).unwrap();
    let mut w = DemoWriter::create(dir, env.params()).unwrap();
    let log = run_episode(&mut env, &mut PushOnly::default(), None, 1).unwrap();
    w.write_episode(log.meta(), &log.steps).unwrap();
    let log = run_episode(&mut env, &mut RandomController::new(), None, 2).unwrap();
    w.write_episode(log.meta(), &log.steps).unwrap();
}

#[test]
fn demonstrations_survive_mutation() {
    let seed_dir = SUITE.scratch("demo-seed");
    demo_seed(&seed_dir);
    assert!(read_demonstrations(&seed_dir).is_ok());
    let manifest = fs::read(seed_dir.join("manifest.json")).unwrap();
    let episode = fs::read(seed_dir.join("episode_0000.jsonl")).unwrap();
    for (name, file, seed) in [
        ("demo-manifest", "manifest.json", manifest),
        ("demo-episode", "episode_0000.jsonl", episode),
    ] {
        let dir = SUITE.scratch(name);
        for f in ["manifest.json", "episode_0000.jsonl", "episode_0001.jsonl"] {
            fs::copy(seed_dir.join(f), dir.join(f)).unwrap();
        }
        let path = dir.join(file);
        let jsonl = file.ends_with(".jsonl");
        let t = target(name, vec![seed], 800, "");
        let r = run(
            &t,
            move |b| {
                fs::write(&path, b).map_err(|e| e.to_string())?;
                match read_demonstrations(&dir) {
                    Ok(_) => Ok(()),
                    Err(e) => {
                        let m = e.to_string();
                        // Errors name the manifest or the episode file they are about.
                        // A panic is what the harness records as a failure.
                        assert!(
                            m.contains("manifest.json") || m.contains("episode_000"),
                            "error names no file: {m}"
                        );
                        Err(m)
                    }
                }
            },
            move |b| {
                if jsonl {
                    std::str::from_utf8(b).is_ok_and(|s| {
                        s.lines()
                            .all(|l| serde_json::from_str::<serde_json::Value>(l).is_ok())
                    })
                } else {
                    fuzzkit::is_json(b)
                }
            },
        );
        SUITE.check(&r, name);
    }
}

#[test]
fn reward_model_files_survive_mutation() {
    let dir = SUITE.scratch("irl-model");
    let seed_path = dir.join("seed.json");
    let dense = |inputs: usize, outputs: usize| DenseLayer {
        inputs,
        outputs,
        weight: (0..inputs * outputs)
            .map(|i| ((i * 37 % 11) as f32 - 5.0) * 0.02)
            .collect(),
        bias: (0..outputs).map(|i| i as f32 * 0.01).collect(),
    };
    IrlRewardNet {
        format: IRL_MODEL_FORMAT.into(),
        version: IRL_MODEL_VERSION,
        side: Some(anatomy::Side::Right),
        input_len: 30,
        input_mean: vec![0.5; 30],
        input_scale: vec![2.0; 30],
        input_mask: (0..30).map(|i| i < 26).collect(),
        layers: vec![dense(30, 8), dense(8, 4), dense(4, 1)],
        output_bound: 1.0,
        info: Default::default(),
    }
    .save(&seed_path)
    .unwrap();
    let path = dir.join("model.json");
    let t = target(
        "irl-model",
        vec![fs::read(&seed_path).unwrap()],
        800,
        "model.json",
    );
    let r = run(
        &t,
        move |b| {
            fs::write(&path, b).map_err(|e| e.to_string())?;
            let net = IrlRewardNet::load(&path).map_err(|e| e.to_string())?;
            let r = net.forward(&[0.1; 30]);
            if r.is_finite() {
                Ok(())
            } else {
                Err(format!(
                    "model.json: a loaded model gave a non-finite reward {r}"
                ))
            }
        },
        fuzzkit::is_json,
    );
    SUITE.check(&r, "irl-model");
}

/// Found by the fuzzer (demo-manifest): a manifest whose episode `file` was another name
/// (`vasc99`, or `../x`) made the reader open it anywhere, and the error named only that
/// path, not the manifest entry that pointed there.
#[test]
fn demo_regression_episode_file_must_be_a_name_in_the_folder() {
    let dir = SUITE.scratch("demo-traversal");
    demo_seed(&dir);
    let m = dir.join("manifest.json");
    let text = fs::read_to_string(&m).unwrap();
    for (bad, want) in [
        ("../episode_0000.jsonl", "not a file name in this folder"),
        ("/etc/hostname", "not a file name in this folder"),
        ("vasc99", "cannot open"),
    ] {
        fs::write(&m, text.replacen("episode_0000.jsonl", bad, 1)).unwrap();
        let e = read_demonstrations(&dir).unwrap_err().to_string();
        assert!(
            e.contains("manifest.json") && e.contains("episodes[0].file"),
            "{e}"
        );
        assert!(e.contains(want), "{e}");
    }
}
