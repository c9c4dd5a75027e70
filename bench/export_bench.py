#!/usr/bin/env python3
"""Python counterpart of bench_export: the same exported files in PyTorch (torch.jit.load).

usage: export_bench.py MODEL.pt [MODEL.pt ...]  (written by bench_export into the temp folder)
Per file: load time, batch forward over 60 s of audio (wall and CPU real-time factor), and
the process's peak resident memory. Single-threaded.
"""
import resource
import sys
import time

import numpy as np
import torch

torch.set_num_threads(1)
n = 60 * 4000
t = np.arange(n) / 4000.0
x = torch.from_numpy((0.3 * np.sin(2 * np.pi * 180 * t) * (0.6 + 0.4 * np.sin(2 * np.pi * 3 * t))).astype(np.float32))
for path in sys.argv[1:]:
    t0 = time.perf_counter()
    m = torch.jit.load(path, _extra_files={"meta.json": ""})
    load_ms = (time.perf_counter() - t0) * 1e3
    with torch.no_grad():
        m(x[:8000])
        t0, c0 = time.perf_counter(), time.process_time()
        y = m(x)
        dt, dc = time.perf_counter() - t0, time.process_time() - c0
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0
    print("%s: load %.1f ms; batch forward, 60 s audio: %.2f s wall (rtf %.4f), %.2f s CPU (rtf_cpu %.4f), "
          "output %s; peak RSS %.0f MB" % (path.split("/")[-1], load_ms, dt, dt / 60, dc, dc / 60, tuple(y.shape), peak))
