#!/usr/bin/env bash
# `motion data summary` on small corpora: one UoE-style corpus written here by Python (numbers
# known in closed form), then datagen corpora of all three layouts when `motion datagen` exists.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"

# UoE-style: subject A with two recordings of 2.0 s and 3.0 s (16 kHz, 3 channels), head
# rotations at 100 Hz with a 3-frame gap (filled) and a 40-frame gap (masked) in rec02,
# target turns 0.5-1.5 s.
"$MOTION_PYTHON" - <<'PY'
import os, wave, numpy as np
for rec, secs, gaps in (("rec01", 2.0, []), ("rec02", 3.0, [(50, 53), (100, 140)])):
    d = "uoe/A"; os.makedirs(d, exist_ok=True)
    n = int(secs * 16000)
    x = (np.random.default_rng(1).normal(0, 0.05, (n, 3)) * 32767).astype("<i2")
    with wave.open(f"{d}/{rec}.wav", "wb") as w:
        w.setnchannels(3); w.setsampwidth(2); w.setframerate(16000); w.writeframes(x.tobytes())
    T = int(secs * 100)
    with open(f"{d}/{rec}_head.csv", "w") as f:
        f.write("time,rx,ry,rz\n")
        for t in range(T):
            lost = any(a <= t < b for a, b in gaps)
            f.write(f"{t/100},nan,nan,nan\n" if lost else f"{t/100},0.01,0.02,{0.001*t}\n")
    with open(f"{d}/{rec}_turns.csv", "w") as f:
        f.write("start,end,speaker\n0.5,1.5,0\n1.5,1.9,1\n")
PY
"$MOTION" data summary --layout uoe --root uoe >uoe.json
"$MOTION_PYTHON" - <<'PY'
import json
j = json.load(open("uoe.json"))
assert j["subjects"] == ["A"], j
r = {x["id"]: x for x in j["recordings"]}
assert set(r) == {"rec01", "rec02"}, r
assert r["rec01"]["frames"] == 200 and r["rec02"]["frames"] == 300, r
assert abs(r["rec02"]["duration_s"] - 3.0) < 1e-9 and r["rec02"]["fps"] == 100
assert abs(r["rec01"]["speaking_ratio"] - 100 / 200) < 1e-9, r["rec01"]
assert abs(r["rec02"]["missing_ratio"] - 43 / 300) < 1e-9, r["rec02"]
assert abs(r["rec02"]["masked_ratio"] - 40 / 300) < 1e-9, r["rec02"]
assert r["rec01"]["missing_ratio"] == 0
assert j["gaps"]["filled_frames"] == 3 and j["gaps"]["masked_frames"] == 40, j["gaps"]
assert j["skipped"] == []
PY

# Bad input: one error line naming the file, exit 1; unknown layout: exit 2 or 1 with a message.
set +e
rm uoe/A/rec02_turns.csv
"$MOTION" data summary --layout uoe --root uoe >out.json 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "missing turns file: exit $rc"
grep -q "rec02_turns.csv" err.txt || fail "error does not name the file: $(cat err.txt)"
[ ! -s out.json ] || fail "output written despite the error"
"$MOTION" data summary --layout uoe --root uoe --skip-incomplete >skip.json 2>err.txt; rc=$?
[ $rc -eq 0 ] || fail "--skip-incomplete: exit $rc: $(cat err.txt)"
grep -q "rec02_turns.csv" skip.json || fail "skipped recording not listed"
"$MOTION" data summary --layout cmu --root uoe >/dev/null 2>err.txt; rc=$?
[ $rc -ne 0 ] || fail "unknown layout accepted"
grep -q "cmu" err.txt || fail "unknown layout not named"
mkdir -p empty
"$MOTION" data summary --layout uoe --root empty >/dev/null 2>err.txt; rc=$?
[ $rc -eq 1 ] && grep -q "empty corpus" err.txt || fail "empty corpus: exit $rc $(cat err.txt)"
set -e

# Datagen corpora of every layout, when the generator is built in.
if "$MOTION" --help | grep -q datagen; then
  for layout in uoe iemocap trinity; do
    "$MOTION" datagen --layout $layout --out gen_$layout --subjects 2 --recordings 2 --minutes 0.2 --seed 3 >/dev/null
    "$MOTION" data summary --layout $layout --root gen_$layout >gen_$layout.json
    "$MOTION_PYTHON" - "$layout" <<'PY'
import json, sys
layout = sys.argv[1]
j = json.load(open(f"gen_{layout}.json"))
n = len(j["recordings"])
assert n == 4, (layout, n)
fps = 20 if layout == "trinity" else 100
for r in j["recordings"]:
    assert r["fps"] == fps, r
    assert abs(r["duration_s"] - 12.0) < 0.5, r
    assert r["frames"] == round(r["duration_s"] * fps), r
    assert 0.05 < r["speaking_ratio"] < 0.95, r
    assert 0 <= r["missing_ratio"] < 0.5, r
want = {"uoe": 2, "iemocap": 4, "trinity": 1}[layout]
assert len(j["subjects"]) == want, (layout, j["subjects"])
PY
  done
else
  echo "datagen not built in: datagen corpora not summarised"
fi
finish "data CLI: ok"
