#!/usr/bin/env bash
# FGD, diversity, beat alignment and GENEA's kinematics (docs/metrics.md) against independent
# numpy/scipy implementations written out here: the Fréchet distance against
# scipy.linalg.sqrtm (1e-6 relative; near-singular covariances included), raw and learned FGD,
# spectral-flux onsets and kinematic beats on hand-built signals, and GENEA 2020's formulas on
# a real BVH take (tests/fixtures/motion/pymo_walk_120fps.bvh).
set -euo pipefail
: "${MOTION:?}" "${MOTION_PYTHON:?}" "${MOTION_SOURCE_DIR:?}" "${MOTION_SCRATCH:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need scipy "$MOTION_PYTHON" -c "import numpy, scipy.linalg, scipy.signal, scipy.ndimage"

cat > ref_fd.py <<'PY'
import numpy as np
from scipy import linalg
def frechet(a, b):
    """FID/FGD reference: ‖μ1 − μ2‖² + tr(Σ1 + Σ2 − 2 sqrtm(Σ1 Σ2)), covariances as np.cov."""
    m1, m2 = a.mean(0), b.mean(0)
    s1, s2 = np.atleast_2d(np.cov(a, rowvar=False)), np.atleast_2d(np.cov(b, rowvar=False))
    covmean = linalg.sqrtm(s1.dot(s2))
    covmean = np.real(covmean)
    return float(((m1 - m2) ** 2).sum() + np.trace(s1) + np.trace(s2) - 2 * np.trace(covmean))
def diversity(x):
    from scipy.spatial.distance import pdist
    return float(pdist(x).mean())
def chunks(x, length, hop):
    n = (len(x) - length) // hop + 1
    return np.stack([x[i * hop:i * hop + length].reshape(-1) for i in range(n)])
PY

# 1. Fréchet distance of feature tables against scipy.linalg.sqrtm.
"$MOTION_PYTHON" - <<'PY'
import numpy as np
rng = np.random.default_rng(7)
# Well-conditioned, different covariances.
np.save("a1.npy", rng.standard_normal((400, 12)) @ rng.standard_normal((12, 12)))
np.save("b1.npy", rng.standard_normal((300, 12)) @ rng.standard_normal((12, 12)) + 0.5)
# Near-singular: one direction with variance ~1e-10 of the others, in a rotated basis.
q = np.linalg.qr(rng.standard_normal((10, 10)))[0]
scale = np.array([1, 2, 3, 1, 0.5, 1, 2, 1, 1, 1e-5])
np.save("a2.npy", (rng.standard_normal((500, 10)) * scale) @ q.T)
np.save("b2.npy", (rng.standard_normal((500, 10)) * scale[::-1] * 1.3) @ q.T + 0.1)
# Nearly rank-deficient: 45 items in 40 dims.
np.save("a3.npy", rng.standard_normal((45, 40)))
np.save("b3.npy", rng.standard_normal((45, 40)) * 1.5 + 0.2)
PY
for k in 1 2 3; do
  "$MOTION" fgd --features --ref a$k.npy --pred b$k.npy > fd$k.json
done
"$MOTION_PYTHON" - <<'PY'
import json, numpy as np
from ref_fd import frechet, diversity
for k in (1, 2, 3):
    a, b = np.load(f"a{k}.npy"), np.load(f"b{k}.npy")
    j = json.load(open(f"fd{k}.json"))
    want = frechet(a, b)
    assert abs(j["fgd"] - want) <= 1e-6 * abs(want), (k, j["fgd"], want)
    assert abs(j["diversity_ref"] - diversity(a)) <= 1e-9 * diversity(a), k
    assert abs(j["diversity_pred"] - diversity(b)) <= 1e-9 * diversity(b), k
    assert j["ref_items"] == len(a) and j["feature_dims"] == a.shape[1]
    print(f"case {k}: FD {j['fgd']:.9g} (scipy {want:.9g})")
PY

# 2. Raw FGD of motion streams: chunks of 30/60 frames, against the same reference.
"$MOTION_PYTHON" - <<'PY'
import numpy as np
rng = np.random.default_rng(1)
T, D = 900, 4
t = np.arange(T) / 20.0
ref = np.stack([np.sin(2 * np.pi * f * t + p) for f, p in [(0.5, 0), (0.8, 1), (1.3, 2), (0.3, 0.5)]], 1)
ref += 0.05 * rng.standard_normal((T, D))
pred = 0.7 * ref + 0.1 * rng.standard_normal((T, D))
hdr = "time," + ",".join(f"c{i}" for i in range(D))
for name, x in (("ref", ref), ("pred", pred)):
    np.savetxt(f"{name}.csv", np.column_stack([t, x]), delimiter=",", header=hdr, comments="", fmt="%.17g")
PY
"$MOTION" fgd --ref ref.csv --pred pred.csv --chunk 30 > raw30.json
"$MOTION" fgd --ref ref.csv --pred pred.csv --chunk 60 --hop 20 > raw60.json
"$MOTION" eval --ref ref.csv --pred pred.csv --fgd-raw --fgd-chunk 30 > eval_raw.json
"$MOTION_PYTHON" - <<'PY'
import json, numpy as np
from ref_fd import frechet, diversity, chunks
ref = np.loadtxt("ref.csv", delimiter=",", skiprows=1)[:, 1:]
pred = np.loadtxt("pred.csv", delimiter=",", skiprows=1)[:, 1:]
for f, L, h in (("raw30.json", 30, 15), ("raw60.json", 60, 20)):
    j = json.load(open(f))
    a, b = chunks(ref, L, h), chunks(pred, L, h)
    want = frechet(a, b)
    assert j["space"] == "raw" and j["chunk_frames"] == L and j["hop"] == h, j
    assert j["ref_items"] == len(a), (j["ref_items"], len(a))
    assert abs(j["fgd"] - want) <= 1e-6 * want, (f, j["fgd"], want)
    assert abs(j["diversity_pred"] - diversity(b)) <= 1e-9 * diversity(b)
e = json.load(open("eval_raw.json"))["fgd_raw"]
assert e["fgd"] == json.load(open("raw30.json"))["fgd"], e
assert e["chunk_frames"] == 30 and e["hop"] == 15
PY

# 3. Learned FGD: train the chunk autoencoder of models/fgd_ae.yaml on motion alone, then
#    the distance of its features (saved by --save-features) against scipy.
cat > fgd_train.yaml <<YAML
model: $MOTION_SOURCE_DIR/models/fgd_ae.yaml
data:
  train: [{motion: ref.npy}]
  valid: [{motion: pred.npy}]
train:
  epochs: 3
  batch_size: 32
  deterministic: true
  seed: 1
YAML
"$MOTION_PYTHON" -c "
import numpy as np
np.save('ref.npy', np.loadtxt('ref.csv', delimiter=',', skiprows=1)[:, 1:])
np.save('pred.npy', np.loadtxt('pred.csv', delimiter=',', skiprows=1)[:, 1:])"
"$MOTION" train --config fgd_train.yaml --out fgdrun --set model.dim=4 --set model.hidden=[32] \
  --set model.bottleneck=6 --no-progress > train.json
"$MOTION" fgd --ref ref.csv --pred pred.csv --model fgdrun --save-features feats > learned.json
"$MOTION" eval --ref ref.csv --pred pred.csv --fgd-model fgdrun > eval_learned.json
"$MOTION" train --config fgd_train.yaml --out fgdrun60 --set model.dim=4 --set model.window=60 \
  --set model.hidden=[32] --set model.bottleneck=6 --no-progress > train60.json
"$MOTION" fgd --ref ref.csv --pred pred.csv --model fgdrun60 > learned60.json
"$MOTION_PYTHON" - <<'PY'
import json, numpy as np
from ref_fd import frechet
j = json.load(open("learned.json"))
a, b = np.load("feats/ref_features.npy"), np.load("feats/pred_features.npy")
assert j["space"] == "learned" and j["chunk_frames"] == 30 and a.shape == (59, 6), (j, a.shape)
want = frechet(a, b)
assert abs(j["fgd"] - want) <= 1e-6 * want, (j["fgd"], want)
e = json.load(open("eval_learned.json"))["fgd"]
assert e["fgd"] == j["fgd"] and e["feature_dims"] == 6, e
j60 = json.load(open("learned60.json"))
assert j60["chunk_frames"] == 60 and j60["hop"] == 30 and j60["ref_items"] == 29, j60
print(f"learned FGD {j['fgd']:.6g}, 60-frame chunks {j60['fgd']:.6g}")
PY

# 4. Beat alignment on hand-built signals: noise bursts in near-silence, motion that slows down
#    at chosen frames; onsets (spectral flux, Dixon 2006) and kinematic beats recomputed here.
"$MOTION_PYTHON" - <<'PY'
import numpy as np, wave
rng = np.random.default_rng(4)
sr, dur = 16000, 6.0
x = 1e-4 * rng.standard_normal(int(sr * dur))
for t0 in (0.6, 1.45, 2.3, 3.1, 4.05, 5.2):
    s = int(t0 * sr)
    x[s:s + 160] += 0.3 * rng.standard_normal(160)
pcm = np.clip(np.round(x * 32767), -32768, 32767).astype("<i2")
with wave.open("clicks.wav", "wb") as w:
    w.setnchannels(1); w.setsampwidth(2); w.setframerate(sr); w.writeframes(pcm.tobytes())
fps, T = 20, 120
steps = np.ones(T - 1)
for f in (12, 29, 46, 62, 81, 104):  # slow-downs near the bursts (not exactly on them)
    steps[f] = 0.25  # exact in float64: no rounding-size minima
pos = np.concatenate([[0], np.cumsum(steps)])
ref = np.zeros((T, 6)); ref[:, 0] = pos; ref[:, 4] = 0.5 * pos
pred = np.zeros((T, 6)); pred[:, 1] = np.cumsum(np.concatenate([[0], 1 + 0.3 * np.sin(np.arange(T - 1) * 0.9)]))
t = np.arange(T) / fps
hdr = "time," + ",".join(f"c{i}" for i in range(6))
np.savetxt("bref.csv", np.column_stack([t, ref]), delimiter=",", header=hdr, comments="", fmt="%.17g")
np.savetxt("bpred.csv", np.column_stack([t, pred]), delimiter=",", header=hdr, comments="", fmt="%.17g")
PY
"$MOTION" eval --ref bref.csv --pred bpred.csv --audio clicks.wav --beat-sigma 0.1 > beat.json
"$MOTION" eval --ref bref.csv --pred bpred.csv --audio clicks.wav --beat-sigma 0.05 --beat-direction onset > beat_onset.json
"$MOTION_PYTHON" - <<'PY'
import json, wave, numpy as np
from scipy.signal import argrelextrema
with wave.open("clicks.wav") as w:
    sr = w.getframerate()
    x = np.frombuffer(w.readframes(w.getnframes()), "<i2") / 32768.0
# Spectral flux onsets as docs/metrics.md defines them.
W, H = round(46.4e-3 * sr), round(10e-3 * sr)
n = len(x)
frames = 1 if n <= W else 1 + -(-(n - W) // H)
x = np.concatenate([x, np.zeros((frames - 1) * H + W - n)])
hann = 0.5 - 0.5 * np.cos(2 * np.pi * np.arange(W) / W)
mag = np.abs(np.fft.rfft(np.stack([x[i * H:i * H + W] * hann for i in range(frames)]), axis=1))
flux = np.concatenate([[0], np.maximum(mag[1:] - mag[:-1], 0).sum(1)])
flux = (flux - flux.mean()) / flux.std()
w, m, delta = 3, 3, 0.5
onsets = []
for i in range(1, frames):
    lo, hi = max(0, i - w), min(frames - 1, i + w)
    if flux[i] > flux[i - 1] and flux[i] == flux[lo:hi + 1].max() and flux[i] >= flux[max(0, i - m * w):hi + 1].mean() + delta:
        onsets.append((i * H + W / 2) / sr)
onsets = np.array(onsets)
assert len(onsets) == 6, onsets
def beats(path, fps=20):
    y = np.loadtxt(path, delimiter=",", skiprows=1)[:, 1:]
    v = np.linalg.norm((np.diff(y, axis=0) * fps).reshape(len(y) - 1, -1, 3), axis=2).mean(1)
    return (argrelextrema(v, np.less)[0] + 0.5) / fps
def ba(fr, to, sigma):
    if len(fr) == 0: return None
    return float(np.mean([np.exp(-np.min((to - t) ** 2) / (2 * sigma ** 2)) for t in fr]))
br, bp = beats("bref.csv"), beats("bpred.csv")
j = json.load(open("beat.json"))["beat_alignment"]
assert j["onsets"] == len(onsets) and j["motion_beats_ref"] == len(br) == 6 and j["motion_beats_pred"] == len(bp), j
for got, want in ((j["ref"], ba(br, onsets, 0.1)), (j["pred"], ba(bp, onsets, 0.1))):
    assert abs(got - want) <= 1e-9, (got, want)
assert j["ref"] > j["pred"], j  # the reference slows down at the bursts
k = json.load(open("beat_onset.json"))["beat_alignment"]
for got, want in ((k["ref"], ba(onsets, br, 0.05)), (k["pred"], ba(onsets, bp, 0.05))):
    assert abs(got - want) <= 1e-9, (got, want)
print("beat alignment ref %.4f pred %.4f (onsets %s)" % (j["ref"], j["pred"], np.round(onsets, 3)))
PY

# 5. GENEA 2020's kinematics on a real take: positions of the BVH at 20 fps, a prediction
#    made from them, and the formulas of genea_numerical_evaluations written out.
BVH="$MOTION_SOURCE_DIR/tests/fixtures/motion/pymo_walk_120fps.bvh"
"$MOTION" bvh positions "$BVH" --fps 20 --out walk20.csv
"$MOTION_PYTHON" - <<'PY'
import numpy as np
from scipy.ndimage import gaussian_filter1d
d = np.loadtxt("walk20.csv", delimiter=",", skiprows=1)
hdr = open("walk20.csv").readline().strip()
# Hip-centric, as GENEA's baselines: subtract the root's position from every joint.
root = d[:, 0:3].copy()
d = d - np.tile(root, d.shape[1] // 3)
np.savetxt("walk_ref.csv", d, delimiter=",", header=hdr, comments="", fmt="%.17g")
np.savetxt("walk_pred.csv", gaussian_filter1d(d, 2.0, axis=0), delimiter=",", header=hdr, comments="", fmt="%.17g")
PY
"$MOTION" eval --ref walk_ref.csv --pred walk_pred.csv --fps 20 --positions --genea --genea-bin-width 0.25 \
  --genea-range 5 > genea.json
"$MOTION_PYTHON" - <<'PY'
import json, numpy as np
ref = np.loadtxt("walk_ref.csv", delimiter=",", skiprows=1)
pred = np.loadtxt("walk_pred.csv", delimiter=",", skiprows=1)
# genea_numerical_evaluations, calk_jerk_or_acceleration.py and hellinger_distance.py.
def per_joint_norms(d, n, dim=3):
    x = np.diff(d, n=n, axis=0)
    out = np.zeros((x.shape[0], x.shape[1] // dim))
    for i in range(x.shape[0]):
        for j in range(x.shape[1] // dim):
            out[i, j] = np.linalg.norm(x[i, j * dim:j * dim + dim])
    return out
def compute_acceleration(d, fps=20): return np.mean(per_joint_norms(d, 2), axis=0) * fps ** 2
def compute_jerks(d, fps=20): return np.mean(per_joint_norms(d, 3), axis=0) * fps ** 3
def compute_speed(d): return per_joint_norms(d, 1)
def normalize(h): return h / np.sum(h)
def hellinger(h1, h2): return np.sqrt(1.0 - np.sum(np.sqrt(normalize(h1) * normalize(h2))))
width, rng_ = 0.25, 5
bins = np.arange(0, rng_ + width, width)
hr, _ = np.histogram(compute_speed(ref), bins=bins)
hp, _ = np.histogram(compute_speed(pred), bins=bins)
g = json.load(open("genea.json"))["genea"]
assert np.allclose(g["acceleration_per_joint_ref"], compute_acceleration(ref), rtol=1e-9, atol=1e-9)
assert np.allclose(g["jerk_per_joint_pred"], compute_jerks(pred), rtol=1e-9, atol=1e-6)
assert abs(g["acceleration_ref"] - np.mean(compute_acceleration(ref))) <= 1e-9 * g["acceleration_ref"]
assert abs(g["jerk_pred"] - np.mean(compute_jerks(pred))) <= 1e-9 * g["jerk_pred"]
assert np.allclose(g["speed_bin_edges"], bins, rtol=0, atol=0), (len(g["speed_bin_edges"]), len(bins))
assert g["speed_counts_ref"] == hr.tolist() and g["speed_counts_pred"] == hp.tolist()
assert g["speed_beyond_ref"] == int((compute_speed(ref) > bins[-1]).sum())
h = hellinger(hr, hp)
assert abs(g["hellinger_speed"] - h) <= 1e-12, (g["hellinger_speed"], h)
assert 0.01 < h < 1, h
print("GENEA: AA ref %.2f pred %.2f, AJ ref %.1f pred %.1f, Hellinger(speed) %.4f, beyond %d" % (
    g["acceleration_ref"], g["acceleration_pred"], g["jerk_ref"], g["jerk_pred"], h, g["speed_beyond_ref"]))
PY

# 6. Errors: one clear line, non-zero exit.
expect_error() {  # expect_error PATTERN CMD...
  local pat=$1; shift
  if "$@" > out.txt 2> err.txt; then fail "expected failure: $*"; fi
  grep -q -- "$pat" err.txt || { cat err.txt >&2; fail "no '$pat' in the error of: $*"; }
}
expect_error "not a finished training run" "$MOTION" fgd --ref ref.csv --pred pred.csv --model nowhere
expect_error "trained on 4" "$MOTION" fgd --ref bref.csv --pred bpred.csv --model fgdrun
expect_error "FGD needs at least 2" "$MOTION" fgd --ref ref.csv --pred pred.csv --chunk 900
expect_error "at least 2 chunks" "$MOTION" eval --ref ref.csv --pred pred.csv --fgd-raw --fgd-chunk 900
expect_error "nosuch.wav" "$MOTION" eval --ref bref.csv --pred bpred.csv --audio nosuch.wav
expect_error "beyond the histogram range" "$MOTION" eval --ref bref.csv --pred bref.csv \
  --genea --genea-range 0.01 --genea-bin-width 0.005
expect_error "bin_width" "$MOTION" eval --ref ref.csv --pred pred.csv --genea --genea-bin-width 0 --joint-dims 1
finish "OK"
