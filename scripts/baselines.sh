#!/usr/bin/env bash
# The expert and the baselines as RESULTS.md reports them (issues 11 and 12):
#   1. built-ins vasc01-12, 80 episodes per case, seeds 0 and 1: expert + random, push-only,
#      wire-lead push on the same episodes;
#   2. the hard set hard01-hard20 (docs/anatomy.md), 40 episodes per case, seed 0;
#   3. sensitivity: device preset x wall friction (0.001 / 0.02 / 0.1), built-ins, 10 episodes
#      per case, seed 0, expert + baselines.
# Usage: scripts/baselines.sh OUT_DIR [ENDONAV_BINARY]. Writes OUT_DIR/*.json; then
# scripts/baselines_table.py OUT_DIR prints the Markdown tables.
set -euo pipefail
out=${1:?usage: scripts/baselines.sh OUT_DIR [ENDONAV_BINARY]}
bin=${2:-target/release/endonav}
mkdir -p "$out"
t() { local name=$1; shift; local t0=$SECONDS; "$bin" eval --json "$@" > "$out/$name.json"; echo "$name: $((SECONDS - t0)) s" | tee -a "$out/timings.txt"; }
: > "$out/timings.txt"
t builtins-seed0 --controller expert --baselines --episodes 80 --seed 0
t builtins-seed1 --controller expert --baselines --episodes 80 --seed 1
hard=$(printf 'hard%02d,' $(seq 1 20)); hard=${hard%,}
t hard-seed0 --controller expert --baselines --episodes 40 --seed 0 --cases "$hard"
for preset in paper steve-dualdevice straight-catheter; do
  for mu in 0.001 0.02 0.1; do
    task="$out/task-$preset-$mu.toml"
    printf '[physics]\npreset = "%s"\nfriction = %s\n' "$preset" "$mu" > "$task"
    t "sens-$preset-$mu" --controller expert --baselines --episodes 10 --seed 0 --task "$task"
  done
done
