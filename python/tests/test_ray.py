"""``python -m endonav.ray`` (issue 17) on a local Ray cluster:

- a grid of 2 rewards × 1 seed runs to a report, equal to the local run, also when a trial's
  worker is SIGKILLed after its first checkpoint (Ray retries it, the retry resumes);
- the same with the experiment folder in storage given as a URI (``file://``, pyarrow's
  LocalFileSystem: the code path of ``s3://`` and ``gs://``), the kill included;
- bad input (an unknown spec key, an unreachable ``--address``, a missing storage path) is a
  clear error that names it, exits non-zero and leaves nothing behind.

Needs the ``endonav`` binary: ``$ENDONAV_BIN`` (python/tests/python_package.rs sets it to the
workspace's target/release/endonav).
"""

import json
import os
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import pytest

import pyarrow  # noqa: F401  (--storage needs it: fail, do not skip, without it)
import ray  # noqa: F401  (the test is about Ray: fail, do not skip, without it)

from endonav import ray as endonav_ray

SPEC = """
name = "ray-tiny"
description = "two rewards, one seed, a thousand steps"
rewards = ["r1", "r4"]
seeds = [0]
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

RUNS = ["r1-seed0", "r4-seed0"]


@pytest.fixture(scope="module")
def endonav_bin():
    path = os.environ.get("ENDONAV_BIN")
    if not path:
        pytest.fail("ENDONAV_BIN is not set (python_package.rs sets it to target/release/endonav)")
    return path


@pytest.fixture(scope="module")
def cluster():
    """A local Ray cluster of 2 CPUs, shared by the grid tests (a cluster start costs 5–15 s
    here); each test's driver joins it with ``--address``, as on a real cluster."""
    ray.init(address="local", num_cpus=2, log_to_driver=False)
    try:
        yield ray.get_runtime_context().gcs_address
    finally:
        ray.shutdown()


@pytest.fixture(scope="module")
def spec(tmp_path_factory):
    path = tmp_path_factory.mktemp("spec") / "tiny.toml"
    path.write_text(SPEC)
    return path


@pytest.fixture(scope="module")
def ref(tmp_path_factory, spec, endonav_bin):
    """The same grid run locally, uninterrupted: started here (so it overlaps the cluster's
    start), its folder returned by the function this fixture gives once it has finished."""
    out = tmp_path_factory.mktemp("ref") / "ref"
    proc = subprocess.Popen(
        [endonav_bin, "experiment", "run", str(spec), "--out", str(out)],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )

    err = []

    def finished() -> Path:
        if not err:
            err.append(proc.communicate()[1])
        assert proc.returncode == 0, err[0]
        return out

    yield finished
    if proc.poll() is None:
        proc.kill()
        proc.wait()


def numbers(run: Path) -> list:
    """metrics.csv without its wall-clock column."""
    lines = (run / "metrics.csv").read_text().splitlines()
    wall = lines[0].split(",").index("wall_s")
    return [",".join(c for i, c in enumerate(l.split(",")) if i != wall) for l in lines]


def driver(*args) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "endonav.ray", "run", *map(str, args)],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )


def kill_after_first_checkpoint(proc: subprocess.Popen, folder: Path, name: str) -> int:
    """SIGKILLs the Ray worker of trial ``name`` once ``folder`` (the experiment folder the
    trials write, or the storage folder they upload to) has its checkpoint, before it ends."""
    run = folder / "runs" / name
    node = folder / "runs" / f"{name}.node.json"
    done = folder / "runs" / f"{name}.done.json"
    t0 = time.monotonic()
    while time.monotonic() - t0 < 300:
        assert proc.poll() is None, proc.stdout.read()
        if (run / "checkpoint" / "checkpoint.bin").exists() and node.exists():
            assert not done.exists(), "the run finished before the worker could be killed"
            pid = json.loads(node.read_text())["attempts"][-1]["worker_pid"]
            os.kill(pid, signal.SIGKILL)
            return pid
        time.sleep(0.01)
    raise AssertionError("no checkpoint appeared")


def check_grid(proc, killed, folder: Path, out: Path, ref: Path):
    """The driver succeeded, the killed trial was retried, every run equals the local one."""
    log, _ = proc.communicate(timeout=600)
    assert proc.returncode == 0, log
    attempts = json.loads((folder / "runs" / "r1-seed0.node.json").read_text())["attempts"]
    assert len(attempts) >= 2, attempts
    assert attempts[0]["worker_pid"] == killed
    assert not attempts[0]["from_checkpoint"] and attempts[-1]["from_checkpoint"], attempts
    assert "r1-seed0" in log and "finished" in log, log
    for name in RUNS:
        assert numbers(out / "runs" / name) == numbers(ref() / "runs" / name), name
        assert (out / "runs" / f"{name}.done.json").exists()


def check_report(out: Path, endonav_bin):
    """``endonav experiment report`` reads the Ray-made folder as it reads a local one."""
    rep = subprocess.run([endonav_bin, "experiment", "report", str(out)], capture_output=True, text=True)
    assert rep.returncode == 0, rep.stderr
    report = (out / "REPORT.md").read_text()
    assert "| R1 |" in report and "| R4 |" in report, report


def test_missing_binary_is_a_clear_error(tmp_path):
    with pytest.raises(endonav_ray.RayGridError, match="not an executable"):
        endonav_ray.find_endonav(str(tmp_path / "no-such-endonav"))


def test_a_trial_uses_the_spec_file_where_it_is_else_its_text(tmp_path):
    spec = tmp_path / "tiny.toml"
    spec.write_text(SPEC)
    assert endonav_ray._spec_here(str(spec), SPEC, None) == str(spec)
    # Another node: the driver's path is missing (or holds other text), so the text is used.
    other = tmp_path / "node"
    other.mkdir()
    assert endonav_ray._spec_here(str(tmp_path / "gone.toml"), SPEC, None) is None
    made = endonav_ray._spec_here(str(tmp_path / "gone.toml"), SPEC, other)
    assert made == str(other / "gone.toml") and Path(made).read_text() == SPEC
    assert endonav_ray._spec_here(str(spec), SPEC + "#", other) == str(other / "tiny.toml")


def test_trials_no_node_can_take_are_named():
    nodes = [{"Alive": True, "Resources": {"CPU": 2.0}}, {"Alive": False, "Resources": {"CPU": 64.0, "GPU": 8.0}}]
    assert endonav_ray.unplaceable(nodes, 2, 0) == []
    assert endonav_ray.unplaceable(nodes, 4, 0) == ["--cpus-per-trial 4: the largest node has 2 CPUs"]
    assert endonav_ray.unplaceable(nodes, 1, 1) == ["--gpus-per-trial 1: the largest node has 0 GPUs"]


def test_grid_on_ray_survives_a_killed_worker_and_reports(tmp_path, ref, cluster, spec, endonav_bin):
    t0 = time.monotonic()
    grid = tmp_path / "grid"
    proc = driver(
        spec, "--out", grid, "--address", cluster, "--cpus-per-trial", 1, "--endonav", endonav_bin
    )
    killed = kill_after_first_checkpoint(proc, grid, "r1-seed0")
    check_grid(proc, killed, grid, grid, ref)
    check_report(grid, endonav_bin)
    print(f"grid on Ray, shared folder, a kill: {time.monotonic() - t0:.1f} s")


def test_grid_with_storage_uri_survives_a_killed_worker(tmp_path, ref, cluster, spec, endonav_bin):
    t0 = time.monotonic()
    store = tmp_path / "store"  # the "bucket": it exists, the experiment folder in it not yet
    store.mkdir()
    out = tmp_path / "results"
    proc = driver(
        spec, "--storage", store.as_uri() + "/exp", "--out", out, "--sync-every", 0.2,
        "--address", cluster, "--endonav", endonav_bin,
    )
    killed = kill_after_first_checkpoint(proc, store / "exp", "r1-seed0")
    check_grid(proc, killed, store / "exp", out, ref)
    # --out is a whole experiment folder, every run finished (what the report needs; the
    # report itself is the test above's, 5 s saved here).
    listed = subprocess.run(
        [endonav_bin, "experiment", "plan", str(spec), "--out", str(out), "--json", "--dry-run"],
        capture_output=True, text=True, check=True,
    )
    assert [r["status"] for r in json.loads(listed.stdout)["runs"]] == ["finished"] * 2
    # The store holds the whole experiment; --out got it without the checkpoints.
    assert not list(out.glob("runs/*/checkpoint/checkpoint.bin"))
    for name in RUNS:
        assert (store / "exp" / "runs" / name / "checkpoint" / "checkpoint.bin").exists()
        assert numbers(store / "exp" / "runs" / name) == numbers(ref() / "runs" / name)
    print(f"grid on Ray, file:// storage, a kill: {time.monotonic() - t0:.1f} s")


def bad_run(tmp_path, *args):
    """Runs the driver on bad input; returns its exit status, its stderr and the seconds."""
    t0 = time.monotonic()
    proc = subprocess.run(
        [sys.executable, "-m", "endonav.ray", "run", *map(str, args)],
        capture_output=True,
        text=True,
        timeout=120,
    )
    return proc.returncode, proc.stderr, time.monotonic() - t0


def test_an_unknown_spec_key_is_refused_before_anything_is_written(tmp_path, endonav_bin):
    spec = tmp_path / "bad.toml"
    spec.write_text(SPEC.replace("[task]\n", "[task]\nmax_stepz = 3\n"))
    out = tmp_path / "grid"
    rc, err, _ = bad_run(tmp_path, spec, "--out", out, "--endonav", endonav_bin)
    assert rc != 0
    assert "max_stepz" in err and "bad.toml" in err, err
    assert not out.exists()


def test_an_unreachable_address_fails_within_a_bounded_time(tmp_path, spec, endonav_bin):
    out = tmp_path / "grid"
    rc, err, took = bad_run(
        tmp_path, spec, "--out", out, "--address", "127.0.0.1:1", "--endonav", endonav_bin
    )
    assert rc != 0
    assert "127.0.0.1:1" in err and "cannot reach" in err, err
    assert took < 30, took
    assert not out.exists()
    # An address that accepts connections but where no Ray cluster answers: ray.init would
    # retry for minutes; the driver gives up after --connect-timeout.
    with socket.create_server(("127.0.0.1", 0)) as silent:
        addr = f"127.0.0.1:{silent.getsockname()[1]}"
        rc, err, took = bad_run(
            tmp_path, spec, "--out", out, "--address", addr, "--connect-timeout", 3,
            "--endonav", endonav_bin,
        )
    assert rc != 0
    assert addr in err and "no Ray cluster answered within 3 s" in err, err
    assert took < 30, took
    assert not out.exists()


def test_a_missing_storage_path_is_refused(tmp_path, spec, endonav_bin):
    # --out in a folder that does not exist (a share that is not mounted)
    out = tmp_path / "not-mounted" / "grid"
    rc, err, _ = bad_run(tmp_path, spec, "--out", out, "--endonav", endonav_bin)
    assert rc != 0 and "not-mounted" in err and "does not exist" in err, err
    assert not out.parent.exists()
    # --storage under a folder that does not exist
    uri = (tmp_path / "no-bucket").as_uri() + "/exp"
    out = tmp_path / "grid"
    rc, err, _ = bad_run(tmp_path, spec, "--storage", uri, "--out", out, "--endonav", endonav_bin)
    assert rc != 0 and "no-bucket" in err and "does not exist" in err, err
    assert not out.exists() and not (tmp_path / "no-bucket").exists()
    # a URI pyarrow cannot open
    rc, err, _ = bad_run(
        tmp_path, spec, "--storage", "nosuchfs://x/exp", "--out", out, "--endonav", endonav_bin
    )
    assert rc != 0 and "nosuchfs://x/exp" in err, err
    assert not out.exists()
