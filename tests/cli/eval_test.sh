#!/usr/bin/env bash
# `motion eval` and `motion peaks` on small fixtures: JSON fields, values against numpy
# references computed here, a report directory, and clear errors on bad input.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SOURCE_DIR:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy/scipy "$MOTION_PYTHON" -c "import numpy, scipy"

"$MOTION_PYTHON" - <<'PY'
import numpy as np
rng = np.random.default_rng(0)
T = 1200
t = np.arange(T) / 100.0
ref = np.stack([0.1 * np.sin(2 * np.pi * f * t + p) for f, p in [(0.7, 0), (0.4, 1), (1.1, 2)]], 1)
ref += 0.01 * rng.standard_normal((T, 3)).cumsum(0) / 10
pred = 0.6 * ref + 0.01 * rng.standard_normal((T, 3))
hdr = "time,rx,ry,rz"
np.savetxt("ref.csv", np.column_stack([t, ref]), delimiter=",", header=hdr, comments="", fmt="%.10g")
np.savetxt("pred.csv", np.column_stack([t, pred]), delimiter=",", header=hdr, comments="", fmt="%.10g")
np.savetxt("short.csv", np.column_stack([t, pred])[:1000], delimiter=",", header=hdr, comments="", fmt="%.10g")
still = np.tile(ref.mean(0), (T, 1))
np.save("still.npy", still)
np.save("ref.npy", ref)
open("turns.csv", "w").write("start,end,speaker\n0,4,0\n4,7,1\n7,12,0\n")
PY

# Full evaluation; check NMSE against numpy and the TWV fields.
"$MOTION" eval --ref ref.csv --pred pred.csv --speaking turns.csv --out run >eval.json
"$MOTION_PYTHON" - <<'PY'
import json, numpy as np
j = json.load(open("eval.json"))
ref = np.loadtxt("ref.csv", delimiter=",", skiprows=1)[:, 1:]
pred = np.loadtxt("pred.csv", delimiter=",", skiprows=1)[:, 1:]
nmse = np.mean(np.mean((ref - pred) ** 2, 0) / np.var(ref, 0))
assert abs(j["nmse"] - nmse) < 1e-9, (j["nmse"], nmse)
assert j["fps"] == 100, j["fps"]
assert 0.0 < j["local_cca"] <= 1.0, j["local_cca"]
w = j["twv"]
for k in ["p_miss", "p_fa", "twv", "n_true", "n_correct", "n_spurious"]:
    assert k in w, k
assert abs(w["twv"] - (1 - w["p_miss"] - 9.9 * w["p_fa"])) < 1e-12
# Speaking frames: [0, 4) s and [7, 12) s at 100 fps.
assert j["speaking_frames"] == 400 + 500, j["speaking_frames"]
assert w["t_speech"] == 900
assert j["peak_signal"] == "angle"
# Kinematics: mean speed of the rotation vector (one 3-D joint), np.diff scaled by fps.
v = np.linalg.norm(np.diff(ref, axis=0) * 100, axis=1)
assert abs(j["kinematics"]["ref"]["velocity"]["mean"] - v.mean()) < 1e-9
jerk = np.linalg.norm(np.diff(ref, 3, axis=0) * 100 ** 3, axis=1)
assert abs(j["kinematics"]["ref"]["jerk"]["mean"] - jerk.mean()) < 1e-6 * jerk.mean()
r = json.load(open("run/results.json"))
assert r["nmse"] == j["nmse"] and "tables" in r and "summary" in r["tables"]
import xml.etree.ElementTree as ET
for f in ["trajectories", "peaks", "kinematics"]:
    ET.parse("run/figures/%s.svg" % f)  # well-formed
md = open("run/results.md").read()
assert "| NMSE |" in md and "figures/peaks.svg" in md
PY

# Still prediction: NMSE 1, no predicted peaks so P_miss 1.
"$MOTION" eval --ref ref.npy --pred still.npy --fps 100 >still.json
"$MOTION_PYTHON" - <<'PY'
import json
j = json.load(open("still.json"))
assert abs(j["nmse"] - 1) < 1e-9, j["nmse"]
assert j["twv"]["p_miss"] == 1 and j["twv"]["n_correct"] == 0, j["twv"]
PY

# Identical streams: TWV 1.
"$MOTION" eval --ref ref.csv --pred ref.csv | grep -q '"twv": 1.0' || fail "identical streams do not give TWV 1"

# peaks: AMPD on one column, compared with the library-independent numpy O(N^2) scalogram.
"$MOTION" peaks --in "$MOTION_SOURCE_DIR/tests/fixtures/eval/walk_channels.csv" --column head_ry >peaks.json
"$MOTION_PYTHON" - "$MOTION_SOURCE_DIR/tests/fixtures/eval/walk_channels.csv" <<'PY'
import json, sys, numpy as np
from scipy.signal import detrend
x = np.genfromtxt(sys.argv[1], delimiter=",", names=True)["head_ry"]
x = detrend(x)
N = len(x); L = (N + 1) // 2 - 1
M = np.ones((L, N))
for k in range(1, L + 1):
    i = np.arange(k, N - k)
    M[k - 1, i[(x[i] > x[i - k]) & (x[i] > x[i + k])]] = 0
lam = int(np.argmin(M.sum(1)))
peaks = np.where((M[: lam + 1] == 0).all(0))[0].tolist()
got = json.load(open("peaks.json"))["peaks"]
assert got == peaks, (len(got), len(peaks), got[:10], peaks[:10])
PY
"$MOTION" peaks --in ref.npy | grep -q '"column": "c0"' || fail "peaks default column"

# BVH input: global positions by forward kinematics (a two-joint chain written here).
"$MOTION_PYTHON" - <<'PY'
import numpy as np
rng = np.random.default_rng(1)
def write(path, angles):
    with open(path, "w") as f:
        f.write("HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                "\tJOINT Head\n\t{\n\t\tOFFSET 0 10 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n"
                "\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 5 0\n\t\t}\n\t}\n}\n")
        f.write("MOTION\nFrames: %d\nFrame Time: 0.05\n" % len(angles))
        for a in angles:
            f.write("0 0 0 %.6f %.6f 0 0 0 0\n" % (a[0], a[1]))
t = np.arange(400) / 20.0
ang = np.stack([20 * np.sin(2 * np.pi * 0.5 * t), 10 * np.sin(2 * np.pi * 0.3 * t + 1)], 1)
write("ref.bvh", ang)
write("pred.bvh", 0.5 * ang + rng.standard_normal(ang.shape))
PY
"$MOTION" eval --ref ref.bvh --pred ref.bvh --cca-window 100 --cca-hop 50 >bvh_same.json
"$MOTION" eval --ref ref.bvh --pred pred.bvh --cca-window 100 --cca-hop 50 >bvh.json
"$MOTION_PYTHON" - <<'PY'
import json, numpy as np
s = json.load(open("bvh_same.json")); j = json.load(open("bvh.json"))
assert j["fps"] == 20 and j["dims"] == 6, (j["fps"], j["dims"])
assert s["position_error"]["mae"] == 0 and s["twv"]["twv"] == 1
# The Head joint sits 10 units above the hips, rotated by the hips' Rz(z)Rx(x): recompute it.
def head(a):
    z, x = np.radians(a[:, 0]), np.radians(a[:, 1])
    # R = Rz(z) Rx(x) applied to (0, 10, 0)
    return np.stack([-10 * np.sin(z) * np.cos(x), 10 * np.cos(z) * np.cos(x), 10 * np.sin(x)], 1)
def angles(path):
    rows = [l.split() for l in open(path).read().split("Frame Time: 0.05\n")[1].splitlines() if l.strip()]
    return np.array([[float(r[3]), float(r[4])] for r in rows])
hr, hp = head(angles("ref.bvh")), head(angles("pred.bvh"))
mae = np.abs(hr - hp).mean() / 2  # hips (joint 0) are still: half of the columns are exact
assert abs(j["position_error"]["mae"] - mae) < 1e-4, (j["position_error"]["mae"], mae)
PY

# Errors: one line, non-zero exit, naming the problem.
set +e
"$MOTION" eval --ref ref.csv --pred short.csv >out.txt 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "unequal lengths exit $rc"
grep -q "1200" err.txt && grep -q "1000" err.txt || fail "unequal lengths error does not name both: $(cat err.txt)"
[ "$(wc -l <err.txt)" -eq 1 ] || fail "more than one error line: $(cat err.txt)"
[ ! -s out.txt ] || fail "output on error"
"$MOTION" eval --ref ref.csv --pred short.csv --trim >trim.json 2>err.txt; rc=$?
[ $rc -eq 0 ] || fail "--trim exit $rc: $(cat err.txt)"
grep -q '"frames": 1000' trim.json || fail "--trim did not cut to 1000 frames"
printf 'time,rx,ry,rz\n0,1,2\n' >bad.csv
"$MOTION" eval --ref bad.csv --pred pred.csv >out.txt 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "ragged CSV exit $rc"
grep -q "bad.csv:2" err.txt || fail "ragged CSV error does not name file:line: $(cat err.txt)"
"$MOTION" eval --ref ref.csv --pred nosuch.csv >out.txt 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "missing file exit $rc"
grep -q "nosuch.csv" err.txt || fail "missing file not named"
"$MOTION" eval --ref ref.csv >out.txt 2>err.txt; rc=$?
[ $rc -eq 2 ] || fail "missing --pred exit $rc"
"$MOTION" peaks --in ref.csv --column nope >out.txt 2>err.txt; rc=$?
[ $rc -eq 2 ] || fail "unknown column exit $rc"
grep -q "nope" err.txt || fail "unknown column not named"
printf 'start,end\n3,1\n' >badturns.csv
"$MOTION" eval --ref ref.csv --pred pred.csv --speaking badturns.csv >out.txt 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "bad turns exit $rc"
grep -q "badturns.csv:2" err.txt || fail "bad turns not located: $(cat err.txt)"
rm -rf run2; touch run2
"$MOTION" eval --ref ref.csv --pred pred.csv --out run2 >out.txt 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "unwritable run dir exit $rc"
set -e
finish "eval CLI: ok"
