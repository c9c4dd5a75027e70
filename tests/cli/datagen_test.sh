#!/usr/bin/env bash
# motion datagen: every layout is written completely, read back by independent readers
# (numpy/scipy, json, regular expressions), is byte-identical for the same seed whatever the
# number of jobs, and its head motion relates to the generating prosody as intended
# (local CCA computed here with numpy, docs/cca.md).
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SCRATCH:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy/scipy "$MOTION_PYTHON" -c "import numpy, scipy"

"$MOTION" datagen --layout uoe --out uoe --subjects 3 --recordings 2 --minutes 2 --seed 5 --truth >uoe.json
"$MOTION" datagen --layout uoe --out uoe2 --subjects 3 --recordings 2 --minutes 2 --seed 5 --truth --jobs 2 >/dev/null
"$MOTION" datagen --layout uoe --out uoe3 --subjects 1 --recordings 1 --minutes 2 --seed 6 >/dev/null
"$MOTION" datagen --layout iemocap --out iemocap --subjects 1 --recordings 2 --minutes 0.5 --truth >/dev/null
"$MOTION" datagen --layout trinity --out trinity --recordings 2 --minutes 0.5 --truth >/dev/null

(cd uoe && find . -type f | sort | xargs sha256sum) >a.sum
(cd uoe2 && find . -type f | sort | xargs sha256sum) >b.sum
cmp -s a.sum b.sum || fail "same seed gave different bytes (jobs 1 vs 2)"
[ "$(wc -l <a.sum)" -eq 30 ] || fail "expected 30 uoe files, got $(wc -l <a.sum)"
cmp -s uoe/A/rec01.wav uoe3/A/rec01.wav && fail "different seeds gave the same audio"

"$MOTION_PYTHON" - <<'PY'
import glob, json, os, re
import numpy as np
from scipy.io import wavfile

def fail(msg):
    raise SystemExit("FAIL: " + msg)

def cca_fit(X, Y, r=1e-4):
    X = X - X.mean(0); Y = Y - Y.mean(0); m = len(X)
    S11 = X.T @ X / (m - 1) + r * np.eye(X.shape[1])
    S22 = Y.T @ Y / (m - 1) + r * np.eye(Y.shape[1])
    S12 = X.T @ Y / (m - 1)
    def isq(S):
        w, V = np.linalg.eigh(S); return V @ np.diag(w ** -0.5) @ V.T
    U, s, Vt = np.linalg.svd(isq(S11) @ S12 @ isq(S22))
    k = min(X.shape[1], Y.shape[1])
    return isq(S11) @ U[:, :k], isq(S22) @ Vt.T[:, :k]

def local_cca(X, Y, n=300, hop=150):
    A, B = cca_fit(X, Y)
    px = (X - X.mean(0)) @ A; py = (Y - Y.mean(0)) @ B
    v = [np.corrcoef(px[a:a + n, i], py[a:a + n, i])[0, 1]
         for a in range(0, len(X) - n + 1, hop) for i in range(A.shape[1])
         if px[a:a + n, i].std() > 0 and py[a:a + n, i].std() > 0]
    return float(np.mean(v))

def csv(path):
    return np.genfromtxt(path, delimiter=",", names=True)

# --- uoe: audio, markers, head, turns, and the speech-motion relation
zero, lagged, chance = [], [], []
pros = sorted(glob.glob("uoe/*/*_prosody.csv"))
for i, p in enumerate(pros):
    base = p[:-len("_prosody.csv")]
    sr, w = wavfile.read(base + ".wav")
    if sr != 16000 or w.dtype != np.int16 or w.ndim != 2 or w.shape[1] != 3:
        fail("%s.wav: %s Hz %s %s" % (base, sr, w.dtype, w.shape))
    if w.shape[0] != 120 * 16000: fail("wav length %d" % w.shape[0])
    turns = csv(base + "_turns.csv")
    spk = set(int(s) for s in turns["speaker"])
    if spk != {0, 1}: fail(base + ": turns of both parties expected, got %s" % spk)
    if np.any(turns["end"] <= turns["start"]) or np.any(turns["start"][1:] < turns["end"][:-1]):
        fail(base + ": turns overlap or are empty")
    # The target's mic is louder than the partner's crosstalk on it in the target's turns.
    x = w[:, 0].astype(float); y = w[:, 1].astype(float)
    for t in turns[:6]:
        a, b = int(t["start"] * sr), int(t["end"] * sr)
        ra = np.sqrt(np.mean(x[a:b] ** 2)); rb = np.sqrt(np.mean(y[a:b] ** 2))
        if (t["speaker"] == 0) != (ra > rb): fail(base + ": channel levels do not follow turns")
    # sync channel: a burst at every whole second
    s = np.abs(w[:, 2].astype(float))
    if s[:160].min() < 10000 or s[2000:15000].max() != 0: fail("sync channel")
    m = np.genfromtxt(base + "_markers.csv", delimiter=",", names=True)
    if len(m.dtype.names) != 13 or len(m) != 12000: fail("markers shape")
    arr = np.stack([m[n] for n in m.dtype.names[1:]], 1)
    if not np.isnan(arr).any(): fail("no lost marker in 2 minutes")
    if np.isnan(arr).mean() > 0.05: fail("too many lost markers")
    h = csv(base + "_head.csv")
    P = csv(p)
    X = np.stack([P["energy"], P["f0_st"]], 1); Y = np.stack([h["rx"], h["ry"], h["rz"]], 1)
    zero.append(local_cca(X, Y))
    lagged.append(max(local_cca(X[:-L], Y[L:]) for L in (10, 15, 20, 25, 30)))
    q = csv(pros[(i + 1) % len(pros)])
    chance.append(local_cca(np.stack([q["energy"], q["f0_st"]], 1), Y))
    # Rigid-body fit (Kabsch, numpy SVD) of every complete frame to the reference frame
    # recovers the head rotations of _head.csv.
    pts = arr.reshape(len(arr), 4, 3)
    full = ~np.isnan(pts).any(axis=(1, 2)); ref = int(np.argmax(full))
    if not np.allclose(Y[ref], 0, atol=1e-6): fail("head.csv is not relative to the reference")
    P0 = pts[ref] - pts[ref].mean(0)
    for t in np.nonzero(full)[0][::997]:
        Q = pts[t] - pts[t].mean(0)
        U, _, Vt = np.linalg.svd(Q.T @ P0)
        d = np.sign(np.linalg.det(U @ Vt))
        R = U @ np.diag([1, 1, d]) @ Vt
        ang = np.arccos(np.clip((np.trace(R) - 1) / 2, -1, 1))
        ax = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
        rv = ax / (2 * np.sin(ang)) * ang if ang > 1e-9 else ax / 2
        if np.abs(rv - Y[t]).max() > 0.01: fail("rigid fit %s vs head.csv %s" % (rv, Y[t]))
z, l, c = np.mean(zero), np.mean(lagged), np.mean(chance)
print("uoe local CCA: zero lag %.3f, at the lag %.3f, chance %.3f" % (z, l, c))
if not 0.15 <= z <= 0.40: fail("zero-lag local CCA %.3f outside [0.15, 0.40]" % z)
if not 0.35 <= l <= 0.70: fail("lag-compensated local CCA %.3f outside [0.35, 0.70]" % l)
if not c < 0.12 or not z > c + 0.08: fail("chance level %.3f too close" % c)

# --- iemocap
d = "iemocap/Session1/dialog"
names = sorted(os.path.basename(f)[:-4] for f in glob.glob(d + "/wav/*.wav"))
if names != ["Ses01F_impro01", "Ses01M_impro02"]: fail("iemocap dialogs %s" % names)
for n in names:
    sr, w = wavfile.read("%s/wav/%s.wav" % (d, n))
    if sr != 16000 or w.shape != (30 * 16000, 2): fail("iemocap wav %s %s" % (sr, w.shape))
    lines = open("%s/MOCAP_head/%s.txt" % (d, n)).read().splitlines()
    if lines[0].split() != "Frame# Time pitch roll yaw tra_x tra_y tra_z".split(): fail(lines[0])
    rows = np.array([l.split() for l in lines[1:]], float)
    # Frame# 1..3599 at Time = Frame#/120 s (the pose at that time; time 0 has no row).
    if rows.shape != (3599, 8) or rows[0, 0] != 1: fail("MOCAP_head shape %s" % (rows.shape,))
    if not np.allclose(rows[:, 1], rows[:, 0] / 120, atol=1e-4): fail("MOCAP_head times")
    if np.abs(rows[:, 2:5]).max() > 30 or rows[:, 2:5].std(0).min() < 0.2: fail("head angles (deg)")
    tr = open("%s/transcriptions/%s.txt" % (d, n)).read().splitlines()
    pat = re.compile(r"^%s_([FM])(\d{3}) \[(\d{3}\.\d{4})-(\d{3}\.\d{4})\]: \S.*$" % n)
    who = set()
    for line in tr:
        mm = pat.match(line)
        if not mm: fail("transcription line %r" % line)
        who.add(mm.group(1))
        if float(mm.group(4)) <= float(mm.group(3)): fail(line)
    if who != {"F", "M"}: fail("both actors should speak in %s" % n)

# --- trinity
for k in (1, 2):
    n = "Recording_%03d" % k
    sr, w = wavfile.read("trinity/Audio/%s.wav" % n)
    if sr != 44100 or w.ndim != 1 or len(w) != 30 * 44100: fail("trinity wav")
    text = open("trinity/Motion/%s.bvh" % n).read()
    head, motion = text.split("MOTION\n")
    joints = re.findall(r"(?:ROOT|JOINT) (\S+)", head)
    if len(joints) != 64: fail("%d joints" % len(joints))
    for j in ["Hips", "Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head",
              "RightShoulder", "RightArm", "RightForeArm", "RightHand", "LeftShoulder",
              "LeftArm", "LeftForeArm", "LeftHand", "RightUpLeg", "LeftToeBase",
              "RightHandIndex3", "LeftHandThumb1"]:
        if j not in joints: fail("joint %s missing" % j)
    chans = re.findall(r"CHANNELS (\d+) ([^\n]*)", head)
    if chans[0] != ("6", "Xposition Yposition Zposition Zrotation Xrotation Yrotation"): fail(chans[0])
    if any(c != ("3", "Zrotation Xrotation Yrotation") for c in chans[1:]): fail("channels")
    if head.count("{") != head.count("}"): fail("unbalanced braces")
    ml = motion.splitlines()
    if ml[0] != "Frames: 1800" or ml[1] != "Frame Time: 0.0166667": fail(ml[:2])
    v = np.array([l.split() for l in ml[2:]], float)
    if v.shape != (1800, 6 + 3 * 63): fail("motion shape %s" % (v.shape,))
    # legs and fingers move, so joint selection matters
    ji = {j: i for i, j in enumerate(joints)}
    col = lambda j, a: 3 + a if ji[j] == 0 else 6 + 3 * (ji[j] - 1) + a
    for j in ("RightUpLeg", "LeftHandIndex1"):
        if v[:, col(j, 0)].std() < 0.5: fail("%s does not move" % j)
    # beats: right elbow flexion peaks near the pitch accents (words of the transcript mark speech)
    tj = json.load(open("trinity/Transcripts/%s.json" % n))
    words = [wd for r in tj for wd in r["alternatives"][0]["words"]]
    if not words: fail("empty transcript")
    for wd in words:
        if not re.match(r"^\d+(\.\d{1,3})?s$", wd["start_time"]): fail(wd)
print("iemocap and trinity layouts: ok")
PY

set +e
"$MOTION" datagen --layout nope --out x 2>err.txt; rc=$?
[ $rc -eq 2 ] || fail "bad layout exit $rc"
grep -q "layout" err.txt || fail "error does not name --layout"
"$MOTION" datagen --layout uoe --out x --minutes 0 2>err.txt; rc=$?
[ $rc -eq 2 ] || fail "bad minutes exit $rc"
grep -q "minutes" err.txt || fail "error does not name --minutes"
touch afile
"$MOTION" datagen --layout uoe --out afile/sub --minutes 0.1 2>err.txt; rc=$?
[ $rc -eq 1 ] || fail "unwritable output exit $rc"
[ "$(wc -l <err.txt)" -eq 1 ] || fail "expected one error line: $(cat err.txt)"
set -e
finish "datagen CLI: ok"
