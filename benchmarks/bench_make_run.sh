#!/bin/sh
# `make run` on a fresh clone, install included, for each git ref given (default: HEAD), one
# after the other in the same run so that the times are side by side:
#   sh benchmarks/bench_make_run.sh layout pictures
# Each clone gets its own new .venv (pip's cache is shared, as on a machine that has installed
# Python packages before); the table gives the wall time of `make run` and the packages the
# venv holds.
set -eu
repo=$(git rev-parse --show-toplevel)
[ $# -gt 0 ] || set -- HEAD
tmp=$(mktemp -d)
echo "| ref | make run (s) | packages installed | size of .venv (MB) |"
echo "|---|---:|---:|---:|"
for ref in "$@"; do
    dir="$tmp/$ref"
    git clone --quiet --no-hardlinks "$repo" "$dir"
    git -C "$dir" checkout --quiet "$ref"
    start=$(date +%s.%N)
    make -C "$dir" run > "$tmp/$ref.log" 2>&1 || { echo "make run failed for $ref:"; tail "$tmp/$ref.log"; exit 1; }
    end=$(date +%s.%N)
    n=$("$dir/.venv/bin/python" -m pip list --format=freeze 2>/dev/null | wc -l)
    mb=$(du -sm "$dir/.venv" | cut -f1)
    echo "| $ref | $(echo "$end - $start" | bc) | $n | $mb |"
done
rm -rf "$tmp"
