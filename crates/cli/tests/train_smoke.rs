//! Smoke tests of `endonav train` / `train --resume` / `eval --checkpoint` on runs of a few
//! hundred steps (toy task; navigation task on the device mechanics): the run folder gets its
//! files, evaluation reads the best checkpoint, and on the navigation task `endonav eval
//! --checkpoint` repeats the run's own evaluation exactly (same episodes, same numbers).

mod common;
use common::{assert_success, endonav};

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
    let out = endonav()
        .args(["train", "--env", "toy", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert_success(&out);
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
    let out = endonav()
        .arg("train")
        .arg("--resume")
        .arg(&run)
        .output()
        .unwrap();
    assert_success(&out);
    // refusing to overwrite without --force
    let out = endonav()
        .args(["train", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let out = endonav()
        .args(["eval", "--checkpoint"])
        .arg(run.join("best"))
        .args(["--episodes", "3", "--json"])
        .output()
        .unwrap();
    assert_success(&out);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["overall"]["episodes"], 3);
    assert!(report["overall"]["success_rate"]
        .as_f64()
        .is_some_and(|s| (0.0..=1.0).contains(&s)));
    // the navigation task's options do not apply to a toy run
    let out = endonav()
        .args(["eval", "--checkpoint"])
        .arg(run.join("best"))
        .args(["--cases", "vasc01"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `metrics.csv` as (header, rows of cells).
fn read_csv(path: &std::path::Path) -> (Vec<String>, Vec<Vec<String>>) {
    let text = std::fs::read_to_string(path).unwrap();
    let mut lines = text.lines();
    let split = |l: &str| l.split(',').map(str::to_string).collect::<Vec<_>>();
    let header = split(lines.next().unwrap());
    (header, lines.map(split).collect())
}

/// The run's evaluations on the navigation task and `endonav eval --checkpoint RUN/best`
/// report the same summary: every column of the best row of `metrics.csv`, bit for bit
/// (both go through `env::summarise` on the same episodes).
#[test]
fn nav_run_on_the_mechanics_and_eval_of_its_checkpoint_agree() {
    let dir = std::env::temp_dir().join(format!("endonav-train-nav-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("tiny.toml");
    std::fs::write(
        &config,
        "total_steps = 200\nn_envs = 2\nphase_steps = 50\nheatup_steps = 100\nupdates_per_step = 0.1\n\
         lstm_units = 8\nhidden = [16]\nbatch_size = 4\nsequence_steps = 4\nburn_in_steps = 2\n\
         eval_every_steps = 100\neval_episodes = 3\ncheckpoint_every_steps = 0\n",
    )
    .unwrap();
    let run = dir.join("run");
    let out = endonav()
        .args([
            "train",
            "--env",
            "nav",
            "--cases",
            "vasc01",
            "--targets",
            "exp1",
        ])
        .arg("--config")
        .arg(&config)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert_success(&out);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        stdout.contains("overall"),
        "train ends with an evaluation table:\n{stdout}"
    );
    let env_toml = std::fs::read_to_string(run.join("env.toml")).unwrap();
    assert!(env_toml.contains("kind = \"nav\""), "{env_toml}");
    assert!(env_toml.contains("experiment1_eval"), "{env_toml}");
    let episodes_out = dir.join("episodes.jsonl");
    let out = endonav()
        .args(["eval", "--checkpoint"])
        .arg(run.join("best"))
        .args(["--episodes", "3", "--json", "--episodes-out"])
        .arg(&episodes_out)
        .output()
        .unwrap();
    assert_success(&out);
    let report: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    assert_eq!(report["controller"], "sac");
    assert_eq!(report["per_case"]["vasc01"]["episodes"], 3);
    let overall = report["overall"].as_object().unwrap();
    // best/ is the policy of the first evaluation with the highest success rate
    let (header, rows) = read_csv(&run.join("metrics.csv"));
    assert_eq!(rows.len(), 2, "evaluations at 100 and 200 steps");
    let col = |name: &str| header.iter().position(|h| h == name).unwrap();
    let success = |r: &Vec<String>| r[col("success_rate")].parse::<f64>().unwrap();
    let best = rows
        .iter()
        .fold(None::<&Vec<String>>, |b, r| match b {
            Some(b) if success(b) >= success(r) => Some(b),
            _ => Some(r),
        })
        .unwrap();
    // every summary field is a column, and each holds the number eval --json prints
    let summary_columns = &header[3..];
    let mut keys: Vec<&String> = overall.keys().collect();
    keys.sort();
    let mut columns: Vec<&String> = summary_columns.iter().collect();
    columns.sort();
    assert_eq!(keys, columns, "metrics.csv columns vs eval --json fields");
    for name in summary_columns {
        let cell = &best[col(name)];
        match &overall[name.as_str()] {
            serde_json::Value::Null => assert!(cell.is_empty(), "{name}: {cell} vs null"),
            v => assert_eq!(
                cell.parse::<f64>().ok(),
                v.as_f64(),
                "{name}: {cell} in metrics.csv, {v} from eval --checkpoint"
            ),
        }
    }
    let per_episode = std::fs::read_to_string(&episodes_out).unwrap();
    assert_eq!(per_episode.lines().count(), 3);
    // --checkpoint and --controller exclude each other
    let out = endonav()
        .args(["eval", "--checkpoint"])
        .arg(run.join("best"))
        .args(["--controller", "expert"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Two `endonav train` runs of one short configuration on the navigation task (the device
/// mechanics) agree bit for bit, the second on other thread counts: the figures of a run
/// depend on its seed and settings, not on how its threads were scheduled.
#[test]
fn two_nav_runs_of_one_config_agree_exactly() {
    let dir = std::env::temp_dir().join(format!("endonav-train-twice-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    // 2 environments × 250 steps: the first episodes end at the 200-step limit, so the last
    // phases learn (progress.csv has rows)
    let base = "seed = 4\ntotal_steps = 500\nn_envs = 2\nphase_steps = 50\nheatup_steps = 100\n\
                updates_per_step = 0.2\nlstm_units = 8\nhidden = [16]\nbatch_size = 4\n\
                sequence_steps = 4\nburn_in_steps = 2\neval_every_steps = 250\neval_episodes = 3\n\
                checkpoint_every_steps = 0\n";
    let mut runs = Vec::new();
    for (tag, threads) in [
        ("a", ""),
        ("b", "rollout_threads = 3\nlearner_threads = 1\n"),
    ] {
        let config = dir.join(format!("{tag}.toml"));
        std::fs::write(&config, format!("{base}{threads}")).unwrap();
        let run = dir.join(tag);
        let out = endonav()
            .args(["train", "--env", "nav", "--no-final-table", "--config"])
            .arg(&config)
            .arg("--out")
            .arg(&run)
            .output()
            .unwrap();
        assert_success(&out);
        runs.push(run);
    }
    for f in ["metrics.csv", "progress.csv"] {
        let strip = |run: &std::path::Path| {
            let (header, rows) = read_csv(&run.join(f));
            let wall = header.iter().position(|h| h == "wall_s").unwrap();
            rows.into_iter()
                .map(|mut r| {
                    r.remove(wall);
                    r
                })
                .collect::<Vec<_>>()
        };
        let (a, b) = (strip(&runs[0]), strip(&runs[1]));
        assert!(!a.is_empty(), "{f} has rows");
        assert_eq!(a, b, "{f} differs between the two runs");
    }
    // and the best policies act the same (their files differ only in the saved thread counts)
    let eval = |run: &std::path::Path| {
        let out = endonav()
            .args(["eval", "--checkpoint"])
            .arg(run.join("best"))
            .args(["--episodes", "3", "--json"])
            .output()
            .unwrap();
        assert_success(&out);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        v["overall"].clone()
    };
    assert_eq!(eval(&runs[0]), eval(&runs[1]));
    std::fs::remove_dir_all(&dir).unwrap();
}
