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
tmp=${TMPDIR:-/tmp}
bench() { "$build/bin/bench_export" "$@" 2>&1 | grep -vE "^\*\*\*|^-{5,}|^Running|^Run on|^CPU Caches|^  L[123]|^Load Average|^Benchmark "; }
# One hour of audio per case, C++ (BM_SynthHour) and Python (the same file) in turn, so that
# the pair sees the same load. MOTION_BENCH_HOUR=0 skips this part (about 20 min).
if [ "${MOTION_BENCH_HOUR:-1}" != 0 ]; then
  names=(motion_bench_m motion_bench_mr motion_bench_m_demo motion_bench_m_i8 motion_bench_mr_i8 motion_bench_m_demo_i8)
  echo "== one hour of audio, interleaved C++ / Python (torch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)')); variants: 0 thesis M, 1 thesis MR, 2 demo M; 3-5 the same int8"
  for v in 0 3 1 4 2 5; do
    echo "-- $(uptime)"
    bench --benchmark_filter="^BM_SynthHour/$v/"
    /usr/bin/python3 "$root/bench/export_bench.py" --hour "$tmp/${names[$v]}.pt"
  done
fi
echo "== C++ (libmotion)"
bench --benchmark_filter="${MOTION_BENCH_FILTER:-^BM_[^S]|^BM_Synth/|^BM_SynthBody|^BM_Stream}"
echo "== Python (torch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)'))"
/usr/bin/python3 "$root/bench/export_bench.py" "$tmp/motion_bench_m.pt" "$tmp/motion_bench_mr.pt" "$tmp/motion_bench_m_demo.pt" "$tmp/motion_bench_body.pt" \
  "$tmp/motion_bench_m_i8.pt" "$tmp/motion_bench_mr_i8.pt" "$tmp/motion_bench_m_demo_i8.pt"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
