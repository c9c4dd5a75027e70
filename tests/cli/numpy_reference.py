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


def local_cca(x, y, window=300, hop=150, reg=0.0):
    """Local CCA (thesis eq. 3.7): A, B fitted once on the whole pair, then the mean over full
    windows (window frames every hop frames) and canonical pairs of the Pearson correlation of
    the projected pair. None when the streams are shorter than one window."""
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    if len(x) < window:
        return None
    a, b, _ = cca_projections(x, y, reg)
    px, py = (x - x.mean(0)) @ a, (y - y.mean(0)) @ b
    v = []
    for start in range(0, len(x) - window + 1, hop):
        wx, wy = px[start:start + window], py[start:start + window]
        for i in range(a.shape[1]):
            dx, dy = wx[:, i] - wx[:, i].mean(), wy[:, i] - wy[:, i].mean()
            den = math.sqrt((dx * dx).sum() * (dy * dy).sum())
            if den > 0:
                v.append((dx * dy).sum() / den)
    return float(np.mean(v))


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
