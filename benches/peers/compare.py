#!/usr/bin/env python3
"""Issue 13's side-by-side figure: endonav's single guidewire (with friction) against the
MuJoCo capsule-chain peer on the same S-bend, the same push/rotate profile, one control
step = 1/7.5 s, both run in one go, interleaved, so that the ratio sees the same machine
load.

Usage (from the repository root, after `cargo build --release` and `pip install mujoco`):
    python benches/peers/compare.py [--rounds 3] [--endonav target/release/endonav]

Each round runs `endonav bench sim --scene s-bend --devices wire --json` and
`mujoco_wire.py --json` (one after the other, each on one thread) and prints both rates,
per second of wall clock and per second of the process's own CPU time, and their ratios.
The CPU-time ratio is the steadier one on a shared machine; on an idle core both agree.
"""

import argparse
import json
import os
import statistics
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))


def run_json(cmd):
    out = subprocess.run(cmd, check=True, capture_output=True, text=True).stdout
    return json.loads(out.strip().splitlines()[-1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--rounds", type=int, default=3, help="interleaved rounds")
    ap.add_argument("--endonav", default="target/release/endonav", help="endonav binary")
    ap.add_argument("--endonav-steps", type=int, default=1000,
                    help="timed endonav control steps per round (10 episodes of 100)")
    ap.add_argument("--mujoco-episodes", type=int, default=1,
                    help="timed MuJoCo episodes (of 100 control steps) per round")
    ap.add_argument("--devices", default="wire", choices=["wire", "both"],
                    help="endonav's devices (the peer is a single wire)")
    ap.add_argument("--json", action="store_true", help="print one JSON object at the end")
    args = ap.parse_args()
    if args.rounds < 1:
        sys.exit("--rounds must be >= 1")

    ours_cmd = [args.endonav, "bench", "sim", "--scene", "s-bend", "--devices", args.devices,
                "--steps", str(args.endonav_steps), "--json"]
    peer_cmd = [sys.executable, os.path.join(HERE, "mujoco_wire.py"), "--json",
                "--episodes", str(args.mujoco_episodes)]
    rounds = []
    for r in range(args.rounds):
        ours = run_json(ours_cmd)
        peer = run_json(peer_cmd)
        for name, rep in (("endonav", ours), ("mujoco", peer)):
            if not rep["tip_passed_both_arcs"]:
                sys.exit(f"round {r}: the {name} tip did not pass both arcs: {rep}")
        row = {
            "endonav_steps_per_s": ours["control_steps_per_second"],
            "endonav_steps_per_cpu_s": ours["control_steps_per_cpu_second"],
            "mujoco_steps_per_s": peer["control_steps_per_second"],
            "mujoco_steps_per_cpu_s": peer["control_steps_per_cpu_second"],
        }
        row["ratio_wall"] = row["endonav_steps_per_s"] / row["mujoco_steps_per_s"]
        row["ratio_cpu"] = row["endonav_steps_per_cpu_s"] / row["mujoco_steps_per_cpu_s"]
        rounds.append(row)
        print(f"round {r + 1}: endonav {row['endonav_steps_per_s']:.0f}/s wall "
              f"({row['endonav_steps_per_cpu_s']:.0f}/s CPU), MuJoCo "
              f"{row['mujoco_steps_per_s']:.1f}/s wall ({row['mujoco_steps_per_cpu_s']:.1f}/s CPU)"
              f": ratio {row['ratio_wall']:.0f}× wall, {row['ratio_cpu']:.0f}× CPU",
              flush=True)
    med = {k: statistics.median(r[k] for r in rounds) for k in rounds[0]}
    with open("/proc/loadavg") as f:
        load = f.read().split()[0]
    print(f"median of {len(rounds)}: endonav {med['endonav_steps_per_s']:.0f} control steps/s "
          f"wall ({med['endonav_steps_per_cpu_s']:.0f} per CPU s), MuJoCo "
          f"{med['mujoco_steps_per_s']:.1f} ({med['mujoco_steps_per_cpu_s']:.1f}); ratio "
          f"{med['ratio_wall']:.0f}× wall clock, {med['ratio_cpu']:.0f}× CPU time "
          f"(goal ≥ 70×); MuJoCo {peer['mujoco_version']}, endonav μ = {ours['friction']}, "
          f"load average {load}")
    if args.json:
        print(json.dumps({"rounds": rounds, "median": med, "mujoco_version": peer["mujoco_version"],
                          "friction": ours["friction"], "load_average_1min": float(load)}))


if __name__ == "__main__":
    main()
