"""Run an experiment grid on Ray: ``python -m endonav.ray run SPEC --out DIR``.

Every (reward, seed) run of an experiment spec (the format of ``endonav experiment run``,
unchanged) becomes one Ray task with declared resources (``--cpus-per-trial``,
``--gpus-per-trial``). A task runs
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

Storage, two kinds:

- ``--out DIR`` alone: DIR is a folder every node reaches at the same path (NFS or another
  shared file system; on one machine, a local folder). Trials write their run folders there
  in place, under the ``flock`` above.
- ``--storage URI --out DIR``: the experiment folder lives at URI, any file system that
  ``pyarrow.fs`` opens (``s3://bucket/exp2``, ``gs://bucket/exp2``, ``file:///shared/exp2``,
  ``hdfs://...``). A trial works in a scratch folder on its node: it downloads its run folder
  from URI (so ``--resume`` starts from the last uploaded checkpoint), uploads the folder
  each time the trainer writes a checkpoint (the checkpoint last, after the files it is
  consistent with) and when the run finishes (its done marker last). When the grid ends the
  driver downloads URI into DIR, where ``endonav experiment report DIR`` reads it. One
  writer: a trial records its attempt in ``runs/<name>.node.json`` at URI and stops (and
  kills its trainer) when it finds a later attempt there before an upload.

Both need the parent of the folder to exist (``--out``'s parent, or URI's parent: the bucket
or folder that holds it): a share that is not mounted must not become a local folder.

Errors before anything starts: the spec and the folder are checked (``endonav experiment
plan --dry-run``), the storage opened and the cluster reached (in at most
``--connect-timeout`` seconds) before the experiment folder is created, so bad input leaves
nothing behind.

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
import tempfile
import threading
import time
import uuid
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


def plan(endonav: str, spec: str, out: str, dry_run: bool = False) -> dict:
    """``endonav experiment plan SPEC --out OUT --json``: creates or checks the folder.

    ``dry_run``: checks the spec and the folder and lists the runs, creating nothing.
    """
    cmd = [endonav, "experiment", "plan", spec, "--out", out, "--json"]
    proc = subprocess.run(cmd + (["--dry-run"] if dry_run else []), capture_output=True, text=True)
    if proc.returncode != 0:
        raise RayGridError(f"endonav experiment plan {spec}: {proc.stderr.strip()}")
    return json.loads(proc.stdout)


def check_parent(path: str, flag: str = "--out") -> None:
    """The parent folder of ``path`` must exist: a shared folder that is not mounted here must
    not silently become a local one."""
    parent = os.path.dirname(os.path.abspath(path))
    if not os.path.isdir(parent):
        raise RayGridError(
            f"{flag} {path}: its parent folder {parent} does not exist (is the shared folder "
            "mounted here?); create it first"
        )


class Store:
    """An experiment folder at a URI that ``pyarrow.fs`` opens: ``s3://bucket/exp``,
    ``gs://bucket/exp``, ``file:///shared/exp``, ``hdfs://...``. Paths are ``/``-relative to
    the folder (``runs/r1-seed0/metrics.csv``)."""

    def __init__(self, uri: str):
        try:
            import pyarrow.fs as pafs
        except ImportError as e:
            raise RayGridError(f"--storage {uri}: needs pyarrow (pip install pyarrow)") from e
        self._pafs = pafs
        self.uri = uri
        try:
            self.fs, root = pafs.FileSystem.from_uri(uri)
        except Exception as e:  # pyarrow.ArrowInvalid and friends: a URI it cannot open
            raise RayGridError(f"--storage {uri}: {e}") from e
        self.root = root.rstrip("/") or "/"
        # A local folder gets written through a temporary file and a rename; an object store
        # object appears whole when its upload completes.
        self._rename = isinstance(self.fs, pafs.LocalFileSystem)
        self._made = set()  # folders already created (one request each on an object store)

    def check(self) -> None:
        """The folder's parent (bucket or folder) must exist, the folder be one if it exists."""
        FileType = self._pafs.FileType
        parent = self.root.rsplit("/", 1)[0] if "/" in self.root.strip("/") else ""
        if self.root.startswith("/") and not parent:
            parent = "/"
        try:
            if parent and self.fs.get_file_info(parent).type != FileType.Directory:
                raise RayGridError(
                    f"--storage {self.uri}: its parent {parent} does not exist; create that "
                    "folder (or bucket) first"
                )
            me = self.fs.get_file_info(self.root).type
        except RayGridError:
            raise
        except Exception as e:
            raise RayGridError(f"--storage {self.uri}: cannot reach it: {e}") from e
        if not parent and me != FileType.Directory:
            raise RayGridError(f"--storage {self.uri}: the bucket {self.root} does not exist")
        if me == FileType.File:
            raise RayGridError(f"--storage {self.uri}: is a file, not a folder")
        if me == FileType.Directory and self.read("spec.toml") is None and self.files("", False):
            raise RayGridError(
                f"--storage {self.uri}: holds files but no spec.toml: not an experiment folder"
            )

    def _p(self, rel: str) -> str:
        return f"{self.root}/{rel}" if rel else self.root

    def read(self, rel: str) -> bytes | None:
        """The file's bytes, ``None`` if it does not exist."""
        try:
            with self.fs.open_input_stream(self._p(rel)) as f:
                return f.read()
        except OSError:
            if self.fs.get_file_info(self._p(rel)).type == self._pafs.FileType.NotFound:
                return None
            raise

    def write(self, rel: str, data: bytes) -> None:
        path = self._p(rel)
        folder = path.rsplit("/", 1)[0]
        if folder not in self._made:
            self.fs.create_dir(folder, recursive=True)
            self._made.add(folder)
        target = f"{path}.{uuid.uuid4().hex[:8]}.part" if self._rename else path
        with self.fs.open_output_stream(target) as f:
            f.write(data)
        if self._rename:
            self.fs.move(target, path)

    def files(self, rel: str, recursive: bool = True) -> list:
        """Relative paths of the files under ``rel`` (none if it does not exist)."""
        sel = self._pafs.FileSelector(self._p(rel), recursive=recursive, allow_not_found=True)
        n = len(self.root) + 1
        return [
            i.path[n:]
            for i in self.fs.get_file_info(sel)
            if i.type == self._pafs.FileType.File and not i.path.endswith(".part")
        ]

    def download(self, rels: list, local: Path) -> None:
        """Copies the files ``rels`` into the local folder ``local`` (same relative paths)."""
        for rel in rels:
            data = self.read(rel)
            if data is None:
                continue
            dest = local / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            tmp = dest.with_name(dest.name + ".part")
            tmp.write_bytes(data)
            os.replace(tmp, dest)


def _read_text(where, rel: str) -> str | None:
    """A file of the experiment folder ``where`` (a local path or a :class:`Store`)."""
    if isinstance(where, Store):
        data = where.read(rel)
        return None if data is None else data.decode()
    try:
        return (Path(where) / rel).read_text()
    except OSError:
        return None


def _write_text(where, rel: str, text: str) -> None:
    if isinstance(where, Store):
        where.write(rel, text.encode())
        return
    dest = Path(where) / rel
    tmp = dest.with_name(dest.name + ".tmp")
    tmp.write_text(text)
    os.replace(tmp, dest)


def _attempts(where, name: str) -> list:
    try:
        return json.loads(_read_text(where, f"runs/{name}.node.json") or "{}").get("attempts", [])
    except ValueError:
        return []


def _record_attempt(where, name: str, **extra) -> dict:
    """Appends this attempt (id, host, worker pid, start time, ``extra``: whether it starts
    from a checkpoint, its scratch folder) to ``runs/<name>.node.json``."""
    me = {
        "id": uuid.uuid4().hex,
        "host": socket.gethostname(),
        "worker_pid": os.getpid(),
        "start": time.time(),
        **extra,
    }
    history = _attempts(where, name) + [me]
    _write_text(where, f"runs/{name}.node.json", json.dumps({"attempts": history}, indent=1))
    return me


class _LostOwnership(RuntimeError):
    pass


def _train(cmd: list, name: str, lock_wait_s: float, uploader=None) -> None:
    """Runs the trainer ``cmd`` to its end (waiting while a live earlier attempt holds the
    run's lock); raises on a failure, so Ray retries the trial."""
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
        if uploader is not None:
            uploader.proc = proc
        try:
            _, err = proc.communicate()
        except BaseException:
            # The task is cancelled or the worker shuts down: stop the whole trainer group.
            _kill_group(proc)
            raise
        if uploader is not None and uploader.error is not None:
            raise RayGridError(f"{name}: {uploader.error}")
        if proc.returncode == 0:
            return
        if proc.returncode == LOCKED_EXIT and time.monotonic() < deadline:
            # An earlier attempt's trainer is still alive: wait until it is gone.
            time.sleep(1.0)
            continue
        tail = "\n".join(err.strip().splitlines()[-8:])
        raise RayGridError(f"{name}: endonav exited with status {proc.returncode}:\n{tail}")


def _kill_group(proc) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass


def run_trial(
    endonav: str, spec: str, spec_text: str, out: str, name: str, lock_wait_s: float = 600.0
) -> dict:
    """One trial in a shared folder: the trainer on run ``name`` until it finishes; returns
    its done marker. Runs in a Ray worker (or anywhere). Raises on a trainer failure."""
    ck = Path(out) / "runs" / name / "checkpoint" / "checkpoint.bin"
    _record_attempt(out, name, from_checkpoint=ck.exists())
    scratch = None
    try:
        spec_file = _spec_here(spec, spec_text, None)
        if spec_file is None:  # not on this node: its text in a scratch folder
            scratch = Path(tempfile.mkdtemp(prefix=f"endonav-{name}-"))
            spec_file = _spec_here(spec, spec_text, scratch)
        cmd = [endonav, "experiment", "run", spec_file, "--out", out, "--resume", "--only", name]
        _train(cmd, name, lock_wait_s)
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)
    return json.loads((Path(out) / "runs" / f"{name}.done.json").read_text())


class _Uploader:
    """Uploads a trial's run folder from its scratch copy to the store: each time the trainer
    writes a new checkpoint, and at the end.

    Consistency: the checkpoint is read first and uploaded last. Every row and file of the
    run up to the checkpoint's step was written before the checkpoint (the trainer appends
    the evaluation row and saves ``best/`` before it checkpoints), so whenever the store holds
    a checkpoint it also holds everything a resume from it needs; rows written after it are
    dropped by the resume (``truncate_rows``), and a partial last CSV row is not uploaded.
    """

    def __init__(self, store: Store, exp: Path, name: str, attempt: str, sync_s: float):
        self.store, self.exp, self.name, self.attempt, self.sync_s = store, exp, name, attempt, sync_s
        self.run = exp / "runs" / name
        self.last = None  # (inode, mtime, size) of the checkpoint last uploaded
        self.sent = {}  # relative path -> bytes last uploaded (to skip unchanged files)
        self.proc = None
        self.error = None
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._loop, daemon=True)

    def start(self) -> None:
        self._thread.start()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join()

    def _loop(self) -> None:
        while not self._stop.wait(self.sync_s):
            try:
                self.sync()
            except Exception as e:  # the store failed, or a later attempt owns the run
                self.error = e
                if self.proc is not None:
                    _kill_group(self.proc)
                return

    def _check_owner(self) -> None:
        attempts = _attempts(self.store, self.name)
        if attempts and attempts[-1].get("id") != self.attempt:
            raise _LostOwnership(
                f"a later attempt ({attempts[-1].get('host')}, pid {attempts[-1].get('worker_pid')}) "
                "owns the run now; this one stopped"
            )

    def sync(self, final: bool = False) -> None:
        ck = self.run / "checkpoint" / "checkpoint.bin"
        try:
            st = ck.stat()
            key = (st.st_ino, st.st_mtime_ns, st.st_size)
        except FileNotFoundError:
            key = None
        if not final and (key is None or key == self.last):
            return
        self._check_owner()
        ck_bytes = ck.read_bytes() if key is not None else None
        for f in sorted(self.run.rglob("*")):
            if f == ck or f.name.endswith(".tmp") or not f.is_file():
                continue
            try:
                data = f.read_bytes()
            except FileNotFoundError:  # replaced while we listed
                continue
            if f.suffix == ".csv":
                data = data[: data.rfind(b"\n") + 1]  # whole rows only
            rel = f"runs/{self.name}/{f.relative_to(self.run).as_posix()}"
            if self.sent.get(rel) != data:
                self.store.write(rel, data)
                self.sent[rel] = data
        if ck_bytes is not None:
            self.store.write(f"runs/{self.name}/checkpoint/checkpoint.bin", ck_bytes)
        self.last = key


def _spec_here(spec: str, spec_text: str, scratch: Path | None) -> str | None:
    """The spec file on this node: the driver's own if it is here unchanged (so a learner
    preset beside it is found), else its text written into ``scratch`` (``None`` without
    one)."""
    try:
        if Path(spec).read_text() == spec_text:
            return spec
    except OSError:
        pass
    if scratch is None:
        return None
    path = scratch / Path(spec).name
    path.write_text(spec_text)
    return str(path)


def _remove_dead_scratch(store: Store, name: str, me: dict) -> None:
    """Removes the scratch folders that earlier attempts on this host left when their worker
    was killed (their ``finally`` never ran), once that worker is gone."""
    for a in _attempts(store, name)[:-1]:
        if a.get("host") != me["host"] or not a.get("scratch"):
            continue
        try:
            os.kill(a["worker_pid"], 0)
            continue  # still alive (or the pid was reused): leave it
        except ProcessLookupError:
            shutil.rmtree(a["scratch"], ignore_errors=True)
        except OSError:
            continue


def run_trial_stored(
    endonav: str,
    spec: str,
    spec_text: str,
    uri: str,
    name: str,
    sync_s: float = 1.0,
    lock_wait_s: float = 600.0,
) -> dict:
    """One trial with the experiment folder at ``uri``: downloads run ``name`` into a scratch
    folder, trains it there (resuming the last uploaded checkpoint) while uploading each new
    checkpoint, uploads the finished run and its done marker; returns the marker."""
    store = Store(uri)
    done = store.read(f"runs/{name}.done.json")
    if done is not None:
        return json.loads(done)
    scratch = Path(tempfile.mkdtemp(prefix=f"endonav-{name}-"))
    try:
        exp = scratch / "exp"
        store.download(["spec.toml"] + store.files(f"runs/{name}"), exp)
        ck = exp / "runs" / name / "checkpoint" / "checkpoint.bin"
        me = _record_attempt(store, name, scratch=str(scratch), from_checkpoint=ck.exists())
        _remove_dead_scratch(store, name, me)
        spec_file = _spec_here(spec, spec_text, scratch)
        up = _Uploader(store, exp, name, me["id"], sync_s)
        cmd = [endonav, "experiment", "run", spec_file, "--out", str(exp), "--resume", "--only", name]
        up.start()
        try:
            _train(cmd, name, lock_wait_s, uploader=up)
        finally:
            up.stop()
        if up.error is not None:
            raise RayGridError(f"{name}: {up.error}")
        up.sync(final=True)
        marker = (exp / "runs" / f"{name}.done.json").read_bytes()
        store.write(f"runs/{name}.done.json", marker)  # last: the run is complete in the store
        return json.loads(marker)
    finally:
        shutil.rmtree(scratch, ignore_errors=True)


def _last_row(text: str | None) -> dict | None:
    if not text:
        return None
    rows = list(csv.DictReader(text.splitlines()))
    return rows[-1] if rows else None


def trial_progress(where, name: str) -> dict:
    """What the experiment folder ``where`` (a path or a :class:`Store`) says of a trial:
    steps, last evaluation success, node, attempts."""
    progress = _last_row(_read_text(where, f"runs/{name}/progress.csv")) or {}
    metrics = _last_row(_read_text(where, f"runs/{name}/metrics.csv")) or {}
    attempts = _attempts(where, name)
    return {
        "steps": progress.get("exploration_steps") or metrics.get("exploration_steps") or "0",
        "success": metrics.get("success_rate", ""),
        "node": attempts[-1]["host"] if attempts else "",
        "attempts": len(attempts),
    }


def _table(where, names: list, states: dict) -> str:
    lines = [f"{'trial':<14} {'state':<9} {'steps':>9} {'last eval':>9} {'tries':>5}  node"]
    for name in names:
        p = trial_progress(where, name)
        success = f"{float(p['success']) * 100:.1f} %" if p["success"] else "-"
        lines.append(
            f"{name:<14} {states[name]:<9} {p['steps']:>9} {success:>9} {p['attempts']:>5}  {p['node']}"
        )
    return "\n".join(lines)


def _host_port(address: str) -> tuple:
    """``HOST:PORT`` or ``ray://HOST[:PORT]`` (Ray Client, port 10001 by default)."""
    rest = address[len("ray://"):] if address.startswith("ray://") else address
    host, sep, port = rest.rpartition(":")
    if not sep:
        if address.startswith("ray://"):
            return rest, 10001
        raise RayGridError(f"--address {address}: expected auto, local, HOST:PORT or ray://HOST:PORT")
    try:
        return host.strip("[]"), int(port)
    except ValueError:
        raise RayGridError(f"--address {address}: the port {port!r} is not a number") from None


def connect(address: str | None, timeout_s: float = 30.0):
    """``ray.init`` on ``address`` (default ``$RAY_ADDRESS``, else a new local cluster;
    ``auto`` joins the one ``ray start`` made on this machine), bounded in time.

    A remote address is first probed with a TCP connection (``timeout_s``); if it answers but
    Ray does not come up within ``timeout_s``, the process prints why and exits with status 1
    (``ray.init`` cannot be interrupted; nothing has been written by then)."""
    import ray

    addr = address or os.environ.get("RAY_ADDRESS") or "local"
    watchdog = None
    if addr not in ("local", "auto"):
        host, port = _host_port(addr)
        try:
            socket.create_connection((host, port), timeout=timeout_s).close()
        except OSError as e:
            raise RayGridError(
                f"--address {addr}: cannot reach a Ray cluster there ({e}); start it with "
                "`ray start --head` on that machine, or check the host and port"
            ) from None
    if addr != "local":

        def give_up():
            print(
                f"error: --address {addr}: no Ray cluster answered within {timeout_s:.0f} s "
                "(--connect-timeout); nothing was written",
                file=sys.stderr,
                flush=True,
            )
            os._exit(1)

        watchdog = threading.Timer(timeout_s, give_up)
        watchdog.daemon = True
        watchdog.start()
    try:
        ray.init(address=addr, log_to_driver=False)
    except Exception as e:
        raise RayGridError(f"--address {addr}: {e}") from e
    finally:
        if watchdog is not None:
            watchdog.cancel()
    return ray


def unplaceable(nodes: list, cpus_per_trial: float, gpus_per_trial: float) -> list:
    """Why no node of ``nodes`` (``ray.nodes()``) can take a trial now, if none can: Ray
    would then keep the trials pending until such a node joins (an autoscaler may add one)."""
    alive = [n.get("Resources", {}) for n in nodes if n.get("Alive", True)]
    why = []
    for key, need, flag in [("CPU", cpus_per_trial, "--cpus-per-trial"), ("GPU", gpus_per_trial, "--gpus-per-trial")]:
        have = max((r.get(key, 0.0) for r in alive), default=0.0)
        if need > have:
            why.append(f"{flag} {need:g}: the largest node has {have:g} {key}s")
    return why


def run_grid(
    spec: str,
    out: str,
    address: str | None = None,
    cpus_per_trial: float = 1.0,
    gpus_per_trial: float = 0.0,
    retries: int = 3,
    endonav: str | None = None,
    storage: str | None = None,
    quiet: bool = False,
    poll_s: float = 2.0,
    sync_s: float = 1.0,
    connect_timeout_s: float = 30.0,
) -> dict:
    """Runs every unfinished run of ``spec`` on Ray into ``out`` (a shared folder), or into
    ``storage`` (a URI) and then ``out`` (the driver's copy); returns each run's marker."""
    binary = find_endonav(endonav)
    if not os.path.isfile(spec):
        raise RayGridError(f"spec {spec}: no such file")
    spec = os.path.abspath(spec)
    out = os.path.abspath(out)
    spec_text = Path(spec).read_text()

    # 1. Check everything; write nothing.
    check_parent(out)
    plan(binary, spec, out, dry_run=True)
    store = None
    scratch = None
    try:
        if storage is not None:
            store = Store(storage)
            store.check()
            # The driver's view of the stored experiment: its spec and done markers.
            scratch = Path(tempfile.mkdtemp(prefix="endonav-plan-"))
            view = scratch / "exp"
            markers = [f for f in store.files("runs", recursive=False) if f.endswith(".done.json")]
            store.download(["spec.toml"] + markers, view)
            plan(binary, spec, str(view), dry_run=True)
        ray = connect(address, connect_timeout_s)
        try:
            for why in unplaceable(ray.nodes(), cpus_per_trial, gpus_per_trial):
                print(
                    f"warning: {why}; the trials wait until a node that large joins",
                    file=sys.stderr,
                    flush=True,
                )
            # 2. The experiment folder, then one task per unfinished run.
            if store is not None:
                grid = plan(binary, spec, str(view))
                if store.read("spec.toml") is None:
                    store.write("spec.toml", (view / "spec.toml").read_bytes())
            else:
                grid = plan(binary, spec, out)
            names = [r["name"] for r in grid["runs"]]
            states = {r["name"]: ("finished" if r["status"] == "finished" else "pending") for r in grid["runs"]}
            where = store if store is not None else out
            opts = dict(num_cpus=cpus_per_trial, max_retries=retries, retry_exceptions=True)
            if gpus_per_trial:
                opts["num_gpus"] = gpus_per_trial
            if store is not None:
                trial = ray.remote(run_trial_stored).options(**opts)
                submit = lambda n: trial.remote(binary, spec, spec_text, storage, n, sync_s)  # noqa: E731
            else:
                trial = ray.remote(run_trial).options(**opts)
                submit = lambda n: trial.remote(binary, spec, spec_text, out, n)  # noqa: E731
            pending = {submit(n): n for n in names if states[n] != "finished"}
            for n in pending.values():
                states[n] = "running"
            results, failures = _watch(ray, pending, names, states, where, quiet, poll_s)
        finally:
            ray.shutdown()
        if store is not None:
            # 3. The results come back: the stored experiment into --out.
            if not quiet:
                print(f"downloading {storage} into {out}", flush=True)
            # Without the resumable checkpoints (they stay in the store; the report reads
            # metrics.csv and best/).
            keep = [f for f in store.files("") if "/checkpoint/" not in f]
            store.download(keep, Path(out))
        for n in names:
            if n not in results and n not in failures:
                results[n] = json.loads(_read_text(where, f"runs/{n}.done.json"))
        if failures:
            raise RayGridError(
                "; ".join(f"{n}: {e}" for n, e in failures.items())
                + f" (the other runs are in {storage or out}; rerun the same command to retry)"
            )
        return results
    finally:
        if scratch is not None:
            shutil.rmtree(scratch, ignore_errors=True)


def _watch(ray, pending: dict, names: list, states: dict, where, quiet: bool, poll_s: float):
    """Waits for the trials, redrawing the table; returns (results, failures)."""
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
        if quiet:
            continue
        table = _table(where, names, states)
        if table == last:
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
        print(_table(where, names, states) + "\n", flush=True)
    return results, failures


def main(argv: list | None = None) -> int:
    p = argparse.ArgumentParser(
        prog="python -m endonav.ray", description="Run an endonav experiment grid on Ray."
    )
    sub = p.add_subparsers(dest="command", required=True)
    r = sub.add_parser("run", help="run every (reward, seed) run of a spec as a Ray task")
    r.add_argument("spec", help="experiment spec (TOML, as for `endonav experiment run`)")
    r.add_argument(
        "--out",
        required=True,
        help="experiment folder: reachable by every node, or with --storage the driver's copy "
        "that the results are downloaded into",
    )
    r.add_argument(
        "--storage",
        default=None,
        help="the experiment folder as a URI pyarrow.fs opens (s3://, gs://, file://): trials "
        "sync their run folders there instead of sharing --out",
    )
    r.add_argument(
        "--address",
        default=None,
        help="Ray cluster: HOST:PORT, ray://HOST:PORT, auto (the `ray start` cluster of this "
        "machine) or local (a new one); default $RAY_ADDRESS, else local",
    )
    r.add_argument("--cpus-per-trial", type=float, default=1.0, help="CPUs Ray reserves per trial")
    r.add_argument(
        "--gpus-per-trial",
        type=float,
        default=0.0,
        help="GPUs Ray reserves per trial (num_gpus; the default CPU trainer uses none)",
    )
    r.add_argument("--retries", type=int, default=3, help="retries of a trial whose worker died")
    r.add_argument("--endonav", default=None, help="the endonav binary (default: $ENDONAV_BIN or PATH)")
    r.add_argument(
        "--connect-timeout", type=float, default=30.0, help="seconds to reach the cluster, at most"
    )
    r.add_argument(
        "--sync-every", type=float, default=1.0, help="with --storage: seconds between checks for a new checkpoint"
    )
    args = p.parse_args(argv)
    try:
        run_grid(
            args.spec,
            args.out,
            address=args.address,
            cpus_per_trial=args.cpus_per_trial,
            gpus_per_trial=args.gpus_per_trial,
            retries=args.retries,
            endonav=args.endonav,
            storage=args.storage,
            sync_s=args.sync_every,
            connect_timeout_s=args.connect_timeout,
        )
    except RayGridError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    print(f"all runs finished; report with: endonav experiment report {args.out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
