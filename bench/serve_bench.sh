#!/usr/bin/env bash
# Serving benchmark (docs/performance.md, "Serving"): per model file, interleaved so that the
# three see the same load, (1) bench_export's in-process BM_StreamChunk at 40 ms (C++ Streamer),
# (2) the same file streamed chunk by chunk through torch.jit.load in Python
# (bench/serve_bench.py: per-chunk compute p50/p99), (3) bench_serve: `motion serve`'s Server with
# ONE thread on loopback, its per-chunk compute, chunk and end-to-end latency p50/p99, and the
# concurrent real-time streams it sustains (p99 chunk latency under the 40 ms chunk). Models:
# bench_export's demo and thesis M files, fp32 and int8 (variants 2, 5, 0, 3). `uptime` before
# every figure: the machine is shared.
# Usage: bash bench/serve_bench.sh [build-dir]
# MOTION_SERVE_SECONDS (10) per level, MOTION_SERVE_MAX_STREAMS (64), MOTION_SERVE_PY_SECONDS (30)
# of audio for Python.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
export MOTION_INTRA_OP_THREADS=1 OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
cmake --build "$build" --target bench_export bench_serve >&2
tmp=${TMPDIR:-/tmp}
echo "== $(nproc --all) CPUs; torch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)') for Python"
names=(motion_bench_m motion_bench_mr motion_bench_m_demo motion_bench_m_i8 motion_bench_mr_i8 motion_bench_m_demo_i8)
labels=(thesis_m thesis_mr demo_m thesis_m_int8 thesis_mr_int8 demo_m_int8)
for v in ${MOTION_SERVE_VARIANTS:-2 5 0 3}; do
  file="$tmp/${names[$v]}.pt"
  echo "== ${labels[$v]} ($file)"
  echo "-- $(uptime)"
  echo "-- C++ in process (bench_export BM_StreamChunk/40/$v, writes the file): one 40 ms chunk"
  "$build/bin/bench_export" --benchmark_filter="^BM_StreamChunk/40/$v/" 2>&1 | grep -E "^BM_"
  echo "-- $(uptime)"
  echo "-- Python (bench/serve_bench.py, torch.jit.load, one thread): one 40 ms chunk"
  /usr/bin/python3 "$root/bench/serve_bench.py" "$file" --seconds "${MOTION_SERVE_PY_SECONDS:-30}" --chunk-ms 40
  echo "-- $(uptime)"
  echo "-- served (bench_serve, one server thread, ${MOTION_SERVE_SECONDS:-10} s per level, 40 ms chunks)"
  "$build/bin/bench_serve" --model "${labels[$v]}=$file" --seconds "${MOTION_SERVE_SECONDS:-10}" --chunk-ms 40 \
    --max-streams "${MOTION_SERVE_MAX_STREAMS:-64}"
done
echo "== $(uptime)"
