#!/usr/bin/env bash
# The chapter-3 recipe end to end on its tiny configuration: every table and figure appears,
# the exported model synthesises motion, a rerun skips every stage, and a second run with the
# same seed in another folder gives the same numbers.
set -euo pipefail
: "${MOTION_BUILD_DIR:?}"
recipe="$MOTION_BUILD_DIR/bin/ch3_head_waveform"
cfg="$MOTION_SOURCE_DIR/recipes/ch3_head_waveform/tiny.yaml"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"

"$recipe" --config "$cfg" --out run1 > out1.txt 2> log1.txt || { cat log1.txt >&2; fail "recipe failed"; }
for t in table_3_1 table_3_2 table_3_3 table_3_4 table_3_5 postfilters; do
  grep -q "$t" run1/results.json || fail "results.json lacks $t"
done
for caption in "Table 3.1" "Table 3.2" "Table 3.3" "Table 3.4" "Table 3.5" "Post-filters compared"; do
  grep -q "$caption" run1/results.md || fail "results.md lacks '$caption'"
  grep -q "$caption" out1.txt || fail "printed report lacks '$caption'"
done
ls run1/figures/*.svg > /dev/null || fail "no figures"
# The protocol choices are stated (docs/fidelity.md), and Table 3.1 has its chance columns.
grep -q "protocol.head_reference: recording_mean" run1/results.md || fail "results.md does not state the head reference"
grep -q "TWV false alarms: every_unmatched" run1/results.md || fail "results.md does not state the TWV counting"
grep -q "scaled pooled" run1/results.md || fail "results.md does not state the cross-subject scaling"
grep -q "weights of their last epoch (regressor.train.restore_best: false)" run1/results.md \
  || fail "results.md does not state which regressor weights are evaluated"
grep -q '"regressor_weights": "last_epoch"' run1/results.json || fail "results.json does not state the regressor weights"
"$MOTION_PYTHON" - run1/results.json <<'PY'
import json, sys
t = json.load(open(sys.argv[1]))["tables"]
for name, tb in t.items():
    if not name.startswith("table_3_1"):
        continue
    assert tb["header"][-3:] == ["CCA chance train", "CCA chance valid", "CCA chance test"], (name, tb["header"])
    for row in tb["rows"]:
        for c in row[4:]:
            assert c == "–" or -1 <= float(c) <= 1, (name, row)
PY
# Tables 3.1-3.4 and 3.5's TWV recomputed from the saved predictions with numpy; finite cells.
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/recipe_numbers.py" ch3 run1 > numbers.txt \
  || { cat numbers.txt >&2; fail "the tables disagree with their predictions"; }
for k in prosody fbank mfcc wave wav_ae wav_cccae; do
  grep -q "<circle" "run1/figures/tsne_$k.svg" || fail "t-SNE figure of $k missing or empty"
done
# Item 8's figures: fig. 3.5 with the embeddings' bars, fig. 3.7's training panels, figs. 3.8-3.11
# for every subject and system (their data recomputed above by recipe_numbers.py).
grep -q ">wav_cccae<" run1/figures/fig_3_5_feature_cca.svg || fail "fig. 3.5 lacks the Wav_CCCAE bars"
for s in A B; do
  [ "$(grep -c "<polyline" "run1/figures/fig_3_7_training_$s.svg")" -ge 8 ] || fail "fig. 3.7 training panels of $s: fewer than 8 curves"
  for sys in M_waveform M_MFCC M_AE M_CCCAE; do
    for f in trajectories peaks kinematics; do
      [ -s "run1/figures/example_${s}_${sys}_$f.svg" ] || fail "no example_${s}_${sys}_$f.svg"
    done
  done
done
for m in nmse local_cca; do [ -s "run1/figures/subjects_${m}_train.svg" ] || fail "no training bars of $m"; done
model=$(sed -n 's/^model: *//p' out1.txt)
motion=$(sed -n 's/^motion: *//p' out1.txt)
[ -s "$model" ] || fail "model file '$model' missing"
[ -s "$motion" ] || fail "motion file '$motion' missing"
head -1 "$motion" | grep -q '^rx,ry,rz$' || fail "motion header: $(head -1 "$motion")"
# The report links a viewer per held-out recording; each page holds its tracks and opens in Chromium.
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/report_viewers.py" run1 head 2 reference M_waveform M_MFCC M_AE M_CCCAE

# The exported file checked against the C++ reference inside the recipe, and in Python.
"$MOTION_PYTHON" - "$MOTION_SCRATCH/run1/stages/export.json" <<'PY'
import json, sys
r = json.load(open(sys.argv[1]))["result"]
assert r["max_abs_diff_vs_reference"] < 1e-4, r
PY

# A rerun skips every stage.
"$recipe" --config "$cfg" --out run1 > out1b.txt 2> log1b.txt || fail "rerun failed"
if grep -q "running" log1b.txt; then fail "rerun ran stages: $(grep running log1b.txt)"; fi

# A changed regressor setting retrains the regressors (their folders' weights are not reused)
# and leaves the embeddings, whose settings did not change, as they were.
# (On a copy of run1, which the same-seed check below still needs as it is.)
cp -r run1 run1c
sums() { (cd run1c && find models -name model.pt | sort | xargs md5sum); }
sums > sums_before.txt
"$recipe" --config "$cfg" --out run1c --set regressor.train.learning_rate=3.0e-3 > out1c.txt 2> log1c.txt \
  || { cat log1c.txt >&2; fail "rerun with a changed setting failed"; }
sums > sums_after.txt
grep -q "training again" log1c.txt || fail "changed setting: no regressor was retrained"
changed=$(diff sums_before.txt sums_after.txt | grep '^>' | grep -c '/M_' || true)
[ "$changed" -eq 8 ] || fail "changed setting: $changed of the 8 regressor weight files changed"
if diff sums_before.txt sums_after.txt | grep '^>' | grep -q 'cccae\|/ae'; then
  fail "changed regressor setting retrained an embedding"
fi

# Same seed, another folder: the same numbers.
"$recipe" --config "$cfg" --out run2 > out2.txt 2> log2.txt || { cat log2.txt >&2; fail "second run failed"; }
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/same_numbers.py" run1/results.json run2/results.json results embedding \
  || fail "second run gave other numbers"

# The IEMOCAP-layout benchmark corpus (tiny.yaml's `benchmarks`, §3.6.2): its subjects are rows of
# Table 3.4 and of the feature-CCA table (recomputed above by recipe_numbers.py); with one subject,
# its chance partner is the main corpus's first subject.
for row in "| IEMOCAP Ses01F |" "| IEMOCAP Ses01M |"; do
  grep -qF "$row" run1/results.md || fail "Table 3.4 lacks the row '$row'"
done
grep -qF "| IEMOCAP | Ses01F |" run1/results.md || fail "the feature-CCA table lacks IEMOCAP Ses01F"
cp -r run1 run1i
"$recipe" --config "$cfg" --out run1i --set 'benchmarks.IEMOCAP.split.subjects=[Ses01F]' > out1i.txt 2> log1i.txt \
  || { cat log1i.txt >&2; fail "one-subject benchmark failed"; }
if grep "running" log1i.txt | grep -q "regression\|embedding"; then fail "a benchmark change retrained systems"; fi
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/recipe_numbers.py" ch3 run1i > numbers1i.txt \
  || { cat numbers1i.txt >&2; fail "the one-subject benchmark's numbers disagree"; }
grep -q "IEMOCAP Ses01F chance local CCA against A" numbers1i.txt || fail "Ses01F's chance partner is not A"
if grep -qF "| IEMOCAP Ses01M |" run1i/results.md; then fail "Ses01M reported though not in the split"; fi
# The whole recipe on an IEMOCAP-layout corpus as the main one: its two actors are the subjects.
"$recipe" --config "$cfg" --out run4 --set corpus.layout=iemocap --set corpus.synthetic.subjects=1 \
  --set corpus.synthetic.recordings=6 > out4.txt 2> log4.txt || { cat log4.txt >&2; fail "IEMOCAP-layout main corpus failed"; }
grep -q "Table 3.3 (subject Ses01M)" run4/results.md || fail "IEMOCAP main corpus: no Table 3.3 of Ses01M"
"$MOTION_PYTHON" "$MOTION_SOURCE_DIR/tests/cli/recipe_numbers.py" ch3 run4 > numbers4.txt \
  || { cat numbers4.txt >&2; fail "the IEMOCAP main corpus's numbers disagree"; }

# Bad input: an unknown key fails with its path, exit 1, no report.
set +e
"$recipe" --config "$cfg" --out run3 --set cccae.widht=3 > /dev/null 2> err.txt; rc=$?
set -e
[ $rc -ne 0 ] || fail "unknown key accepted"
grep -q "cccae.widht: unknown key" err.txt || fail "error does not name the key: $(cat err.txt)"
[ ! -e run3/results.md ] || fail "a report was written for a bad config"
set +e
"$recipe" --config "$cfg" --out run5 --set benchmarks.IEMOCAP.corpus.layout=bogus > /dev/null 2> err5.txt; rc=$?
set -e
[ $rc -ne 0 ] || fail "unknown benchmark layout accepted"
grep -q "benchmarks.IEMOCAP.corpus.layout" err5.txt || fail "error does not name the benchmark key: $(cat err5.txt)"
[ ! -e run5/results.md ] || fail "a report was written for a bad benchmark"
finish "ch3 recipe: ok"
