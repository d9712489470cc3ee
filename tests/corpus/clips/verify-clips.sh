#!/usr/bin/env bash
# Runs the real CLIPS on every .bat of this corpus (errors/ included) and diffs its stdout against
# the recorded NAME.out. Prints one line per file; exits 1 if any output differs or a .out is missing.
# Usage: tests/corpus/clips/verify-clips.sh [FILE.bat...]   (CLIPS=/path/to/clips to override)
# Needs only bash, coreutils, diff and clips (a CI step: apt-get install clips).
set -uo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
clips="${CLIPS:-clips}"
command -v "$clips" > /dev/null || { echo "verify-clips.sh: '$clips' not found (apt-get install clips)" >&2; exit 2; }
tmp="$(mktemp -d)"; trap 'rm -rf "$tmp"' EXIT

if [ "$#" -gt 0 ]; then
    files=("$@")
else
    mapfile -t files < <(cd "$here" && find . -name '*.bat' | sed 's|^\./||' | LC_ALL=C sort)
fi

pass=0; fail=0
for f in "${files[@]}"; do
    case "$f" in /*) path="$f" ;; *) if [ -e "$f" ]; then path="$(pwd)/$f"; else path="$here/$f"; fi ;; esac
    dir="$(dirname "$path")"; name="$(basename "$path" .bat)"; rel="${path#$here/}"
    if [ ! -f "$dir/$name.out" ]; then
        printf 'MISSING  %s (no %s.out; run record.sh)\n' "$rel" "$name"; fail=$((fail + 1)); continue
    fi
    if ! (cd "$dir" && timeout 300 "$clips" -f2 "$name.bat" < /dev/null > "$tmp/out"); then
        printf 'FAIL     %s (clips exited non-zero or timed out)\n' "$rel"; fail=$((fail + 1)); continue
    fi
    if diff "$dir/$name.out" "$tmp/out" > "$tmp/diff"; then
        printf 'ok       %s\n' "$rel"; pass=$((pass + 1))
    else
        printf 'DIFF     %s\n' "$rel"; head -10 "$tmp/diff" | sed 's/^/           /'; fail=$((fail + 1))
    fi
done
printf '%d passed, %d failed\n' "$pass" "$fail"
[ "$fail" -eq 0 ]
