#!/usr/bin/env bash
# Runs the evaluation benchmarks of libmotion (C++, Google Benchmark) and their numpy
# counterpart in one go, single-threaded (MOTION_INTRA_OP_THREADS=1, OMP/OPENBLAS_NUM_THREADS=1).
# Usage: bash bench/eval_bench.sh [build-dir]   (builds bench_eval first)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
export MOTION_INTRA_OP_THREADS=${MOTION_INTRA_OP_THREADS:-1}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
cmake --build "$build" --target bench_eval >&2
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-), $(nproc --all) cores"
echo "== C++ (libmotion), median of 3 repetitions (AMPD args: signal/kernel, labels name both)"
"$build/bin/bench_eval" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_min_time=0.5 2>&1 | grep -E "Benchmark|median"
echo "== Python (numpy $(/usr/bin/python3 -c 'import numpy; print(numpy.__version__)'))"
/usr/bin/python3 "$root/bench/eval_bench.py"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
