//! Crash safety of run folders: a training run killed with SIGKILL at random moments (several
//! times, at seeded random delays) and resumed with `endonav train --resume` each time ends
//! with the uninterrupted run's numbers (every `metrics.csv` column but the wall clock), and
//! every intermediate state of the folder is resumable. A corrupted checkpoint is refused
//! with an error naming the file, never loaded. A second writer on a run folder is refused
//! (exit status 75) while the first lives, and the lock goes with a SIGKILLed holder.

mod common;
use common::{csv_without_wall_clock, endonav};
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const TINY: &str = "total_steps = 480\nn_envs = 2\nphase_steps = 40\nheatup_steps = 80\n\
    updates_per_step = 0.25\nlstm_units = 8\nhidden = [16]\nbatch_size = 4\nsequence_steps = 4\n\
    burn_in_steps = 2\neval_every_steps = 120\neval_episodes = 4\ncheckpoint_every_steps = 40\n";

fn scratch(name: &str) -> PathBuf {
    let d = Path::new(env!("CARGO_TARGET_TMPDIR")).join(format!("kill-resume-{name}"));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn train(config: &Path, run: &Path) -> Command {
    let mut c = endonav();
    c.args(["train", "--env", "toy", "--config"])
        .arg(config)
        .arg("--out")
        .arg(run)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

fn resume(run: &Path) -> Command {
    let mut c = endonav();
    c.arg("train")
        .arg("--resume")
        .arg(run)
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

#[test]
fn killed_runs_resume_to_the_uninterrupted_numbers() {
    let dir = scratch("main");
    let config = dir.join("tiny.toml");
    std::fs::write(&config, TINY).unwrap();
    let reference = dir.join("reference");
    let t0 = Instant::now();
    let out = train(&config, &reference).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let full = t0.elapsed();
    let want = csv_without_wall_clock(&reference.join("metrics.csv"));
    assert_eq!(want.len(), 5, "header + 4 evaluations");

    // A seeded LCG for the kill moments: within the first 90 % of an uninterrupted run's time.
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next_delay = || {
        state = state
            .wrapping_mul(6_364_136_223_846_793_005)
            .wrapping_add(1);
        let frac = (state >> 11) as f64 / (1u64 << 53) as f64;
        Duration::from_secs_f64(full.as_secs_f64() * (0.05 + 0.85 * frac))
    };
    let mut kills = 0;
    for trial in 0..3 {
        let run = dir.join(format!("trial{trial}"));
        let mut first = true;
        loop {
            // A kill while the folder was being created leaves no folder: start again.
            let mut child = if first || !run.exists() {
                train(&config, &run).spawn().unwrap()
            } else {
                resume(&run).spawn().unwrap()
            };
            first = false;
            std::thread::sleep(next_delay());
            match child.try_wait().unwrap() {
                Some(status) => {
                    let out = child.wait_with_output().unwrap();
                    assert!(status.success(), "{}", String::from_utf8_lossy(&out.stderr));
                    break;
                }
                None => {
                    child.kill().unwrap(); // SIGKILL on Unix
                    child.wait().unwrap();
                    kills += 1;
                    // The folder must be resumable at once (a kill before the first
                    // checkpoint leaves a folder that `--resume` starts over from).
                }
            }
            assert!(kills < 40, "the run never finished between kills");
        }
        assert_eq!(
            csv_without_wall_clock(&run.join("metrics.csv")),
            want,
            "trial {trial}: resumed run differs"
        );
    }
    assert!(
        kills >= 3,
        "only {kills} kills landed: the test did not interrupt anything"
    );
}

#[test]
fn a_corrupted_checkpoint_is_refused() {
    let dir = scratch("corrupt");
    let config = dir.join("tiny.toml");
    std::fs::write(
        &config,
        TINY.replace("total_steps = 480", "total_steps = 120"),
    )
    .unwrap();
    let run = dir.join("run");
    let out = train(&config, &run).output().unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let ckpt = run.join("checkpoint/checkpoint.bin");
    let bytes = std::fs::read(&ckpt).unwrap();
    // One flipped bit in the middle of the weights, then a truncation.
    let mut flipped = bytes.clone();
    let mid = flipped.len() / 2;
    flipped[mid] ^= 0x10;
    let mut truncated = bytes.clone();
    truncated.truncate(bytes.len() - 7);
    for (what, b) in [("bit flip", flipped), ("truncation", truncated)] {
        std::fs::write(&ckpt, &b).unwrap();
        let out = endonav()
            .args(["eval", "--checkpoint"])
            .arg(run.join("checkpoint"))
            .args(["--episodes", "2"])
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success(),
            "{what}: a corrupted checkpoint was loaded"
        );
        assert!(err.contains("checkpoint.bin"), "{what}: {err}");
        let out = resume(&run).output().unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(
            !out.status.success(),
            "{what}: resumed from a corrupted checkpoint"
        );
        assert!(err.contains("checkpoint.bin"), "{what}: {err}");
    }
}

/// Waits until the run's lock file names `pid` (the writer got past its lock).
fn wait_for_lock_holder(run: &Path, pid: u32) {
    let lock = PathBuf::from(format!("{}.lock", run.display()));
    let t0 = Instant::now();
    while !std::fs::read_to_string(&lock).is_ok_and(|s| s.starts_with(&format!("pid {pid} "))) {
        assert!(
            t0.elapsed() < Duration::from_secs(60),
            "{} never named pid {pid}",
            lock.display()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn one_writer_per_run_folder() {
    let dir = scratch("lock");
    let config = dir.join("long.toml");
    // Long enough to still be running when the second writer comes.
    std::fs::write(
        &config,
        TINY.replace("total_steps = 480", "total_steps = 100000000"),
    )
    .unwrap();
    let run = dir.join("run");
    let mut first = train(&config, &run).spawn().unwrap();
    wait_for_lock_holder(&run, first.id());

    // While it lives: --resume and a fresh --out (even with --force) are refused untouched.
    for mut second in [resume(&run), {
        let mut c = train(&config, &run);
        c.arg("--force");
        c
    }] {
        let out = second.output().unwrap();
        assert_eq!(out.status.code(), Some(75), "{out:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains("is being written by another process"), "{err}");
        assert!(err.contains(&format!("pid {}", first.id())), "{err}");
    }
    assert!(
        run.join("config.toml").exists(),
        "the refused writer touched the folder"
    );

    // The kernel releases the lock with its SIGKILLed holder: the next writer gets it.
    first.kill().unwrap();
    first.wait().unwrap();
    let mut next = resume(&run).spawn().unwrap();
    wait_for_lock_holder(&run, next.id());
    next.kill().unwrap();
    next.wait().unwrap();
}
