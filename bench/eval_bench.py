#!/usr/bin/python3
"""numpy counterpart of bench/eval_bench.cpp, on the same inputs, single-threaded.

The inputs are drawn with torch's generator under the same seeds as the C++ benchmark (torch is
used for nothing else), so λ and the peak counts printed here can be compared with the C++
labels. AMPD: the same algorithm as libmotion's (detrend, count maxima per scale, λ = first
argmax of the count, peaks = maxima at every scale ≤ λ), one vectorised numpy pass per scale
over all L = ceil(N/2) - 1 scales (O(N) memory; the whole scalogram would be N·L ≈ 450 M cells),
without ranks or bounds. Its peaks are checked equal to libmotion's through `motion peaks` by
tests/cli/eval_test.sh. Kinematics: np.diff 1, 2, 3 times, per-joint norms, their means and
maxima, pooled histograms with shared edges and the Hellinger distance, and the speed
histograms and Hellinger distance per joint (what compare_kinematics computes).
FGD: the same 10-minute take (12 000 × 45, torch's generator, seed 2) and an autoencoder of the
same sizes as models/fgd_ae.yaml in PyTorch (float32, as libmotion's), features of 30-frame
chunks at hop 15, then numpy/scipy: np.cov, scipy.linalg.sqrtm (the FID/FGD reference code),
scipy.spatial.distance.pdist for diversity; raw FGD on the flattened chunks likewise.
Times: wall and CPU (process) time per call, medians of 3 runs.
"""
import statistics
import time

import numpy as np
import torch
from scipy.signal import detrend


def ampd(x):
    x = detrend(x)
    n = len(x)
    L = (n + 1) // 2 - 1
    best, best_k = 0, 0
    for k in range(1, L + 1):
        c = x[k:n - k]
        cnt = int(np.count_nonzero((c > x[:n - 2 * k]) & (c > x[2 * k:])))
        if cnt > best:
            best, best_k = cnt, k
    if best_k == 0:
        return [], 0
    keep = np.ones(n, bool)
    keep[:best_k] = keep[n - best_k:] = False
    for k in range(1, best_k + 1):
        i = np.arange(k, n - k)
        m = np.zeros(n, bool)
        m[i] = (x[i] > x[i - k]) & (x[i] > x[i + k])
        keep &= m
    return np.nonzero(keep)[0], best_k


def hellinger(p, q):
    return np.sqrt(max(0.0, 1 - np.sum(np.sqrt(p * q))))


def kinematics(ref, pred, fps=20.0, bins=50):
    out = {}
    for order, name in ((1, "speed"), (2, "acceleration"), (3, "jerk")):
        mags = []
        for x in (ref, pred):
            m = np.linalg.norm((np.diff(x, order, axis=0) * fps ** order).reshape(len(x) - order, -1, 3), axis=2)
            mags.append((m, m.mean(), m.max(), m.mean(0), m.max(0)))
        (a, _, amax, _, ajmax), (b, _, bmax, _, bjmax) = mags
        hi = max(amax, bmax)
        pa, _ = np.histogram(a, bins, (0, hi))
        pb, _ = np.histogram(b, bins, (0, hi))
        out[name] = hellinger(pa / pa.sum(), pb / pb.sum())
        if order == 1:
            per_joint = []
            for j in range(a.shape[1]):
                hj = max(ajmax[j], bjmax[j])
                pa, _ = np.histogram(a[:, j], bins, (0, hj))
                pb, _ = np.histogram(b[:, j], bins, (0, hj))
                per_joint.append(hellinger(pa / pa.sum(), pb / pb.sum()))
            out["speed_per_joint"] = per_joint
    return out


def twv(ref, pred, t_speech, half=25, guard_half=10):
    pairs = []
    j0 = 0
    for i, r in enumerate(ref):
        while j0 < len(pred) and pred[j0] < r - half:
            j0 += 1
        j = j0
        while j < len(pred) and pred[j] <= r + half:
            pairs.append((abs(pred[j] - r), i, j))
            j += 1
    pairs.sort()
    ru, pu = set(), set()
    for _, i, j in pairs:
        if i not in ru and j not in pu:
            ru.add(i)
            pu.add(j)
    matched = np.array(sorted(ref[i] for i in ru))
    spurious = 0
    for j, p in enumerate(pred):
        if j in pu:
            continue
        k = np.searchsorted(matched, p - guard_half)
        if not (k < len(matched) and matched[k] <= p + guard_half):
            spurious += 1
    p_miss = 1 - len(ru) / len(ref)
    p_fa = spurious / (t_speech - len(ref))
    return 1 - p_miss - 9.9 * p_fa


def timeit(name, f, label):
    wall, cpu = [], []
    for _ in range(3):
        t, c = time.perf_counter(), time.process_time()
        f()
        wall.append(time.perf_counter() - t)
        cpu.append(time.process_time() - c)
    print("%-22s %10.2f ms wall %10.2f ms CPU   %s" % (name, statistics.median(wall) * 1e3,
                                                     statistics.median(cpu) * 1e3, label))


N = 30000


def smooth(n):
    torch.manual_seed(0)
    x = torch.randn(1, 1, n, dtype=torch.float64)
    k = torch.ones(1, 1, 25, dtype=torch.float64) / 25
    return torch.conv1d(x, k, padding=12).reshape(-1).numpy()


def signal(name, n=N):
    if name == "random":
        torch.manual_seed(0)
        return torch.randn(n, dtype=torch.float64).numpy()
    if name == "smooth":
        return smooth(n)
    if name == "spike":
        x = np.arange(n) * 0.01
        x[n // 2] += 1000
        return x
    if name == "valley":
        torch.manual_seed(0)
        t = (torch.arange(n, dtype=torch.float64) - n // 2) / (n // 2)
        x = (t.pow(2) + 1e-6 * torch.randn(n, dtype=torch.float64)).numpy()
        x[0] = x[n - 1] = -10
        return x
    raise ValueError(name)


for name in ("random", "smooth", "spike", "valley"):
    x = signal(name)
    p, lam = ampd(x)
    timeit("ampd_%s/%d" % (name, N), lambda: ampd(x),
           "lambda=%d peaks=%d scales_counted=%d" % (lam, len(p), (N + 1) // 2 - 1))
peaks, lam = ampd(signal("smooth"))
pred = np.unique(np.array([p + (i % 41) - 20 for i, p in enumerate(peaks)]))
timeit("twv", lambda: twv(list(peaks), list(pred), N), "%d peaks" % len(peaks))
torch.manual_seed(1)
r1 = torch.randn(N, 45, dtype=torch.float64).cumsum(0).numpy()
r2 = torch.randn(N, 45, dtype=torch.float64).cumsum(0).numpy()
k = kinematics(r1, r2)
timeit("kinematics", lambda: kinematics(r1, r2),
       "30000x45, 15 joints, ref+pred hellinger_speed=%.6f" % k["speed"])


def frechet(a, b):
    from scipy import linalg
    m1, m2 = a.mean(0), b.mean(0)
    s1, s2 = np.cov(a, rowvar=False), np.cov(b, rowvar=False)
    covmean = np.real(linalg.sqrtm(s1.dot(s2)))
    return float(((m1 - m2) ** 2).sum() + np.trace(s1) + np.trace(s2) - 2 * np.trace(covmean))


def fgd_compare(fa, fb):
    from scipy.spatial.distance import pdist
    return frechet(fa, fb), pdist(fa).mean(), pdist(fb).mean()


def chunks(x, length=30, hop=15):
    n = (len(x) - length) // hop + 1
    return np.lib.stride_tricks.sliding_window_view(x, (length, x.shape[1]))[::hop, 0][:n].reshape(n, -1)


torch.manual_seed(2)
t1 = (torch.randn(12000, 45, dtype=torch.float64).cumsum(0) * 0.1).numpy()
t2 = (torch.randn(12000, 45, dtype=torch.float64).cumsum(0) * 0.1).numpy()
torch.manual_seed(3)
enc = torch.nn.Sequential(torch.nn.Linear(1350, 256), torch.nn.Tanh(), torch.nn.Linear(256, 32), torch.nn.Tanh())
mu, sd = t1.mean(0), t1.std(0, ddof=1)


def features(x):
    with torch.no_grad():
        return enc(torch.from_numpy(chunks((x - mu) / sd)).float()).double().numpy()


fg = fgd_compare(features(t1), features(t2))
timeit("fgd", lambda: fgd_compare(features(t1), features(t2)),
       "12000x45 ref+pred, %d chunks of 30, 32 features, fgd=%.6g" % (len(chunks(t1)), fg[0]))
wall = time.perf_counter()
fr = fgd_compare(chunks(t1), chunks(t2))
print("%-22s %10.2f ms wall (one run)   12000x45 ref+pred, %d chunks of 30 (1350 dims), fgd=%.6g" % (
    "fgd_raw", (time.perf_counter() - wall) * 1e3, len(chunks(t1)), fr[0]))

