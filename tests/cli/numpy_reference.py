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


def projected_window_correlations(a, b, x, y, window, hop):
    """The Pearson correlation of the projections x·A, y·B in every full window (window frames
    every hop frames) and canonical pair (0 where a projection is constant in the window):
    [windows * pairs]; empty when the streams are shorter than one window."""
    x = np.asarray(x, np.float64)
    y = np.asarray(y, np.float64)
    px, py = x @ a, y @ b
    v = []
    for start in range(0, len(x) - window + 1, hop):
        wx, wy = px[start:start + window], py[start:start + window]
        for i in range(a.shape[1]):
            dx, dy = wx[:, i] - wx[:, i].mean(), wy[:, i] - wy[:, i].mean()
            den = math.sqrt((dx * dx).sum() * (dy * dy).sum())
            v.append((dx * dy).sum() / den if den > 0 else 0.0)
    return np.array(v)


def projected_local_cca(a, b, x, y, window, hop):
    """Mean over full windows and canonical pairs of projected_window_correlations. None when
    the streams are shorter than one window."""
    if len(x) < window:
        return None
    return float(np.mean(projected_window_correlations(a, b, x, y, window, hop)))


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


def pooled_projections(pairs, reg, fit_frames=20000):
    """A linear CCA on the pooled frames of [(x, y), ...] (at most fit_frames, evenly spaced);
    None when there are no more frames than dims."""
    if not pairs:
        return None
    x = np.concatenate([np.asarray(p, np.float64) for p, _ in pairs])
    y = np.concatenate([np.asarray(q, np.float64) for _, q in pairs])
    if len(x) > fit_frames:
        idx = np.round(np.linspace(0, len(x) - 1, fit_frames)).astype(int)
        x, y = x[idx], y[idx]
    if len(x) <= max(x.shape[1], y.shape[1]):
        return None
    a, b, _ = cca_projections(x, y, reg)
    return a, b


def set_local_cca(evaluated, training, fit, window, hop, reg, fit_frames=20000):
    """Local CCA of a set of sequences [(x, y), ...] under a named fit (docs/fidelity.md item 2):
    "per_sequence" fits each sequence on itself (eq. 3.7 as written; sequences with no more frames
    than dims are left out), "evaluated_set" fits once on the pooled frames of the evaluated set,
    "training_set" once on the pooled training pairs. The score is the mean over the sequences
    of at least `window` frames; None when none can be scored."""
    if fit not in ("per_sequence", "evaluated_set", "training_set"):
        raise ValueError("unknown CCA fit %r" % fit)
    proj = None
    if fit != "per_sequence":
        proj = pooled_projections(training if fit == "training_set" else evaluated, reg, fit_frames)
        if proj is None:
            return None
    v = []
    for x, y in evaluated:
        if len(x) < window:
            continue
        if proj is None:
            if len(x) <= max(np.shape(x)[1], np.shape(y)[1]):
                continue
            v.append(local_cca(x, y, window, hop, reg))
        else:
            v.append(projected_local_cca(proj[0], proj[1], x, y, window, hop))
    return float(np.mean(v)) if v else None


def scale_subject_sets(sets, scaling):
    """Per-subject feature sets [n_i, D] scaled for a cross-subject comparison (Table 3.2;
    docs/fidelity.md item 7): "pooled" z-scores every set with the statistics of all sets
    together, "none" leaves them, "per_subject" z-scores each with its own (population std;
    a constant dimension keeps a unit scale)."""
    sets = [np.asarray(s, np.float64) for s in sets]

    def z(x, mean, std):
        return (x - mean) / np.where(std > 0, std, 1.0)

    if scaling == "per_subject":
        return [z(s, s.mean(0), s.std(0)) for s in sets]
    if scaling == "pooled":
        pooled = np.concatenate(sets)
        return [z(s, pooled.mean(0), pooled.std(0)) for s in sets]
    if scaling == "none":
        return sets
    raise ValueError("unknown subject scaling %r" % scaling)


def rotvec_to_matrix(r):
    """Rotation vectors [T, 3] (rad) -> rotation matrices [T, 3, 3] (Rodrigues' formula)."""
    r = np.atleast_2d(np.asarray(r, np.float64))
    th = np.linalg.norm(r, axis=1)
    k = np.where(th[:, None] > 0, r / np.where(th > 0, th, 1)[:, None], 0.0)
    kx = np.zeros((len(r), 3, 3))
    kx[:, 0, 1], kx[:, 0, 2], kx[:, 1, 2] = -k[:, 2], k[:, 1], -k[:, 0]
    kx[:, 1, 0], kx[:, 2, 0], kx[:, 2, 1] = k[:, 2], -k[:, 1], k[:, 0]
    s, c = np.sin(th)[:, None, None], np.cos(th)[:, None, None]
    return np.eye(3)[None] + s * kx + (1 - c) * (kx @ kx)


def matrix_to_rotvec(m):
    """Rotation matrices [T, 3, 3] -> rotation vectors [T, 3] (angles below pi)."""
    m = np.asarray(m, np.float64)
    th = np.arccos(np.clip((np.trace(m, axis1=1, axis2=2) - 1) / 2, -1, 1))
    w = np.stack([m[:, 2, 1] - m[:, 1, 2], m[:, 0, 2] - m[:, 2, 0], m[:, 1, 0] - m[:, 0, 1]], 1)
    sin = np.sin(th)
    scale = np.where(sin > 1e-12, th / (2 * np.where(sin > 1e-12, sin, 1)), 0.5)
    return w * scale[:, None]


def mean_orientation(r):
    """The mean orientation of rotation vectors [T, 3]: the unit quaternion q maximising
    sum_t (q . q_t)^2, the principal eigenvector of sum_t q_t q_t^T (Markley et al. 2007), as a
    rotation vector [3]."""
    r = np.asarray(r, np.float64)
    th = np.linalg.norm(r, axis=1)
    axis = r / np.where(th > 0, th, 1)[:, None]
    q = np.c_[np.cos(th / 2), axis * np.sin(th / 2)[:, None]]  # (w, x, y, z)
    w, v = np.linalg.eigh(q.T @ q)
    m = v[:, -1]
    if m[0] < 0:
        m = -m
    half = math.atan2(np.linalg.norm(m[1:]), m[0])
    n = np.linalg.norm(m[1:])
    return m[1:] / n * 2 * half if n > 0 else np.zeros(3)


def relative_to(r, ref):
    """Rotation vectors R_t . R_ref^-1 (the rotation from the reference pose to frame t in the
    fixed axes; docs/fidelity.md item 0), by rotation matrices."""
    return matrix_to_rotvec(rotvec_to_matrix(r) @ rotvec_to_matrix(ref)[0].T[None])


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


def detrend(x):
    """x minus its least-squares line a + b·i over i = 0..N-1 (scipy.signal.detrend's
    "linear"), by numpy's least squares."""
    x = np.asarray(x, np.float64)
    n = len(x)
    if n < 2:
        return np.zeros_like(x)
    a = np.c_[np.ones(n), np.arange(n, dtype=np.float64)]
    return x - a @ np.linalg.lstsq(a, x, rcond=None)[0]


def ampd(x):
    """AMPD peaks (Scholkmann, Boss & Wolf 2012, as docs/metrics.md states them) from the
    definition, scale by scale: on the detrended signal, sample i is a maximum at scale k when
    k <= i <= N-1-k and x_i > x_(i-k) and x_i > x_(i+k); for k = 1..L, L = ceil(N/2) - 1, the
    scalogram row sum is gamma_k = N - (maxima at scale k); lambda is the first k of least
    gamma_k; the peaks are the samples that are maxima at every scale 1..lambda. No maximum at
    any scale: no peaks."""
    x = detrend(x)
    n = len(x)
    levels = (n + 1) // 2 - 1

    def maxima(k):
        i = np.arange(k, n - k)
        out = np.zeros(n, bool)
        out[i] = (x[i] > x[i - k]) & (x[i] > x[i + k])
        return out

    gamma = [n - int(maxima(k).sum()) for k in range(1, levels + 1)]
    if not gamma or min(gamma) == n:
        return np.array([], np.int64)
    scale = int(np.argmin(gamma)) + 1
    at_all = np.ones(n, bool)
    for k in range(1, scale + 1):
        at_all &= maxima(k)
    return np.flatnonzero(at_all)


def twv_counts(ref_peaks, pred_peaks, window=51, false_alarms="every_unmatched", guard=21):
    """(N_correct, N_spurious) of predicted against reference peak frames (thesis eq. 3.8;
    docs/metrics.md): pairs with |p - r| <= (window - 1)/2 matched one to one, nearest first
    (ties: earlier r, then earlier p). "every_unmatched": every unmatched predicted peak is a
    false alarm; "outside_guard": not those within (guard - 1)/2 of a matched reference peak."""
    half = (window - 1) // 2
    pairs = sorted((abs(int(p) - int(r)), int(r), int(p)) for r in ref_peaks for p in pred_peaks
                   if abs(int(p) - int(r)) <= half)
    used_r, used_p = set(), set()
    for _, r, p in pairs:
        if r not in used_r and p not in used_p:
            used_r.add(r)
            used_p.add(p)
    unmatched = [int(p) for p in pred_peaks if int(p) not in used_p]
    if false_alarms == "outside_guard":
        g = (guard - 1) // 2 if guard > 0 else -1
        unmatched = [p for p in unmatched if not any(abs(p - r) <= g for r in used_r)]
    elif false_alarms != "every_unmatched":
        raise ValueError("unknown false-alarm counting %r" % false_alarms)
    return len(used_p), len(unmatched)


def pooled_twv(streams, false_alarms="every_unmatched", beta=9.9):
    """TWV of head motion [(reference, prediction, speaking mask), ...] (rotation vectors [T, 3]
    and a 0/1 mask [T]), pooled over the streams (docs/metrics.md): the peak signal is the
    rotation angle |r| per frame, AMPD peaks on speaking frames count, N_NT = T_speech - N_true
    per stream; P_miss = 1 - sum N_correct / sum N_true, P_FA = sum N_spurious / sum N_NT,
    TWV = 1 - P_miss - beta P_FA. Returns a dict like results.json's twv entry."""
    n_true = n_correct = n_spurious = 0
    n_nt = 0.0
    for ref, pred, speaking in streams:
        mask = np.asarray(speaking).astype(bool).reshape(-1)
        rp = [i for i in ampd(np.linalg.norm(np.asarray(ref, np.float64), axis=1)) if mask[i]]
        pp = [i for i in ampd(np.linalg.norm(np.asarray(pred, np.float64), axis=1)) if mask[i]]
        correct, spurious = twv_counts(rp, pp, false_alarms=false_alarms)
        n_true += len(rp)
        n_correct += correct
        n_spurious += spurious
        n_nt += int(mask.sum()) - len(rp)
    p_miss = 1 - n_correct / n_true if n_true > 0 else 0.0
    p_fa = n_spurious / n_nt
    return {"n_true": n_true, "n_correct": n_correct, "n_spurious": n_spurious, "p_miss": p_miss, "p_fa": p_fa,
            "twv": 1 - p_miss - beta * p_fa}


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
