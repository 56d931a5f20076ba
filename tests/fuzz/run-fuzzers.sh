#!/bin/sh
# Build the libFuzzer targets with clang (ASan + UBSan, no recovery) and run
# each one for a number of executions on its seed corpus.
#
#   tests/fuzz/run-fuzzers.sh                 # 1,000,000 executions per target (the documented run)
#   tests/fuzz/run-fuzzers.sh --runs 20000 --slow-runs 2000   # the ctest smoke run
#   options: --runs N, --slow-runs N (raw_capture, a whole pipeline run per input; default --runs),
#            --build-dir DIR (default build/fuzz), --targets "a b", --cxx clang++
#
# Needs clang and libFuzzer's runtime (Debian 12: clang libclang-rt-14-dev).
# Any crash, sanitizer report or broken invariant stops that target, leaves
# the input in DIR/artifacts/ and makes the script fail. New inputs the
# fuzzer finds go to DIR/corpus/<target>/ (the seeds in tests/fuzz/corpus are
# only read).
set -eu
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
runs=1000000
build="$root/build/fuzz"
targets="command_parser candump_reader node_commands capture_sidecar scenario records_csv calibration_json raw_capture"
slow_runs=
cxx=${CXX_FUZZ:-clang++}
while [ $# -gt 0 ]; do
  case "$1" in
    --runs) runs=$2; shift 2 ;;
    --slow-runs) slow_runs=$2; shift 2 ;;
    --build-dir) build=$2; shift 2 ;;
    --targets) targets=$2; shift 2 ;;
    --cxx) cxx=$2; shift 2 ;;
    *) echo "run-fuzzers.sh: unknown option $1" >&2; exit 2 ;;
  esac
done
[ -n "$slow_runs" ] || slow_runs=$runs
command -v "$cxx" > /dev/null || { echo "run-fuzzers.sh: $cxx not found (apt-get install clang libclang-rt-14-dev)" >&2; exit 2; }

cmake -S "$here/standalone" -B "$build" -G Ninja -DCMAKE_CXX_COMPILER="$cxx" > "$build.configure.log" 2>&1 || {
  cat "$build.configure.log" >&2; exit 1; }
cmake --build "$build" -j2 > "$build.build.log" 2>&1 || { tail -40 "$build.build.log" >&2; exit 1; }

export ASAN_OPTIONS="abort_on_error=1:detect_leaks=1:strict_string_checks=1:detect_stack_use_after_return=1"
export UBSAN_OPTIONS="halt_on_error=1:print_stacktrace=1"
mkdir -p "$build/artifacts"
failed=0
n=0
for t in $targets; do
  n=$((n + 1))
  work="$build/corpus/$t"
  mkdir -p "$work"
  log="$build/fuzz_$t.log"
  start=$(date +%s)
  # JSON documents and records files need room; a raw capture's payload is repeated to its length.
  case "$t" in
    capture_sidecar|scenario|records_csv|calibration_json) max_len=4096; n_runs=$runs ;;
    raw_capture) max_len=1024; n_runs=$slow_runs ;;
    *) max_len=1024; n_runs=$runs ;;
  esac
  if "$build/fuzz_$t" -runs="$n_runs" -max_len="$max_len" -timeout=10 -rss_limit_mb=2048 -print_final_stats=1 \
       -artifact_prefix="$build/artifacts/$t-" "$work" "$here/corpus/$t" > "$log" 2>&1; then
    done_line=$(grep -E '^Done [0-9]+ runs' "$log" | tail -1)
    execs=$(grep -E '^stat::number_of_executed_units' "$log" | awk '{print $2}')
    cov=$(grep -E '^#[0-9]+' "$log" | tail -1 | sed -E 's/.*cov: ([0-9]+).*/\1/')
    echo "fuzz_$t: $done_line; $execs executions, coverage $cov edges, $(($(date +%s) - start)) s, no crash"
  else
    failed=$((failed + 1))
    echo "fuzz_$t: FAILED (crash, sanitizer report or broken invariant); see $log and $build/artifacts/"
    grep -E 'invariant broken|ERROR: |runtime error|SUMMARY' "$log" | head -5
  fi
done
if [ "$failed" -ne 0 ]; then
  echo "$failed of $n fuzz targets failed"
  exit 1
fi
if [ "$slow_runs" = "$runs" ]; then
  echo "all $n fuzz targets: no crash, no sanitizer report ($runs runs each)"
else
  echo "all $n fuzz targets: no crash, no sanitizer report ($runs runs each, raw_capture $slow_runs)"
fi
