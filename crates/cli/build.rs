//! Records the commit this binary is built from as `ENDONAV_COMMIT` (`git describe --always
//! --dirty`; `unknown` outside a git checkout), for the run folders' `provenance.toml`.
//!
//! Cargo reruns this when HEAD, the branch it points to or the index changes (a commit, a
//! checkout, a `git add`); an edit that is never staged leaves `-dirty` as of the last run.

use std::path::PathBuf;
use std::process::Command;

fn git(args: &[&str]) -> Option<String> {
    let out = Command::new("git").args(args).output().ok()?;
    if !out.status.success() {
        return None;
    }
    let s = String::from_utf8(out.stdout).ok()?.trim().to_string();
    (!s.is_empty()).then_some(s)
}

fn main() {
    let commit = git(&["describe", "--always", "--dirty", "--abbrev=12"])
        .unwrap_or_else(|| "unknown".into());
    println!("cargo:rustc-env=ENDONAV_COMMIT={commit}");
    let mut watch = vec!["HEAD".to_string(), "index".to_string()];
    if let Some(r) = git(&["symbolic-ref", "-q", "HEAD"]) {
        watch.push(r);
    }
    for w in watch {
        if let Some(p) = git(&["rev-parse", "--path-format=absolute", "--git-path", &w]) {
            if PathBuf::from(&p).exists() {
                println!("cargo:rerun-if-changed={p}");
            }
        }
    }
    // Without a git checkout, only a change to this file reruns it.
    println!("cargo:rerun-if-changed=build.rs");
}
