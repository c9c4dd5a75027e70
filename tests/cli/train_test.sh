#!/usr/bin/env bash
# motion train: a full run and its folder, SIGKILL then --resume == uninterrupted (the same
# final weights, byte for byte), SIGINT saves and exits 130, strict configuration, bad data;
# then every stage (embedding, FNN and LSTM regressors, post-filter) on a datagen corpus.
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SCRATCH:?}" "${MOTION_SOURCE_DIR:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"

"$MOTION_PYTHON" - <<'PY'
import numpy as np
rng = np.random.default_rng(3)
for name, n in (("train", 3000), ("valid", 600)):
    x = rng.standard_normal((n, 8))
    y = np.stack([x[:, 0] - 0.5 * x[:, 1], np.tanh(x[:, 2]), 0.3 * x[:, 3] * x[:, 4]], 1)
    y += 0.05 * rng.standard_normal(y.shape)
    np.save(f"{name}_x.npy", x)
    np.save(f"{name}_y.npy", y)
    np.save(f"{name}_mask.npy", (np.arange(n) % 10 != 0).astype(np.float64))
np.save("short_y.npy", np.zeros((10, 3)))
PY

cat > cfg.yaml <<'YAML'
model:
  type: regressor
  feature_dim: 8
  context: 2
  output_dim: 3
  hidden: [64, 32]
  dropout: 0.1
data:
  train: [{features: train_x.npy, motion: train_y.npy, mask: train_mask.npy}]
  valid: [{features: valid_x.npy, motion: valid_y.npy}]
  # The mask drops single frames (every 10th): this run tests the centre-frame rule
  # (speaking_reach 0). Under Fig. 3.2's t ± 20 rule, the default, no frame would remain; the
  # corpus runs in part 6 train under that default.
  windows: {speaking_reach: 0}
train:
  epochs: 20
  batch_size: 32
  learning_rate: 2.0e-3
  deterministic: true
  checkpoint_every: 7
  seed: 5
YAML

# 1. An uninterrupted run and its folder.
"$MOTION" train --config cfg.yaml --out runA > a.json
for f in config.yaml metrics.jsonl checkpoint.pt best.pt model.pt final_metrics.json; do
  [ -s "runA/$f" ] || fail "runA/$f missing"
done
[ "$(wc -l < runA/metrics.jsonl)" = 20 ] || fail "expected 20 metrics lines"
"$MOTION_PYTHON" - <<'PY' || fail "run A did not learn"
import json
import numpy as np
lines = [json.loads(l) for l in open("runA/metrics.jsonl")]
first, best = lines[0]["valid_loss"], min(l["valid_loss"] for l in lines)
# The reference: numpy's least-squares linear fit on the same (masked) training frames, scored
# by NMSE on the validation frames. It cannot model y2 = 0.3 x3 x4 (NMSE about 1 there), so a
# network that learned the nonlinear part beats it clearly; a still prediction scores 1.
x, y, m = np.load("train_x.npy"), np.load("train_y.npy"), np.load("train_mask.npy") > 0
vx, vy = np.load("valid_x.npy"), np.load("valid_y.npy")
w = np.linalg.lstsq(np.c_[x[m], np.ones(m.sum())], y[m], rcond=None)[0]
linear = float((((np.c_[vx, np.ones(len(vx))] @ w - vy) ** 2).mean(0) / vy.var(0)).mean())
print(f"valid NMSE epoch 1 {first:.4f}, best {best:.4f}, numpy linear least squares {linear:.4f}")
assert best < 0.8 * first
assert best < 0.5 * linear, (best, linear)
s = json.load(open("runA/final_metrics.json"))
assert s["train_items"] == 2700 and s["steps"] == 20 * (2700 // 32), s
PY

# Handshake: --stop-at-step N makes the run stop itself (SIGSTOP) right after step N; a stopped
# process stays stopped, so the signal below always lands at that step.
wait_stopped() {  # pid: true once the process is stopped, false if it ends first (or in 120 s)
  local state
  for _ in $(seq 1 1200); do
    state=$(awk '{print $3}' "/proc/$1/stat" 2> /dev/null) || return 1
    case $state in T) return 0 ;; Z|X) return 1 ;; esac
    sleep 0.1
  done
  return 1
}

# 2. SIGKILL at step 8 (the step-7 checkpoint exists); a restart needs --resume; then equal
# weights.
"$MOTION" train --config cfg.yaml --out runB --no-progress --stop-at-step 8 > /dev/null 2> b.log &
pid=$!
wait_stopped $pid || fail "run B did not stop at step 8: $(cat b.log)"
[ -f runB/checkpoint.pt ] || fail "no checkpoint at step 8"
kill -9 $pid
status=0; wait $pid || status=$?
[ $status = 137 ] || fail "run B was not killed by SIGKILL (status $status)"
[ ! -f runB/model.pt ] || fail "the killed run already had a final model"
status=0; "$MOTION" train --config cfg.yaml --out runB > /dev/null 2> b2.log || status=$?
[ $status = 2 ] && grep -q -- "--resume" b2.log || fail "restart without --resume: status $status"
"$MOTION" train --config cfg.yaml --out runB --resume > /dev/null 2> b3.log
grep -q "resumed" b3.log || fail "no resume message"
cmp runA/model.pt runB/model.pt || fail "SIGKILL + resume differs from the uninterrupted run"
cmp runA/metrics.jsonl runB/metrics.jsonl > /dev/null 2>&1 ||
  "$MOTION_PYTHON" -c "
import json, sys
a = [json.loads(l) for l in open('runA/metrics.jsonl')]
b = [json.loads(l) for l in open('runB/metrics.jsonl')]
assert len(a) == len(b), (len(a), len(b))
for x, y in zip(a, b):
    assert (x['epoch'], x['step'], x['train_loss'], x['valid_loss']) == \
           (y['epoch'], y['step'], y['train_loss'], y['valid_loss']), (x, y)
" || fail "metrics of the resumed run differ"

# 3. SIGINT: checkpoint saved, exit 130, no final metrics; resume ends equal as well.
# SIGINT at step 8 (delivered once the stopped run continues).
"$MOTION" train --config cfg.yaml --out runC --no-progress --stop-at-step 8 > c.json 2> c.log &
pid=$!
wait_stopped $pid || fail "run C did not stop at step 8: $(cat c.log)"
kill -INT $pid
kill -CONT $pid
status=0; wait $pid || status=$?
[ $status = 130 ] || fail "SIGINT exit status $status, expected 130"
grep -q "interrupted after step 8" c.log || fail "no interruption message at step 8: $(cat c.log)"
[ ! -f runC/final_metrics.json ] || fail "an interrupted run wrote final metrics"
"$MOTION" train --config cfg.yaml --out runC --resume > /dev/null 2>&1
cmp runA/model.pt runC/model.pt || fail "SIGINT + resume differs from the uninterrupted run"

# 4. --set overrides reach the resolved config; a changed config cannot resume a run.
"$MOTION" train --config cfg.yaml --out runD --set train.epochs=2 --set model.hidden=[16] \
  > /dev/null 2>&1
grep -q "epochs: 2" runD/config.yaml || fail "override not in config.yaml"
[ "$(wc -l < runD/metrics.jsonl)" = 2 ] || fail "override of train.epochs not applied"
status=0; "$MOTION" train --config cfg.yaml --out runD --resume --set train.epochs=3 \
  > /dev/null 2> d.log || status=$?
[ $status = 2 ] && grep -q "differs" d.log || fail "resume with another config: status $status"

# 5. Bad input: one error line naming the key or file, non-zero status, no run output.
expect_error() {  # expected-status pattern args...
  local want=$1 pattern=$2; shift 2
  local status=0
  "$MOTION" train "$@" > /dev/null 2> err.log || status=$?
  [ $status = "$want" ] || { cat err.log >&2; fail "status $status for: $*"; }
  grep -q -- "$pattern" err.log || { cat err.log >&2; fail "no '$pattern' for: $*"; }
}
expect_error 1 "train.epochz" --config cfg.yaml --out bad1 --set train.epochz=3
expect_error 1 "model.botleneck" --config cfg.yaml --out bad2 --set model.botleneck=3
sed 's/train_x.npy/missing.npy/' cfg.yaml > cfg_missing.yaml
expect_error 1 "missing.npy" --config cfg_missing.yaml --out bad3
sed 's/motion: train_y.npy/motion: short_y.npy/' cfg.yaml > cfg_short.yaml
expect_error 1 "short_y.npy" --config cfg_short.yaml --out bad4
expect_error 1 "do not fit the model" --config cfg.yaml --out bad5 --set model.feature_dim=9
expect_error 1 "learning_rate" --config cfg.yaml --out bad6 --set train.learning_rate=-1
[ ! -e bad1/model.pt ] && [ ! -e bad5/model.pt ] || fail "a failed run left a model"

# 6. Every stage on a small datagen corpus (uoe layout), split per subject: the recordings of
#    subject A train, those of B validate. Prosody features, cached between the runs.
"$MOTION" datagen --layout uoe --out corpus --subjects 2 --recordings 2 --minutes 0.2 --seed 4 \
  > /dev/null
cat > corpus_base.yaml <<'YAML'
data:
  corpus:
    layout: uoe
    root: corpus
    load: {features: {kind: prosody}, cache_dir: cache}
  split: {mode: listed, lists: {A: {train: [rec01, rec02]}, B: {valid: [rec01, rec02]}}}
train: {epochs: 3, batch_size: 64, learning_rate: 1.0e-3, seed: 2, progress: 0}
YAML
stage() {  # name model-yaml extra-data-yaml
  { echo "model: $2"; sed "s/^data:/data:$3/" corpus_base.yaml; } > "cfg_$1.yaml"
  "$MOTION" train --config "cfg_$1.yaml" --out "run_$1" > /dev/null 2> "$1.log" ||
    { cat "$1.log" >&2; fail "corpus stage $1"; }
  for f in config.yaml train.log metrics.jsonl checkpoint.pt model.pt final_metrics.json \
           motion_normalizer.json; do
    [ -s "run_$1/$f" ] || fail "run_$1/$f missing"
  done
}
stage fnn '{type: regressor, feature_dim: 3, context: 5, output_dim: 3, hidden: [32, 16]}' ''
# The FNN once more, validated on a held-out recording of the subject it trains on (A: rec01
# trains, rec02 validates), where falling validation loss is the right expectation.
sed 's/lists: {A: {train: \[rec01, rec02\]}, B: {valid: \[rec01, rec02\]}}/lists: {A: {train: [rec01], valid: [rec02]}}/' \
  cfg_fnn.yaml > cfg_fnn_held.yaml
grep -q "valid: \[rec02\]" cfg_fnn_held.yaml || fail "cfg_fnn_held.yaml: the split was not replaced"
"$MOTION" train --config cfg_fnn_held.yaml --out run_fnn_held > /dev/null 2> fnn_held.log ||
  { cat fnn_held.log >&2; fail "corpus stage fnn_held"; }
stage lstm '{type: regressor, feature_dim: 3, context: 2, output_dim: 3, hidden: [lstm16, 8], sequence_length: 50}' ''
stage cccae '{type: cccae, input_dim: 33, context: 5, hidden: [16], bottleneck: 4, target_context: 0}' ''
# No --threads: each network trains on its measured default (core/threads.h, printed by
# motion info), and says so.
grep -q "train: 1 intra-op thread(s), the measured default for a regressor" fnn.log run_fnn/train.log ||
  fail "the FNN run does not report its default threads"
grep -q "the measured default for a cccae" cccae.log run_cccae/train.log || fail "the CCCAE run does not report its default threads"
stage postfilter '{type: postfilter, window: 10, hop: 5, dim: 3, hidden: [32], bottleneck: 8}' \
  '\n  windows: {hop: 5, speaking_only: false}'
grep -q "$PWD/corpus" run_fnn/config.yaml || fail "corpus root not resolved in config.yaml"
grep -q "4 recordings of 2 subjects" run_fnn/train.log || fail "train.log lacks the corpus summary"
[ -s run_fnn/feature_normalizer.json ] || fail "no feature normaliser"
[ ! -e run_postfilter/feature_normalizer.json ] || fail "the post-filter normalised features"
"$MOTION_PYTHON" - <<'PY' || fail "corpus runs"
import json, math

def summary(name):
    return json.load(open(f"run_{name}/final_metrics.json"))
fnn, lstm, pf = summary("fnn"), summary("lstm"), summary("postfilter")
# Speaking frames only: fewer frame items than the 2 x 1200 training frames; the post-filter
# (speaking_only: false, hop 5) anchors every 5th frame.
assert 0 < fnn["train_items"] < 2400, fnn
assert 0 < pf["train_items"] <= 2 * 240, pf
# LSTM: chunks of 50 frames (24 per recording) holding at least one speaking frame.
assert 0 < lstm["train_items"] <= 48, lstm
for name in ("fnn", "fnn_held", "lstm", "cccae", "postfilter"):
    lines = [json.loads(l) for l in open(f"run_{name}/metrics.jsonl")]
    assert len(lines) == 3 and all("valid_loss" in l for l in lines), (name, lines)
    train = [l["train_loss"] for l in lines]
    valid = [l["valid_loss"] for l in lines]
    print(name, "train loss", " ".join(f"{v:.4f}" for v in train), "valid loss", " ".join(f"{v:.4f}" for v in valid))
    # Something was learned: finite losses, the training loss falls from the first epoch and so
    # does the validation loss. Subject B validates every network but fnn_held; the FNN on 3
    # prosody dimensions fits subject A and rises on B (1.39, 1.59, 1.72 when this check was
    # written), so for it the falling validation loss is required of fnn_held, the same network
    # validated on A's held-out recording (2.20, 2.03, 1.92).
    assert all(math.isfinite(v) for v in train + valid), (name, train, valid)
    assert train[-1] < train[0], (name, "training loss did not fall", train)
    if name != "fnn":
        assert valid[-1] < valid[0], (name, "validation loss did not fall", valid)
n = json.load(open("run_fnn/motion_normalizer.json"))
assert len(n["mean"]) == 3 and len(n["std"]) == 3, n
PY
expect_error 1 "data.corpus.layout" --config cfg_fnn.yaml --out bad7 --set data.corpus.layout=xyz
expect_error 1 "nope" --config cfg_fnn.yaml --out bad8 --set data.split.lists.A.train=[nope]
# 7. Chapter 5 from configs: a double DCCCAE run on a tiny Trinity-style corpus (125 ms waveform
#    frames at 20 fps), then the frame-to-sequence regressor on its wave embeddings
#    (data.embedding_run), its decoder seeded from the double DCCCAE's motion decoder. The CCA
#    terms are off here (alpha 0): with 3 × 500 wave values per item a CCA batch would need
#    more than 1500 rows, far beyond this corpus; the embedding plumbing does not depend on them.
"$MOTION" datagen --layout trinity --out tcorpus --subjects 1 --recordings 3 --minutes 0.15 \
  --seed 5 > /dev/null
cat > trinity_base.yaml <<'YAML'
data:
  corpus:
    layout: trinity
    root: tcorpus
    load: {features: {kind: wave, wave: {window_ms: 125}}, cache_dir: tcache}
  split: {mode: listed, lists: {trinity: {train: [Recording_001, Recording_002], valid: [Recording_003]}}}
train: {epochs: 2, batch_size: 64, learning_rate: 1.0e-3, seed: 3, progress: 0}
YAML
{ echo "model: {type: double_dcccae, wave_frame_dim: 500, wave_context: 1, wave_hidden: [32], wave_embedding: 8, motion_dim: 45, motion_frames: 10, motion_hidden: [32], motion_embedding: 6, alpha_wave: 0, alpha_motion: 0}"
  cat trinity_base.yaml; } > cfg_dd.yaml
"$MOTION" train --config cfg_dd.yaml --out run_dd > /dev/null 2> dd.log ||
  { cat dd.log >&2; fail "double DCCCAE run"; }
F2S="model: {type: frame_to_sequence, wave_embedding: 8, hidden: [16], motion_embedding: 6, decoder_hidden: [32], motion_dim: 45, motion_frames: 10}"
{ echo "$F2S"; sed 's/^data:/data:\n  embedding_run: run_dd/' trinity_base.yaml; } > cfg_f2s.yaml
"$MOTION" train --config cfg_f2s.yaml --out run_f2s > /dev/null 2> f2s.log ||
  { cat f2s.log >&2; fail "frame-to-sequence run on wave embeddings"; }
grep -q "motion decoder seeded from $PWD/run_dd" run_f2s/train.log || fail "decoder not seeded"
grep -q "embedding_run: $PWD/run_dd" run_f2s/config.yaml || fail "embedding_run not resolved"
"$MOTION_PYTHON" - <<'PY' || fail "frame-to-sequence run"
import json
# The features it trained on are the 8-dim wave embeddings, not the 500-sample frames.
n = json.load(open("run_f2s/feature_normalizer.json"))
assert len(n["mean"]) == 8, len(n["mean"])
m = json.load(open("run_f2s/final_metrics.json"))
assert m["model"] == "frame_to_sequence" and m["train_items"] > 0, m
lines = [json.loads(l) for l in open("run_f2s/metrics.jsonl")]
assert len(lines) == 2 and all(l["valid_loss"] == l["valid_loss"] for l in lines), lines
print("frame_to_sequence on wave embeddings: valid loss",
      " ".join(f"{l['valid_loss']:.4f}" for l in lines))
PY
expect_error 1 "is a regressor run, not an embedding run" --config cfg_f2s.yaml --out bad9 \
  --set data.embedding_run="$PWD/run_fnn"
expect_error 1 "is not a finished training run" --config cfg_f2s.yaml --out bad10 \
  --set data.embedding_run="$PWD/tcorpus"
expect_error 1 "data.embedding_run" --config cfg_f2s.yaml --out bad11 \
  --set model.decoder_hidden=[16]
[ ! -e bad9/model.pt ] && [ ! -e bad11/model.pt ] || fail "a failed embedding run left a model"
finish "train CLI: ok"
