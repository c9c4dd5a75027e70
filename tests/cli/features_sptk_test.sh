#!/usr/bin/env bash
# `motion features --kind mfcc` against SPTK 3.9 run live (docs/fidelity.md item 4): with the
# defaults the front end is the thesis's 4 kHz (§3.4) and matches SPTK at 4 kHz
#   sox -D IN -r 4000 | x2x +sf | frame -l 100 -p 40 | mfcc -l 100 -s 4 -m 12 -n 20 -E
# and with --set mfcc.sample_rate=16000 it matches SPTK at 16 kHz (frame -l 400 -p 160,
# mfcc -s 16). Score: for each of c1..c12 the largest |Pearson r| over lags -2..2 frames,
# averaged (>= 0.95 each way, and below 0.95 for 16 kHz features against SPTK at 4 kHz); the
# lag-0 mean is printed beside it.
set -euo pipefail
: "${MOTION:?}" "${MOTION_SOURCE_DIR:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"
need sptk command -v sptk
need sox command -v sox
IN="$MOTION_SOURCE_DIR/tests/fixtures/audio/speech16k.wav"   # espeak-ng speech (make_references.sh)

pcm() { sox -D "$1" -r "$2" -t raw -e signed -b 16 -c 1 - | sptk x2x +sf; }  # -D: no dither (deterministic)
pcm "$IN" 4000 | sptk frame -l 100 -p 40 | sptk mfcc -l 100 -s 4 -m 12 -n 20 -E > sptk4k.f32
pcm "$IN" 16000 | sptk frame -l 400 -p 160 | sptk mfcc -l 400 -s 16 -m 12 -n 20 -E > sptk16k.f32
"$MOTION" -q features --audio "$IN" --kind mfcc --out ours_default.npy
"$MOTION" -q features --audio "$IN" --kind mfcc --set mfcc.sample_rate=16000 --out ours16k.npy

"$MOTION_PYTHON" - <<'PY'
import numpy as np
def score(ours, ref):
    n = min(len(ours), len(ref))
    a, b = ours[:n, :12], ref[:n, :12]           # c1..c12 (SPTK -E order: c1..c12, energy)
    best, lag0 = [], []
    for k in range(12):
        rs = []
        for lag in range(-2, 3):
            x = a[max(0, lag):n + min(0, lag), k]
            y = b[max(0, -lag):n - max(0, lag), k]
            rs.append(abs(np.corrcoef(x, y)[0, 1]))
        best.append(max(rs)); lag0.append(rs[2])
    return float(np.mean(best)), float(np.mean(lag0))
s4 = np.fromfile("sptk4k.f32", dtype="<f4").reshape(-1, 13)
s16 = np.fromfile("sptk16k.f32", dtype="<f4").reshape(-1, 13)
d = np.load("ours_default.npy"); h = np.load("ours16k.npy")
assert d.shape[1] == 39 and h.shape[1] == 39, (d.shape, h.shape)
r4, r4_0 = score(d, s4)
r16, r16_0 = score(h, s16)
x, x0 = score(h, s4)
print(f"default vs SPTK 4 kHz: {r4:.3f} (lag 0: {r4_0:.3f}); 16 kHz option vs SPTK 16 kHz: "
      f"{r16:.3f} (lag 0: {r16_0:.3f}); 16 kHz features vs SPTK 4 kHz: {x:.3f}")
assert r4 >= 0.95, r4
assert r16 >= 0.95, r16
# The check tells the rates apart: features computed at 16 kHz (the earlier default) fail it
# against SPTK at 4 kHz (the issue measured 0.56).
assert x < 0.95, ("16 kHz features pass the 4 kHz check", x)
PY
echo "features vs SPTK: ok"
