#!/usr/bin/env python3
"""PyTorch 1.13 counterpart of bench/train_bench.cpp: the same networks, batch sizes, losses
(the regressors, post-filter and frame-to-sequence networks: MSE normalised by a per-dimension
target variance of ones, as the C++ networks' target_variance buffer) and Adam step
(torch.optim.Adam as a Python user runs it, plus a foreach / set_to_none variant of the FNN),
timed on the wall clock and in process CPU time (all threads).
The CCA term is Deep CCA with autograd through eigh in float64 (the usual Python
implementation). Threads: MOTION_INTRA_OP_THREADS (default 1) unless a benchmark sets 2.
Usage: /usr/bin/python3 bench/train_bench.py [--only A,B] [--skip C] [--threads 1,2] [--json FILE]
(bench/train_bench.sh runs one case and thread count per call, in turn with its C++ twin)."""
import argparse
import json
import os
import statistics
import time

import torch
from torch import nn

torch.set_num_interop_threads(1)


def mlp(sizes, out_act=None):
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i + 2 < len(sizes):
            layers.append(nn.Tanh())
    if out_act is not None:
        layers.append(out_act)
    return nn.Sequential(*layers)


def inv_sqrt(s):
    w, v = torch.linalg.eigh(s)
    w = w.clamp_min(1e-12 * w.max())
    return (v * w.rsqrt()) @ v.T


def cca_loss(h1, h2, r=1e-4):
    h1 = h1.double()
    h2 = h2.double()
    m = h1.shape[0]
    h1 = h1 - h1.mean(0)
    h2 = h2 - h2.mean(0)
    s11 = h1.T @ h1 / (m - 1) + r * torch.eye(h1.shape[1], dtype=h1.dtype)
    s22 = h2.T @ h2 / (m - 1) + r * torch.eye(h2.shape[1], dtype=h2.dtype)
    s12 = h1.T @ h2 / (m - 1)
    t = inv_sqrt(s11) @ s12 @ inv_sqrt(s22)
    k = min(h1.shape[1], h2.shape[1])
    return -torch.linalg.svdvals(t)[:k].sum().float()


class Cccae(nn.Module):
    def __init__(self, sizes, alpha=1.0):
        super().__init__()
        self.enc = mlp(sizes)
        self.dec = mlp(sizes[::-1])
        self.alpha = alpha

    def loss(self, x, y):
        z = self.enc(x)
        l = ((self.dec(z) - x) ** 2).mean()
        return l + self.alpha * cca_loss(z, y) if self.alpha > 0 else l


class DoubleDcccae(nn.Module):
    def __init__(self):
        super().__init__()
        self.wave = Cccae([3500, 1024, 512, 256], 0)
        self.motion = Cccae([1350, 512, 256, 90], 0)

    def loss(self, x, y):
        zw = self.wave.enc(x)
        zm = self.motion.enc(y)
        l = ((self.wave.dec(zw) - x) ** 2).mean() + ((self.motion.dec(zm) - y) ** 2).mean()
        return l + cca_loss(zw, y) + cca_loss(zm, x)


class Regressor(nn.Module):
    """hidden: ints (Linear + tanh) or ('lstm', n); output Linear; loss MSE."""

    def __init__(self, inp, hidden, out=3):
        super().__init__()
        self.layers = nn.ModuleList()
        self.kinds = []
        for h in hidden:
            if isinstance(h, tuple):
                self.layers.append(nn.LSTM(inp, h[1], batch_first=True))
                self.kinds.append("lstm")
                inp = h[1]
            else:
                self.layers.append(nn.Linear(inp, h))
                self.kinds.append("linear")
                inp = h
        self.out = nn.Linear(inp, out)
        self.register_buffer("target_variance", torch.ones(out))

    def forward(self, x):
        for k, layer in zip(self.kinds, self.layers):
            x = layer(x)[0] if k == "lstm" else torch.tanh(layer(x))
        return self.out(x)

    def loss(self, x, y):
        return nmse(self(x), y, self.target_variance)


class Mse(nn.Module):
    """net with the normalised MSE of the C++ post-filter and frame-to-sequence networks."""

    def __init__(self, net, out):
        super().__init__()
        self.net = net
        self.register_buffer("target_variance", torch.ones(out))

    def loss(self, x, y):
        return nmse(self.net(x), y, self.target_variance)


def nmse(pred, y, var):
    """The C++ networks' normalized_mse: MSE divided by the per-dimension target variance."""
    return ((pred - y) ** 2 / var.clamp_min(1e-12)).mean()


def dense_step_flops(sizes, batch):
    f = [2.0 * batch * sizes[i] * sizes[i + 1] for i in range(len(sizes) - 1)]
    return 3 * sum(f) - f[0]


def bench_steps(net, x, y, seconds=2.0, min_steps=3, foreach=None, set_to_none=False):
    """(wall s, process CPU s) per step: median over up to 3 timed loops after one warm-up
    step; heavy steps (> seconds / min_steps) run exactly min_steps steps once."""
    opt = torch.optim.Adam(net.parameters(), lr=2e-4, foreach=foreach)

    def step():
        opt.zero_grad(set_to_none=set_to_none)
        l = net.loss(x, y)
        l.backward()
        opt.step()

    t0, c0 = time.perf_counter(), time.process_time()
    step()
    warm = time.perf_counter() - t0
    if warm * min_steps > seconds:
        if warm > 10 * seconds:  # the double DCCCAE: one timed step
            min_steps = 1
        t0, c0 = time.perf_counter(), time.process_time()
        for _ in range(min_steps):
            step()
        return (time.perf_counter() - t0) / min_steps, (time.process_time() - c0) / min_steps
    walls, cpus = [], []
    for _ in range(3):
        n, t0, c0 = 0, time.perf_counter(), time.process_time()
        while True:
            step()
            n += 1
            el = time.perf_counter() - t0
            if el >= seconds:
                break
        walls.append(el / n)
        cpus.append((time.process_time() - c0) / n)
    return statistics.median(walls), statistics.median(cpus)


def timed_loops(fn, seconds=1.0):
    """(wall s, process CPU s) per call of fn: median of 3 loops of `seconds` each."""
    walls, cpus = [], []
    for _ in range(3):
        k, t0, c0 = 0, time.perf_counter(), time.process_time()
        while time.perf_counter() - t0 < seconds:
            fn()
            k += 1
        walls.append((time.perf_counter() - t0) / k)
        cpus.append((time.process_time() - c0) / k)
    return statistics.median(walls), statistics.median(cpus)


def matmul_peak(seconds=1.0):
    n = 2048
    a, b = torch.randn(n, n), torch.randn(n, n)
    c = torch.empty(n, n)
    torch.mm(a, b, out=c)
    wall, cpu = timed_loops(lambda: torch.mm(a, b, out=c), seconds)
    f = 2.0 * n ** 3 / 1e9
    return f / wall, f / cpu


def nmse_alone(seconds=1.0):
    """The frame-to-sequence loss alone, forward + backward on [4096, 1350] (BM_NormalizedMse):
    (wall s, process CPU s) per evaluation, median of 3 loops."""
    pred = torch.randn(4096, 1350, requires_grad=True)
    y, var = torch.randn(4096, 1350), torch.ones(1350)

    def step():
        pred.grad = None
        nmse(pred, y, var).backward()

    return timed_loops(step, seconds)


FNN = [4096, 2048, 1024, 512, 256, 64]
MR = [("lstm", 256), 2048, 1024, 512, 256, 64]
MR2 = [("lstm", 256), 2048, 1024, 512, 256, ("lstm", 64)]


def cases():
    r = torch.randn
    fnn = dense_step_flops([1530] + FNN + [3], 256)
    yield "Cccae", [1, 2], lambda: (Cccae([100, 512, 256, 30]), r(256, 100), r(256, 3)), 256, 0, {}
    yield "FnnM", [1, 2], lambda: (Regressor(1530, FNN), r(256, 1530), r(256, 3)), 256, fnn, {}
    # The same step with PyTorch's faster options (multi-tensor Adam, gradients set to None).
    yield ("FnnM_foreach", [1], lambda: (Regressor(1530, FNN), r(256, 1530), r(256, 3)), 256, fnn,
           {"foreach": True, "set_to_none": True})
    yield ("LstmMR", [1, 2], lambda: (Regressor(1530, MR), r(32, 100, 1530), r(32, 100, 3)),
           3200, 0, {})
    yield ("LstmMR2", [1, 2], lambda: (Regressor(1530, MR2), r(32, 100, 1530), r(32, 100, 3)),
           3200, 0, {})
    yield ("PostFilter", [1, 2], lambda: (Mse(mlp([150, 256, 64, 256, 150]), 150),) + (r(256, 150),) * 2,
           256, 0, {})
    yield ("FrameToSequence", [1, 2],
           lambda: (Mse(nn.Sequential(mlp([256, 512, 512, 90]), mlp([90, 256, 512, 1350])), 1350),
                    r(4096, 256), r(4096, 1350)), 4096, 0, {})
    yield "DoubleDcccae", [1, 2], lambda: (DoubleDcccae(), r(4096, 3500), r(4096, 1350)), 4096, 0, {}


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--only", default="", help="comma-separated case names")
    ap.add_argument("--skip", default="", help="comma-separated case names")
    ap.add_argument("--threads", default="", help="comma-separated intra-op thread counts")
    ap.add_argument("--json", default="", help="also write the results as JSON lines here")
    args = ap.parse_args()
    only = set(filter(None, args.only.split(",")))
    skip = set(filter(None, args.skip.split(",")))
    only_threads = {int(t) for t in filter(None, args.threads.split(","))}
    out = open(args.json, "w") if args.json else None

    def emit(rec):
        line = f"py {rec['name']}/intra_op:{rec['threads']}"
        for k, v in rec.items():
            if k not in ("name", "threads"):
                line += f"  {k}={v:.4g}"
        print(line, flush=True)
        if out:
            out.write(json.dumps(rec) + "\n")
            out.flush()

    for th in (1, 2) if not only or "MatmulPeak" in only else ():
        torch.set_num_threads(th)
        w, c = matmul_peak()
        emit({"name": "MatmulPeak", "threads": th, "GFLOP_per_s": w, "GFLOP_per_cpu_s": c})
    if (not only or "NormalizedMse" in only) and "NormalizedMse" not in skip:
        torch.set_num_threads(1)
        w, c = nmse_alone()
        emit({"name": "NormalizedMse", "threads": 1, "step_ms": w * 1e3, "cpu_ms": c * 1e3})
    for name, threads, make, frames, flops, opts in cases():
        if (only and name not in only) or name in skip:
            continue
        for th in threads:
            if only_threads and th not in only_threads:
                continue
            torch.set_num_threads(th)
            torch.manual_seed(0)
            net, x, y = make()
            wall, cpu = bench_steps(net, x, y, **opts)
            rec = {"name": name, "threads": th, "step_ms": wall * 1e3, "cpu_ms": cpu * 1e3,
                   "frames_per_s": frames / wall, "frames_per_cpu_s": frames / cpu}
            if flops:
                rec["GFLOP_per_s"] = flops / wall / 1e9
                rec["GFLOP_per_cpu_s"] = flops / cpu / 1e9
            emit(rec)


if __name__ == "__main__":
    main()
