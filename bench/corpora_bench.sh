#!/usr/bin/env bash
# Speed of the corpus loaders (datagen corpora of the three layouts, 2 x 2 x 1 min each, in
# /dev/shm) and of window batching, C++ (bench_corpora) then the Python/torch DataLoader
# counterpart (bench/corpora_bench.py) in one go, single-threaded.
# Usage: bash bench/corpora_bench.sh [BUILD_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
export MOTION_INTRA_OP_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
cmake --build "$build" --target bench_corpora >&2
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== C++ (libmotion), median of 3 repetitions (items_per_second: corpus seconds or windows)"
"$build/bin/bench_corpora" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  2>&1 | grep -E "Benchmark|median"
echo "== Python"
/usr/bin/python3 "$root/bench/corpora_bench.py"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
