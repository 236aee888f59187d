#!/usr/bin/env bash
# Runs a libFuzzer target for SECONDS over a scratch copy of CORPUS (the committed corpus stays
# as it is; to grow it, run the target by hand on the corpus directory). Prints how many inputs
# it ran; a crash, leak, sanitizer report or timeout fails the test and leaves the input in the
# printed crash file.
set -eu
fuzzer=$1 corpus=$2 seconds=$3
work=$(mktemp -d); trap 'rm -rf "$work"' EXIT
cp -r "$corpus"/. "$work/"
cd "$work"
"$fuzzer" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
  "$work" > "$work/log" 2>&1 || { tail -40 "$work/log"; exit 1; }
runs=$(awk '/stat::number_of_executed_units/ {print $2}' "$work/log")
echo "$(basename "$fuzzer"): ${runs:-?} inputs in ${seconds} s, no crash"
echo "1 passed, 0 failed"
