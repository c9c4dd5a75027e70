#!/usr/bin/env python3
"""The measurements behind the int8 form of docs/export.md ("int8 models").

usage: OMP_NUM_THREADS=1 python3 bench/int8_forms.py [--kernels]
Default: fp32 vs per-call dynamic, fixed-range dynamic (the exported form) and static int8 on
the thesis M regressor (random weights, tanh), one thread, onednn: CPU time at 6 000 frames,
wall time per 4-row call (a 40 ms streaming chunk at 100 fps: p50 / p99 over 1 000 calls),
largest difference from fp32, and whether 4-row chunks equal the batch. --kernels: one dense layer on
onednn and qnnpack against an exact integer emulation, full (0..255) and reduced (0..127)
activation range, per-tensor and per-channel weights.
"""
import sys
import torch, time, os
torch.set_num_threads(1)


def kernels():
    torch.manual_seed(0)
    def qparams(lo, hi, qmax):
        lo, hi = min(lo, 0.0), max(hi, 0.0)
        scale = (hi - lo) / qmax
        return scale, int(min(qmax, max(0, round(-lo / scale))))
    for eng in ('onednn', 'qnnpack'):
        torch.backends.quantized.engine = eng
        for name, x, w in (('randn input', torch.randn(50, 512), torch.randn(256, 512) / 512 ** 0.5),
                           ('saturated tanh input', torch.tanh(3 * torch.randn(50, 512)), torch.randn(256, 512) / 512 ** 0.5),
                           ('saturated tanh, large weights', torch.tanh(3 * torch.randn(50, 512)), torch.randn(256, 512))):
            b = torch.randn(256) * 0.1
            ws = float(w.abs().max()) / 127
            wq = torch.quantize_per_tensor(w, ws, 0, torch.qint8)
            p = torch.ops.quantized.linear_prepack(wq, b)
            for rr, qmax in ((False, 255), (True, 127)):
                y = torch.ops.quantized.linear_dynamic(x, p, rr)
                s, zp = qparams(float(x.min()), float(x.max()), qmax)
                xq = torch.clamp(torch.round(x / s) + zp, 0, qmax)
                ref = ((xq - zp).double() * s) @ (wq.int_repr().double() * ws).t() + b.double()
                print('%s, %s, activations 0..%d: max |op - exact emulation| %.2e, max |y| %.1f'
                      % (eng, name, qmax, (y.double() - ref).abs().max(), y.abs().max()))
        wc = torch.randn(64, 128)
        xc = torch.randn(5, 128)
        pc = torch.ops.quantized.linear_prepack(torch.quantize_per_channel(
            wc, (wc.abs().amax(1) / 127).double(), torch.zeros(64, dtype=torch.long), 0, torch.qint8), torch.zeros(64))
        pt = torch.ops.quantized.linear_prepack(torch.quantize_per_tensor(wc, float(wc.abs().max() / 127), 0, torch.qint8), torch.zeros(64))
        for nm, pp in (('per-channel', pc), ('per-tensor', pt)):
            print('%s, %s weights: max |op - fp32| %.3f (max |fp32| %.1f)'
                  % (eng, nm, (torch.ops.quantized.linear_dynamic(xc, pp, False) - xc @ wc.t()).abs().max(), (xc @ wc.t()).abs().max()))


if '--kernels' in sys.argv:
    kernels()
    sys.exit(0)
torch.manual_seed(0)
torch.backends.quantized.engine = 'onednn'
sizes = [1530, 4096, 2048, 1024, 512, 256, 64, 3]
Ws = [torch.randn(o, i) / i ** 0.5 for i, o in zip(sizes[:-1], sizes[1:])]
Bs = [torch.zeros(o) for o in sizes[1:]]
P = [torch.ops.quantized.linear_prepack(torch.quantize_per_tensor(w, float(w.abs().max() / 127), 0, torch.qint8), b)
     for w, b in zip(Ws[:-1], Bs[:-1])]
x = torch.randn(6000, 1530)
lo0, hi0 = float(x.min()), float(x.max())
def fp32(x):
    for i, (w, b) in enumerate(zip(Ws, Bs)):
        x = torch.nn.functional.linear(x, w, b)
        if i < 6: x = torch.tanh(x)
    return x
def dyn(x):
    for p in P: x = torch.tanh(torch.ops.quantized.linear_dynamic(x, p, True))
    return torch.nn.functional.linear(x, Ws[-1], Bs[-1])
rows = []
for j, w in enumerate(Ws[:-1]):
    lo, hi = (lo0, hi0) if j == 0 else (-1.0, 1.0)
    r = torch.full((1, w.shape[1]), hi); r[0, 0] = lo
    rows.append((lo, hi, r))
def fixed(x):
    for p, (lo, hi, r) in zip(P, rows):
        y = torch.ops.quantized.linear_dynamic(torch.cat([x.clamp(lo, hi), r]), p, True)
        x = torch.tanh(y[:x.shape[0]])
    return torch.nn.functional.linear(x, Ws[-1], Bs[-1])
def static(x):
    q = torch.quantize_per_tensor(x.clamp(lo0, hi0), (hi0 - lo0) / 255, int(round(-lo0 / ((hi0 - lo0) / 255))), torch.quint8)
    for p in P:
        q = torch.tanh(torch.ops.quantized.linear(q, p, 8.0 / 255, 128))  # pre-activation range [-4, 4]
    return torch.nn.functional.linear(q.dequantize(), Ws[-1], Bs[-1])
def cpu(f, n=2):
    f(x); c = time.process_time()
    for _ in range(n): f(x)
    return (time.process_time() - c) / n
def chunk_ms(f, calls=1000):
    for a in range(0, 40, 4): f(x[a:a + 4])
    ms = []
    for j in range(calls):
        a = (4 * j) % (x.shape[0] - 4)
        t0 = time.perf_counter(); f(x[a:a + 4]); ms.append((time.perf_counter() - t0) * 1e3)
    return sorted(ms)
print(os.popen('uptime').read().strip())
with torch.no_grad():
    for r in range(2):
        t = {k: cpu(f) for k, f in (('fp32', fp32), ('dynamic', dyn), ('fixed', fixed), ('static', static))}
        print(' '.join('%s %.2f s (%.0f s/hour, x%.2f)' % (k, v, v / 6000 * 360000, t['fp32'] / v) for k, v in t.items()))
        for k, f in (('fp32', fp32), ('dynamic', dyn), ('fixed', fixed), ('static', static)):
            ms = chunk_ms(f)
            print('  %s, 4-row calls: p50 %.3f ms, p99 %.3f ms' % (k, ms[len(ms) // 2], ms[int(len(ms) * 0.99)]))
    y = fp32(x)
    for k, f in (('dynamic', dyn), ('fixed', fixed), ('static', static)):
        z = f(x)
        parts = torch.cat([f(x[a:a + 4]) for a in range(0, 400, 4)])
        print('%s: max |int8 - fp32| %.4f (max |fp32| %.3f); 4-row chunks vs batch, first 400 rows: %.2e'
              % (k, (z - y).abs().max(), y.abs().max(), (parts - z[:400]).abs().max()))
print(os.popen('uptime').read().strip())
