#!/usr/bin/env bash
# Runs the evaluation benchmarks of libmotion (C++, Google Benchmark) and their numpy
# counterpart in one go, single-threaded (MOTION_INTRA_OP_THREADS=1, OMP/OPENBLAS_NUM_THREADS=1).
# Then FGD of a 10-minute take end to end as a user runs it: the chunk autoencoder of
# models/fgd_ae.yaml trained by `motion train` (2 epochs; not timed), then `motion fgd --model`
# on the take and a prediction (12 000 × 45 .npy each, reading included), 3 runs, wall and CPU.
# Usage: bash bench/eval_bench.sh [build-dir]   (builds bench_eval and motion first)
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
export MOTION_INTRA_OP_THREADS=${MOTION_INTRA_OP_THREADS:-1}
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1
cmake --build "$build" --target bench_eval --target motion_cli >&2
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== CPU: $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2-), $(nproc --all) cores"
echo "== C++ (libmotion), median of 3 repetitions (AMPD args: signal/kernel, labels name both)"
"$build/bin/bench_eval" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_min_time=0.5 2>&1 | grep -E "Benchmark|median"
echo "== Python (numpy $(/usr/bin/python3 -c 'import numpy; print(numpy.__version__)'))"
/usr/bin/python3 "$root/bench/eval_bench.py"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
echo "== CLI: motion fgd of a 10-minute take (20 fps, 45 dims) after motion train"
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
/usr/bin/python3 - "$work" <<'PY'
import sys, numpy as np, torch
torch.manual_seed(2)  # the take of BM_Fgd and eval_bench.py
np.save(sys.argv[1] + "/ref.npy", (torch.randn(12000, 45, dtype=torch.float64).cumsum(0) * 0.1).numpy())
np.save(sys.argv[1] + "/pred.npy", (torch.randn(12000, 45, dtype=torch.float64).cumsum(0) * 0.1).numpy())
PY
cat > "$work/train.yaml" <<YAML
model: $root/models/fgd_ae.yaml
data:
  train: [{motion: $work/ref.npy}]
train: {epochs: 2, batch_size: 256, seed: 1}
YAML
"$build/bin/motion" train --config "$work/train.yaml" --out "$work/fgd_ae" --no-progress > /dev/null
TIMEFORMAT="motion fgd --model: %R s wall, %U s user + %S s sys"
for _ in 1 2 3; do
  time "$build/bin/motion" fgd --ref "$work/ref.npy" --pred "$work/pred.npy" --model "$work/fgd_ae" > "$work/fgd.json"
done
/usr/bin/python3 -c "import json, sys; j = json.load(open(sys.argv[1])); print('  fgd=%.6g over %d chunks of %d frames, %d features' % (j['fgd'], j['ref_items'], j['chunk_frames'], j['feature_dims']))" "$work/fgd.json"
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
