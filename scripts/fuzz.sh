#!/usr/bin/env bash
# Longer local fuzzing of every reader (CI runs the default, ~1 000–2 500 cases per target).
#   scripts/fuzz.sh [CASES_PER_TARGET] [SEED]
# Failing inputs are written to target/tmp/fuzz-failures/, counts to target/tmp/fuzz-report/.
# Reproduce one case: ENDONAV_FUZZ_SEED=<seed> ENDONAV_FUZZ_ONLY=<case> cargo test --release \
#   -p <crate> --test fuzz_readers <test name> -- --nocapture
set -euo pipefail
cd "$(dirname "$0")/.."
export ENDONAV_FUZZ_CASES="${1:-20000}"
export ENDONAV_FUZZ_SEED="${2:-$RANDOM}"
echo "fuzzing: $ENDONAV_FUZZ_CASES cases per target, seed $ENDONAV_FUZZ_SEED"
cargo test --release -p endonav-anatomy -p endonav-env -p endonav-agent --test fuzz_readers -- --nocapture
cat target/tmp/fuzz-report/*.txt
