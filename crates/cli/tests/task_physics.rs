//! The physics settings of the task file (`--task FILE`, its `[physics]` table) reach every
//! front end: `train` (recorded in the run folder's env.toml, reused by `eval --checkpoint`),
//! `eval` and `simulate`. Each test sets a non-default wall friction and shows that the
//! episodes differ from the default ones and that the output records it.

mod common;
use common::endonav;
use std::path::{Path, PathBuf};
use std::process::Output;

fn ok(out: Output) -> Output {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    out
}

fn tmp(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("endonav-task-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A task file with high wall friction (the default is 0.02).
fn sticky_task(dir: &Path) -> PathBuf {
    let p = dir.join("sticky.toml");
    std::fs::write(&p, "[physics]\nfriction = 0.5\n").unwrap();
    p
}

fn json(out: &Output) -> serde_json::Value {
    serde_json::from_slice(&out.stdout).unwrap()
}

#[test]
fn eval_runs_and_reports_the_task_files_physics() {
    let dir = tmp("eval");
    let task = sticky_task(&dir);
    let args = [
        "eval",
        "--controller",
        "push",
        "--cases",
        "vasc01",
        "--episodes",
        "2",
        "--json",
    ];
    let default = json(&ok(endonav().args(args).output().unwrap()));
    let sticky = json(&ok(endonav()
        .args(args)
        .arg("--task")
        .arg(&task)
        .output()
        .unwrap()));
    assert_eq!(sticky["env"]["physics"]["friction"], 0.5);
    assert_eq!(default["env"]["physics"]["friction"], 0.02);
    assert_ne!(
        sticky["overall"], default["overall"],
        "friction 0.5 changes the push-only episodes"
    );
    // A physics-only file (the former --params format) is refused with a hint.
    let bare = dir.join("bare.toml");
    std::fs::write(&bare, "friction = 0.5\n").unwrap();
    let out = endonav()
        .args(args)
        .arg("--task")
        .arg(&bare)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("[physics]"), "{err}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn simulate_uses_and_records_the_task_files_physics() {
    let dir = tmp("sim");
    let task = sticky_task(&dir);
    let csv = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/data/vasc01_right_mca_push_rotate.csv"
    );
    let run = |out: &Path, task: Option<&Path>| -> serde_json::Value {
        let mut c = endonav();
        c.args([
            "simulate",
            "--case",
            "vasc01",
            "--actions",
            csv,
            "--gif-only",
        ])
        .args(["--every", "200", "--width-px", "600", "--out"])
        .arg(out);
        if let Some(t) = task {
            c.arg("--task").arg(t);
        }
        ok(c.output().unwrap());
        serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap()
    };
    let default = run(&dir.join("default"), None);
    let sticky = run(&dir.join("sticky"), Some(&task));
    assert_eq!(sticky["physics"]["friction"], 0.5);
    assert_eq!(default["physics"]["friction"], 0.02);
    assert_ne!(sticky["guidewire_tip_mm"], default["guidewire_tip_mm"]);
    // The former --params is refused, naming its replacement.
    let out = endonav()
        .args(["simulate", "--case", "vasc01", "--actions", csv, "--out"])
        .arg(dir.join("old"))
        .arg("--params")
        .arg(&task)
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--task"));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn train_records_the_task_files_physics_and_eval_checkpoint_reuses_it() {
    let dir = tmp("train");
    let task = sticky_task(&dir);
    let config = dir.join("tiny.toml");
    std::fs::write(
        &config,
        "total_steps = 120\nn_envs = 2\nphase_steps = 40\nheatup_steps = 80\nupdates_per_step = 0.1\n\
         lstm_units = 8\nhidden = [16]\nbatch_size = 4\nsequence_steps = 4\nburn_in_steps = 2\n\
         eval_every_steps = 0\neval_episodes = 2\ncheckpoint_every_steps = 0\n",
    )
    .unwrap();
    let train = |out: &Path, task: Option<&Path>| {
        let mut c = endonav();
        c.args(["train", "--cases", "vasc01", "--no-final-table", "--config"])
            .arg(&config)
            .arg("--out")
            .arg(out);
        if let Some(t) = task {
            c.arg("--task").arg(t);
        }
        ok(c.output().unwrap());
        std::fs::read_to_string(out.join("metrics.csv")).unwrap()
    };
    let (a, b) = (dir.join("default"), dir.join("sticky"));
    let default = train(&a, None);
    let sticky = train(&b, Some(&task));
    let env_toml = std::fs::read_to_string(b.join("env.toml")).unwrap();
    let spec: toml::Value = toml::from_str(&env_toml).unwrap();
    for table in ["nav", "nav_eval"] {
        assert_eq!(
            spec[table]["physics"]["friction"].as_float(),
            Some(0.5),
            "{env_toml}"
        );
    }
    // Same seed, same policy updates up to the evaluation: only the physics differs.
    let last = |csv: &str| {
        csv.lines()
            .last()
            .unwrap()
            .split(',')
            .skip(3)
            .collect::<Vec<_>>()
            .join(",")
    };
    assert_ne!(last(&default), last(&sticky), "the episodes differ");
    // eval --checkpoint runs on the run's physics: it repeats the run's evaluation.
    let report = json(&ok(endonav()
        .args(["eval", "--checkpoint"])
        .arg(b.join("best"))
        .args(["--episodes", "1", "--json"])
        .output()
        .unwrap()));
    assert_eq!(report["env"]["physics"]["friction"], 0.5);
    std::fs::remove_dir_all(&dir).unwrap();
}
