"""``python -m endonav.bench``: environment steps per second through ``gymnasium.make``
against the same stepping loop kept inside Rust.

Both loops take uniform random actions (SAC's heat-up policy) on the same cases and reset
when an episode ends; the Rust figure comes from ``Core.bench_rust`` (a fresh env with the
same parameters, GIL released), the Python figure from ``gym.make`` + ``env.step`` with the
actions drawn by ``action_space.sample()``. The difference is what Python, Gymnasium's
wrappers and the PyO3 boundary cost per step. ``--threads N`` also steps N envs in N
Python threads at once, which scales only because the physics releases the GIL.
"""

from __future__ import annotations

import argparse
import threading
import time

import gymnasium as gym

import endonav  # noqa: F401  (registers the id)


def _gym_loop(env, steps: int, seed: int) -> tuple[float, int]:
    env.reset(seed=seed)
    env.action_space.seed(seed)
    episodes = 0
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            episodes += 1
            env.reset()
    return time.perf_counter() - start, episodes


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(prog="python -m endonav.bench", description=__doc__,
                                 formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--steps", type=int, default=1000, help="steps per measurement")
    ap.add_argument("--cases", default="vasc01",
                    help="comma-separated cases (default vasc01)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--threads", type=int, default=2,
                    help="also step this many envs in as many Python threads (0: skip)")
    a = ap.parse_args(argv)
    if a.steps < 1:
        ap.error("--steps must be >= 1")
    cases = [c for c in a.cases.split(",") if c]

    env = gym.make(endonav.ENV_ID, cases=cases)
    # Warm up once (first-use case indexing, allocations), then measure.
    _gym_loop(env, min(50, a.steps), a.seed)
    rust_s, rust_eps = env.unwrapped._core.bench_rust(a.steps, a.seed)
    py_s, py_eps = _gym_loop(env, a.steps, a.seed)
    rust_rate, py_rate = a.steps / rust_s, a.steps / py_s
    print(f"endonav {endonav.__version__}: {a.steps} random-action steps, cases {','.join(cases)}")
    print(f"  Rust only (Core.bench_rust):  {rust_rate:8.1f} steps/s  "
          f"({1e3 * rust_s / a.steps:.3f} ms/step, {rust_eps} episodes ended)")
    print(f"  gym.make + env.step (Python): {py_rate:8.1f} steps/s  "
          f"({1e3 * py_s / a.steps:.3f} ms/step, {py_eps} episodes ended)")
    print(f"  overhead per step: {1e6 * (py_s - rust_s) / a.steps:.1f} µs "
          f"({100 * (py_s / rust_s - 1):.1f} %)")
    env.close()

    if a.threads > 0:
        envs = [gym.make(endonav.ENV_ID, cases=cases) for _ in range(a.threads)]
        results = [None] * a.threads

        def run(i):
            results[i] = _gym_loop(envs[i], a.steps, a.seed + i)

        threads = [threading.Thread(target=run, args=(i,)) for i in range(a.threads)]
        start = time.perf_counter()
        for t in threads:
            t.start()
        for t in threads:
            t.join()
        wall = time.perf_counter() - start
        total = a.threads * a.steps
        print(f"  {a.threads} envs in {a.threads} Python threads: {total / wall:8.1f} steps/s "
              f"in total ({total / wall / py_rate:.2f}× one thread)")
        for e in envs:
            e.close()
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
