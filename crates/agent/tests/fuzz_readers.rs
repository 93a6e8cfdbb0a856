//! Fuzzing the learner's readers with structure-aware mutants of valid files (fuzzkit): the
//! SAC learner TOML, the IRL trainer TOML, experiment specs (`experiments/*.toml`, with the
//! learner preset they name) and policy checkpoints (`checkpoint.bin`, whose
//! sections hold the config, an info JSON and the weights). Properties per input: no panic,
//! bounded time, bounded heap (a checkpoint's declared sizes must not be trusted), an error
//! that names the file. `ENDONAV_FUZZ_CASES=N` runs N cases per target (scripts/fuzz.sh).

use std::fs;
use std::path::Path;
use std::time::Duration;

use agent::experiment::ExperimentSpec;
use agent::irl::IrlConfig;
use agent::{load_policy, save_policy, Learner, SacConfig};
use fuzzkit::{run, Target};

#[global_allocator]
static ALLOC: fuzzkit::CountingAlloc = fuzzkit::CountingAlloc;

const SUITE: fuzzkit::Suite = fuzzkit::Suite {
    crate_name: "agent",
    manifest_dir: env!("CARGO_MANIFEST_DIR"),
    tmp_dir: env!("CARGO_TARGET_TMPDIR"),
};

fn target(name: &'static str, seeds: Vec<Vec<u8>>, cases: usize, file: &str) -> Target {
    SUITE.target(name, seeds, cases, file, Duration::from_secs(20))
}

#[test]
fn learner_toml_survives_mutation() {
    let path = SUITE.scratch("sac").join("learner.toml");
    let seeds = vec![
        SacConfig::default().to_toml().into_bytes(),
        fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/quick.toml")).unwrap(),
    ];
    let t = target("learner-toml", seeds, 1500, "learner.toml");
    let r = run(
        &t,
        move |b| {
            let text = std::str::from_utf8(b).map_err(|e| format!("learner.toml: {e}"))?;
            SacConfig::from_toml_str(text, &path)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        fuzzkit::is_toml,
    );
    SUITE.check(&r, "learner-toml");
}

#[test]
fn irl_toml_survives_mutation() {
    let path = SUITE.scratch("irl").join("irl.toml");
    let seed = toml::to_string(&IrlConfig::default()).unwrap().into_bytes();
    let t = target("irl-toml", vec![seed], 1000, "irl.toml");
    let r = run(
        &t,
        move |b| {
            let text = std::str::from_utf8(b).map_err(|e| format!("irl.toml: {e}"))?;
            IrlConfig::from_toml_str(text, &path)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        fuzzkit::is_toml,
    );
    SUITE.check(&r, "irl-toml");
}

/// Experiment specs: the committed CPU-scale specs as seeds (the paper-scale ones need the
/// `gpu` feature), read from a scratch copy of the
/// repository layout (`experiments/spec.toml` beside `configs/`) so that the learner preset
/// they name resolves as it does for a user.
#[test]
fn experiment_specs_survive_mutation() {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let scratch = SUITE.scratch("experiment");
    fs::create_dir_all(scratch.join("experiments")).unwrap();
    fs::create_dir_all(scratch.join("configs")).unwrap();
    for preset in ["cpu.toml", "quick.toml"] {
        fs::copy(
            root.join("configs").join(preset),
            scratch.join("configs").join(preset),
        )
        .unwrap();
    }
    let mut seeds = Vec::new();
    for name in ["exp1-cpu.toml", "exp2-cpu.toml"] {
        let bytes = fs::read(root.join("experiments").join(name)).unwrap();
        let text = std::str::from_utf8(&bytes).unwrap();
        let origin = scratch.join("experiments").join(name);
        ExperimentSpec::from_toml_str(text, &origin)
            .unwrap_or_else(|e| panic!("seed {name} must be a valid spec: {e}"));
        seeds.push(bytes);
    }
    let path = scratch.join("experiments").join("spec.toml");
    let t = target("experiment-spec", seeds, 1000, "spec.toml");
    let r = run(
        &t,
        move |b| {
            let text = std::str::from_utf8(b).map_err(|e| format!("spec.toml: {e}"))?;
            ExperimentSpec::from_toml_str(text, &path)
                .map(drop)
                .map_err(|e| e.to_string())
        },
        fuzzkit::is_toml,
    );
    SUITE.check(&r, "experiment-spec");
}

#[test]
fn policy_checkpoints_survive_mutation() {
    let dir = SUITE.scratch("ckpt-seed");
    let config = SacConfig {
        hidden: vec![16, 16],
        lstm_units: 8,
        ..SacConfig::default()
    };
    let learner = Learner::new(&config, 30, 4).unwrap();
    save_policy(&dir, &config, &learner.actor, 123, &env::summarise(&[])).unwrap();
    let seed = fs::read(dir.join("checkpoint.bin")).unwrap();
    assert!(load_policy(&dir).is_ok());
    let input = SUITE.scratch("ckpt");
    let file = input.join("checkpoint.bin");
    // The file ends with a CRC-32 of the rest, which refuses every mutant; to reach the
    // section parser and the readers of the sections behind it, 7 cases in 8 are re-sealed
    // with a correct checksum (the 8th is written as mutated, testing the refusal).
    let body = seed[..seed.len() - 4].to_vec();
    let t = target("checkpoint", vec![body], 800, "checkpoint.bin");
    let r = run(
        &t,
        move |b| {
            let mut sealed = b.to_vec();
            if !b.len().is_multiple_of(8) {
                sealed.extend_from_slice(&crc32fast::hash(b).to_le_bytes());
            }
            fs::write(&file, &sealed).map_err(|e| e.to_string())?;
            load_policy(&input).map(drop).map_err(|e| e.to_string())
        },
        // A checkpoint "parses" when its magic and section table are intact: count those.
        |b: &[u8]| b.starts_with(b"ENCKPT02"),
    );
    SUITE.check(&r, "checkpoint");
}
