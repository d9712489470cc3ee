#!/usr/bin/env bash
# CLIPS 6.30 against `prodc batch` on the CLIPS benchmark programs, side by side.
# Usage: rules/bench/clips-vs-prodc.sh [NAME...]
#   NAME: a benchmark of rules/bench/clips/ (join3, negation, counter, waltz), manners128 (the
#   tests/corpus/clips/manners128.bat), or a path to any .bat. Default: every rules/bench/clips/*.bat
#   plus tests/corpus/clips/manners128.bat.
# Each .bat runs in its own folder: `clips -f2 NAME.bat < /dev/null` and `$PRODC batch NAME.bat`.
# PRODC defaults to ${CARGO_TARGET_DIR:-ROOT/target}/dist/prodc, built first with
# `cargo build --profile dist -q -p prodc` (release with link-time optimisation) only when PRODC
# is unset.
# Prints one row per benchmark: wall seconds of both (user CPU seconds in brackets; the machine may
# be shared, so wall time is noisy), the ratio CLIPS/prodc of wall times, and whether the two
# outputs are identical (else the first differing lines). A prodc failure is reported in its row.
# Exits 1 if any prodc run failed or differed, 0 otherwise.
set -uo pipefail
root="$(cd "$(dirname "$0")/../.." && pwd)"
clips="${CLIPS:-clips}"
timeout_s="${BENCH_TIMEOUT:-600}"
command -v "$clips" > /dev/null || { echo "clips-vs-prodc.sh: '$clips' not found (apt-get install clips)" >&2; exit 2; }

if [ -z "${PRODC:-}" ]; then
    PRODC="${CARGO_TARGET_DIR:-$root/target}/dist/prodc"
    if ! (cd "$root" && cargo build --profile dist -q -p prodc); then
        echo "clips-vs-prodc.sh: cargo build failed; prodc rows will fail" >&2
    fi
fi

benches=()
if [ "$#" -gt 0 ]; then
    for n in "$@"; do
        if [ -f "$n" ]; then benches+=("$(cd "$(dirname "$n")" && pwd)/$(basename "$n")")
        elif [ -f "$root/rules/bench/clips/$n.bat" ]; then benches+=("$root/rules/bench/clips/$n.bat")
        elif [ -f "$root/tests/corpus/clips/$n.bat" ]; then benches+=("$root/tests/corpus/clips/$n.bat")
        else echo "clips-vs-prodc.sh: no benchmark named $n" >&2; exit 2; fi
    done
else
    for f in "$root"/rules/bench/clips/*.bat; do benches+=("$f"); done
    benches+=("$root/tests/corpus/clips/manners128.bat")
fi

work="$(mktemp -d)"; trap 'rm -rf "$work"' EXIT

# run_timed OUT ERR CMD...: runs CMD in the current directory; sets t_real, t_user and t_rc.
run_timed() {
    local out="$1" err="$2"; shift 2
    local TIMEFORMAT='%R %U' times
    times=$( { time timeout "$timeout_s" "$@" < /dev/null > "$out" 2> "$err"; echo "rc=$?" >&3; } 3> "$work/rc" 2>&1 )
    t_rc=$(sed -n 's/^rc=//p' "$work/rc")
    t_real=${times% *}; t_user=${times#* }
}

status=0
printf '%-12s %16s %16s %12s  %s\n' benchmark "CLIPS s (user)" "prodc s (user)" CLIPS/prodc output
for bat in "${benches[@]}"; do
    dir="$(dirname "$bat")"; base="$(basename "$bat")"; name="${base%.bat}"
    cd "$dir" || continue
    run_timed "$work/clips.out" "$work/clips.err" "$clips" -f2 "$base"
    c_real=$t_real c_user=$t_user c_rc=$t_rc
    clips_col=$(printf '%.2f (%.2f)' "$c_real" "$c_user")
    [ "$c_rc" = 0 ] || clips_col="failed($c_rc)"
    if [ -x "$PRODC" ]; then
        run_timed "$work/prodc.out" "$work/prodc.err" "$PRODC" batch "$base"
    else
        t_rc=127; t_real=0; t_user=0; echo "no executable $PRODC" > "$work/prodc.err"
    fi
    if [ "$t_rc" != 0 ]; then
        printf '%-12s %16s %16s %12s  %s\n' "$name" "$clips_col" "prodc failed" "-" \
            "(exit $t_rc: $(head -c 160 "$work/prodc.err" | tr '\n' ' '))"
        status=1; continue
    fi
    prodc_col=$(printf '%.2f (%.2f)' "$t_real" "$t_user")
    ratio=$(awk -v c="$c_real" -v p="$t_real" 'BEGIN { if (p > 0) printf "%.2f", c / p; else print "-" }')
    if diff "$work/clips.out" "$work/prodc.out" > "$work/diff"; then
        verdict="identical"
    else
        verdict="DIFFERENT: $(grep -m 4 '^[<>]' "$work/diff" | tr '\n' ' ' | head -c 200)"
        status=1
    fi
    printf '%-12s %16s %16s %12s  %s\n' "$name" "$clips_col" "$prodc_col" "$ratio" "$verdict"
done
exit $status
