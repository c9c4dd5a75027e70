#!/usr/bin/env bash
# Installs the built libmotion into a private prefix, builds examples/own_trainer against it
# with find_package(libmotion), runs it, then runs the TorchScript file it wrote with the
# installed `motion synth` and checks that the file reproduces the trainer's own prediction.
set -euo pipefail
work=$2
here=$(cd "$(dirname "$0")" && pwd)
bash "$here/../../tests/consumer/install_and_build.sh" "$here" "$1" "$work"
"$work/build/own_trainer" "$work/out" | tee "$work/out.txt"
grep -Eq '^test NMSE [0-9.e+-]+, local CCA -?[0-9.e+-]+$' "$work/out.txt" || { echo "FAIL: no metrics line" >&2; exit 1; }
audio=$(sed -n 's/^audio //p' "$work/out.txt")
[ -f "$audio" ] || { echo "FAIL: no held-out audio named" >&2; exit 1; }
channel=$(sed -n 's/^channel //p' "$work/out.txt")
[ -n "$channel" ] || { echo "FAIL: no audio channel named" >&2; exit 1; }
"$work/prefix/bin/motion" synth --model "$work/out/conv_head.pt" --audio "$audio" --channel "$channel" \
  --out "$work/synth.csv"
"${MOTION_PYTHON:-python3}" - "$work/synth.csv" "$work/out/test_prediction.csv" <<'PY'
import sys
import numpy as np
def channels(path):  # the rx, ry, rz columns by name (motion synth writes a time column first)
    with open(path) as f:
        names = f.readline().strip().split(",")
    data = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    return data[:, [names.index(c) for c in ("rx", "ry", "rz")]]
synth = channels(sys.argv[1])
pred = channels(sys.argv[2])
assert synth.shape[1] == 3 and pred.shape[1] == 3, (synth.shape, pred.shape)
n = min(len(synth), len(pred))
assert n > 100 and abs(len(synth) - len(pred)) <= 2, (len(synth), len(pred))
diff = np.abs(synth[:n] - pred[:n]).max()
print("exported model vs the trainer's prediction: max |diff| %.2e rad over %d frames" % (diff, n))
assert diff < 1e-3, diff
PY
echo "own_trainer: ok"
