#!/usr/bin/python3
"""Where the LSTM steps' time goes, on the LibTorch that libmotion links (Debian's python3-torch
runs the same library and OpenBLAS): the MR step's operators by input shape
(torch.autograd.profiler), then one LSTM layer's forward + backward and the three kinds of
small per-step products of torch::lstm with OpenBLAS on 2 threads and on 1, in turn, 3 rounds
(docs/performance.md, "The LSTM steps"). Usage: /usr/bin/python3 bench/lstm_probe.py"""
import ctypes, os, statistics as st, sys, time

import torch

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
import train_bench as tb  # noqa: E402

torch.set_num_threads(1)
print("load average", os.getloadavg())
blas = ctypes.CDLL("libblas.so.3")  # OpenBLAS through Debian's alternatives (scripts/setup.sh)

torch.manual_seed(0)
net = tb.Regressor(1530, tb.MR)
x, y = torch.randn(32, 100, 1530), torch.randn(32, 100, 3)
opt = torch.optim.Adam(net.parameters(), lr=2e-4)


def step():
    opt.zero_grad()
    net.loss(x, y).backward()
    opt.step()


step()
with torch.autograd.profiler.profile(record_shapes=True) as prof:
    step()
print(prof.key_averages(group_by_input_shape=True).table(sort_by="self_cpu_time_total", row_limit=15))


def timed(f, n=5):
    f()
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        f()
        ts.append(time.perf_counter() - t0)
    return 1e3 * st.median(ts)


lstm = torch.nn.LSTM(1530, 256, batch_first=True)
h, w, g = torch.randn(32, 256), torch.randn(1024, 256), torch.randn(32, 1024)
for r in range(3):
    for n in ((2, 1) if r % 2 == 0 else (1, 2)):
        blas.openblas_set_num_threads(n)
        layer = timed(lambda: lstm(x)[0].sum().backward(), 3)
        print(f"round {r + 1}, OpenBLAS threads {n}: LSTM layer forward + backward {layer:.1f} ms; "
              f"100 x [32,256]x[256,1024] {timed(lambda: [h.mm(w.t()) for _ in range(100)]):.1f} ms, "
              f"100 x [1024,32]x[32,256] {timed(lambda: [g.t().mm(h) for _ in range(100)]):.1f} ms, "
              f"100 x [32,1024]x[1024,256] {timed(lambda: [g.mm(w) for _ in range(100)]):.1f} ms")
print("load average", os.getloadavg())
