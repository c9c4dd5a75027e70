#!/usr/bin/python3
"""A/B of two builds' training step on a noisy machine: runs bench_train binaries in turn
(A B, then B A, ...) for R rounds, appends one JSON line per run to OUT, and prints medians and
the per-round paired difference of the FNN M step.

  /usr/bin/python3 bench/ab_train.py R OUT.jsonl old=/path/to/bench_train new=build/bin/bench_train
  /usr/bin/python3 bench/ab_train.py --summary OUT.jsonl

A label may carry environment settings: one=build/bin/bench_train:MOTION_ELEMENTWISE_THREADS=1.
The machine's speed drifts by 15-30 % between runs (docs/performance.md); alternating the order
each round and pairing the runs of a round keep that drift out of the comparison."""
import json, os, statistics as st, subprocess, sys, time

FILTER = "BM_MatmulPeak/intra_op:1|BM_FnnM/intra_op:1/batch:256|BM_FnnM_Phases/fused:1/opt_threads:2"
FNN = "BM_FnnM/intra_op:1/batch:256/real_time"
PEAK = "BM_MatmulPeak/intra_op:1/real_time"
PHASES = "BM_FnnM_Phases/fused:1/opt_threads:2/real_time"


def run(rounds, out, cfgs):
    with open(out, "a") as f:
        for r in range(rounds):
            for c in (cfgs if r % 2 == 0 else cfgs[::-1]):
                label, rest = c.split("=", 1)
                binary, _, envs = rest.partition(":")
                env = dict(os.environ)
                for kv in filter(None, envs.split(",")):
                    k, v = kv.split("=", 1)
                    env[k] = v
                res = subprocess.run([binary, f"--benchmark_filter={FILTER}", "--benchmark_min_time=1",
                                      "--benchmark_format=json"], env=env, capture_output=True, text=True)
                if res.returncode != 0:
                    sys.exit(f"ab_train: {binary} failed (exit {res.returncode}): {res.stderr.strip()[-300:]}")
                rec = {"round": r, "label": label, "time": time.time(), "load": os.getloadavg()[0],
                       "benchmarks": {b["name"]: {k: v for k, v in b.items() if isinstance(v, (int, float))}
                                      for b in json.loads(res.stdout)["benchmarks"]}}
                f.write(json.dumps(rec) + "\n")
                f.flush()
                print(f"round {r + 1}/{rounds} {label}: FNN M {rec['benchmarks'][FNN]['real_time']:.1f} ms",
                      file=sys.stderr)


def summary(out):
    recs = [json.loads(line) for line in open(out)]
    labels = list(dict.fromkeys(r["label"] for r in recs))
    for lab in labels:
        rs = [r["benchmarks"] for r in recs if r["label"] == lab]
        step = [b[FNN]["real_time"] for b in rs]
        ratio = [b[FNN]["GFLOP_per_s"] / b[PEAK]["GFLOP_per_s"] for b in rs]
        ph = {k: st.median(b[PHASES][k] for b in rs) for k in ("forward_ms", "backward_ms", "adam_ms")}
        print(f"{lab}: {len(rs)} runs; FNN M step {st.median(step):.1f} ms [{min(step):.0f}-{max(step):.0f}], "
              f"{st.median(b[FNN]['GFLOP_per_s'] for b in rs):.1f} GFLOP/s; matmul "
              f"{st.median(b[PEAK]['real_time'] for b in rs):.1f} ms, {st.median(b[PEAK]['GFLOP_per_s'] for b in rs):.1f} GFLOP/s; "
              f"step/matmul per run: median {100 * st.median(ratio):.1f} % [{100 * min(ratio):.0f}-{100 * max(ratio):.0f}]; "
              f"phases (wall ms) forward {ph['forward_ms']:.1f}, backward {ph['backward_ms']:.1f}, Adam {ph['adam_ms']:.1f}")
    if len(labels) == 2:
        a, b = labels
        rounds = {}
        for r in recs:
            rounds.setdefault(r["round"], {})[r["label"]] = r["benchmarks"][FNN]["real_time"]
        d = [p[b] - p[a] for p in rounds.values() if a in p and b in p]
        print(f"{b} - {a}, FNN M step per round: median {st.median(d):+.1f} ms, mean {st.mean(d):+.1f}; "
              f"{b} faster in {sum(x < 0 for x in d)} of {len(d)} rounds")


if __name__ == "__main__":
    if len(sys.argv) == 3 and sys.argv[1] == "--summary":
        summary(sys.argv[2])
    elif len(sys.argv) >= 5:
        run(int(sys.argv[1]), sys.argv[2], sys.argv[3:])
        summary(sys.argv[2])
    else:
        sys.exit(__doc__)
