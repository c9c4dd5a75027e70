"""Independent numpy references for the recipe and training tests (tests/cli/*_test.sh).

Nothing here calls libmotion: the metrics are computed from the saved arrays with their
textbook definitions, so a recipe's table can be recomputed from its saved predictions.
"""
import math

import numpy as np


def nmse(ref, pred):
    """Mean over dimensions of MSE_d / Var_d(ref) (population variance); dimensions whose
    reference is constant are left out (as libmotion's eval::nmse does)."""
    ref = np.asarray(ref, np.float64)
    pred = np.asarray(pred, np.float64)
    var = ref.var(0)
    keep = var > 0
    return float(np.mean(((pred - ref) ** 2).mean(0)[keep] / var[keep]))


def cca_projections(x, y, reg=0.0):
    """Global linear CCA by QR and SVD: projections A, B (columns paired, descending
    correlation) of the centred views, and the canonical correlations."""
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    cx, cy = x - x.mean(0), y - y.mean(0)
    if reg > 0:  # ridge on the covariances: the whitening route
        m = len(x)

        def isqrt(s):
            w, v = np.linalg.eigh(s)
            return v @ np.diag(w ** -0.5) @ v.T

        s11 = cx.T @ cx / (m - 1) + reg * np.eye(x.shape[1])
        s22 = cy.T @ cy / (m - 1) + reg * np.eye(y.shape[1])
        u, s, vt = np.linalg.svd(isqrt(s11) @ (cx.T @ cy / (m - 1)) @ isqrt(s22))
        k = min(x.shape[1], y.shape[1])
        return isqrt(s11) @ u[:, :k], isqrt(s22) @ vt.T[:, :k], s[:k]
    q1, r1 = np.linalg.qr(cx)
    q2, r2 = np.linalg.qr(cy)
    u, s, vt = np.linalg.svd(q1.T @ q2)
    k = min(x.shape[1], y.shape[1])
    return np.linalg.solve(r1, u[:, :k]), np.linalg.solve(r2, vt.T[:, :k]), s[:k]


def projected_local_cca(a, b, x, y, window, hop):
    """Mean over full windows (window frames every hop frames) and canonical pairs of the
    Pearson correlation of the projections x·A, y·B (0 where a projection is constant in the
    window). None when the streams are shorter than one window."""
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    if len(x) < window:
        return None
    px, py = x @ a, y @ b
    v = []
    for start in range(0, len(x) - window + 1, hop):
        wx, wy = px[start:start + window], py[start:start + window]
        for i in range(a.shape[1]):
            dx, dy = wx[:, i] - wx[:, i].mean(), wy[:, i] - wy[:, i].mean()
            den = math.sqrt((dx * dx).sum() * (dy * dy).sum())
            v.append((dx * dy).sum() / den if den > 0 else 0.0)
    return float(np.mean(v))


def local_cca(x, y, window=300, hop=150, reg=0.0):
    """Local CCA (thesis eq. 3.7; docs/cca.md): A, B fitted once on the whole pair, then
    projected_local_cca. None when the streams are shorter than one window."""
    if len(x) < window:
        return None
    a, b, _ = cca_projections(x, y, reg)
    return projected_local_cca(a, b, x, y, window, hop)


def stack_frames(x, c):
    """x [T, D] -> [T, (2c+1)·D]: frames t-c .. t+c side by side, clamped at the ends."""
    x = np.asarray(x)
    idx = np.clip(np.arange(len(x))[:, None] + np.arange(-c, c + 1)[None, :], 0, len(x) - 1)
    return x[idx].reshape(len(x), -1)


def fitted_local_cca(train_x, train_y, parts, window, hop, reg, fit_frames=20000):
    """Thesis Table 5.2: CCA fitted on the training frames (at most fit_frames, evenly spaced),
    then the mean local CCA per part over its sequences of at least `window` frames.
    parts: {part: [(x, y), ...]} -> {part: score or None}."""
    x = np.concatenate([np.asarray(t, np.float64) for t in train_x])
    y = np.concatenate([np.asarray(t, np.float64) for t in train_y])
    if len(x) > fit_frames:
        idx = np.round(np.linspace(0, len(x) - 1, fit_frames)).astype(int)
        x, y = x[idx], y[idx]
    a, b, _ = cca_projections(x, y, reg)
    out = {}
    for part, pairs in parts.items():
        v = [projected_local_cca(a, b, px, py, window, hop) for px, py in pairs if len(px) >= window]
        out[part] = float(np.mean(v)) if v else None
    return out


def symmetric_kl(p, q, bins=50, alpha=0.5):
    """Thesis Table 3.2 (docs/metrics.md): per dimension, histograms of both sets on `bins`
    equal bins over their joint range with a pseudo-count alpha per bin, KL(p||q) + KL(q||p)
    in nats; the mean over dimensions (a dimension constant in both contributes 0)."""
    p = np.asarray(p, np.float64)
    q = np.asarray(q, np.float64)
    total = 0.0
    for d in range(p.shape[1]):
        lo = min(p[:, d].min(), q[:, d].min())
        hi = max(p[:, d].max(), q[:, d].max())
        if hi > lo:
            hp = np.histogram(p[:, d], bins, (lo, hi))[0] + alpha
            hq = np.histogram(q[:, d], bins, (lo, hi))[0] + alpha
            hp, hq = hp / hp.sum(), hq / hq.sum()
            total += float(((hp - hq) * np.log(hp / hq)).sum())
    return total / p.shape[1]


def standardise(train, seqs):
    """Standardised copies of seqs with the mean and population std of the training frames
    (a std below 1e-8 taken as 1)."""
    t = np.concatenate([np.asarray(s, np.float64) for s in train])
    mean, std = t.mean(0), t.std(0)
    std[std < 1e-8] = 1
    return [(np.asarray(s, np.float64) - mean) / std for s in seqs]


def non_finite(obj, path="results"):
    """Paths of every NaN or infinite number in a parsed JSON document (also numeric strings
    such as "nan" or "inf" in table cells)."""
    bad = []
    if isinstance(obj, dict):
        for k, v in obj.items():
            bad += non_finite(v, "%s.%s" % (path, k))
    elif isinstance(obj, list):
        for i, v in enumerate(obj):
            bad += non_finite(v, "%s[%d]" % (path, i))
    elif isinstance(obj, float):
        if not math.isfinite(obj):
            bad.append(path)
    elif isinstance(obj, str) and obj.strip().lower() in ("nan", "-nan", "inf", "-inf", "+inf", "infinity"):
        bad.append(path)
    return bad
