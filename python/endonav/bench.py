"""``python -m endonav.bench``: environment steps per second through ``gymnasium.make``
against the same stepping loop kept inside Rust.

Both loops take the same kind of actions on the same cases and reset when an episode ends:
``--policy random`` (default) uniform random actions (SAC's heat-up policy; the devices
stay near the insertion point, so the physics is cheap and the overhead shows most),
``--policy expert`` the scripted expert's (the devices get deployed to the MCA, as in
training later on). The Rust figure comes from ``Core.bench_rust`` (a fresh env with the
same parameters, GIL released), the Python figure from ``gym.make`` + ``env.step`` with
actions from ``action_space.sample()`` or ``endonav.expert_action(env)``. The difference is what Python, Gymnasium's
wrappers and the PyO3 boundary cost per step. ``--threads N`` also steps N envs in N
Python threads at once, which scales only because the physics releases the GIL.
"""

from __future__ import annotations

import argparse
import os
import threading
import time

import gymnasium as gym

import endonav  # noqa: F401  (registers the id)


def _gym_loop(env, steps: int, seed: int, policy: str) -> tuple[float, float, int]:
    """(wall s, this thread's CPU s, episodes ended) of `steps` steps through `env`."""
    env.reset(seed=seed)
    env.action_space.seed(seed)
    if policy == "expert":
        core = env.unwrapped._core

        def act():
            # float64, as the Rust loop uses (endonav.expert_action rounds to float32,
            # which would steer the two loops into different episodes).
            return core.expert_action()
    else:
        act = env.action_space.sample
    episodes = 0
    start, cpu = time.perf_counter(), time.thread_time()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(act())
        if terminated or truncated:
            episodes += 1
            env.reset()
    return time.perf_counter() - start, time.thread_time() - cpu, episodes


def _rust_loop(env, steps: int, seed: int, policy: str) -> tuple[float, float, int]:
    """The same for the Rust-only loop (it runs on this thread, GIL released)."""
    cpu = time.thread_time()
    wall, episodes = env.unwrapped._core.bench_rust(steps, seed, policy)
    return wall, time.thread_time() - cpu, episodes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m endonav.bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=1000, help="steps per measurement")
    ap.add_argument("--cases", default="vasc01",
                    help="comma-separated cases (default vasc01)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--policy", choices=["random", "expert"], default="random",
                    help="random actions or the scripted expert's (default random)")
    ap.add_argument("--repeat", type=int, default=3,
                    help="measure each loop this many times (interleaved), keep the fastest")
    ap.add_argument("--threads", type=int, default=2,
                    help="also step this many envs in as many Python threads (0: skip)")
    a = ap.parse_args(argv)
    if a.steps < 1 or a.repeat < 1:
        ap.error("--steps and --repeat must be >= 1")
    cases = [c for c in a.cases.split(",") if c]

    env = gym.make(endonav.ENV_ID, cases=cases)
    # Warm up once (first-use case indexing, allocations), then measure.
    _gym_loop(env, min(50, a.steps), a.seed, a.policy)
    rust, py = [], []
    for _ in range(a.repeat):
        rust.append(_rust_loop(env, a.steps, a.seed, a.policy))
        py.append(_gym_loop(env, a.steps, a.seed, a.policy))
    n = a.steps
    print(f"endonav {endonav.__version__}: {n} steps, {a.policy} actions, "
          f"cases {','.join(cases)}; fastest of {a.repeat} (wall clock and this thread's CPU time)")
    for name, runs in (("Rust only (Core.bench_rust) ", rust), ("gym.make + env.step (Python)", py)):
        wall = min(r[0] for r in runs)
        cpu = min(r[1] for r in runs)
        print(f"  {name}: {n / wall:8.1f} steps/s wall, {n / cpu:8.1f} steps/s CPU "
              f"({1e6 * cpu / n:.0f} µs CPU/step, {runs[0][2]} episodes ended)")
    rust_cpu, py_cpu = min(r[1] for r in rust), min(r[1] for r in py)
    py_rate = n / min(r[0] for r in py)
    print(f"  Python overhead per step (CPU): {1e6 * (py_cpu - rust_cpu) / n:.1f} µs "
          f"({100 * (py_cpu / rust_cpu - 1):+.1f} %)")
    env.close()

    if a.threads > 0:
        envs = [gym.make(endonav.ENV_ID, cases=cases) for _ in range(a.threads)]
        results = [None] * a.threads

        def run(i):
            results[i] = _gym_loop(envs[i], a.steps, a.seed + i, a.policy)

        threads = [threading.Thread(target=run, args=(i,)) for i in range(a.threads)]
        start = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.perf_counter() - start
        total = a.threads * a.steps
        print(f"  {a.threads} envs in {a.threads} Python threads: {total / wall:8.1f} steps/s "
              f"wall in total ({total / wall / py_rate:.2f}× one thread's wall rate; "
              f"{os.cpu_count()} CPUs, load average {os.getloadavg()[0]:.1f})")
        for e in envs:
            e.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
