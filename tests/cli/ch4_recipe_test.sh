#!/usr/bin/env bash
# The chapter-4 recipe end to end on its tiny configuration (a UoE-style and an IEMOCAP-style
# synthetic corpus): every row and column of the chapter-4 tables, the figures 4.3/4.4 and their
# data, the stimuli (audio checked against the corpus's own WAV, ground-truth motion against the
# generator's head rotations), a rerun that skips every stage, a second run with the same numbers,
# and a bad key that fails with its path.
set -euo pipefail
: "${MOTION_BUILD_DIR:?}"
recipe="$MOTION_BUILD_DIR/bin/ch4_head_lstm"
cfg="$MOTION_SOURCE_DIR/recipes/ch4_head_lstm/tiny.yaml"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"

"$recipe" --config "$cfg" --out run1 > out1.txt 2> log1.txt || { cat log1.txt >&2; fail "recipe failed"; }
for caption in "Chapter 4 (uoe)" "Chapter 4 (iemocap)" "Chapter 4 summary" "Fig. 4.3" "Fig. 4.4"; do
  grep -q "$caption" run1/results.md || fail "results.md lacks '$caption'"
  grep -q "$caption" out1.txt || fail "printed report lacks '$caption'"
done
grep -q "^stimuli: " out1.txt || fail "no stimuli line printed"
# The report links a viewer per held-out recording; each page holds its tracks and opens in Chromium.
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/report_viewers.py" run1 head 3 reference \
  M_AE M_CCCAE M_MFCC MR_AE MR_CCCAE MR_MFCC MR2_AE MR2_CCCAE MR2_MFCC
# The chapter-4 tables recomputed from the saved predictions with numpy; finite cells.
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/recipe_numbers.py" ch4 run1 > numbers.txt \
  || { cat numbers.txt >&2; fail "the tables disagree with their predictions"; }

"$MOTION_PYTHON" - run1 <<'PY'
import csv, json, math, os, sys, wave
import xml.etree.ElementTree as ET
import numpy as np

run = sys.argv[1]
sys.path.insert(0, os.path.join(os.environ["MOTION_SOURCE_DIR"], "tests", "cli"))
from numpy_reference import mean_orientation, relative_to
r = json.load(open(os.path.join(run, "results.json")))
assert "head rotation relative to each recording's mean orientation" in open(os.path.join(run, "results.md")).read()
systems = [f"{m}_{f}" for m in ("M", "MR", "MR2") for f in ("AE", "CCCAE", "MFCC")]
subjects = {"uoe": ["A", "B"], "iemocap": ["Ses01F"]}

# Tables: every row and column, numbers where numbers belong.
header = ["Subject", "System", "NMSE train", "NMSE test", "Local CCA train", "Local CCA test",
          "P_miss", "P_FA", "TWV"]
for corpus, subs in subjects.items():
    t = r["tables"]["table_4_" + corpus]
    assert t["header"] == header, t["header"]
    rows = {(row[0], row[1]): row for row in t["rows"]}
    assert len(rows) == len(t["rows"]) == len(subs) * (len(systems) + 1), (corpus, len(t["rows"]))
    for s in subs:
        for name in systems + ["Anchor"]:
            row = rows[(s, name)]
            cells = row[2:] if name != "Anchor" else [row[3]] + row[5:]
            for c in cells:
                assert math.isfinite(float(c)), (corpus, s, name, row)  # never "–", "nan", "inf"
            if name == "Anchor":
                assert row[2] == "–" and row[4] == "–", row
summary = r["tables"]["table_4_summary"]
assert summary["header"] == ["System"] + [f"{c} {m}" for c in ("uoe", "iemocap")
                                          for m in ("NMSE", "Local CCA", "TWV")], summary["header"]
assert [row[0] for row in summary["rows"]] == systems + ["Anchor"], summary["rows"]
for row in summary["rows"]:
    for c in row[1:]:
        assert math.isfinite(float(c)), row

# The summary is the mean over subjects of the per-subject tables (3 decimals).
ev = r["evaluation"]
for i, name in enumerate(systems):
    for j, corpus in enumerate(subjects):
        vals = [ev[corpus][s]["systems"][name]["test"]["nmse"] for s in subjects[corpus]]
        assert abs(float(summary["rows"][i][1 + 3 * j]) - sum(vals) / len(vals)) < 6e-4, (name, corpus)

# Figure data: figs 4.3 (NMSE) and 4.4 (local CCA) per subject and system, the thesis's two
# figures; the head kinematics as histograms on shared edges summing to 1.
f43 = r["figures"]["fig_4_3"]
f44 = r["figures"]["fig_4_4"]
kin = r["figures"]["head_kinematics"]
for corpus, subs in subjects.items():
    for s in subs:
        for name in systems:
            assert f43[corpus][s][name] == ev[corpus][s]["systems"][name]["test"]["nmse"]
            assert f44[corpus][s][name] == ev[corpus][s]["systems"][name]["test"]["local_cca"]
    for q in ("speed", "acceleration"):
        d = kin[corpus][q]
        assert len(d["edges"]) == 21, len(d["edges"])
        assert sorted(d["p"]) == sorted(systems + ["ground_truth"]), sorted(d["p"])
        for k, p in d["p"].items():
            assert len(p) == 20 and abs(sum(p) - 1) < 1e-9, (corpus, q, k, sum(p))
for fig in ("fig_4_3", "fig_4_4", "head_kinematics"):
    root = ET.parse(os.path.join(run, "figures", fig + ".svg")).getroot()
    assert root.tag.endswith("svg"), root.tag
md = open(os.path.join(run, "results.md")).read()
assert "Fig. 4.3: per-subject test NMSE" in md and "Fig. 4.4: per-subject test local CCA" in md

# Stimuli: the manifest, every file, the audio against the corpus WAV, the ground truth against
# the generator's head rotations (rec*_head.csv, rad), the systems against their predictions.
sdir = os.path.join(run, "stimuli")
m = json.load(open(os.path.join(sdir, "manifest.json")))
conditions = ["ground_truth", "anchor"] + systems
assert m["conditions"] == conditions, m["conditions"]
assert len(m["stimuli"]) == 3, len(m["stimuli"])
page = open(os.path.join(sdir, "index.html")).read()
for st in m["stimuli"]:
    n = st["frames"]
    assert n == 300, st
    w = wave.open(os.path.join(sdir, st["audio"]))
    rate, got = w.getframerate(), np.frombuffer(w.readframes(w.getnframes()), dtype="<i2")
    assert w.getnchannels() == 1 and w.getsampwidth() == 2
    assert abs(len(got) / rate - n / m["fps"]) < 1.0 / rate + 1e-9, (len(got), rate)
    assert st["audio"] in page
    if st["corpus"] == "uoe":
        src = wave.open(os.path.join(run, "uoe", "corpus", st["subject"], st["recording"] + ".wav"))
        chans = src.getnchannels()
        allf = np.frombuffer(src.readframes(src.getnframes()), dtype="<i2").reshape(-1, chans)
        s0 = round(st["start_s"] * src.getframerate())
        assert np.array_equal(got, allf[s0:s0 + len(got), 0]), "audio is not the target channel"
    motions = {}
    for cond in conditions:
        rows = list(csv.reader(open(os.path.join(sdir, st["motion"][cond]["csv"]))))
        assert rows[0] == ["time", "rx", "ry", "rz"], rows[0]
        a = np.array(rows[1:], dtype=float)
        assert a.shape == (n, 4) and np.isfinite(a).all(), (cond, a.shape)
        motions[cond] = a[:, 1:]
        bvh = open(os.path.join(sdir, st["motion"][cond]["bvh"])).read().split("\n")
        assert bvh[0].strip() == "HIERARCHY"
        frames = [l for l in bvh if l.startswith("Frames:")]
        assert frames and int(frames[0].split()[1]) == n, frames
        assert st["motion"][cond]["bvh"] in page
    assert not np.allclose(motions["anchor"], motions["ground_truth"]), "anchor equals the ground truth"
    if st["corpus"] == "uoe":
        # The generator's rotations re-expressed under the head-pose reference the report states
        # (each recording's mean orientation, docs/fidelity.md item 0), with numpy here.
        head = np.loadtxt(os.path.join(run, "uoe", "corpus", st["subject"], st["recording"] + "_head.csv"),
                          delimiter=",", skiprows=1)[:, 1:]
        head = relative_to(head, mean_orientation(head))
        f0 = round(st["start_s"] * m["fps"])
        err = np.abs(head[f0:f0 + n] - motions["ground_truth"]).max()
        assert err < 0.01, ("ground truth vs generator head rotation", err)
    for name in systems:
        pred = [p for p in os.listdir(os.path.join(run, st["corpus"], "predictions", st["subject"], name))
                if p.startswith(st["recording"] + "_")]
        assert len(pred) == 1, pred
PY

# The study over the stimuli (docs/study.md): one clip per stimulus, every condition, the ground
# truth as the hidden duplicate, the reference from another utterance; `motion study build`
# accepts it and writes a page per clip and condition plus the references.
"$MOTION_PYTHON" - run1 <<'PY'
import json, os, sys
import numpy as np
import yaml
sdir = os.path.join(os.path.abspath(sys.argv[1]), "stimuli")
m = json.load(open(os.path.join(sdir, "manifest.json")))
s = yaml.safe_load(open(os.path.join(sdir, "study.yaml")))
assert s["mushra"]["conditions"] == m["conditions"], s["mushra"]["conditions"]
assert s["mushra"]["duplicate"] == "ground_truth"
assert [c["id"] for c in s["clips"]] == [st["id"] for st in m["stimuli"]]
systems = [c for c in m["conditions"] if c not in ("ground_truth", "anchor")]
for a, b in s["mushra"]["pairs"] + s.get("ab", {}).get("pairs", []):
    assert a in systems and b in systems, (a, b)
for a, b in s.get("ab", {}).get("pairs", []):
    assert a.split("_", 1)[1] == b.split("_", 1)[1] and a.split("_")[0] != b.split("_")[0], (a, b)
for c in s["clips"]:
    ref = np.loadtxt(os.path.join(sdir, c["reference"]), delimiter=",", skiprows=1)
    gt = np.loadtxt(os.path.join(sdir, c["motion"]["ground_truth"]), delimiter=",", skiprows=1)
    assert ref.shape == gt.shape and not np.allclose(ref[:, 1:], gt[:, 1:]), "reference equals the clip's motion"
print("study.yaml: %d clips, %d conditions, %d pairs" % (len(s["clips"]), len(m["conditions"]), len(s["mushra"]["pairs"])))
open("study_pages.txt", "w").write(str(len(s["clips"]) * (len(m["conditions"]) + 1)))
PY
"$MOTION" study build --study run1/stimuli/study.yaml > study_build.json || fail "motion study build on the recipe's study"
npages=$(ls run1/stimuli/pages | wc -l)
[ "$npages" -eq "$(cat study_pages.txt)" ] || fail "study pages: $npages, expected $(cat study_pages.txt)"

# A rerun skips every stage.
"$recipe" --config "$cfg" --out run1 > out1b.txt 2> log1b.txt || fail "rerun failed"
if grep -q "running" log1b.txt; then fail "rerun ran stages: $(grep running log1b.txt)"; fi
# One stage group alone, forced, reruns only its own stages.
"$recipe" --config "$cfg" --out run1 --stage evaluation --force > /dev/null 2> log1c.txt || fail "--stage evaluation failed"
[ "$(grep -c 'running' log1c.txt)" -eq 3 ] || fail "--stage evaluation ran: $(grep running log1c.txt)"

# Same seed, another folder: the same numbers.
"$recipe" --config "$cfg" --out run2 > out2.txt 2> log2.txt || { cat log2.txt >&2; fail "second run failed"; }
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/same_numbers.py" run1/results.json run2/results.json evaluation embedding figures \
  || fail "second run gave other numbers"

# Reuse of trained embeddings through corpora.<name>.embeddings_from (a chapter-3 run's
# embeddings.json; here one naming run1's own AE / CCCAE folders): the embedding stage loads those
# weights, so its table equals run1's. Only the corpus and embedding stages are selected, so the
# run stops, as it must, at the first regression stage it would need.
"$MOTION_PYTHON" - run1 > emb.json <<'PY'
import json, os, sys
run = os.path.abspath(sys.argv[1])
subjects = sorted(os.listdir(os.path.join(run, "uoe", "models")))
print(json.dumps({"width": 30, "subjects": {s: {n: os.path.join(run, "uoe", "models", s, n) for n in ("ae30", "cccae30")}
                                          for s in subjects}}))
PY
set +e
"$recipe" --config "$cfg" --out run4 --set corpora.uoe.embeddings_from="$MOTION_SCRATCH/emb.json" \
  --stage corpus --stage embedding > /dev/null 2> err4.txt; rc=$?
set -e
[ $rc -ne 0 ] && grep -q "regression.* is needed but not done" err4.txt || fail "embeddings_from run: $(tail -3 err4.txt)"
"$MOTION_PYTHON" - run1/uoe/stages run4/uoe/stages <<'PY'
import glob, json, os, sys
a = sorted(glob.glob(os.path.join(sys.argv[2], "embedding.*.json")))
assert a, "no embedding stage ran with embeddings_from"
for f in a:
    mine = json.load(open(f))["result"]
    theirs = json.load(open(os.path.join(sys.argv[1], os.path.basename(f))))["result"]
    assert mine == theirs, (f, mine, theirs)
print("embeddings_from: %d embedding stages equal to the run that trained them" % len(a))
PY
# A manifest without the subject, and a missing file: errors naming the key, no report.
echo '{"width": 30, "subjects": {}}' > emb_empty.json
set +e
"$recipe" --config "$cfg" --out run5 --set corpora.uoe.embeddings_from="$MOTION_SCRATCH/emb_empty.json" > /dev/null 2> err5.txt; rc=$?
"$recipe" --config "$cfg" --out run6 --set corpora.uoe.embeddings_from=nothing.json > /dev/null 2> err6.txt; rc6=$?
set -e
[ $rc -ne 0 ] && grep -q "corpora.uoe.embeddings_from: no ae30 of subject" err5.txt || fail "empty manifest: $(cat err5.txt)"
[ $rc6 -ne 0 ] && grep -q "embeddings_from" err6.txt || fail "missing manifest: $(cat err6.txt)"
[ ! -e run5/results.md ] && [ ! -e run6/results.md ] || fail "a report was written with a bad embeddings_from"

# Bad input: an unknown key fails with its path, exit 1, no report.
set +e
"$recipe" --config "$cfg" --out run3 --set regressors.MR.hiden=3 > /dev/null 2> err.txt; rc=$?
set -e
[ $rc -ne 0 ] || fail "unknown key accepted"
grep -q "regressors.MR.hiden: unknown key" err.txt || fail "error does not name the key: $(cat err.txt)"
[ ! -e run3/results.md ] || fail "a report was written for a bad config"
finish "ch4 recipe: ok"
