#!/usr/bin/env bash
# Training throughput of the thesis's networks: C++ (libmotion, Google Benchmark) and the same
# networks in PyTorch 1.13 (Debian's python3-torch), one after the other in one go, the same
# shapes and intra-op threads per case, then one side-by-side table (wall and process-CPU
# milliseconds per step, frames per second, GFLOP/s of the FNN M against the matmul peak
# measured in the same run). Usage: bash bench/train_bench.sh [build-dir]
# TRAIN_BENCH_SKIP=DoubleDcccae (comma-separated case names) leaves cases out.
# TRAIN_BENCH_ROUNDS=R (default 3): C++ then Python, R times in turn; every figure printed is the
# median over the rounds (this machine's step times vary by 15-30 % from one run to the next),
# with the range of the wall times beside the table.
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
rounds=${TRAIN_BENCH_ROUNDS:-3}
for r in $(seq "$rounds"); do
  echo "== round $r of $rounds: C++ (libmotion), load average $(cut -d' ' -f1-3 /proc/loadavg)"
  "$build/bin/bench_train" --benchmark_min_time=1 --benchmark_filter="$filter" \
    --benchmark_out="$out/cpp$r.json" --benchmark_out_format=json 2>&1 | grep -E "^(BM_|-)" || true
  echo "== round $r of $rounds: Python (PyTorch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)'))"
  /usr/bin/python3 "$root/bench/train_bench.py" --skip "$skip" --json "$out/py$r.jsonl"
done
echo "== load average after: $(cut -d' ' -f1-3 /proc/loadavg)"
/usr/bin/python3 - "$out" "$rounds" <<'PY'
import json, statistics, sys
out, rounds = sys.argv[1], int(sys.argv[2])
def median_records(runs):
    """{key: record} per run -> {key: record of per-field medians}, plus the wall-time ranges."""
    merged, ranges = {}, {}
    for key in set().union(*runs):
        recs = [r[key] for r in runs if key in r]
        merged[key] = {f: statistics.median(r[f] for r in recs) for f in recs[0]
                       if isinstance(recs[0][f], (int, float)) and all(f in r for r in recs)}
        wall = "real_time" if "real_time" in recs[0] else "step_ms"
        if wall in recs[0]:
            ranges[key] = (min(r[wall] for r in recs), max(r[wall] for r in recs))
    return merged, ranges
cpp_runs, py_runs = [], []
for r in range(1, rounds + 1):
    run = {}
    for b in json.load(open(f"{out}/cpp{r}.json"))["benchmarks"]:
        parts = b["name"].split("/")
        # batch:256 is the batch of the Python twin: that row is compared, batch:1024 is C++ only
        param = "/".join(q for q in parts[1:]
                         if not q.startswith(("iterations:", "real_time", "min_time:")) and q != "batch:256")
        run[(parts[0][3:], param)] = b
    cpp_runs.append(run)
    run = {}
    for line in open(f"{out}/py{r}.jsonl"):
        rec = json.loads(line)
        run[(rec["name"], f"intra_op:{rec['threads']}")] = rec
    py_runs.append(run)
cpp, cpp_range = median_records(cpp_runs)
py, py_range = median_records(py_runs)
print(f"medians over {rounds} rounds")
def fmt(v, w=9):
    return f"{v:{w}.1f}" if v is not None else " " * (w - 1) + "-"
print(f"{'case':<24}{'C++ ms':>9}{'py ms':>9}{'C++ cpu':>9}{'py cpu':>9}"
      f"{'C++ fr/cpu-s':>14}{'py fr/cpu-s':>13}{'cpu ratio':>10}")
for key in sorted(set(cpp) | set(py), key=lambda k: (k[0], k[1])):
    if key[0] in ("MatmulPeak", "FnnM_Phases", "FnnM_Gemms", "FnnM_PeakRatio", "WeightGradBeta",
                  "NormalizedMse", "DenseTanh", "HelperCall"):
        continue
    c, p = cpp.get(key), py.get(key)
    cw = c["real_time"] if c else None
    cc = c["cpu_ms"] if c else None
    pw = p["step_ms"] if p else None
    pc = p["cpu_ms"] if p else None
    cf = f"{c['frames_per_cpu_s']:14.0f}" if c else " " * 13 + "-"
    pf = f"{p['frames_per_cpu_s']:13.0f}" if p else " " * 12 + "-"
    ratio = f"{pc / cc:10.2f}" if c and p else " " * 9 + "-"
    cr, pr = cpp_range.get(key), py_range.get(key)
    spread = (f"  C++ {cr[0]:.0f}-{cr[1]:.0f}" if cr else "") + (f"  py {pr[0]:.0f}-{pr[1]:.0f}" if pr else "")
    print(f"{key[0] + '/' + key[1]:<24}{fmt(cw)}{fmt(pw)}{fmt(cc)}{fmt(pc)}{cf}{pf}{ratio}{spread}")
print("(ms = wall ms per step; cpu = process CPU ms per step, all threads; cpu ratio = py / C++;")
print(" the last columns: lowest and highest wall ms per step over the rounds)")
for th in ("intra_op:1", "intra_op:2"):
    pk = cpp.get(("MatmulPeak", th))
    fn = cpp.get(("FnnM", th))
    pp, pf = py.get(("MatmulPeak", th)), py.get(("FnnM", th))
    if pk and fn:
        print(f"C++ {th}: matmul 2048² {pk['GFLOP_per_cpu_s']:.1f} GFLOP/cpu-s "
              f"({pk['GFLOP_per_s']:.1f} wall); FNN M step {fn['GFLOP_per_cpu_s']:.1f} GFLOP/cpu-s "
              f"= {100 * fn['GFLOP_per_cpu_s'] / pk['GFLOP_per_cpu_s']:.0f} % of the matmul "
              f"(wall {100 * fn['GFLOP_per_s'] / pk['GFLOP_per_s']:.0f} %; two benchmarks timed "
              f"minutes apart: the in-turn ratio below is the one to quote)")
    if pp and pf:
        print(f"py  {th}: matmul 2048² {pp['GFLOP_per_cpu_s']:.1f} GFLOP/cpu-s; FNN M step "
              f"{pf['GFLOP_per_cpu_s']:.1f} = {100 * pf['GFLOP_per_cpu_s'] / pp['GFLOP_per_cpu_s']:.0f} %")
gm, pk = cpp.get(("FnnM_Gemms", "")), cpp.get(("MatmulPeak", "intra_op:1"))
big = cpp.get(("FnnM", "intra_op:1/batch:1024"))
if big and pk:
    print(f"C++ FNN M step at batch 1024: {big['real_time']:.1f} ms, {big['GFLOP_per_s']:.1f} GFLOP/s "
          f"= {100 * big['GFLOP_per_s'] / pk['GFLOP_per_s']:.0f} % of the matmul (wall)")
if gm and pk:
    print(f"C++ FNN M step's matrix products alone: {gm['real_time']:.1f} ms, {gm['GFLOP_per_s']:.1f} "
          f"GFLOP/s = {100 * gm['GFLOP_per_s'] / pk['GFLOP_per_s']:.0f} % of the matmul (wall)")
for arg in ("products:0", "products:1", "products:0/batch:1024"):
    pr = cpp.get(("FnnM_PeakRatio", arg))
    if not pr:
        continue
    what = {"products:0": "FNN M step, batch 256", "products:1": "its matrix products alone",
            "products:0/batch:1024": "FNN M step, batch 1024"}[arg]
    line = (f"C++ {what}, timed in turn with the matmul: {pr['step_ms']:.1f} ms against "
            f"{pr['matmul_ms']:.1f}, {pr['peak_pct']:.1f} % of the matmul (median per iteration)")
    if "peak_pct_fresh" in pr:
        line += (f"; without recycled gradients {pr['step_ms_fresh']:.1f} ms, "
                 f"{pr['peak_pct_fresh']:.1f} %")
    print(line)
wb = cpp.get(("WeightGradBeta", ""))
if wb:
    print(f"C++ weight gradients of the three large layers, median wall ms: fresh (BLAS beta 0) "
          f"{wb['beta0_ms']:.1f}, added onto zeros (beta 1) {wb['beta1_ms']:.1f}")
for arg in ("fused:0/opt_threads:1", "fused:1/opt_threads:1", "fused:1/opt_threads:2"):
    ph = cpp.get(("FnnM_Phases", arg))
    if ph:
        what = "FusedAdam, grads dropped" if arg.startswith("fused:1") else "torch::optim::Adam, zero_grad"
        print(f"C++ FNN M phases ({what}, {arg.split('/')[1]}), wall ms (CPU ms): grad reset "
              f"{ph['grad_reset_ms']:.1f} ({ph['grad_reset_cpu_ms']:.1f}), forward {ph['forward_ms']:.1f} "
              f"({ph['forward_cpu_ms']:.1f}), backward {ph['backward_ms']:.1f} ({ph['backward_cpu_ms']:.1f}), "
              f"Adam {ph['adam_ms']:.1f} ({ph['adam_cpu_ms']:.1f}); {ph['GFLOP_per_s']:.1f} GFLOP/s")
dt = cpp.get(("DenseTanh", ""))
if dt:
    print("C++ FNN M's first two layers in turn in one process, median wall ms forward / backward: "
          f"plain linear + tanh {dt['plain_fwd_ms']:.1f} / {dt['plain_bwd_ms']:.1f}; nn::dense on 1 "
          f"element-wise thread {dt['dense1_fwd_ms']:.1f} / {dt['dense1_bwd_ms']:.1f}, on 2 "
          f"{dt['dense2_fwd_ms']:.1f} / {dt['dense2_bwd_ms']:.1f}")
pl, fu = cpp.get(("NormalizedMse", "fused:0")), cpp.get(("NormalizedMse", "fused:1"))
pn = py.get(("NormalizedMse", "intra_op:1"))
if pl and fu:
    print(f"C++ frame-to-sequence loss [4096, 1350], forward + backward, CPU ms: plain expression "
          f"{pl['cpu_ms']:.1f}, normalized_mse (fused) {fu['cpu_ms']:.1f}"
          + (f"; Python (plain expression) {pn['cpu_ms']:.1f}" if pn else ""))
PY
