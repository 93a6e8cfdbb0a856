"""``python -m endonav.ray``: a spec's grid on a local Ray cluster equals the local run, also
when a trial's worker is SIGKILLed after its first checkpoint (Ray retries it, the retry
resumes from the checkpoint), and ``endonav experiment report`` works on the result.

Needs the ``endonav`` binary: ``$ENDONAV_BIN`` (python/tests/python_package.rs sets it to the
workspace's target/release/endonav).
"""

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import ray  # noqa: F401  (the test is about Ray: fail, do not skip, without it)

from endonav import ray as endonav_ray

SPEC = """
name = "ray-tiny"
description = "one reward, two seeds, a few hundred steps"
rewards = ["r1"]
seeds = [0, 1]
[learner]
total_steps = 1200
n_envs = 2
phase_steps = 50
heatup_steps = 100
updates_per_step = 0.1
lstm_units = 8
hidden = [16]
batch_size = 4
sequence_steps = 4
burn_in_steps = 2
eval_every_steps = 400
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
"""


@pytest.fixture
def endonav_bin():
    path = os.environ.get("ENDONAV_BIN")
    if not path:
        pytest.fail("ENDONAV_BIN is not set (python_package.rs sets it to target/release/endonav)")
    return path


def numbers(run: Path) -> list:
    """metrics.csv without its wall-clock column."""
    lines = (run / "metrics.csv").read_text().splitlines()
    wall = lines[0].split(",").index("wall_s")
    return [",".join(c for i, c in enumerate(l.split(",")) if i != wall) for l in lines]


def test_missing_binary_is_a_clear_error(tmp_path):
    with pytest.raises(endonav_ray.RayGridError, match="not an executable"):
        endonav_ray.find_endonav(str(tmp_path / "no-such-endonav"))


def test_grid_on_ray_survives_a_killed_worker_and_matches_a_local_run(tmp_path, endonav_bin):
    spec = tmp_path / "tiny.toml"
    spec.write_text(SPEC)

    # The reference: the same grid run locally, uninterrupted.
    ref = tmp_path / "ref"
    subprocess.run(
        [endonav_bin, "experiment", "run", str(spec), "--out", str(ref)],
        check=True,
        capture_output=True,
    )

    grid = tmp_path / "grid"
    driver = subprocess.Popen(
        [sys.executable, "-m", "endonav.ray", "run", str(spec), "--out", str(grid),
         "--cpus-per-trial", "1", "--endonav", endonav_bin],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    # Kill r1-seed0's Ray worker once the run has a checkpoint and before it finishes.
    run = grid / "runs" / "r1-seed0"
    node = grid / "runs" / "r1-seed0.node.json"
    done = grid / "runs" / "r1-seed0.done.json"
    killed = None
    t0 = time.monotonic()
    while killed is None and time.monotonic() - t0 < 300:
        assert driver.poll() is None, driver.stdout.read()
        if (run / "checkpoint" / "checkpoint.bin").exists() and node.exists():
            assert not done.exists(), "the run finished before the worker could be killed"
            pid = json.loads(node.read_text())["attempts"][-1]["worker_pid"]
            os.kill(pid, signal.SIGKILL)
            killed = pid
        time.sleep(0.01)
    assert killed is not None, "no checkpoint appeared"
    out, _ = driver.communicate(timeout=600)
    assert driver.returncode == 0, out

    attempts = json.loads(node.read_text())["attempts"]
    assert len(attempts) >= 2, attempts
    assert attempts[0]["worker_pid"] == killed
    assert "r1-seed0" in out and "finished" in out, out
    for name in ["r1-seed0", "r1-seed1"]:
        assert numbers(grid / "runs" / name) == numbers(ref / "runs" / name), name
        assert (grid / "runs" / f"{name}.done.json").exists()

    # The report reads the Ray-made folder as it reads a local one.
    rep = subprocess.run(
        [endonav_bin, "experiment", "report", str(grid)], capture_output=True, text=True
    )
    assert rep.returncode == 0, rep.stderr
    assert "| R1 |" in (grid / "REPORT.md").read_text()
