#!/usr/bin/env bash
# Serving benchmark: concurrent real-time streams one core sustains through `motion serve` on
# loopback, with p50/p99 chunk and end-to-end latency (bench/serve_bench.cpp), for the demo and
# thesis M models of bench_export, fp32 and int8 (the same files, so its in-process
# BM_StreamChunk figures, run first, sit beside the served ones; variants 2, 5, 0, 3).
# Usage: bash bench/serve_bench.sh [build-dir]
# MOTION_SERVE_MODELS="name=path ..." serves other model files instead (e.g. int8 exports).
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
export MOTION_INTRA_OP_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
cmake --build "$build" --target bench_export bench_serve >&2
tmp=${TMPDIR:-/tmp}
echo "== $(uptime)"
echo "== in process (bench_export; writes the model files): one 40 ms chunk"
"$build/bin/bench_export" --benchmark_filter='^BM_StreamChunk/40/' 2>&1 | grep -E "^BM_"
models=${MOTION_SERVE_MODELS:-"demo_m=$tmp/motion_bench_m_demo.pt demo_m_int8=$tmp/motion_bench_m_demo_i8.pt thesis_m=$tmp/motion_bench_m.pt thesis_m_int8=$tmp/motion_bench_m_i8.pt"}
args=()
for m in $models; do args+=(--model "$m"); done
echo "== served (bench_serve, one server thread, ${MOTION_SERVE_SECONDS:-10} s per level, 40 ms chunks)"
"$build/bin/bench_serve" "${args[@]}" --seconds "${MOTION_SERVE_SECONDS:-10}" --chunk-ms 40 --max-streams "${MOTION_SERVE_MAX_STREAMS:-64}"
echo "== $(uptime)"
