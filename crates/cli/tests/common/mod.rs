//! Helpers shared by the CLI's integration tests (each test binary uses a part of them).
#![allow(dead_code)]

use std::path::Path;
use std::process::{Command, Output};

/// The `endonav` binary under test.
pub fn endonav() -> Command {
    Command::new(env!("CARGO_BIN_EXE_endonav"))
}

/// Run `endonav ARGS` to completion.
pub fn run(args: &[&str]) -> Output {
    endonav()
        .args(args)
        .output()
        .expect("the endonav binary runs")
}

/// Run `endonav ARGS`: (success, stdout, stderr).
pub fn run_text(args: &[&str]) -> (bool, String, String) {
    let out = run(args);
    (
        out.status.success(),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

/// Fail with the command's stderr unless it succeeded.
pub fn assert_success(out: &Output) {
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
}

/// The lines of a run folder's CSV (`metrics.csv`, `progress.csv`) with the `wall_s`
/// column removed: what must be equal between two runs of the same seed.
pub fn csv_without_wall_clock(path: &Path) -> Vec<String> {
    let text =
        std::fs::read_to_string(path).unwrap_or_else(|e| panic!("reading {}: {e}", path.display()));
    let header: Vec<&str> = text.lines().next().unwrap_or("").split(',').collect();
    let wall = header.iter().position(|h| *h == "wall_s");
    text.lines()
        .map(|l| {
            l.split(',')
                .enumerate()
                .filter(|(i, _)| Some(*i) != wall)
                .map(|(_, c)| c)
                .collect::<Vec<_>>()
                .join(",")
        })
        .collect()
}
