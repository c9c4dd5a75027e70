#!/usr/bin/env bash
# The chapter-3 recipe data-parallel (docs/distributed.md, "Recipes"): tiny.yaml on 2 ranks
# (--world-size/--rank/--master on loopback) gives the numbers of results.json of 1 process at
# the global batch (every trainer's batch_size doubled), within the tolerance measured there;
# rank 1 writes nothing to its --out; a rerun on 2 ranks reuses rank 0's finished trainings (sent
# to rank 1, whose folder is gone) and gives the same numbers exactly; a rank with another
# configuration is refused by name; --stage is refused.
set -euo pipefail
: "${MOTION_BUILD_DIR:?}"
recipe="$MOTION_BUILD_DIR/bin/ch3_head_waveform"
cfg="$MOTION_SOURCE_DIR/recipes/ch3_head_waveform/tiny.yaml"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"
export OMP_NUM_THREADS=1

# two_ranks OUT ARGS...: rank 1 (its --out OUT.rank1) in the background, rank 0 in the foreground.
two_ranks() {
  local out=$1 port rc0=0 rc1=0
  shift
  port=$(free_port)
  "$recipe" --config "$cfg" --out "$out.rank1" --world-size 2 --rank 1 --master "127.0.0.1:$port" "$@" \
    > "$out.rank1.txt" 2> "$out.rank1.err" &
  local p1=$!
  "$recipe" --config "$cfg" --out "$out" --world-size 2 --rank 0 --master "127.0.0.1:$port" "$@" \
    > "$out.rank0.txt" 2> "$out.rank0.err" || rc0=$?
  wait "$p1" || rc1=$?
  [ "$rc0" = 0 ] && [ "$rc1" = 0 ] ||
    { tail -20 "$out.rank0.err" "$out.rank1.err" >&2; fail "two ranks into $out: exit $rc0 and $rc1"; }
}

# 1 process at the global batch: every training's batch_size twice tiny.yaml's.
"$recipe" --config "$cfg" --out one --set cccae.train.batch_size=256 \
  --set regressor.train.batch_size=256 --set postfilter.train.batch_size=32 > one.txt 2> one.err ||
  { tail -20 one.err >&2; fail "one process"; }
two_ranks two
[ ! -e two.rank1 ] || fail "rank 1 wrote into its --out: $(find two.rank1 | head)"
grep -q "dist: 2 ranks joined" two.rank0.err || fail "rank 0 did not join a group"
grep -q "\[rank 1/2\]" two.rank1.err || fail "rank 1's log lines are not tagged with its rank"
if ls "${TMPDIR:-/tmp}"/motion_ch3_head_waveform_rank1_* > /dev/null 2>&1; then
  fail "rank 1's private folder was left behind"
fi
# Every number of the trained systems (embeddings, regressors, post-filters) against 1 process:
# float32 training sums in another order, so the weights differ by rounding (~1e-7). Measured
# (docs/distributed.md): metrics within 6.6e-6 relative, the Hellinger distances between speed
# histograms within 4.2e-4 (a frame whose speed crosses a bin edge moves a whole count), peak
# counts equal. Bounds: 1e-4, 5e-3 for the Hellinger distances, counts exact.
"$MOTION_PYTHON" - one/results.json two/results.json <<'PY'
import json, math, sys
a, b = (json.load(open(p)) for p in sys.argv[1:3])
worst = {"metric": (0.0, ""), "hellinger": (0.0, "")}
counts, n = [], 0
def walk(x, y, path):
    global n
    if isinstance(x, dict):
        assert isinstance(y, dict) and x.keys() == y.keys(), path
        for k in x: walk(x[k], y[k], path + "." + k)
    elif isinstance(x, list):
        assert isinstance(y, list) and len(x) == len(y), path
        for i, (u, v) in enumerate(zip(x, y)): walk(u, v, "%s[%d]" % (path, i))
    elif x is None or y is None or isinstance(x, bool) or isinstance(x, str):
        assert x == y, (path, x, y)
    elif isinstance(x, int) and isinstance(y, int):
        if x != y: counts.append((path, x, y))
    else:
        if math.isnan(x) and math.isnan(y): return
        n += 1
        d = abs(x - y) / max(abs(x), abs(y), 1e-3)
        kind = "hellinger" if path.rsplit(".", 1)[-1].startswith("hellinger") else "metric"
        if d > worst[kind][0]: worst[kind] = (d, path)
for k in ("analysis", "embedding", "results"):
    walk(a[k], b[k], k)
print("2 ranks vs 1 process at the global batch: %d numbers; largest relative difference %.3g (%s), "
      "of a Hellinger distance %.3g (%s); %d counts differ %s" % (
          n, worst["metric"][0], worst["metric"][1], worst["hellinger"][0], worst["hellinger"][1],
          len(counts), counts[:3]))
assert worst["metric"][0] <= 1e-4, "metrics differ beyond 1e-4"
assert worst["hellinger"][0] <= 5e-3, "Hellinger distances differ beyond 5e-3"
assert not counts, "counts differ"
PY

# A rerun on 2 ranks: every training reused from rank 0's folder (rank 1 has none), same numbers.
cp two/results.json first.json
two_ranks two
if grep -q "training items" two.rank0.err two.rank1.err; then fail "the rerun trained again"; fi
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/same_numbers.py" first.json two/results.json \
  analysis embedding results || fail "the rerun gave other numbers"

# A rank started with another recipe configuration is refused on both ranks, naming it.
port=$(free_port)
"$recipe" --config "$cfg" --out bad_cfg.rank1 --world-size 2 --rank 1 --master "127.0.0.1:$port" \
  --set regressor.train.learning_rate=3.0e-3 > /dev/null 2> bad_cfg.rank1.err &
p1=$!
rc0=0; rc1=0
"$recipe" --config "$cfg" --out bad_cfg --world-size 2 --rank 0 --master "127.0.0.1:$port" \
  > /dev/null 2> bad_cfg.rank0.err || rc0=$?
wait $p1 || rc1=$?
[ $rc0 -ne 0 ] && [ $rc1 -ne 0 ] || fail "a configuration mismatch was accepted ($rc0, $rc1)"
for r in 0 1; do
  grep -q "rank 1 refused: its recipe configuration differs from rank 0's" bad_cfg.rank$r.err ||
    { cat bad_cfg.rank$r.err >&2; fail "rank $r: no clear refusal"; }
done
[ ! -e bad_cfg/results.json ] || fail "a refused run wrote results"

# --stage cannot select stages of a data-parallel run.
set +e
"$recipe" --config "$cfg" --out bad --world-size 2 --rank 0 --master 127.0.0.1:1 --stage report \
  > /dev/null 2> bad.err; rc=$?
set -e
[ $rc -ne 0 ] || fail "--stage accepted in a data-parallel run"
grep -q "stage" bad.err || fail "the --stage refusal does not say why: $(cat bad.err)"
[ ! -e bad/results.md ] || fail "a refused run wrote a report"
finish "ch3 recipe on 2 ranks: ok"
