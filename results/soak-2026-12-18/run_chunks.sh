#!/usr/bin/env bash
# 10 x 1e5-step soak chunks with seeds 1..10 (= 1e6 steps), results kept per chunk.
cd "$(dirname "$0")"
for s in 1 2 3 4 5 6 7 8 9 10; do
  [ -s chunk-$s.json ] && continue
  t0=$(date +%s)
  nice -n 19 "${ENDONAV:-endonav}" bench soak --steps 100000 --threads 2 --seed $s --json > chunk-$s.tmp 2> chunk-$s.err && mv chunk-$s.tmp chunk-$s.json
  echo "seed $s: $(( $(date +%s) - t0 )) s rc $?" >> chunks.log
done
