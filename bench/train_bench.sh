#!/usr/bin/env bash
# Training throughput of the thesis's networks: C++ (libmotion, Google Benchmark) and the same
# networks in PyTorch 1.13 (Debian's python3-torch), one after the other in one go, the same
# shapes and intra-op threads per case, then one side-by-side table (wall and process-CPU
# milliseconds per step, frames per second, GFLOP/s of the FNN M against the matmul peak
# measured in the same run). Usage: bash bench/train_bench.sh [build-dir]
# TRAIN_BENCH_SKIP=DoubleDcccae (comma-separated case names) leaves cases out.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
skip=${TRAIN_BENCH_SKIP:-}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cmake --build "$build" --target bench_train >&2
echo "== load average before: $(cut -d' ' -f1-3 /proc/loadavg)"
filter=.
if [ -n "$skip" ]; then filter="-$(echo "$skip" | sed 's/,/|/g')"; fi
echo "== C++ (libmotion)"
"$build/bin/bench_train" --benchmark_min_time=1 --benchmark_filter="$filter" \
  --benchmark_out="$out/cpp.json" --benchmark_out_format=json 2>&1 | grep -E "^(BM_|-)" || true
echo "== Python (PyTorch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)'))"
/usr/bin/python3 "$root/bench/train_bench.py" --skip "$skip" --json "$out/py.jsonl"
echo "== load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/python3 - "$out/cpp.json" "$out/py.jsonl" <<'PY'
import json, sys
cpp = {}
for b in json.load(open(sys.argv[1]))["benchmarks"]:
    parts = b["name"].split("/")
    case, param = parts[0][3:], parts[1]
    cpp[(case, param)] = b
py = {}
for line in open(sys.argv[2]):
    r = json.loads(line)
    py[(r["name"], f"intra_op:{r['threads']}")] = r
def fmt(v, w=9):
    return f"{v:{w}.1f}" if v is not None else " " * (w - 1) + "-"
print(f"{'case':<24}{'C++ ms':>9}{'py ms':>9}{'C++ cpu':>9}{'py cpu':>9}"
      f"{'C++ fr/cpu-s':>14}{'py fr/cpu-s':>13}{'cpu ratio':>10}")
for key in sorted(set(cpp) | set(py), key=lambda k: (k[0], k[1])):
    if key[0] in ("MatmulPeak", "FnnM_Phases"):
        continue
    c, p = cpp.get(key), py.get(key)
    cw = c["real_time"] if c else None
    cc = c["cpu_ms"] if c else None
    pw = p["step_ms"] if p else None
    pc = p["cpu_ms"] if p else None
    cf = f"{c['frames_per_cpu_s']:14.0f}" if c else " " * 13 + "-"
    pf = f"{p['frames_per_cpu_s']:13.0f}" if p else " " * 12 + "-"
    ratio = f"{pc / cc:10.2f}" if c and p else " " * 9 + "-"
    print(f"{key[0] + '/' + key[1]:<24}{fmt(cw)}{fmt(pw)}{fmt(cc)}{fmt(pc)}{cf}{pf}{ratio}")
print("(ms = wall ms per step; cpu = process CPU ms per step, all threads; cpu ratio = py / C++)")
for th in ("intra_op:1", "intra_op:2"):
    pk = cpp.get(("MatmulPeak", th))
    fn = cpp.get(("FnnM", th))
    pp, pf = py.get(("MatmulPeak", th)), py.get(("FnnM", th))
    if pk and fn:
        print(f"C++ {th}: matmul 2048² {pk['GFLOP_per_cpu_s']:.1f} GFLOP/cpu-s "
              f"({pk['GFLOP_per_s']:.1f} wall); FNN M step {fn['GFLOP_per_cpu_s']:.1f} GFLOP/cpu-s "
              f"= {100 * fn['GFLOP_per_cpu_s'] / pk['GFLOP_per_cpu_s']:.0f} % of the matmul "
              f"(wall {100 * fn['GFLOP_per_s'] / pk['GFLOP_per_s']:.0f} %)")
    if pp and pf:
        print(f"py  {th}: matmul 2048² {pp['GFLOP_per_cpu_s']:.1f} GFLOP/cpu-s; FNN M step "
              f"{pf['GFLOP_per_cpu_s']:.1f} = {100 * pf['GFLOP_per_cpu_s'] / pp['GFLOP_per_cpu_s']:.0f} %")
for arg in ("fused:0", "fused:1"):
    ph = cpp.get(("FnnM_Phases", arg))
    if ph:
        print(f"C++ FNN M phases ({'FusedAdam, grads dropped' if arg == 'fused:1' else 'torch::optim::Adam, zero_grad'}), "
              f"CPU ms: grad reset {ph['grad_reset_ms']:.1f}, forward {ph['forward_ms']:.1f}, "
              f"backward {ph['backward_ms']:.1f}, Adam {ph['adam_ms']:.1f}; "
              f"{ph['GFLOP_per_cpu_s']:.1f} GFLOP/cpu-s")
PY
