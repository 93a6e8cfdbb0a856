#!/usr/bin/env python3
"""Markdown tables from the JSON reports of scripts/baselines.sh (RESULTS.md)."""
import json
import sys
from pathlib import Path

CONTROLLERS = ["expert", "push", "wire-lead", "random"]
LABEL = {"expert": "expert", "push": "push-only", "wire-lead": "wire-lead", "random": "random"}


def load(p):
    d = json.loads(Path(p).read_text())
    rep = {"expert": d}
    rep.update(d.get("baselines", {}))
    return rep


def pct(x):
    return f"{100 * x:.1f} %"


def per_case_table(rep, title):
    cases = list(rep["expert"]["per_case"].keys())
    print(f"\n{title}\n")
    print("| case | " + " | ".join(LABEL[c] for c in CONTROLLERS) + " | expert failures (wrong branch / siphon stall / time-out) |")
    print("|---|" + "---|" * (len(CONTROLLERS) + 1))
    for case in cases + ["all"]:
        cells = []
        for c in CONTROLLERS:
            m = rep[c]["overall"] if case == "all" else rep[c]["per_case"][case]
            cells.append(pct(m["success_rate"]))
        m = rep["expert"]["overall"] if case == "all" else rep["expert"]["per_case"][case]
        fails = "/".join(str(m.get(k, "?")) for k in
                         ["wrong_branch_failures", "siphon_stall_failures", "time_out_failures"])
        name = "**all**" if case == "all" else case
        if case == "all":
            cells = [f"**{x}**" for x in cells]
        print(f"| {name} | " + " | ".join(cells) + f" | {fails} |")


def overall_table(rep):
    print("\n| overall | " + " | ".join(LABEL[c] for c in CONTROLLERS) + " |")
    print("|---|" + "---|" * len(CONTROLLERS))
    rows = [
        ("procedure time (successes), s", lambda m: f"{m['procedure_time_s']:.1f} ± {m['procedure_time_s_sd']:.1f}" if m["successful_episodes"] else "—"),
        ("mean tip force, mN", lambda m: f"{1000 * m['mean_tip_force_n']:.2f}"),
        ("max tip force on settled steps, mN", lambda m: f"{1000 * m['max_equilibrium_tip_force_n']:.1f}"),
        ("max tip force, any step, mN", lambda m: f"{1000 * m['max_tip_force_n']:.1f}"),
        ("wrong-branch rate, %", lambda m: f"{100 * m['wrong_branch_rate']:.1f}"),
        ("unconverged steps, %", lambda m: f"{100 * m['unconverged_step_share']:.1f}"),
    ]
    for name, f in rows:
        print(f"| {name} | " + " | ".join(f(rep[c]["overall"]) for c in CONTROLLERS) + " |")


def main(out):
    out = Path(out)
    for name, title in [("builtins-seed0", "Built-ins, seed 0, 80 episodes per case:"),
                        ("builtins-seed1", "Built-ins, seed 1, 80 episodes per case:"),
                        ("hard-seed0", "Hard set hard01-hard20, seed 0, 40 episodes per case:")]:
        p = out / f"{name}.json"
        if p.exists():
            rep = load(p)
            per_case_table(rep, title)
            overall_table(rep)
    sens = sorted(out.glob("sens-*.json"))
    if sens:
        print("\nSensitivity (built-ins, seed 0, 10 episodes per case; success overall):\n")
        print("| preset | friction | " + " | ".join(LABEL[c] for c in CONTROLLERS) + " |")
        print("|---|---|" + "---|" * len(CONTROLLERS))
        for p in sens:
            preset, mu = p.stem[len("sens-"):].rsplit("-", 1)
            rep = load(p)
            print(f"| {preset} | {mu} | " + " | ".join(pct(rep[c]["overall"]["success_rate"]) for c in CONTROLLERS) + " |")


if __name__ == "__main__":
    main(sys.argv[1])
