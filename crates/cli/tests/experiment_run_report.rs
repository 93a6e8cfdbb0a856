//! `endonav experiment run` / `--resume` / `experiment report` on a tiny spec (two rewards ×
//! one seed, a few hundred exploration steps on the device mechanics): every run is an
//! ordinary run folder, `--resume` of a finished grid trains nothing, a run whose finished
//! marker is lost resumes from its checkpoint to an immediate finish, a different spec is
//! refused, and the report has a row per reward and per baseline with the metric columns.

mod common;
use common::{assert_success, csv_without_wall_clock, endonav};
use std::path::{Path, PathBuf};
use std::process::Output;

const SPEC: &str = r#"
name = "tiny"
description = "two rewards, one seed, 200 steps"
rewards = ["r1", "r4"]
seeds = [0]
[learner]
total_steps = 200
n_envs = 2
phase_steps = 50
heatup_steps = 100
updates_per_step = 0.1
lstm_units = 8
hidden = [16]
batch_size = 4
sequence_steps = 4
burn_in_steps = 2
eval_every_steps = 100
eval_episodes = 4
checkpoint_every_steps = 100
[task]
max_steps = 40
[train]
cases = ["vasc01"]
targets = "experiment1_train"
[eval]
cases = ["vasc01"]
targets = "experiment1_eval"
"#;

fn run_grid(spec: &Path, out: &Path, resume: bool) -> Output {
    let mut cmd = endonav();
    cmd.args(["experiment", "run"])
        .arg(spec)
        .arg("--out")
        .arg(out);
    if resume {
        cmd.arg("--resume");
    }
    cmd.output().unwrap()
}

fn read(p: PathBuf) -> String {
    std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn tiny_grid_runs_resumes_without_retraining_and_reports() {
    let dir = std::env::temp_dir().join(format!("endonav-experiment-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("tiny.toml");
    std::fs::write(&spec, SPEC).unwrap();
    let out = dir.join("exp");

    assert_success(&run_grid(&spec, &out, false));
    for run in ["r1-seed0", "r4-seed0"] {
        for f in [
            "config.toml",
            "env.toml",
            "metrics.csv",
            "checkpoint/checkpoint.bin",
            "best/checkpoint.bin",
        ] {
            assert!(out.join("runs").join(run).join(f).exists(), "{run}/{f}");
        }
        assert!(out.join("runs").join(format!("{run}.done.json")).exists());
        // an ordinary run folder: evaluations at 100 and 200 steps
        let metrics = read(out.join("runs").join(run).join("metrics.csv"));
        assert_eq!(metrics.lines().count(), 3, "{run}:\n{metrics}");
        let env_toml = read(out.join("runs").join(run).join("env.toml"));
        let reward = &run[..2];
        assert!(
            env_toml.contains(&format!("reward = \"{reward}\"")),
            "{env_toml}"
        );
    }
    let before: Vec<String> = ["metrics.csv", "progress.csv"]
        .iter()
        .map(|f| read(out.join("runs/r4-seed0").join(f)))
        .collect();

    // a second run without --resume is refused
    let again = run_grid(&spec, &out, false);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("--resume"));

    // --resume of a finished grid trains nothing
    let resumed = run_grid(&spec, &out, true);
    assert_success(&resumed);
    let log = String::from_utf8_lossy(&resumed.stderr);
    assert_eq!(log.matches("finished, skipped").count(), 2, "{log}");

    // a run whose marker is lost resumes from its final checkpoint: no step, no new row
    std::fs::remove_file(out.join("runs/r4-seed0.done.json")).unwrap();
    let resumed = run_grid(&spec, &out, true);
    assert_success(&resumed);
    let log = String::from_utf8_lossy(&resumed.stderr);
    assert!(log.contains("r4-seed0: resuming"), "{log}");
    assert!(out.join("runs/r4-seed0.done.json").exists());
    let after: Vec<String> = ["metrics.csv", "progress.csv"]
        .iter()
        .map(|f| read(out.join("runs/r4-seed0").join(f)))
        .collect();
    assert_eq!(before, after, "resuming a finished run must not train");

    // a spec that resolves differently is refused on --resume
    let other = dir.join("other.toml");
    std::fs::write(
        &other,
        SPEC.replace("total_steps = 200", "total_steps = 300"),
    )
    .unwrap();
    let refused = run_grid(&other, &out, true);
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("learner"));

    // the report: a row per reward and per baseline, with every metric column
    let rep = endonav()
        .args(["experiment", "report"])
        .arg(&out)
        .output()
        .unwrap();
    assert_success(&rep);
    let md = read(out.join("REPORT.md"));
    let header = md
        .lines()
        .find(|l| l.starts_with("| controller |"))
        .unwrap_or_else(|| panic!("no results table:\n{md}"));
    for col in [
        "success (%)",
        "procedure time (s)",
        "path ratio (%)",
        "mean tip force (N)",
        "exploration steps",
    ] {
        assert!(header.contains(col), "{col} missing: {header}");
    }
    let n_cols = header.matches('|').count();
    for label in ["R1", "R4", "push", "expert"] {
        let row = md
            .lines()
            .find(|l| l.starts_with(&format!("| {label} |")))
            .unwrap_or_else(|| panic!("no row for {label}:\n{md}"));
        assert_eq!(row.matches('|').count(), n_cols, "{row}");
        // 4 evaluation episodes each
        assert!(row.contains("| 4 |"), "{row}");
    }
    // the exploration steps of each reward's best model are one of its evaluations
    let r1 = md.lines().find(|l| l.starts_with("| R1 |")).unwrap();
    assert!(r1.contains("100 ± 0 |") || r1.contains("200 ± 0 |"), "{r1}");
    for section in [
        "## Against push-only",
        "## Paired t-tests between rewards",
        "## One-way ANOVA over the rewards",
        "fig_success.png",
    ] {
        assert!(md.contains(section), "{section} missing");
    }
    assert!(out.join("fig_success.png").exists());
    for f in ["r1-seed0", "r4-seed0", "baseline-push", "baseline-expert"] {
        assert!(out.join("evals").join(format!("{f}.json")).exists(), "{f}");
    }
    // the re-evaluated best models agree with their runs' own evaluations
    let check = md
        .split("## Re-evaluation check")
        .nth(1)
        .expect("re-evaluation section");
    for line in check.lines().filter(|l| l.contains("-seed")) {
        let cells: Vec<&str> = line.split('|').map(str::trim).collect();
        assert_eq!(cells[2], cells[3], "{line}");
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// Same spec, same seeds, two output folders: every run's evaluations and training log are
/// identical apart from wall-clock time, and so are the report's result tables.
#[test]
fn the_same_spec_gives_the_same_grid() {
    let dir = std::env::temp_dir().join(format!("endonav-exp-determinism-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let spec = dir.join("tiny.toml");
    std::fs::write(
        &spec,
        SPEC.replace("rewards = [\"r1\", \"r4\"]", "rewards = [\"r4\"]"),
    )
    .unwrap();
    let mut logs = Vec::new();
    let mut tables = Vec::new();
    for name in ["a", "b"] {
        let out = dir.join(name);
        assert_success(&run_grid(&spec, &out, false));
        let run = out.join("runs/r4-seed0");
        logs.push((
            csv_without_wall_clock(&run.join("metrics.csv")),
            csv_without_wall_clock(&run.join("progress.csv")),
        ));
        let rep = endonav()
            .args(["experiment", "report"])
            .arg(&out)
            .output()
            .unwrap();
        assert_success(&rep);
        let md = read(out.join("REPORT.md"));
        let rows: Vec<String> = md
            .lines()
            .filter(|l| l.starts_with("| R4 |") || l.starts_with("| push |"))
            .map(str::to_owned)
            .collect();
        assert!(!rows.is_empty(), "no result rows:\n{md}");
        tables.push(rows);
    }
    assert_eq!(
        logs[0].0.len(),
        3,
        "two evaluations expected: {:?}",
        logs[0].0
    );
    assert_eq!(
        logs[0], logs[1],
        "the same spec must give the same training"
    );
    assert_eq!(
        tables[0], tables[1],
        "the same spec must give the same report"
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
