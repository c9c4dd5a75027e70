#!/usr/bin/env bash
# Runs every benchmark script (bench/*_bench.sh: libmotion's C++ benchmarks and their
# Python/PyTorch counterparts) one after the other, so none competes with another for the
# cores, and keeps the whole output in one log (default bench/results/<UTC time>.log).
# Usage: bash bench/run_all.sh [build-dir]   (MOTION_BENCH_ONLY="cca audio" runs a subset)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
log=${MOTION_BENCH_LOG:-$root/bench/results/$(date -u +%Y%m%dT%H%M%SZ).log}
mkdir -p "$(dirname "$log")"
names=()
if [ -n "${MOTION_BENCH_ONLY:-}" ]; then
  for n in $MOTION_BENCH_ONLY; do names+=("$n"); done
else
  for f in "$root"/bench/*_bench.sh; do n=$(basename "$f" _bench.sh); names+=("$n"); done
fi
{
  echo "== $(date -u) on $(nproc) cores; $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2)"
  "$build/bin/motion" info
} | tee "$log"
failed=()
for n in "${names[@]}"; do
  script="$root/bench/${n}_bench.sh"
  [ -f "$script" ] || { echo "run_all: no $script" >&2; exit 2; }
  echo "=== $n ($(date -u +%H:%M:%S), load $(cut -d' ' -f1-3 /proc/loadavg))" | tee -a "$log"
  start=$(date +%s)
  if ! bash "$script" "$build" 2>&1 | tee -a "$log"; then failed+=("$n"); fi
  echo "=== $n took $(( $(date +%s) - start )) s" | tee -a "$log"
done
echo "log: $log"
if [ ${#failed[@]} -gt 0 ]; then echo "run_all: failed: ${failed[*]}" >&2; exit 1; fi
