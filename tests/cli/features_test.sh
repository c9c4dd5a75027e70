#!/usr/bin/env bash
# `motion features` end to end: every kind on a 3-channel WAV, CSV header and NPY shape, frame
# counts, the f0 column, and the errors for bad input.
set -euo pipefail
: "${MOTION:?}"
. "$MOTION_SOURCE_DIR/tests/cli/common.sh"
enter_scratch
need numpy "$MOTION_PYTHON" -c "import numpy"

# 2.5 s, 44.1 kHz, 3 channels: a 150 Hz harmonic tone, noise, silence (sox).
sox -n -r 44100 -b 16 tone.wav synth 2.5 sawtooth 150 vol 0.3
sox -n -r 44100 -b 16 noise.wav synth 2.5 whitenoise vol 0.1
sox -n -r 44100 -b 16 quiet.wav trim 0 2.5
sox -M tone.wav noise.wav quiet.wav rec.wav

for kind in wave mfcc fbank prosody; do
  "$MOTION" -q features --audio rec.wav --kind "$kind" --channel 0 --out "$kind.csv"
  "$MOTION" -q features --audio rec.wav --kind "$kind" --channel 0 --fps 20 --out "$kind.npy"
done
"$MOTION_PYTHON" - <<'PY'
import csv, numpy as np
dims = {"wave": (100, 500), "mfcc": (39, 39), "fbank": (40, 40), "prosody": (3, 3)}
for kind, (d100, d20) in dims.items():
    with open(kind + ".csv") as f:
        rows = list(csv.reader(f))
    header, body = rows[0], np.array(rows[1:], dtype=float)
    assert body.shape == (250, d100), (kind, body.shape)     # 2.5 s at 100 fps
    assert len(header) == d100, (kind, header[:5])
    n = np.load(kind + ".npy")
    assert n.shape[0] == 50, (kind, n.shape)                  # 2.5 s at 20 fps
    if kind != "wave":
        assert n.shape[1] == d20, (kind, n.shape)
with open("prosody.csv") as f:
    rows = list(csv.reader(f))
assert rows[0] == ["f0", "voicing", "log_energy"], rows[0]
f0 = np.array([float(r[0]) for r in rows[1:]])
assert abs(np.median(f0[20:230]) - 150) < 3, np.median(f0[20:230])
with open("mfcc.csv") as f:
    h = next(csv.reader(f))
assert h[0] == "c1" and h[12] == "energy" and h[13] == "d_c1", h[:14]
PY

# Noise and silence channels are unvoiced.
"$MOTION" -q features --audio rec.wav --kind prosody --channel 1 --out p1.csv
"$MOTION" -q features --audio rec.wav --kind prosody --channel 2 --out p2.csv --vad
"$MOTION_PYTHON" - <<'PY'
import numpy as np
for name in ["p1.csv", "p2.csv"]:
    a = np.loadtxt(name, delimiter=",", skiprows=1)
    assert (a[:, 0] == 0).all(), name
b = np.genfromtxt("p2.csv", delimiter=",", names=True)
assert "vad" in b.dtype.names and (b["vad"] == 0).all()
PY

# Config file and overrides: chapter-5 MFCC (26 bands, 100 ms) at 20 fps.
printf 'features:\n  fps: 20\n  mfcc:\n    mel_bands: 26\n    window_ms: 100\n' > ch5.yaml
"$MOTION" -q features --audio rec.wav --kind mfcc --config ch5.yaml --set mfcc.deltas=false --out ch5.npy
"$MOTION_PYTHON" -c "import numpy as np; a=np.load('ch5.npy'); assert a.shape==(50,13), a.shape"

set +e
expect() {  # expect STATUS PATTERN -- command...
  local want=$1 pat=$2; shift 3
  "$@" >out.txt 2>err.txt; local rc=$?
  [ $rc -eq "$want" ] || fail "$* exited $rc, expected $want: $(cat err.txt)"
  grep -q -- "$pat" err.txt || fail "$*: error does not mention '$pat': $(cat err.txt)"
}
expect 1 missing.wav -- "$MOTION" features --audio missing.wav --kind mfcc --out x.csv
printf 'not a wav' > bad.wav
expect 1 bad.wav -- "$MOTION" features --audio bad.wav --kind mfcc --out x.csv
expect 2 "unknown feature kind" -- "$MOTION" features --audio rec.wav --kind mfc --out x.csv
expect 2 "channel" -- "$MOTION" features --audio rec.wav --kind mfcc --channel 3 --out x.csv
expect 2 ".csv or .npy" -- "$MOTION" features --audio rec.wav --kind mfcc --out x.txt
expect 1 "mfcc.mel_band" -- "$MOTION" features --audio rec.wav --kind mfcc --set mfcc.mel_band=3 --out x.csv
expect 1 "nodir" -- "$MOTION" features --audio rec.wav --kind mfcc --out nodir/x.csv
[ ! -e x.csv ] || fail "a failed run left x.csv behind"
finish "features CLI: ok"
