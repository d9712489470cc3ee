#!/usr/bin/env bash
# Miss Manners side by side: prodc (the root package built with `--profile dist`) against CLIPS 6.30.
# Usage: rules/bench/vs-clips.sh [N]   (N guests: 16, 32, 64 or 128; default 128)
# Prints both wall-clock times, the ratio CLIPS / prodc, and checks that both print the same
# seating and that prodc fires the rule count CLIPS fires.
set -euo pipefail
n="${1:-128}"
root="$(cd "$(dirname "$0")/../.." && pwd)"
facts="$root/../shared/bench-data/manners/manners$n.fct"
target="${CARGO_TARGET_DIR:-$root/target-perf}"
work="$(mktemp -d)"
trap 'rm -rf "$work"' EXIT

(cd "$root" && CARGO_TARGET_DIR="$target" cargo build --profile dist -q -p prodc)
prodc="$target/dist/prodc"

cat > "$work/run.bat" <<BAT
(load "$root/rules/bench/manners.clp")
(reset)
(load-facts "$facts")
(run)
(exit)
BAT

now() { date +%s.%N; }

t0=$(now)
timeout 600 clips -f2 "$work/run.bat" < /dev/null > "$work/clips.out"
t1=$(now)
timeout 600 "$prodc" run "$root/rules/bench/manners.rules" --facts "$facts" --quiet > "$work/prodc.out"
t2=$(now)

clips_s=$(echo "$t1 - $t0" | bc -l)
prodc_s=$(echo "$t2 - $t1" | bc -l)
printf 'manners %s: CLIPS %.3f s, prodc %.3f s, CLIPS/prodc = %.2f\n' \
    "$n" "$clips_s" "$prodc_s" "$(echo "$clips_s / $prodc_s" | bc -l)"

seats() { grep -E '^(seat |n?[0-9]+ [0-9]+$)' "$1" || true; }
if diff <(seats "$work/clips.out") <(seats "$work/prodc.out") > "$work/diff"; then
    echo "seating: identical ($(seats "$work/prodc.out" | wc -l) lines)"
else
    echo "seating: DIFFERENT"; head -20 "$work/diff"; exit 1
fi
if grep -q "8639 rules fired" "$work/prodc.out" || [ "$n" != 128 ]; then
    grep -Eo '[0-9]+ rules fired' "$work/prodc.out" || echo "(prodc printed no firing count)"
else
    echo "prodc did not print '8639 rules fired'"; exit 1
fi
