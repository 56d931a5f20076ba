#!/usr/bin/env bash
# Instructions per ADC sample pair of the firmware pipeline on the host,
# counted by valgrind's callgrind (repeatable: instructions, not seconds).
# Usage: tests/bench/instructions_per_pair.sh [build/release]
set -euo pipefail
build=${1:-build/release}
bin="$build/tests/bench/bench_pipeline"
out=$(mktemp -d)
valgrind --tool=callgrind --callgrind-out-file="$out/cg.out" --toggle-collect='rlg::fw::pipeline_process*' \
  "$bin" --instructions > "$out/stdout" 2> "$out/stderr"
pairs=$(awk '/^pairs/ {print $2}' "$out/stdout")
ir=$(awk '/^summary:/ {print $2}' "$out/cg.out")
awk -v ir="$ir" -v p="$pairs" 'BEGIN { printf "pipeline: %d instructions over %d sample pairs = %.2f instructions per pair\n", ir, p, ir / p }'
rm -rf "$out"
