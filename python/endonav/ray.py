"""Run an experiment grid on Ray: ``python -m endonav.ray run SPEC --out DIR``.

Every (reward, seed) run of an experiment spec (the format of ``endonav experiment run``,
unchanged) becomes one Ray task with declared resources (``--cpus-per-trial``). A task runs
the Rust trainer as the ``endonav`` binary::

    endonav experiment run SPEC --out DIR --resume --only r1-seed0

so it writes its run folder ``DIR/runs/r1-seed0/`` exactly as a local run does, and
``endonav experiment report DIR`` works unchanged on the result.

Why the binary and not the wheel: a trial is then one operating-system process that owns its
run folder, can be killed as a whole (its process group) and holds the folder's lock
(``DIR/runs/<name>.lock``, an ``flock`` the kernel releases when the process dies), and its
exact resume from a checkpoint is the one ``endonav experiment run --resume`` already tests.
The trainer runs no Python, so there is no GIL to release.

Fault tolerance: a task whose worker dies (node lost, process killed) is retried by Ray
(``--retries``, default 3) on any worker; the retry resumes the run from its last checkpoint
and ends with the same numbers as an uninterrupted run. One writer per run folder: the
trainer is started with ``ENDONAV_EXIT_WITH_PARENT`` (it dies with its Ray worker, Linux)
and in its own process group; and a retried trial whose earlier trainer is still alive
anywhere that shares the lock finds the lock held (exit status 75) and waits for it.

Storage: ``--out`` must be a folder every node reaches at the same path (NFS or another
shared file system; a local folder on one machine). Object-store URIs are not supported:
the trainer writes its folder in place and the one-writer lock needs file locks.

Progress: a table of trials (state, steps, last evaluation success, node, attempts) is
printed while the grid runs; Ray's dashboard works as usual (``ray[default]``).
"""

from __future__ import annotations

import argparse
import csv
import json
import os
import shutil
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

#: Exit status of ``endonav`` when a live process holds the run folder's lock.
LOCKED_EXIT = 75


class RayGridError(RuntimeError):
    """A grid that cannot run: no binary, a bad spec, a trial that failed for good."""


def find_endonav(explicit: str | None = None) -> str:
    """The ``endonav`` binary: ``explicit``, else ``$ENDONAV_BIN``, else ``endonav`` on PATH."""
    for candidate in (explicit, os.environ.get("ENDONAV_BIN")):
        if candidate:
            if not (os.path.isfile(candidate) and os.access(candidate, os.X_OK)):
                raise RayGridError(f"endonav binary {candidate!r} is not an executable file")
            return os.path.abspath(candidate)
    found = shutil.which("endonav")
    if found is None:
        raise RayGridError(
            "no endonav binary: build it (cargo build --release) and pass --endonav "
            "target/release/endonav, set ENDONAV_BIN, or put it on PATH"
        )
    return found


def plan(endonav: str, spec: str, out: str) -> dict:
    """``endonav experiment plan SPEC --out OUT --json``: creates or checks the folder."""
    proc = subprocess.run(
        [endonav, "experiment", "plan", spec, "--out", out, "--json"],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise RayGridError(f"endonav experiment plan {spec}: {proc.stderr.strip()}")
    return json.loads(proc.stdout)


def _node_file(out: str, name: str) -> Path:
    return Path(out) / "runs" / f"{name}.node.json"


def run_trial(endonav: str, spec: str, out: str, name: str, lock_wait_s: float = 600.0) -> dict:
    """One trial: the trainer on run ``name`` until it finishes; returns its done marker.

    Runs in a Ray worker (or anywhere). Raises on a trainer failure, so Ray retries it.
    """
    node = _node_file(out, name)
    history = []
    if node.exists():
        try:
            history = json.loads(node.read_text()).get("attempts", [])
        except (OSError, ValueError):
            history = []
    history.append({"host": socket.gethostname(), "worker_pid": os.getpid(), "start": time.time()})
    tmp = node.with_suffix(".tmp")
    tmp.write_text(json.dumps({"attempts": history}, indent=1))
    os.replace(tmp, node)

    cmd = [endonav, "experiment", "run", spec, "--out", out, "--resume", "--only", name]
    env = dict(os.environ, ENDONAV_EXIT_WITH_PARENT=str(os.getpid()))
    deadline = time.monotonic() + lock_wait_s
    while True:
        proc = subprocess.Popen(
            cmd,
            env=env,
            stdout=subprocess.DEVNULL,
            stderr=subprocess.PIPE,
            text=True,
            start_new_session=True,
        )
        try:
            _, err = proc.communicate()
        except BaseException:
            # The task is cancelled or the worker shuts down: stop the whole trainer group.
            try:
                os.killpg(proc.pid, signal.SIGKILL)
            except ProcessLookupError:
                pass
            raise
        if proc.returncode == 0:
            break
        if proc.returncode == LOCKED_EXIT and time.monotonic() < deadline:
            # An earlier attempt's trainer is still alive: wait until it is gone.
            time.sleep(1.0)
            continue
        tail = "\n".join(err.strip().splitlines()[-8:])
        raise RayGridError(f"{name}: endonav exited with status {proc.returncode}:\n{tail}")
    done = Path(out) / "runs" / f"{name}.done.json"
    return json.loads(done.read_text())


def _last_row(path: Path) -> dict | None:
    try:
        with path.open(newline="") as f:
            rows = list(csv.DictReader(f))
    except OSError:
        return None
    return rows[-1] if rows else None


def trial_progress(out: str, name: str) -> dict:
    """What the run folder says of a trial: steps, last evaluation success, node, attempts."""
    run = Path(out) / "runs" / name
    progress = _last_row(run / "progress.csv") or {}
    metrics = _last_row(run / "metrics.csv") or {}
    try:
        attempts = json.loads(_node_file(out, name).read_text()).get("attempts", [])
    except (OSError, ValueError):
        attempts = []
    return {
        "steps": progress.get("exploration_steps") or metrics.get("exploration_steps") or "0",
        "success": metrics.get("success_rate", ""),
        "node": attempts[-1]["host"] if attempts else "",
        "attempts": len(attempts),
    }


def _table(out: str, names: list, states: dict) -> str:
    lines = [f"{'trial':<14} {'state':<9} {'steps':>9} {'last eval':>9} {'tries':>5}  node"]
    for name in names:
        p = trial_progress(out, name)
        success = f"{float(p['success']) * 100:.1f} %" if p["success"] else "-"
        lines.append(
            f"{name:<14} {states[name]:<9} {p['steps']:>9} {success:>9} {p['attempts']:>5}  {p['node']}"
        )
    return "\n".join(lines)


def run_grid(
    spec: str,
    out: str,
    address: str | None = None,
    cpus_per_trial: float = 1.0,
    retries: int = 3,
    endonav: str | None = None,
    quiet: bool = False,
    poll_s: float = 2.0,
) -> dict:
    """Runs every unfinished run of ``spec`` into ``out`` on Ray; returns each run's marker."""
    import ray

    binary = find_endonav(endonav)
    spec = os.path.abspath(spec)
    out = os.path.abspath(out)
    grid = plan(binary, spec, out)
    names = [r["name"] for r in grid["runs"]]
    states = {r["name"]: ("finished" if r["status"] == "finished" else "pending") for r in grid["runs"]}
    started_here = False
    if not ray.is_initialized():
        ray.init(address=address, log_to_driver=False)
        started_here = True
    try:
        trial = ray.remote(run_trial).options(
            num_cpus=cpus_per_trial, max_retries=retries, retry_exceptions=True
        )
        pending = {trial.remote(binary, spec, out, n): n for n in names if states[n] != "finished"}
        for n in pending.values():
            states[n] = "running"
        results, failures = {}, {}
        last, last_states, last_print, drawn = "", None, 0.0, 0
        tty = sys.stdout.isatty()
        while pending:
            ready, _ = ray.wait(list(pending), num_returns=1, timeout=poll_s)
            for ref in ready:
                n = pending.pop(ref)
                try:
                    results[n] = ray.get(ref)
                    states[n] = "finished"
                except Exception as e:  # a trial that failed after all retries
                    failures[n] = e
                    states[n] = "failed"
            table = _table(out, names, states)
            if quiet or table == last:
                continue
            if tty:
                # Redraw the table in place.
                sys.stdout.write(f"\x1b[{drawn}F\x1b[J" if drawn else "")
                print(table, flush=True)
                drawn = table.count("\n") + 1
            elif states != last_states or time.monotonic() - last_print > 60:
                # A log: on each change of state, else once a minute.
                print(table + "\n", flush=True)
                last_print = time.monotonic()
            last, last_states = table, dict(states)
        if not quiet and not tty:
            print(_table(out, names, states) + "\n", flush=True)
        for n in names:
            if n not in results and n not in failures:
                results[n] = json.loads((Path(out) / "runs" / f"{n}.done.json").read_text())
        if failures:
            raise RayGridError(
                "; ".join(f"{n}: {e}" for n, e in failures.items())
                + f" (the other runs are in {out}; rerun the same command to retry)"
            )
        return results
    finally:
        if started_here:
            ray.shutdown()


def main(argv: list | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m endonav.ray", description="Run an endonav experiment grid on Ray."
    )
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run every (reward, seed) run of a spec as a Ray task")
    r.add_argument("spec", help="experiment spec (TOML, as for `endonav experiment run`)")
    r.add_argument("--out", required=True, help="experiment folder, reachable by every node")
    r.add_argument("--address", default=None, help="Ray cluster: auto, HOST:PORT, or none for a local one")
    r.add_argument("--cpus-per-trial", type=float, default=1.0, help="CPUs Ray reserves per trial")
    r.add_argument("--retries", type=int, default=3, help="retries of a trial whose worker died")
    r.add_argument("--endonav", default=None, help="the endonav binary (default: $ENDONAV_BIN or PATH)")
    args = p.parse_args(argv)
    try:
        run_grid(
            args.spec,
            args.out,
            address=args.address,
            cpus_per_trial=args.cpus_per_trial,
            retries=args.retries,
            endonav=args.endonav,
        )
    except RayGridError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"all runs finished; report with: endonav experiment report {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
