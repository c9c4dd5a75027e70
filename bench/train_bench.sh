#!/usr/bin/env bash
# Training throughput of the thesis's networks: C++ (libmotion, Google Benchmark) against the
# same networks in PyTorch 1.13 (Debian's python3-torch), interleaved: for every network step
# and intra-op thread count the C++ and the Python step are timed one right after the other
# (C++ first in odd rounds, Python first in even ones), so that both see the same minutes of a
# machine whose speed drifts by 15-30 % between runs. Each round's Python / C++ ratio is a
# paired figure; the table gives its median and range over the rounds, and how many rounds
# C++ was at least as fast. After the steps, per round: the FNN M step timed in turn with the
# 2048² matmul (BM_FnnM_PeakRatio) and FusedAdam against torch::optim::Adam (BM_FnnM_Phases).
# Usage: bash bench/train_bench.sh [build-dir]
# TRAIN_BENCH_ROUNDS=R (default 3); TRAIN_BENCH_SKIP=DoubleDcccae,... leaves cases out;
# TRAIN_BENCH_THREADS="1 2" (default) the intra-op thread counts.
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
skip=",${TRAIN_BENCH_SKIP:-},"
rounds=${TRAIN_BENCH_ROUNDS:-3}
threads=${TRAIN_BENCH_THREADS:-1 2}
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
cmake --build "$build" --target bench_train >&2
load() { cut -d' ' -f1-3 /proc/loadavg; }
echo "== $(date -u +%FT%TZ) $(uptime)"
echo "== PyTorch $(/usr/bin/python3 -c 'import torch; print(torch.__version__)'), $(nproc) CPUs"
cases="Cccae FnnM LstmMR LstmMR2 PostFilter FrameToSequence DoubleDcccae"
for r in $(seq "$rounds"); do
  echo "== round $r of $rounds, load average $(load)"
  k=0
  for c in $cases; do
    case "$skip" in *",$c,"*) continue ;; esac
    for t in $threads; do
      k=$((k + 1))
      filter="^BM_$c/intra_op:$t/"
      [ "$c" = FnnM ] && filter="^BM_FnnM/intra_op:$t/batch:256/"
      cpp() {
        "$build/bin/bench_train" --benchmark_min_time=1 --benchmark_filter="$filter" \
          --benchmark_out="$out/cpp.$r.$c.$t.json" --benchmark_out_format=json \
          --benchmark_format=console 2>&1 | grep -E "^BM_" | sed "s/^/C++ /" || true
      }
      py() {
        /usr/bin/python3 "$root/bench/train_bench.py" --only "$c" --threads "$t" \
          --json "$out/py.$r.$c.$t.jsonl"
      }
      echo "-- $c, $t intra-op thread(s), load average $(load)"
      if [ $(((r + k) % 2)) -eq 0 ]; then cpp; py; else py; cpp; fi
    done
  done
  echo "-- FNN M against the matmul, FusedAdam against torch::optim::Adam, load average $(load)"
  "$build/bin/bench_train" --benchmark_min_time=1 \
    --benchmark_filter='^BM_FnnM_PeakRatio|^BM_FnnM_Phases|^BM_NormalizedMse' \
    --benchmark_out="$out/extra.$r.json" --benchmark_out_format=json 2>&1 | grep -E "^BM_" || true
done
echo "== end, $(uptime)"
/usr/bin/python3 - "$out" "$rounds" <<'PY'
import glob, json, os, statistics as st, sys
out, rounds = sys.argv[1], int(sys.argv[2])
steps = {}  # (case, threads) -> round -> {"cpp": (wall, cpu), "py": (wall, cpu)}
for path in glob.glob(f"{out}/cpp.*.json"):
    _, r, case, th, _ = os.path.basename(path).split(".")
    for b in json.load(open(path))["benchmarks"]:
        steps.setdefault((case, int(th)), {}).setdefault(int(r), {})["cpp"] = (b["real_time"], b["cpu_ms"])
for path in glob.glob(f"{out}/py.*.jsonl"):
    _, r, case, th, _ = os.path.basename(path).split(".")
    for line in open(path):
        rec = json.loads(line)
        if rec["name"] == case:
            steps.setdefault((case, int(th)), {}).setdefault(int(r), {})["py"] = (rec["step_ms"], rec["cpu_ms"])
def span(v, f="{:.2f}"):
    return f"{f.format(st.median(v))} [{f.format(min(v))}-{f.format(max(v))}]"
print(f"\nmedians over {rounds} rounds [range]; ratio = Python / C++ of the same round "
      f"(> 1: C++ faster); C++ >= py: rounds in which C++ was at least as fast (wall, CPU)")
print(f"{'step':<20}{'C++ wall ms':>22}{'py wall ms':>22}{'C++ cpu ms':>11}{'py cpu ms':>11}"
      f"{'wall ratio':>20}{'cpu ratio':>20}{'C++ >= py':>11}")
for key in sorted(steps):
    rs = [v for v in steps[key].values() if "cpp" in v and "py" in v]
    if not rs:
        continue
    cw, cc = [v["cpp"][0] for v in rs], [v["cpp"][1] for v in rs]
    pw, pc = [v["py"][0] for v in rs], [v["py"][1] for v in rs]
    wr = [p / c for p, c in zip(pw, cw)]
    cr = [p / c for p, c in zip(pc, cc)]
    print(f"{key[0] + '/' + str(key[1]):<20}{span(cw, '{:.1f}'):>22}{span(pw, '{:.1f}'):>22}"
          f"{st.median(cc):>11.1f}{st.median(pc):>11.1f}{span(wr):>20}{span(cr):>20}"
          f"{f'{sum(x >= 1 for x in wr)}/{len(wr)}, {sum(x >= 1 for x in cr)}/{len(cr)}':>11}")
extra = {}
for r in range(1, rounds + 1):
    path = f"{out}/extra.{r}.json"
    if os.path.exists(path):
        for b in json.load(open(path))["benchmarks"]:
            extra.setdefault(b["name"].replace("/real_time", ""), []).append(b)
for name, bs in extra.items():
    if name.startswith("BM_FnnM_PeakRatio"):
        print(f"{name[3:]}: step {span([b['step_ms'] for b in bs], '{:.1f}')} ms against the matmul "
              f"{span([b['matmul_ms'] for b in bs], '{:.1f}')} ms, timed in turn: "
              f"{span([b['peak_pct'] for b in bs], '{:.1f}')} % of the matmul (per round: median over iterations)")
    elif name.startswith("BM_FnnM_Phases"):
        ph = {k: st.median(b[k] for b in bs) for k in ("grad_reset_ms", "forward_ms", "backward_ms", "adam_ms", "adam_cpu_ms")}
        print(f"{name[3:]}, wall ms: gradient reset {ph['grad_reset_ms']:.1f}, forward {ph['forward_ms']:.1f}, "
              f"backward {ph['backward_ms']:.1f}, Adam {ph['adam_ms']:.1f} ({ph['adam_cpu_ms']:.1f} CPU ms)")
    elif name.startswith("BM_NormalizedMse"):
        print(f"{name[3:]}: {span([b['cpu_ms'] for b in bs], '{:.1f}')} CPU ms per forward + backward")
PY
