#!/usr/bin/env bash
# The decision cycle side by side: the engine's `decision_loop` example against the same loop in
# CLIPS 6.30 (`rules/bench/decision.clp`). engine/tests/decision.rs checks both fire the same
# rules. Usage: rules/bench/decision-vs-clips.sh [CYCLES]   (default 1,000,000)
# Prints user CPU seconds of both whole processes (the machine is shared: wall time is noisy) and
# the ratio CLIPS / prodc.
set -euo pipefail
n="${1:-1000000}"
root="$(cd "$(dirname "$0")/../.." && pwd)"
target="${CARGO_TARGET_DIR:-$root/target-perf}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

(cd "$root" && CARGO_TARGET_DIR="$target" cargo build --release -q -p prodc-engine --example decision_loop)

cat > "$work/run.bat" <<BAT
(load "$root/rules/bench/decision.clp")
(reset)
(cycles $n)
(exit)
BAT

user() { /usr/bin/time -f "%U" "$@" 2>&1 >/dev/null | tail -1; }
clips_s=$(user timeout 600 clips -f2 "$work/run.bat")
prodc_s=$(user timeout 600 "$target/release/examples/decision_loop" "$n")
printf 'decision loop, %s cycles: CLIPS %.2f s, prodc %.2f s (user CPU), CLIPS/prodc = %.2f\n' \
    "$n" "$clips_s" "$prodc_s" "$(echo "$clips_s / $prodc_s" | bc -l)"
printf 'per cycle: CLIPS %.2f us, prodc %.2f us\n' \
    "$(echo "$clips_s * 1000000 / $n" | bc -l)" "$(echo "$prodc_s * 1000000 / $n" | bc -l)"
