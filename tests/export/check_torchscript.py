#!/usr/bin/env python3
"""Loads a libmotion model with PyTorch's torch.jit.load and compares its output with the C++ one.

usage: check_torchscript.py MODEL.pt WAVE.npy EXPECT.npy [TOL]

Exit 0 when the outputs agree to TOL (1e-5), 1 when they do not, 3 (with a message) when
numpy or torch is not importable (the caller fails, or skips with MOTION_ALLOW_SKIP=1).
"""
import json
import sys
import zipfile

try:
    import numpy as np
    import torch
except ImportError as e:  # pragma: no cover - depends on the machine
    print("python3-torch is not available (%s)" % e)
    sys.exit(3)


def main():
    model_path, wave_path, expect_path = sys.argv[1:4]
    tol = float(sys.argv[4]) if len(sys.argv) > 4 else 1e-5
    # meta.json before the module: an int8 file (format_version 2) is loaded with the quantized
    # engine it names selected, since its weights are re-packed for the current engine on load.
    with zipfile.ZipFile(model_path) as z:
        name = [n for n in z.namelist() if n.endswith("/extra/meta.json")][0]
        meta = json.loads(z.read(name))
    engine = meta.get("quantization", {}).get("engine")
    if engine is not None:
        torch.backends.quantized.engine = engine
    m = torch.jit.load(model_path)
    for key in ("sample_rate", "fps", "channels", "representation", "libmotion", "format_version"):
        assert key in meta, "meta.json lacks %s" % key
    wave = torch.from_numpy(np.load(wave_path).astype(np.float32))
    expect = np.load(expect_path)
    with torch.no_grad():
        got = m(wave).numpy()
    assert got.shape == expect.shape, "shape %s, expected %s" % (got.shape, expect.shape)
    assert got.shape[1] == len(meta["channels"]), "channels do not match the output"
    diff = float(np.abs(got.astype(np.float64) - expect).max())
    print("torch %s: %s, engine %s, output %s, max |python - C++| = %.3g"
          % (torch.__version__, model_path, torch.backends.quantized.engine if engine else "-", got.shape, diff))
    if not diff <= tol:
        print("FAIL: difference above %g" % tol)
        return 1
    # The streaming entry points are there and callable from Python too.
    for i, stage in enumerate(meta["stages"]):
        sub = getattr(m, "stage%d" % i)
        if stage["kind"] == "network" and stage["stateful"]:
            state = sub.initial_state()
            assert len(state) % 2 == 0 and len(state) > 0
    return 0


if __name__ == "__main__":
    sys.exit(main())
