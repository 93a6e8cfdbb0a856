//! The Python package's tests, run from `cargo test --workspace --release`.
//!
//! Why from a Rust test: the README's one test command (which CI runs) then covers the
//! wheel too. This test does what a user on a fresh machine does: creates a virtual
//! environment, installs maturin, gymnasium, numpy, pytest, hypothesis, ray and pyarrow into
//! it from PyPI, builds the wheel with maturin from this repository, installs it, and runs
//! `pytest python/tests` against the installed package (from outside the source tree, so the
//! installed wheel is what is imported).
//!
//! The environment is kept in cargo's target directory (`target/tmp/endonav-venv`) and
//! reused while it imports its packages; delete it to start over. Environment variables:
//! `ENDONAV_PYTHON` picks the interpreter (default `python3`); `ENDONAV_SKIP_PYTHON=1`
//! skips this test (it then says so). Without a Python interpreter the test is skipped
//! with a message, unless `ENDONAV_REQUIRE_PYTHON=1` (CI sets it), when it fails; every
//! other failure (no network for pip, a failing build or test) fails.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::Instant;

/// What the venv needs besides the wheel (the wheel is installed with `--no-deps`).
const REQUIREMENTS: &[&str] = &[
    "maturin>=1.16,<2",
    "gymnasium>=1.0",
    "numpy>=1.21",
    "pytest>=7",
    // property tests of the Python API (python/tests/test_properties.py)
    "hypothesis>=6",
    // python -m endonav.ray (the experiment grid on Ray) and its test; about 50 s to install.
    "ray>=2.9,<3",
    // python -m endonav.ray --storage URI (pyarrow.fs) and its test; about 23 s to install.
    "pyarrow>=14",
];

fn run(cmd: &mut Command, what: &str) -> Result<String, String> {
    let out = cmd
        .output()
        .map_err(|e| format!("{what}: cannot start {cmd:?}: {e}"))?;
    let text = format!(
        "{}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    if out.status.success() {
        Ok(text)
    } else {
        Err(format!("{what} failed ({}):\n{text}", out.status))
    }
}

fn venv_bin(venv: &Path, exe: &str) -> PathBuf {
    if cfg!(windows) {
        venv.join("Scripts").join(format!("{exe}.exe"))
    } else {
        venv.join("bin").join(exe)
    }
}

#[test]
fn python_package_builds_and_passes_pytest() -> Result<(), String> {
    if std::env::var("ENDONAV_SKIP_PYTHON").as_deref() == Ok("1") {
        eprintln!("SKIPPED: the Python package tests (ENDONAV_SKIP_PYTHON=1)");
        return Ok(());
    }
    let python = std::env::var("ENDONAV_PYTHON").unwrap_or_else(|_| "python3".into());
    if Command::new(&python).arg("--version").output().is_err() {
        if std::env::var("ENDONAV_REQUIRE_PYTHON").as_deref() == Ok("1") {
            return Err(format!(
                "no Python interpreter '{python}' and ENDONAV_REQUIRE_PYTHON=1: install \
                 Python >= 3.9 with venv (Debian: python3 python3-venv)"
            ));
        }
        eprintln!(
            "SKIPPED: the Python package tests: no Python interpreter '{python}' \
             (install Python >= 3.9 with venv, or set ENDONAV_PYTHON)"
        );
        return Ok(());
    }
    let crate_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    let tmp = Path::new(env!("CARGO_TARGET_TMPDIR"));
    let venv = tmp.join("endonav-venv");
    let py = venv_bin(&venv, "python");
    let t0 = Instant::now();

    // 1. The virtual environment with the build and test tools.
    let check = [
        "-c",
        "import maturin, gymnasium, numpy, pytest, ray, hypothesis, pyarrow",
    ];
    if !(py.exists()
        && Command::new(&py)
            .args(check)
            .output()
            .is_ok_and(|o| o.status.success()))
    {
        run(
            Command::new(&python)
                .args(["-m", "venv", "--clear"])
                .arg(&venv),
            "creating the virtual environment",
        )?;
        run(
            Command::new(&py)
                .args([
                    "-m",
                    "pip",
                    "install",
                    "--quiet",
                    "--disable-pip-version-check",
                ])
                .args(REQUIREMENTS),
            "pip install (needs PyPI)",
        )?;
    }
    let t_venv = t0.elapsed().as_secs_f64();

    // 2. The wheel, built as a user would, then installed.
    let wheels = tmp.join("endonav-wheels");
    let _ = std::fs::remove_dir_all(&wheels);
    run(
        Command::new(venv_bin(&venv, "maturin"))
            .args(["build", "--release", "--quiet", "-m"])
            .arg(crate_dir.join("Cargo.toml"))
            .arg("--out")
            .arg(&wheels)
            .arg("-i")
            .arg(&py),
        "maturin build",
    )?;
    let wheel = std::fs::read_dir(&wheels)
        .map_err(|e| format!("{}: {e}", wheels.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .find(|p| p.extension().is_some_and(|x| x == "whl"))
        .ok_or_else(|| format!("maturin wrote no wheel into {}", wheels.display()))?;
    run(
        Command::new(&py)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .args(["--force-reinstall", "--no-deps"])
            .arg(&wheel),
        "installing the wheel",
    )?;
    let t_build = t0.elapsed().as_secs_f64();

    // 3. pytest, from outside the source tree. The Ray test drives the workspace's
    // `endonav` binary (built by the same `cargo test --workspace --release`).
    let endonav = tmp
        .parent()
        .map(|t| {
            t.join("release")
                .join(format!("endonav{}", std::env::consts::EXE_SUFFIX))
        })
        .filter(|p| p.exists())
        .ok_or_else(|| {
            format!(
                "no endonav binary beside {}: build it first (cargo build --release, or the \
                 README's `cargo test --workspace --release`, which builds it)",
                tmp.display()
            )
        })?;
    let out = run(
        Command::new(&py)
            .current_dir(tmp)
            .env("ENDONAV_BIN", &endonav)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(crate_dir.join("tests")),
        "pytest python/tests",
    )?;
    eprintln!("{out}");
    eprintln!(
        "python package: venv {t_venv:.0} s, wheel {:.0} s, pytest {:.0} s",
        t_build - t_venv,
        t0.elapsed().as_secs_f64() - t_build
    );
    if !out.contains(" passed") {
        return Err(format!("pytest reported no passed tests:\n{out}"));
    }
    Ok(())
}
