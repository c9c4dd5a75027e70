#!/usr/bin/env bash
# Runs the export/inference benchmarks (C++, Google Benchmark) and the Python torch counterpart
# in one go, single-threaded. Usage: bash bench/export_bench.sh [build-dir]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
export MOTION_INTRA_OP_THREADS=${MOTION_INTRA_OP_THREADS:-1}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
cmake --build "$build" --target bench_export >&2
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== $(uptime)"
echo "== threads: MOTION_INTRA_OP_THREADS=$MOTION_INTRA_OP_THREADS OMP_NUM_THREADS=$OMP_NUM_THREADS OPENBLAS_NUM_THREADS=$OPENBLAS_NUM_THREADS ($(nproc --all) CPUs)"
echo "== C++ (libmotion)"
"$build/bin/bench_export" ${MOTION_BENCH_FILTER:+--benchmark_filter=$MOTION_BENCH_FILTER} 2>&1 | grep -vE "^\*\*\*|^-{5,}"
echo "== Python (torch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)'))"
tmp=${TMPDIR:-/tmp}
/usr/bin/python3 "$root/bench/export_bench.py" "$tmp/motion_bench_m.pt" "$tmp/motion_bench_mr.pt" "$tmp/motion_bench_m_demo.pt" "$tmp/motion_bench_body.pt"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
