#!/usr/bin/env python3
"""Python counterpart of bench_export: the same exported files in PyTorch (torch.jit.load).

usage: export_bench.py MODEL.pt [MODEL.pt ...]  (written by bench_export into the temp folder)
       export_bench.py --hour MODEL.pt
Per file: load time, batch forward over 60 s of audio (wall and CPU real-time factor), and
the process's peak resident memory. Single-threaded. --hour: one hour of audio in 10 s blocks
(the blocks BM_SynthHour's synthesize() runs; the model's forward on each block), CPU and wall
seconds, peak memory: the Python twin of BM_SynthHour. int8 files (format_version 2) are
loaded with the quantized engine their meta.json names selected.
"""
import resource
import sys
import time

import numpy as np
import torch

from torchscript_model import load  # bench/torchscript_model.py

torch.set_num_threads(1)  # and OPENBLAS_NUM_THREADS=1 from export_bench.sh


def signal(seconds):
    t = np.arange(int(seconds * 4000)) / 4000.0
    return torch.from_numpy((0.3 * np.sin(2 * np.pi * 180 * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 3 * t))).astype(np.float32))


if sys.argv[1] == "--hour":
    path = sys.argv[2]
    m, meta = load(path)
    x = signal(3600)
    block = 10 * 4000
    with torch.no_grad():
        m(x[:block])
        t0, c0 = time.perf_counter(), time.process_time()
        frames = 0
        for a in range(0, x.shape[0], block):
            frames += m(x[a:a + block]).shape[0]
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print("python %s (%s): one hour in 10 s blocks: %.1f s wall, %.1f s CPU per audio hour, %d frames; peak RSS %.0f MB"
          % (path.split("/")[-1], "int8 " + meta["quantization"]["engine"] if "quantization" in meta else "fp32",
             dt, dc, frames, peak))
    sys.exit(0)

x = signal(60)
for path in sys.argv[1:]:
    t0 = time.perf_counter()
    m, _ = load(path)
    load_ms = (time.perf_counter() - t0) * 1e3
    with torch.no_grad():
        m(x[:8000])
        t0, c0 = time.perf_counter(), time.process_time()
        y = m(x)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print("%s: load %.1f ms; batch forward, 60 s audio: %.2f s wall (rtf %.4f), %.2f s CPU (rtf_cpu %.4f), "
          "output %s; peak RSS %.0f MB" % (path.split("/")[-1], load_ms, dt, dt / 60, dc, dc / 60, tuple(y.shape), peak))

# The thesis M regressor (stage4 of the first file) at batch 1 and the one-thread matrix rate at
# synth's shapes, for comparison with BM_Gemv / BM_Matmul / BM_RegressorFloor.
def cpu_ms(f, n):
    f()
    c0 = time.process_time()
    for _ in range(n):
        f()
    return (time.process_time() - c0) / n * 1e3


reg = torch.jit.load(sys.argv[1]).stage4
layers = [(getattr(reg, "l%d_weight" % j), getattr(reg, "l%d_bias" % j)) for j in range(7)]
mb = sum(w.numel() + b.numel() for w, b in layers) * 4 / 1e6
with torch.no_grad():
    v1 = torch.randn(1, 1530)

    def lin():
        v = v1
        for w, b in layers:
            v = torch.tanh(torch.nn.functional.linear(v, w, b))

    def mv():
        v = v1[0]
        for w, b in layers:
            v = torch.tanh(torch.addmv(b, w, v))

    a, b_ = cpu_ms(lin, 50), cpu_ms(mv, 50)
    print("thesis M regressor, one frame (%.1f MB of weights): linear %.2f ms CPU (%.1f GB/s), addmv %.2f ms CPU (%.1f GB/s)"
          % (mb, a, mb / a, b_, mb / b_))
    x6 = torch.randn(6000, 1530)
    f = cpu_ms(lambda: reg(x6), 3)
    flop = 2 * sum(w.numel() for w, _ in layers)
    print("thesis M regressor, 6000 frames: %.0f ms CPU, %.1f GFLOP/s, %.0f s per audio hour (%.2f MFLOP/frame)"
          % (f, flop * 6000 / f / 1e6, f / 6000 * 360000 / 1e3, flop / 1e6))
