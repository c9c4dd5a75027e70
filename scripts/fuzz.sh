#!/usr/bin/env bash
# Builds the libFuzzer harnesses (fuzz/, clang-14 with ASan + UBSan, in build-fuzz/ or
# $MOTION_FUZZ_BUILD_DIR) and runs them (docs/fuzzing.md).
#
#   bash scripts/fuzz.sh              every harness, 60 s each
#   bash scripts/fuzz.sh bvh 1800     one harness for 30 minutes
#   MOTION_FUZZ_BUILD_ONLY=1 bash scripts/fuzz.sh
#
# Each run starts from tests/fixtures/fuzz/<name>/ plus the corpus earlier runs kept
# (build-fuzz/corpus/<name>/), uses fuzz/<name>.dict when there is one, and counts a finding
# for a crash, a sanitizer report, a leak, an input over 10 s or over 2 GB. Findings land in
# build-fuzz/findings/<name>/; a line per run goes to build-fuzz/runs.tsv (harness, seconds
# asked and run, the fuzzer's CPU seconds, executions, edges, peak RSS, findings, niceness and
# load average) for the table in docs/fuzzing.md. Run at normal priority on an idle core: on a
# busy machine at nice 19 an input of 0.4 s was starved past the 10-s timeout.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${MOTION_FUZZ_BUILD_DIR:-$root/build-fuzz}
seconds=${2:-60}
all=(bvh csv npy yaml audio iemocap uoe transcripts normalizer model serve manifest pipeline config)
if [ $# -ge 1 ] && [ "$1" != all ]; then harnesses=("$1"); else harnesses=("${all[@]}"); fi
for h in "${harnesses[@]}"; do
  [ -f "$root/fuzz/$h.cpp" ] || { echo "fuzz: no harness '$h' (have: ${all[*]})" >&2; exit 2; }
done

MOTION_SETUP_FUZZ=1 MOTION_SETUP_TOOLS=0 bash "$root/scripts/setup.sh"
export CCACHE_DIR=${CCACHE_DIR:-$HOME/.cache/ccache} CCACHE_BASEDIR=$root
export CCACHE_SLOPPINESS=pch_defines,time_macros,include_file_mtime,include_file_ctime
if [ ! -f "$build/build.ninja" ]; then
  cmake -S "$root/fuzz" -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
    -DCMAKE_CXX_COMPILER=clang++-14 >&2
fi
targets=()
for h in "${harnesses[@]}"; do targets+=(--target "fuzz_$h"); done
cmake --build "$build" -j "${MOTION_JOBS:-1}" "${targets[@]}" >&2
[ "${MOTION_FUZZ_BUILD_ONLY:-0}" = 1 ] && exit 0

export ASAN_OPTIONS=${ASAN_OPTIONS:-detect_leaks=1:abort_on_error=1:symbolize=1}
export UBSAN_OPTIONS=${UBSAN_OPTIONS:-print_stacktrace=1:halt_on_error=1}
# LibTorch's thread pools are not what is fuzzed: one thread keeps runs reproducible.
export OMP_NUM_THREADS=1 MKL_NUM_THREADS=1
header=$'date\tharness\tseconds\twall_s\tcpu_s\texecutions\tedges\tpeak_rss_mb\tfindings\tnice\tload'
if [ -f "$build/runs.tsv" ] && [ "$(head -1 "$build/runs.tsv")" != "$header" ]; then
  mv "$build/runs.tsv" "$build/runs.$(date -u +%Y%m%dT%H%M%S).tsv"  # an older layout
fi
[ -f "$build/runs.tsv" ] || printf '%s\n' "$header" > "$build/runs.tsv"
niceness=$(nice)
if [ "$niceness" -gt 0 ]; then
  echo "fuzz: running at nice $niceness: on a busy machine a slow input can pass the 10-s timeout" >&2
fi
status=0
for h in "${harnesses[@]}"; do
  corpus=$build/corpus/$h findings=$build/findings/$h
  mkdir -p "$corpus" "$findings"
  cp -n "$root/tests/fixtures/fuzz/$h"/* "$corpus"/ 2>/dev/null || true
  rm -f "$corpus/README.md"
  dict=()
  case $h in uoe|iemocap) d=$root/fuzz/csv.dict ;; transcripts|normalizer) d=$root/fuzz/json.dict ;; *) d=$root/fuzz/$h.dict ;; esac
  [ -f "$d" ] && dict=(-dict="$d")
  before=$(ls "$findings" | wc -l)
  log=$build/logs/$h.$(date -u +%Y%m%dT%H%M%S).log
  mkdir -p "$build/logs"
  load=$(cut -d' ' -f1-3 /proc/loadavg)
  echo "fuzz: $h for ${seconds}s (load $load), log $log" >&2
  start=$(date +%s)
  set +e
  TIMEFORMAT='%U %S'
  { time "$build/fuzz_$h" "${dict[@]}" -max_total_time="$seconds" -timeout=10 -rss_limit_mb=2048 \
    -malloc_limit_mb=2048 -print_final_stats=1 -artifact_prefix="$findings/" \
    "$corpus" > "$log" 2>&1; } 2> "$log.time"
  rc=$?
  set -e
  wall=$(($(date +%s) - start))
  cpu=$(awk '{printf "%.0f", $1 + $2}' "$log.time")
  rm -f "$log.time"
  rss=$(sed -n 's/^stat::peak_rss_mb: *//p' "$log" | tail -1)
  execs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log" | tail -1)
  edges=$(grep -o 'cov: [0-9]*' "$log" | tail -1 | cut -d' ' -f2)
  after=$(ls "$findings" | wc -l)
  found=$((after - before))
  printf '%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\t%s\n' "$(date -u +%FT%TZ)" "$h" "$seconds" \
    "$wall" "$cpu" "${execs:-?}" "${edges:-?}" "${rss:-?}" "$found" "$niceness" "$load" \
    >> "$build/runs.tsv"
  echo "fuzz: $h: ${wall}s (${cpu} s CPU), ${execs:-?} executions, ${edges:-?} edges," \
    "peak RSS ${rss:-?} MB, $found finding(s), exit $rc" >&2
  if [ "$rc" != 0 ] || [ "$found" != 0 ]; then
    status=1
    grep -m5 -E 'ERROR|SUMMARY|terminate|what\(\)' "$log" >&2 || true
  fi
done
exit $status
