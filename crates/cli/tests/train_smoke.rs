//! Smoke test of `endonav train` / `train --resume` / `eval` on a run of a few hundred steps:
//! the run folder gets its files, and evaluation reads the best checkpoint.

use std::process::Command;

#[test]
fn train_resume_and_eval_a_tiny_run() {
    let dir = std::env::temp_dir().join(format!("endonav-train-smoke-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("tiny.toml");
    std::fs::write(
        &config,
        "total_steps = 240\nn_envs = 2\nphase_steps = 40\nheatup_steps = 80\nupdates_per_step = 0.25\n\
         lstm_units = 8\nhidden = [16]\nbatch_size = 4\nsequence_steps = 4\nburn_in_steps = 2\n\
         eval_every_steps = 120\neval_episodes = 4\ncheckpoint_every_steps = 120\n",
    )
    .unwrap();
    let run = dir.join("run");
    let exe = env!("CARGO_BIN_EXE_endonav");
    let out = Command::new(exe)
        .args(["train", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    for f in [
        "config.toml",
        "metrics.csv",
        "progress.csv",
        "learning_curve.png",
        "checkpoint/checkpoint.bin",
        "best/checkpoint.bin",
    ] {
        assert!(run.join(f).exists(), "{f} missing");
    }
    let metrics = std::fs::read_to_string(run.join("metrics.csv")).unwrap();
    assert_eq!(
        metrics.lines().count(),
        3,
        "header + evaluations at 120 and 240:\n{metrics}"
    );
    // a finished run resumes to an immediate finish
    let out = Command::new(exe)
        .arg("train")
        .arg("--resume")
        .arg(&run)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // refusing to overwrite without --force
    let out = Command::new(exe)
        .args(["train", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let out = Command::new(exe)
        .args(["eval", "--checkpoint"])
        .arg(run.join("best"))
        .args(["--episodes", "3", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["episodes"], 3);
    assert!(report["success_rate"]
        .as_f64()
        .is_some_and(|s| (0.0..=1.0).contains(&s)));
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn nav_stub_run_and_eval_report_the_env_metrics() {
    let dir = std::env::temp_dir().join(format!("endonav-train-nav-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("tiny.toml");
    std::fs::write(
        &config,
        "total_steps = 200\nn_envs = 2\nphase_steps = 50\nheatup_steps = 100\nupdates_per_step = 0.1\n\
         lstm_units = 8\nhidden = [16]\nbatch_size = 4\nsequence_steps = 4\nburn_in_steps = 2\n\
         eval_every_steps = 0\neval_episodes = 2\ncheckpoint_every_steps = 0\n",
    )
    .unwrap();
    let run = dir.join("run");
    let exe = env!("CARGO_BIN_EXE_endonav");
    let out = Command::new(exe)
        .args(["train", "--env", "nav-stub", "--case", "vasc01", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(std::fs::read_to_string(run.join("env.toml"))
        .unwrap()
        .contains("nav-stub"));
    let out = Command::new(exe)
        .args(["eval", "--checkpoint"])
        .arg(run.join("best"))
        .args(["--episodes", "2", "--json"])
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["overall"]["episodes"], 2);
    assert!(report["cases"]["vasc01"]["success_rate"].as_f64().is_some());
    std::fs::remove_dir_all(&dir).unwrap();
}
