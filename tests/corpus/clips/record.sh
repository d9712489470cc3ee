#!/usr/bin/env bash
# Re-records the expected output NAME.out of every CLIPS batch file NAME.bat of this corpus
# (errors/ included) from the real CLIPS 6.30:  cd DIR && clips -f2 NAME.bat < /dev/null > NAME.out
# Usage: tests/corpus/clips/record.sh [FILE.bat...]   (default: every .bat of the corpus)
# The recording is an assertion: review every changed .out by hand (git diff) before committing.
# Needs only bash, coreutils and clips (CLIPS=/path/to/clips to use another binary).
set -euo pipefail
here="$(cd "$(dirname "$0")" && pwd)"
clips="${CLIPS:-clips}"
command -v "$clips" > /dev/null || { echo "record.sh: '$clips' not found (apt-get install clips)" >&2; exit 2; }

if [ "$#" -gt 0 ]; then
    files=("$@")
else
    mapfile -t files < <(cd "$here" && find . -name '*.bat' | sed 's|^\./||' | LC_ALL=C sort)
fi

for f in "${files[@]}"; do
    case "$f" in /*) path="$f" ;; *) if [ -e "$f" ]; then path="$(pwd)/$f"; else path="$here/$f"; fi ;; esac
    dir="$(dirname "$path")"; name="$(basename "$path" .bat)"
    [ -f "$dir/$name.bat" ] || { echo "record.sh: no such batch file: $f" >&2; exit 2; }
    (cd "$dir" && timeout 300 "$clips" -f2 "$name.bat" < /dev/null > "$name.out.tmp") || {
        echo "record.sh: clips failed or timed out on $f" >&2; rm -f "$dir/$name.out.tmp"; exit 1; }
    # Second run: the output must be deterministic.
    (cd "$dir" && timeout 300 "$clips" -f2 "$name.bat" < /dev/null > "$name.out.tmp2")
    if ! cmp -s "$dir/$name.out.tmp" "$dir/$name.out.tmp2"; then
        echo "record.sh: $f is not deterministic (two runs differ); not recorded" >&2
        rm -f "$dir/$name.out.tmp" "$dir/$name.out.tmp2"; exit 1
    fi
    rm -f "$dir/$name.out.tmp2"
    if [ -f "$dir/$name.out" ] && cmp -s "$dir/$name.out.tmp" "$dir/$name.out"; then
        rm -f "$dir/$name.out.tmp"; echo "unchanged  ${path#$here/}"
    else
        mv "$dir/$name.out.tmp" "$dir/$name.out"; echo "recorded   ${path#$here/} ($(wc -l < "$dir/$name.out") lines)"
    fi
done
