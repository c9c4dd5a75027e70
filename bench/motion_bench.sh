#!/usr/bin/env bash
# Runs the motion benchmarks of libmotion (C++, Google Benchmark) and their numpy/scipy
# counterpart (Debian's python3) in one go, single-threaded (MOTION_INTRA_OP_THREADS=1,
# OMP/OPENBLAS_NUM_THREADS=1 for numpy). Usage: bash bench/motion_bench.sh [build-dir]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
export MOTION_INTRA_OP_THREADS=${MOTION_INTRA_OP_THREADS:-1}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
export MOTION_WALK_BVH=${MOTION_WALK_BVH:-$root/tests/fixtures/motion/pymo_walk_120fps.bvh}
cmake --build "$build" --target bench_motion >&2
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== C++ (libmotion), median of 3 repetitions"
"$build/bin/bench_motion" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_min_time=0.5 2>&1 | grep -E "Benchmark|median"
echo "== Python (numpy $(/usr/bin/python3 -c 'import numpy; print(numpy.__version__)'), scipy $(/usr/bin/python3 -c 'import scipy; print(scipy.__version__)'))"
/usr/bin/python3 "$root/bench/motion_bench.py"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
