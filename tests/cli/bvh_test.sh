#!/usr/bin/env bash
# motion bvh info / positions on the real PyMO walk, against a Python reading of the file and
# Blender's forward kinematics (tests/fixtures/motion/pymo_walk_blender_fk.csv); error exits.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SOURCE_DIR:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"
walk=$MOTION_SOURCE_DIR/tests/fixtures/motion/pymo_walk_120fps.bvh
fk=$MOTION_SOURCE_DIR/tests/fixtures/motion/pymo_walk_blender_fk.csv

"$MOTION" bvh info "$walk" >info.json
"$MOTION_PYTHON" - "$walk" info.json <<'PY'
import json, re, sys
text = open(sys.argv[1]).read()
j = json.load(open(sys.argv[2]))
joints = re.findall(r"^\s*(?:ROOT|JOINT)\s+(\S+)", text, re.M)
assert j["joints"] == joints, (j["joints"], joints)
assert j["frames"] == int(re.search(r"Frames:\s*(\d+)", text).group(1)), j
assert abs(j["frame_time"] - float(re.search(r"Frame Time:\s*(\S+)", text).group(1))) < 1e-12, j
assert j["channels"] == sum(int(n) for n in re.findall(r"CHANNELS\s+(\d+)", text)), j
PY

# All joints, then a subset given out of file order: columns in file order.
"$MOTION" bvh positions "$walk" --out all.csv
"$MOTION" bvh positions "$walk" --out sub.csv --joints RightHand,Head,Hips
"$MOTION" bvh positions "$walk" --out fps40.csv --fps 40 --joints Head
"$MOTION_PYTHON" - all.csv sub.csv fps40.csv "$fk" <<'PY'
import sys
import numpy as np
def load(p):
    with open(p) as f:
        cols = f.readline().strip().split(",")
    return cols, np.loadtxt(p, delimiter=",", skiprows=1, ndmin=2)
cols, allp = load(sys.argv[1])
scols, sub = load(sys.argv[2])
fcols, f40 = load(sys.argv[3])
rcols, ref = load(sys.argv[4])
assert cols == rcols[1:], (cols[:6], rcols[:6])
assert allp.shape == (1064, 69), allp.shape
err = np.abs(allp[ref[:, 0].astype(int)] - ref[:, 1:]).max()
assert err < 1e-3, "positions differ from Blender by %g" % err
assert scols == ["Hips_X", "Hips_Y", "Hips_Z", "Head_X", "Head_Y", "Head_Z",
                 "RightHand_X", "RightHand_Y", "RightHand_Z"], scols
idx = [cols.index(c) for c in scols]
assert np.abs(sub - allp[:, idx]).max() < 1e-6
# 1064 frames at 1/0.008333 fps -> 40 fps: floor(1064 * 40 * 0.008333) = 354 frames; output
# frame k is the pose at k/40 s, i.e. at input position u = k / (40 * 0.008333).
assert fcols == ["Head_X", "Head_Y", "Head_Z"] and f40.shape == (354, 3), (fcols, f40.shape)
u = np.arange(354) / 40 / 0.008333
i0 = np.floor(u).astype(int)
a = u - i0
head = allp[:, cols.index("Head_X"):cols.index("Head_X") + 3]
approx = head[i0] * (1 - a[:, None]) + head[np.minimum(i0 + 1, 1063)] * a[:, None]
# Slerp of the rotations is not linear in positions, but between neighbouring 120 fps frames
# the two agree to well under a millimetre.
assert np.abs(f40 - approx).max() < 0.05, np.abs(f40 - approx).max()
PY

set +e
# Truncated file: exit 1, one error line naming file and line, no output file.
head -n 500 "$walk" >trunc.bvh
"$MOTION" bvh positions trunc.bvh --out trunc.csv 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "truncated file exit $rc, expected 1"
[ "$(wc -l <err.txt)" -eq 1 ] || fail "expected one error line, got: $(cat err.txt)"
grep -q "trunc.bvh:500:.*truncated" err.txt || fail "error does not name the line: $(cat err.txt)"
[ ! -e trunc.csv ] || fail "output written for a bad input"
# Non-numeric value.
sed '200s/^\([^ ]*\) /\1 abc /' "$walk" >word.bvh
"$MOTION" bvh info word.bvh >/dev/null 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "non-numeric exit $rc"
grep -q "word.bvh:200:.*'abc'" err.txt || fail "non-numeric error: $(cat err.txt)"
# Unknown joint: usage error naming it.
"$MOTION" bvh positions "$walk" --out x.csv --joints Neck1 2>err.txt; rc=$?
[ $rc -eq 2 ] || fail "unknown joint exit $rc, expected 2"
grep -q "Neck1" err.txt || fail "unknown joint error: $(cat err.txt)"
[ ! -e x.csv ] || fail "output written for an unknown joint"
"$MOTION" bvh info /nonexistent.bvh 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "missing file exit $rc"
"$MOTION" bvh 2>err.txt; rc=$?
[ $rc -eq 2 ] || fail "bare 'bvh' exit $rc, expected 2"
finish "bvh CLI: ok"
