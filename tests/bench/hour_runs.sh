#!/usr/bin/env bash
# Wall time of the hour-long runs the README quotes, on this machine, with the
# load beside each figure (other jobs sharing the cores change them):
#   1. rlg-sim ... --out - | rlg-run --raw - ...: an hour of the paper gyro
#      through a pipe, no capture on disk;
#   2. rlg-paper's main job (paper-noisy) with --threads 1 and --threads 2,
#      side by side in the same run, and their ratio (goal <= 0.6); with a
#      repeat count R, R pairs in alternating order (1 then 2, 2 then 1, ...),
#      each pair's ratio, their median and the ratio of the summed wall
#      times: a virtual machine's speed can drift by a quarter between two
#      runs minutes apart, and alternating keeps the drift out of the ratio.
# A benchmark, not a test: it asserts nothing and prints its figures.
# Usage: tests/bench/hour_runs.sh [build/release] [seconds (3600)] [pipe|paper|all] [repeats (1)]
set -euo pipefail
build=${1:-build/release}
duration=${2:-3600}
what=${3:-all}
repeats=${4:-1}
if ! [[ $repeats =~ ^[1-9][0-9]*$ ]]; then
  echo "hour_runs.sh: repeats must be a whole number >= 1, not '$repeats'" >&2
  exit 2
fi
bin="$build/host_tools"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
TIMEFORMAT='%R %U %S'
load() { cut -d' ' -f1-3 /proc/loadavg; }
wall=0
timed() {  # timed LABEL CMD: runs CMD (a shell string), prints its wall and CPU time; sets $wall
  local label=$1 l0 t user sys
  l0=$(load)
  if ! t=$( { time bash -c "set -o pipefail; $2" > "$out/log" 2>&1; } 2>&1 ); then
    echo "$label failed:" >&2
    tail -5 "$out/log" >&2
    exit 1
  fi
  read -r wall user sys <<< "$t"
  awk -v l="$label" -v w="$wall" -v c="$user + $sys" -v u="$user" -v s="$sys" -v a="$l0" -v b="$(load)" \
    'BEGIN { printf "%-44s %8.1f s wall  %8.1f s CPU (user+sys)   load average before %s, after %s\n", l, w, u + s, a, b }'
}
echo "machine: $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2 | sed 's/^ *//')"
echo "uptime at the start: $(uptime)"
if [[ $what == pipe || $what == all ]]; then
  timed "pipe: rlg-sim -s paper -d $duration | rlg-run --raw -" \
    "$bin/rlg-sim -s paper -d $duration --out - --meta $out/meta -q | $bin/rlg-run --raw - --fs 2000000 --bits 14 --dither-frequency 359 -q -o $out/pipe.csv"
  echo "  records: $(grep -vc '^#' "$out/pipe.csv"); on disk: $(du -sh "$out" | cut -f1) (no capture)"
fi
if [[ $what == paper || $what == all ]]; then
  ratios=()
  sum1=0
  sum2=0
  for ((r = 1; r <= repeats; ++r)); do
    if ((r % 2 == 1)); then order="1 2"; else order="2 1"; fi
    for n in $order; do
      timed "rlg-paper -d $duration --threads $n" "$bin/rlg-paper -d $duration --threads $n --python '' -o $out/t$n"
      if ((n == 1)); then t1=$wall; else t2=$wall; fi
    done
    if cmp -s "$out/t1/records.csv" "$out/t2/records.csv"; then same="identical"; else same="DIFFERENT"; fi
    ratio=$(awk -v a="$t2" -v b="$t1" 'BEGIN { printf "%.3f", a / b }')
    ratios+=("$ratio")
    sum1=$(awk -v a="$sum1" -v b="$t1" 'BEGIN { print a + b }')
    sum2=$(awk -v a="$sum2" -v b="$t2" 'BEGIN { print a + b }')
    echo "  pair $r (order $order): two threads / one thread: $ratio of the wall time (goal <= 0.6); records $same"
  done
  if ((repeats > 1)); then
    median=$(printf '%s\n' "${ratios[@]}" | sort -n | awk '{ v[NR] = $1 } END { print (NR % 2) ? v[(NR + 1) / 2] : (v[NR / 2] + v[NR / 2 + 1]) / 2 }')
    awk -v m="$median" -v a="$sum2" -v b="$sum1" -v n="$repeats" -v all="${ratios[*]}" \
      'BEGIN { printf "  %d pairs: ratios %s; median %.3f, summed wall times %.3f (goal <= 0.6)\n", n, all, m, a / b }'
  fi
fi
echo "uptime at the end: $(uptime)"
