#!/usr/bin/python3
"""numpy counterpart of bench/eval_bench.cpp, same inputs, single-threaded.

AMPD: the same algorithm as libmotion's (detrend, count maxima per scale, λ = first argmax of
the count, peaks = maxima at every scale ≤ λ), one vectorised numpy pass per scale over all
L = ceil(N/2) - 1 scales (O(N) memory; the whole scalogram would be N·L ≈ 450 M cells), without
the bound-based skipping. Its peaks are checked equal to libmotion's through `motion peaks` by
tests/cli/eval_test.sh. Kinematics: np.diff 1, 2, 3 times, per-joint norms, histograms.
Times: wall per call, median of 3 runs.
"""
import statistics
import time

import numpy as np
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


def smooth(n):
    rng = np.random.default_rng(0)
    return np.convolve(rng.standard_normal(n), np.ones(25) / 25, mode="same")


def kinematics(ref, pred, fps=20.0, bins=50):
    out = []
    for order in (1, 2, 3):
        a = np.linalg.norm((np.diff(ref, order, axis=0) * fps ** order).reshape(len(ref) - order, -1, 3), axis=2)
        b = np.linalg.norm((np.diff(pred, order, axis=0) * fps ** order).reshape(len(pred) - order, -1, 3), axis=2)
        hi = max(a.max(), b.max())
        pa, _ = np.histogram(a, bins, (0, hi))
        pb, _ = np.histogram(b, bins, (0, hi))
        pa, pb = pa / pa.sum(), pb / pb.sum()
        out.append(np.sqrt(max(0.0, 1 - np.sum(np.sqrt(pa * pb)))))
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
    times = []
    for _ in range(3):
        t = time.perf_counter()
        f()
        times.append(time.perf_counter() - t)
    ms = statistics.median(times) * 1e3
    print("%-22s %10.2f ms   %s" % (name, ms, label))


rng = np.random.default_rng(0)
xr = rng.standard_normal(30000)
timeit("ampd_random/30000", lambda: ampd(xr), "numpy, one pass per scale")
xs = smooth(30000)
peaks, lam = ampd(xs)
timeit("ampd_smooth/30000", lambda: ampd(xs), "lambda=%d peaks=%d" % (lam, len(peaks)))
xw = np.arange(30000) * 0.01
xw[15000] += 1000
peaks_w, lam_w = ampd(xw)
timeit("ampd_worst/30000", lambda: ampd(xw), "line + spike, lambda=%d peaks=%d" % (lam_w, len(peaks_w)))
pred = np.unique(np.array([p + (i % 41) - 20 for i, p in enumerate(peaks)]))
timeit("twv", lambda: twv(list(peaks), list(pred), 30000), "%d peaks" % len(peaks))
r1 = np.cumsum(np.random.default_rng(1).standard_normal((30000, 45)), 0)
r2 = np.cumsum(np.random.default_rng(2).standard_normal((30000, 45)), 0)
timeit("kinematics", lambda: kinematics(r1, r2), "30000x45, 15 joints, ref+pred")
