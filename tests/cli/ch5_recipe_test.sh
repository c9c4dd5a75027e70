#!/usr/bin/env bash
# The chapter-5 recipe end to end on its tiny configuration: every row and column of tables 5.2
# and 5.3 appears, the synthesised BVH is valid (an independent Python parser here, and
# Blender's importer when Blender is installed), a rerun skips every stage, a second run with
# the same seeds in another folder, on an existing corpus root with an audio-only take, gives
# the same numbers and BVH, and a bad key fails naming its path. The synthesis system
# exported from its run directory (`motion export --run`) gives, through `motion synth`, the
# recipe's own motion and BVH; Python's torch.jit.load runs the file; bad synth input fails.
set -euo pipefail
: "${MOTION_BUILD_DIR:?}" "${MOTION:?}" "${MOTION_PYTHON:?}"
recipe="$MOTION_BUILD_DIR/bin/ch5_body_ddcccae"
cfg="$MOTION_SOURCE_DIR/recipes/ch5_body_ddcccae/tiny.yaml"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"

"$recipe" --config "$cfg" --out run1 > out1.txt 2> log1.txt || { cat log1.txt >&2; fail "recipe failed"; }
for caption in "Table 5.2 (valid)" "Table 5.2 (train)" "Table 5.3:" "Table 5.3, after the body post-filter" "Kinematics"; do
  grep -q "$caption" run1/results.md || fail "results.md lacks '$caption'"
  grep -q "$caption" out1.txt || fail "printed report lacks '$caption'"
done
ls run1/figures/*.svg > /dev/null || fail "no figures"
# The report links a viewer per held-out recording; each page holds its tracks and opens in Chromium.
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/report_viewers.py" run1 body 1 reference M_D-DCCCAE
# Tables 5.2 and 5.3 recomputed from the saved predictions with numpy; finite cells.
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/recipe_numbers.py" ch5 run1 > numbers.txt \
  || { cat numbers.txt >&2; fail "the tables disagree with their predictions"; }

# Every row and column of both tables, with numbers where the layout has them.
"$MOTION_PYTHON" - run1/results.json <<'PY'
import json, math, sys
r = json.load(open(sys.argv[1]))
def table(name):
    if name not in r["tables"]: sys.exit("results.json lacks table %s" % name)
    return r["tables"][name]
for part in ("valid", "train"):
    tb = table("table_5_2_" + part)
    # Each width's local CCA, then its chance level (time-shuffled pairs of the same sizes).
    assert tb["header"] == ["Feature", "width 1", "chance 1", "width 3", "chance 3", "width 5", "chance 5",
                            "width 7", "chance 7"], tb["header"]
    rows = {row[0]: row[1:] for row in tb["rows"]}
    assert list(rows) == ["Waveform", "MFCC", "DCCCAE", "D-DCCCAE", "D-DCCCAE+emb"], list(rows)
    for f in ("Waveform", "MFCC"):
        assert all(c != "–" for c in rows[f]), (part, f, rows[f])
    assert all(rows["DCCCAE"][i] != "–" for i in (0, 1, 6, 7)), rows["DCCCAE"]
    for f in ("D-DCCCAE", "D-DCCCAE+emb"):
        assert rows[f][6] != "–" and rows[f][7] != "–", rows[f]
    for f, cells in rows.items():
        for c in cells:
            assert c == "–" or -1 <= float(c) <= 1, (part, f, cells)
for name in ("table_5_3", "table_5_3_postfilter"):
    tb = table(name)
    assert tb["header"] == ["System", "MSE train", "MSE valid", "CCA train", "CCA valid"], tb["header"]
    systems = [row[0] for row in tb["rows"]]
    # Labelled by what they map: tiny.yaml's double DCCCAE has 10-frame blocks.
    assert systems == ["M_MFCC (7to7)", "M_DCCCAE (7to7)", "M_D-DCCCAE (7to10)", "M_D-DCCCAE+emb (7to10)"], systems
    for row in tb["rows"]:
        for c in row[1:]:
            v = float(c)
            assert math.isfinite(v), row
# Local CCA is a mean of correlations; MSE of standardised motion is >= 0.
res = r["results"]
for sys_, by_filter in res.items():
    for f, parts in by_filter.items():
        for p, m in parts.items():
            assert -1 <= m["local_cca"] <= 1 and m["mse"] >= 0 and m["hellinger_speed"] >= 0, (sys_, f, p, m)
            # docs/metrics.md: FGD (learned and raw), diversity, beat alignment.
            assert m["fgd"] >= 0 and m["fgd_raw"] >= 0 and m["diversity"] >= 0, (sys_, f, p, m)
            assert 0 <= m["beat_alignment"] <= 1 and 0 <= m["beat_alignment_ref"] <= 1, (sys_, f, p, m)
kt = table("kinematics")
assert kt["header"][-4:] == ["FGD", "FGD raw", "Diversity", "Beat align."], kt["header"]
for row in kt["rows"]:
    assert all(c != "–" for c in row[-2:]), row
    if row[0] != "Ground truth":
        assert float(row[-4]) >= 0 and float(row[-3]) >= 0 and 0 <= float(row[-1]) <= 1, row
PY
# Raw FGD and its diversity (docs/metrics.md) recomputed from the saved predictions with
# numpy/scipy: the chunks of every segment of a part pooled, the Fréchet distance by
# scipy.linalg.sqrtm and, as the chunks may be fewer than their dimensions (singular
# covariances, where sqrtm loses digits), by the eigenvalues of Σ1Σ2 (numpy.linalg.eigvals).
need scipy "$MOTION_PYTHON" -c "import scipy.linalg"
"$MOTION_PYTHON" - run1 "$cfg" <<'PY'
import glob, json, os, sys
import numpy as np
from scipy import linalg
from scipy.spatial.distance import pdist
run = sys.argv[1]
fg = {}
section = False
for line in open(sys.argv[2]):  # the fgd section of tiny.yaml: set.window and hop
    if line.startswith("fgd:"):
        section = True
    elif section and not line.startswith(" "):
        break
    elif section and line.strip().startswith("set:"):
        fg["window"] = int(line.split("window:")[1].split(",")[0])
    elif section and line.strip().startswith("hop:"):
        fg["hop"] = int(line.split(":")[1])
L, h = fg["window"], fg["hop"]
def chunks(x):
    n = (len(x) - L) // h + 1
    return np.stack([x[i * h:i * h + L].reshape(-1) for i in range(max(n, 0))]) if n > 0 else np.zeros((0, L * x.shape[1]))
def stats(a):
    return a.mean(0), np.cov(a, rowvar=False)
res = json.load(open(os.path.join(run, "results.json")))["results"]
checked = 0
for part in ("train", "valid"):
    files = sorted(glob.glob(os.path.join(run, "predictions", "reference", part, "*.npy")))
    ref = np.concatenate([chunks(np.load(f).astype(np.float64)) for f in files])
    for sysname in res:
        pred = np.concatenate([chunks(np.load(os.path.join(run, "predictions", sysname, part, os.path.basename(f))).astype(np.float64))
                               for f in files])
        (m1, s1), (m2, s2) = stats(ref), stats(pred)
        base = ((m1 - m2) ** 2).sum() + np.trace(s1) + np.trace(s2)
        by_sqrtm = base - 2 * np.trace(np.real(linalg.sqrtm(s1 @ s2)))
        by_eig = base - 2 * np.sqrt(np.clip(np.real(np.linalg.eigvals(s1 @ s2)), 0, None)).sum()
        m = res[sysname]["none"][part]
        assert m["fgd_raw_chunks"] == len(ref), (m["fgd_raw_chunks"], len(ref))
        assert abs(m["fgd_raw"] - by_eig) <= 1e-6 * abs(by_eig), (sysname, part, m["fgd_raw"], by_eig)
        # sqrtm of a singular product: agreement to its own accuracy, sqrt of rounding size.
        assert abs(m["fgd_raw"] - by_sqrtm) <= 1e-3 * abs(by_sqrtm), (sysname, part, m["fgd_raw"], by_sqrtm)
        for key, x in (("diversity_raw", pred), ("diversity_raw_ref", ref)):
            want = pdist(x).mean()
            assert abs(m[key] - want) <= 1e-9 * want, (sysname, part, key, m[key], want)
        checked += 1
print("raw FGD of %d system/part pairs equals numpy/scipy (%d-frame chunks, hop %d, %d dims)" % (checked, L, h, ref.shape[1]))
PY

# The synthesised BVH: 20 fps, one frame per 50 ms of audio, the corpus skeleton.
bvh=$(sed -n 's/^motion: *//p' out1.txt | head -1)
[ -s "$bvh" ] || fail "BVH '$bvh' missing"
"$MOTION_PYTHON" - "$bvh" run1/corpus/Motion/Recording_001.bvh run1/corpus/Audio/Recording_003.wav <<'PY'
import sys, wave
def parse(path):
    lines = open(path).read().split("\n")
    i = lines.index("MOTION")
    joints, channels = [], 0
    for l in lines[:i]:
        w = l.split()
        if w and w[0] in ("ROOT", "JOINT"): joints.append(w[1])
        if w and w[0] == "CHANNELS": channels += int(w[1])
    frames = int(lines[i + 1].split()[1])
    ft = float(lines[i + 2].split()[2])
    data = [l for l in lines[i + 3:] if l.strip()]
    assert len(data) == frames, (len(data), frames)
    for l in data:
        vals = [float(v) for v in l.split()]
        assert len(vals) == channels
    return joints, frames, ft
j, n, ft = parse(sys.argv[1])
jr, _, _ = parse(sys.argv[2])
assert j == jr, "skeleton differs from the corpus's"
assert abs(ft - 0.05) < 1e-9, ft
w = wave.open(sys.argv[3])
secs = w.getnframes() / w.getframerate()
assert abs(n - secs * 20) <= 1, (n, secs)
PY
# Export the synthesis system from the run directory the recipe wrote; synthesise the held-out
# take's audio (44.1 kHz, resampled by synth) and compare with the recipe's own motion
# (run1/synth/*.npy: its networks, nn::overlap_blocks and post-filter, not the export code) and
# with the recipe's BVH (same skeleton, same numbers as printed).
[ -s run1/export/M_D-DCCCAE/export.yaml ] || fail "the recipe wrote no export run directory"
"$MOTION" export --run run1/export/M_D-DCCCAE --out body.pt > export.json || fail "export --run"
audio=run1/corpus/Audio/Recording_003.wav ref=run1/corpus/Motion/Recording_001.bvh
"$MOTION" synth --model body.pt --audio $audio --out body.npy > synth_npy.json || fail "synth .npy"
"$MOTION" synth --model body.pt --audio $audio --out body.bvh --skeleton $ref > synth_bvh.json || fail "synth .bvh"
# The file records the corpus skeleton (export.yaml's skeleton.bvh): BVH output without
# --skeleton is the same motion in the same hierarchy.
"$MOTION" synth --model body.pt --audio $audio --out body_recorded.bvh > /dev/null || fail "synth .bvh, recorded skeleton"
"$MOTION" bvh info body.bvh > body_info.json || fail "motion bvh info (read_bvh) cannot read the synthesised BVH"
"$MOTION_PYTHON" - run1/synth/Recording_003.npy "$bvh" body_info.json <<'PY'
import json, sys, numpy as np
e = json.load(open("export.json"))
assert e["max_abs_diff_vs_reference"] < 1e-5, e
assert e["skeleton"] is True, e
got, want = np.load("body.npy"), np.load(sys.argv[1])
assert got.shape == want.shape == (1200, 45), (got.shape, want.shape)
d = np.abs(got - want).max()
assert d < 1e-5, "exported vs the recipe's synthesis: max |diff| %g" % d
print("export --run vs the recipe's synthesis: %d frames x %d, max |diff| %.2e" % (got.shape + (d,)))
def bvh(path):
    lines = open(path).read().split("\n")
    i = lines.index("MOTION")
    return lines[:i], float(lines[i + 2].split()[2]), np.array([[float(v) for v in l.split()] for l in lines[i + 3:] if l.strip()])
h1, ft1, a = bvh("body.bvh")
h2, ft2, b = bvh(sys.argv[2])
assert h1 == h2 and ft1 == ft2 == 0.05 and a.shape == b.shape, (ft1, ft2, a.shape, b.shape)
d = np.abs(a - b).max()
assert d < 1e-4, "synth BVH vs the recipe's BVH: max |diff| %g" % d
h3, ft3, c = bvh("body_recorded.bvh")
assert h3 == h1 and ft3 == ft1 and c.shape == a.shape, "the recorded skeleton's BVH differs in its hierarchy"
dr = np.abs(c - a).max()
assert dr < 1e-6, "synth BVH with the recorded skeleton vs --skeleton: max |diff| %g" % dr
print("synth BVH with the file's recorded skeleton vs --skeleton: max |diff| %.1e" % dr)
info = json.load(open(sys.argv[3]))
assert info["frames"] == 1200 and abs(info["frame_time"] - 0.05) < 1e-12 and len(info["joints"]) == 64, info
print("synth BVH vs the recipe's: %d channels, max |diff| %.1e" % (a.shape[1], d))
PY
# Python loads the file and gives the C++ output (samples at the model's 2 kHz as .npy).
"$MOTION_PYTHON" -c "
import numpy as np
t = np.arange(16000) / 2000.0
np.save('w2k.npy', (0.3 * np.sin(2 * np.pi * 150 * t) * np.sin(2 * np.pi * 2 * t) + 0.05 * np.random.RandomState(1).randn(16000)).astype(np.float32))"
"$MOTION" synth --model body.pt --audio w2k.npy --out w2k_motion.npy > /dev/null || fail "synth w2k.npy"
if have python3-torch "$MOTION_PYTHON" -c "import torch"; then
  "$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/export/check_torchscript.py" body.pt w2k.npy w2k_motion.npy \
    || fail "python check of the body model"
fi
# A body model streams: 40 ms chunks give the batch output (the recipe's own synthesis).
"$MOTION" synth --model body.pt --audio $audio --out body_stream.npy --stream --chunk-ms 40 > stream.json \
  || fail "synth --stream of a body model"
"$MOTION_PYTHON" - run1/synth/Recording_003.npy <<'PY'
import json, sys, numpy as np
got, want = np.load("body_stream.npy"), np.load(sys.argv[1])
assert got.shape == want.shape, (got.shape, want.shape)
d = np.abs(got - want).max()
assert d < 1e-5, "synth --stream vs the recipe's synthesis: max |diff| %g" % d
lat = json.load(open("stream.json"))["stream"]["latency_s"]
print("synth --stream (40 ms chunks) vs the recipe's synthesis: max |diff| %.2e, latency %g s" % (d, lat))
PY
# Bad synth input: one error line, non-zero exit, no output file.
set +e
# A file without a skeleton (a run directory whose export.yaml names none, as earlier ones).
mkdir -p run1/export/bare
sed '/^skeleton:/d' run1/export/M_D-DCCCAE/export.yaml > run1/export/bare/export.yaml
cp -r run1/export/M_D-DCCCAE/normalizers run1/export/bare/
"$MOTION" export --run run1/export/bare --out bare.pt > bare.json || fail "export --run without a skeleton"
grep -q '"skeleton": false' bare.json || fail "export --run of a run without a skeleton: $(cat bare.json)"
"$MOTION" synth --model bare.pt --audio $audio --out bad.bvh 2> err.txt; rc=$?
[ $rc -ne 0 ] && grep -q -- "--skeleton" err.txt || fail "body BVH without --skeleton: rc $rc $(cat err.txt)"
sed 's/JOINT LeftForeArm$/JOINT LeftLowerArm/' $ref > noforearm.bvh
"$MOTION" synth --model body.pt --audio $audio --out bad.bvh --skeleton noforearm.bvh 2> err.txt; rc=$?
[ $rc -ne 0 ] && grep -q "noforearm.bvh" err.txt && grep -q "LeftForeArm" err.txt \
  || fail "skeleton without a joint: rc $rc $(cat err.txt)"
set -e
[ ! -e bad.bvh ] && [ ! -e bad.npy ] || fail "an output was written for bad input"

frames=$(sed -n 's/^Frames: *//p' "$bvh")
blender=${MOTION_BLENDER:-blender}
if have blender command -v "$blender"; then
  # Debian's Blender 3.4 importer opens files with mode 'rU', which its Python 3.11 rejects:
  # strip the 'U' (as tests/cli/export_test.sh does; no other change to the importer).
  # Both the recipe's BVH and the one `motion synth` wrote, in one Blender session.
  timeout 300 "$blender" -b --factory-startup --python-exit-code 1 --python-expr "
import builtins, bpy
_o = builtins.open
builtins.open = lambda f, mode='r', *a, **k: _o(f, mode.replace('U', ''), *a, **k)
for name, path in (('recipe', '$PWD/$bvh'), ('synth', '$PWD/body.bvh')):
    before = set(bpy.data.objects)
    bpy.ops.import_anim.bvh(filepath=path, update_scene_fps=True, update_scene_duration=True)
    arm = [o for o in bpy.data.objects if o.type == 'ARMATURE' and o not in before]
    assert len(arm) == 1, arm
    r = arm[0].animation_data.action.frame_range
    print('BLENDER_BVH', name, len(arm[0].data.bones), int(round(r[1] - r[0] + 1)), bpy.context.scene.render.fps)
" > blender.txt 2>&1 || { tail -5 blender.txt >&2; fail "blender could not import the BVH"; }
  for name in recipe synth; do
    grep -q "BLENDER_BVH $name 64 $frames 20\$" blender.txt || fail "blender import ($name): $(grep BLENDER blender.txt)"
  done
fi

# A rerun skips every stage.
"$recipe" --config "$cfg" --out run1 > out1b.txt 2> log1b.txt || fail "rerun failed"
if grep -q "running" log1b.txt; then fail "rerun ran stages: $(grep running log1b.txt)"; fi
# One stage alone, forced, runs just that stage.
"$recipe" --config "$cfg" --out run1 --stage report --force > /dev/null 2> log1c.txt || fail "--stage report failed"
[ "$(grep -c 'running' log1c.txt)" = 1 ] || fail "--stage report ran: $(grep running log1c.txt)"

# The same recipe in another folder on an existing Trinity root (corpus.root): run1's corpus
# with the held-out take's motion removed, as GENEA's test takes have audio only. The scored
# takes and the seeds are run1's, so every number and the BVH synthesised from the audio-only
# take are run1's too (this is also the same-seed rerun check).
cp -r run1/corpus real
rm real/Motion/Recording_003.bvh
"$recipe" --config "$cfg" --out run4 --root real --set 'split.test=[]' > out4.txt 2> log4.txt \
  || { cat log4.txt >&2; fail "run on a corpus root failed"; }
grep -q "real/Audio/Recording_003.wav" run4/stages/synthesis.json || fail "the audio-only take was not synthesised"
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/same_numbers.py" run1/results.json run4/results.json \
  stacking dcccae ddcccae results || fail "the numbers from the corpus root differ"
cmp <(sed 1,/MOTION/d run1/synth/Recording_003.bvh) <(sed 1,/MOTION/d run4/synth/Recording_003.bvh) \
  || fail "the BVH from the corpus root differs from run1's"

# Bad input: an unknown key fails with its path, no report.
set +e
"$recipe" --config "$cfg" --out run3 --set ddcccae.beta_varaint=2 > /dev/null 2> err.txt; rc=$?
set -e
[ $rc -ne 0 ] || fail "unknown key accepted"
grep -q "ddcccae.beta_varaint: unknown key" err.txt || fail "error does not name the key: $(cat err.txt)"
[ ! -e run3/results.md ] || fail "a report was written for a bad config"
finish "ch5 recipe: ok"
