#!/usr/bin/env bash
# Data-parallel training on this machine (docs/distributed.md, figures in docs/performance.md):
# for each thesis network (FNN M, MR, MR2, CCCAE, post-filter) the time of an optimiser step at
# 1 process and at 2 processes (Gloo over loopback, one thread each, the same global batch),
# the gradient all-reduce time per step and per MB, and the communication / computation ratio.
# Synthetic arrays (the step time does not depend on the values). Prints one table and `uptime`.
#   bash bench/dist_bench.sh [build-dir]
# MOTION_DIST_BENCH_NETS="m cccae" restricts the networks.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-$root/build}
motion=$build/bin/motion
py=/usr/bin/python3
work=$(mktemp -d)
trap 'rm -rf "$work"' EXIT
export OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MOTION_INTRA_OP_THREADS=1 MOTION_INTER_OP_THREADS=1
cd "$work"
echo "load before: $(uptime)"

"$py" - <<'PY'
import numpy as np
rng = np.random.default_rng(1)
np.save("x30.npy", rng.standard_normal((6000, 30)).astype(np.float32))
np.save("x100.npy", rng.standard_normal((6000, 100)).astype(np.float32))
np.save("y.npy", rng.standard_normal((6000, 3)).astype(np.float32))
np.save("y_long.npy", rng.standard_normal((60000, 3)).astype(np.float32))
PY

# name model features motion global-batch
nets=(
  "m $root/models/m.yaml x30.npy y.npy 256"
  "mr $root/models/mr.yaml x30.npy y.npy 8"
  "mr2 $root/models/mr2.yaml x30.npy y.npy 8"
  "cccae $root/models/cccae.yaml x100.npy y.npy 256"
  "postfilter $root/models/postfilter.yaml - y_long.npy 256"
)
want=${MOTION_DIST_BENCH_NETS:-m mr mr2 cccae postfilter}
free_port() { "$py" -c "import socket; s = socket.socket(); s.bind(('127.0.0.1', 0)); print(s.getsockname()[1])"; }

printf '%-11s %6s %9s %5s %10s %12s %12s %10s\n' network procs grad_MB batch step_ms allreduce_ms ms_per_MB comm/comp
for entry in "${nets[@]}"; do
  read -r name model x y batch <<< "$entry"
  case " $want " in *" $name "*) ;; *) continue ;; esac
  feats=""
  [ "$x" != - ] && feats="features: $x, "
  # Steps: 2 epochs of at least 6 steps each at the global batch; the second epoch is timed.
  cat > "$name.yaml" <<YAML
model: $model
data:
  train: [{${feats}motion: $y}]
  windows: {speaking_only: false, hop: $([ "$name" = postfilter ] && echo 25 || echo 1)}
train: {epochs: 2, batch_size: $batch, seed: 1, progress: 0}
YAML
  # Items per epoch are what the data gives; cap the epoch with a subset via train.batch_size only.
  for procs in 1 2; do
    out=run_${name}_$procs
    b=$((batch / procs))
    if [ $procs = 1 ]; then
      "$motion" train --config "$name.yaml" --out "$out" --set "train.batch_size=$b" > /dev/null 2> "$out.err"
    else
      port=$(free_port)
      "$motion" train --config "$name.yaml" --out "$out" --set "train.batch_size=$b" \
        --world-size 2 --rank 1 --master "127.0.0.1:$port" > /dev/null 2> "$out.rank1.err" &
      p1=$!
      "$motion" train --config "$name.yaml" --out "$out" --set "train.batch_size=$b" \
        --world-size 2 --rank 0 --master "127.0.0.1:$port" > /dev/null 2> "$out.err"
      wait $p1
    fi
    "$py" - "$out" "$name" "$procs" "$batch" <<'PY'
import json, sys
out, name, procs, batch = sys.argv[1], sys.argv[2], int(sys.argv[3]), int(sys.argv[4])
lines = [json.loads(l) for l in open(f"{out}/metrics.jsonl")]
m = json.load(open(f"{out}/final_metrics.json"))
steps = m["steps"]
per_epoch = steps // len(lines)
step = lines[-1]["seconds"] / per_epoch          # the second epoch: no warm-up
mb = m["parameters"] * 4 / 2**20                  # float32 gradients
ar = m.get("allreduce_seconds", 0.0) / steps
comp = step - ar
print(f"{name:<11} {procs:>6} {mb:>9.2f} {batch:>5} {step * 1e3:>10.1f} {ar * 1e3:>12.2f} "
      f"{(ar / mb * 1e3 if procs > 1 else 0):>12.3f} {(ar / comp if procs > 1 else 0):>10.3f}")
PY
  done
done
echo "load after: $(uptime)"
