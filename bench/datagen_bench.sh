#!/usr/bin/env bash
# Generation speed of the synthetic corpora: the Google Benchmark components and whole corpora
# (2 subjects x 2 recordings x 1 min per layout) written to /dev/shm, then `motion datagen` of
# the main job's corpus (uoe 3 x 4 x 1 min) into a disk folder, where each file's fsync adds
# wall time. Prints corpus minutes per CPU second and per wall second of each whole corpus.
# Usage: bash bench/datagen_bench.sh [BUILD_DIR]
set -euo pipefail
root=$(cd "$(dirname "$0")/.." && pwd)
build=${1:-${MOTION_BUILD_DIR:-$root/build}}
cmake --build "$build" --target bench_datagen motion_cli >&2
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
"$build/bin/bench_datagen" --benchmark_repetitions=3 --benchmark_report_aggregates_only=true \
  --benchmark_out="$out/bench.json" --benchmark_out_format=json 2>&1 | grep -E "Benchmark|median"
/usr/bin/python3 - "$out/bench.json" <<'PY'
import json, sys
for b in json.load(open(sys.argv[1]))["benchmarks"]:
    if not b["name"].startswith("BM_Corpus") or b.get("aggregate_name") != "median":
        continue
    minutes = 4.0  # 2 x 2 x 1 min
    cpu, wall = b["cpu_time"] / 1e3, b["real_time"] / 1e3  # ms -> s
    jobs = b["label"].split("jobs=")[1]
    note = "" if jobs == "1" else " (CPU of the calling thread only)"
    print(f"corpus {b['label']}: {minutes / cpu:.1f} corpus min per CPU s{note}, "
          f"{minutes / wall:.1f} per wall s")
PY
/usr/bin/time -f "motion datagen uoe 3x4x1 min to disk, jobs 2: %e s wall, %U s user, %S s sys (incl. ~0.5 s start-up)" \
  "$build/bin/motion" -q datagen --layout uoe --out "$out/uoe" --subjects 3 --recordings 4 \
  --minutes 1 --jobs 2 >/dev/null
echo "== load average: $(cut -d' ' -f1-3 /proc/loadavg)"
