//! Issue 10: run folders record what they ran on (`provenance.toml`: each case's geometry
//! hash, the task settings hash, the commit), and `eval --checkpoint` / `train --resume`
//! refuse a run whose case geometry or settings changed, naming what changed, unless
//! `--allow-changed-provenance`. A run folder made before provenance existed gets a warning.

mod common;
use common::{assert_success, endonav};
use std::path::Path;
use std::process::Output;

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn eval(run: &Path, extra: &[&str]) -> Output {
    endonav()
        .args(["eval", "--checkpoint"])
        .arg(run.join("best"))
        .args(["--episodes", "1", "--json"])
        .args(extra)
        .output()
        .unwrap()
}

fn resume(run: &Path, extra: &[&str]) -> Output {
    endonav()
        .args(["train", "--no-final-table", "--resume"])
        .arg(run)
        .args(extra)
        .output()
        .unwrap()
}

/// The `geometry_sha256` recorded for `case` in `provenance.toml` text.
fn recorded_hash(text: &str, case: &str) -> String {
    let table = text
        .split(&format!("[cases.{case}]"))
        .nth(1)
        .unwrap_or_else(|| panic!("no [cases.{case}] in\n{text}"));
    let line = table
        .lines()
        .find(|l| l.starts_with("geometry_sha256"))
        .unwrap();
    line.split('"').nth(1).unwrap().to_string()
}

#[test]
fn changed_cases_or_settings_are_refused_unless_allowed() {
    let dir = std::env::temp_dir().join(format!("endonav-provenance-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let config = dir.join("tiny.toml");
    std::fs::write(
        &config,
        "total_steps = 100\nn_envs = 1\nphase_steps = 50\nheatup_steps = 100\n\
         lstm_units = 8\nhidden = [16]\nbatch_size = 4\nsequence_steps = 4\nburn_in_steps = 2\n\
         eval_every_steps = 100\neval_episodes = 1\ncheckpoint_every_steps = 100\n",
    )
    .unwrap();
    let run = dir.join("run");
    let out = endonav()
        .args(["train", "--no-final-table", "--cases", "vasc01", "--config"])
        .arg(&config)
        .arg("--out")
        .arg(&run)
        .output()
        .unwrap();
    assert_success(&out);

    // What the run recorded: the commit, the settings hash, vasc01's geometry hash.
    let prov_path = run.join("provenance.toml");
    let prov = std::fs::read_to_string(&prov_path).unwrap();
    assert!(prov.contains("commit = "), "{prov}");
    assert!(prov.contains("settings_sha256 = "), "{prov}");
    let vasc01 = recorded_hash(&prov, "vasc01");
    assert_eq!(vasc01.len(), 64);

    // Unchanged: evaluates and resumes without a word about provenance.
    let out = eval(&run, &[]);
    assert_success(&out);
    assert!(!stderr(&out).contains("provenance"), "{}", stderr(&out));
    let out = resume(&run, &[]);
    assert_success(&out);

    // vasc01 regenerated since the run (as if: its recorded hash is another one).
    let old = "ab".repeat(32);
    std::fs::write(&prov_path, prov.replace(&vasc01, &old)).unwrap();
    for (what, out) in [("eval", eval(&run, &[])), ("resume", resume(&run, &[]))] {
        assert!(!out.status.success(), "{what} must refuse");
        let e = stderr(&out);
        assert!(e.contains("case 'vasc01'"), "{what}: {e}");
        assert!(
            e.contains(&old) && e.contains(&vasc01),
            "{what} names both hashes: {e}"
        );
        assert!(e.contains("--allow-changed-provenance"), "{what}: {e}");
    }
    // ... evaluated elsewhere, it is not checked; with the override, a warning.
    assert_success(&eval(&run, &["--cases", "vasc02"]));
    let out = eval(&run, &["--allow-changed-provenance"]);
    assert_success(&out);
    assert!(stderr(&out).contains("warning") && stderr(&out).contains("'vasc01'"));
    assert_success(&resume(&run, &["--allow-changed-provenance"]));
    std::fs::write(&prov_path, &prov).unwrap();

    // env.toml edited (other friction): the settings changed; --task replaces them.
    let env_path = run.join("env.toml");
    let env_toml = std::fs::read_to_string(&env_path).unwrap();
    let edited = env_toml.replacen("friction = ", "friction = 0.0123 #", 2);
    assert_ne!(edited, env_toml, "env.toml holds the friction:\n{env_toml}");
    std::fs::write(&env_path, &edited).unwrap();
    let out = eval(&run, &[]);
    assert!(!out.status.success());
    assert!(
        stderr(&out).contains("env.toml was edited"),
        "{}",
        stderr(&out)
    );
    assert!(!resume(&run, &[]).status.success());
    let task = dir.join("task.toml");
    std::fs::write(&task, "cases = [\"vasc01\"]\n").unwrap();
    assert_success(&eval(&run, &["--task", task.to_str().unwrap()]));
    assert_success(&eval(&run, &["--allow-changed-provenance"]));
    std::fs::write(&env_path, &env_toml).unwrap();

    // A run made before provenance: a warning, not an error.
    std::fs::remove_file(&prov_path).unwrap();
    for out in [eval(&run, &[]), resume(&run, &[])] {
        assert_success(&out);
        let e = stderr(&out);
        assert!(
            e.contains("warning") && e.contains("provenance.toml"),
            "{e}"
        );
    }
    // The override belongs to --checkpoint / --resume.
    let out = endonav()
        .args(["eval", "--allow-changed-provenance", "--episodes", "1"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    std::fs::remove_dir_all(&dir).unwrap();
}
