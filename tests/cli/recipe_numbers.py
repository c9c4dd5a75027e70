"""Recomputes numbers of a recipe's tables from its saved predictions with numpy
(tests/cli/numpy_reference.py), rejects non-finite cells and checks plausibility bands.

usage: recipe_numbers.py ch3|ch4|ch5 RUN_DIR
Exit 1 with the first disagreement; prints what was recomputed.
"""
import glob
import json
import math
import os
import sys

import numpy as np

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from numpy_reference import local_cca, nmse, non_finite  # noqa: E402


def fail(msg):
    raise SystemExit("FAIL: " + msg)


def close(name, got, want, tol):
    if got is None or want is None or not abs(got - want) <= tol * max(1.0, abs(want)):
        fail("%s: results.json %r, numpy %r" % (name, got, want))
    print("%-60s results %.6f  numpy %.6f" % (name, got, want))


def stems(folder):
    return sorted(os.path.splitext(os.path.basename(p))[0] for p in glob.glob(os.path.join(folder, "*.npy")))


def table_cells(r):
    """Every cell of every table that is not a label or the missing mark must be finite."""
    for name, t in r.get("tables", {}).items():
        for row in t.get("rows", []):
            for c in row:
                if isinstance(c, str):
                    try:
                        v = float(c)
                    except ValueError:
                        continue  # a label or "–"
                    if not math.isfinite(v):
                        fail("table %s has a non-finite cell: %s" % (name, row))


def load_results(run, *keys):
    """results.json of RUN with finite table cells and finite numbers under the given keys."""
    r = json.load(open(os.path.join(run, "results.json")))
    table_cells(r)
    for key in keys:
        node = r
        for k in key.split("."):
            node = node[k]
        bad = non_finite(node, key)
        if bad:
            fail("non-finite values: %s" % bad[:5])
    return r


def arrays(folder, names=None):
    """{stem: array} of the .npy files in folder (or of `names` there)."""
    return {i: np.load(os.path.join(folder, i + ".npy")) for i in (stems(folder) if names is None else names)}


def check_scores(name, got, ref, preds, window, hop):
    """NMSE and local CCA of a system on a part, as the mean over its recordings, against the
    results; the NMSE within a plausible band (a still prediction scores 1)."""
    close(name + " NMSE", got["nmse"], float(np.mean([nmse(ref[i], preds[i]) for i in ref])), 1e-5)
    ccas = [c for c in (local_cca(ref[i], preds[i], window, hop) for i in ref) if c is not None]
    if ccas:
        close(name + " local CCA", got["local_cca"], float(np.mean(ccas)), 1e-4)
    if not 0 < got["nmse"] < 20:
        fail("%s NMSE %r outside (0, 20)" % (name, got["nmse"]))


def check_twv(name, tw):
    """TWV's own arithmetic (thesis eq. 3.8, β = 9.9) from the counts it reports."""
    if tw["n_true"] > 0:
        close(name + " P_miss = 1 - N_correct/N_true", tw["p_miss"], 1 - tw["n_correct"] / tw["n_true"], 1e-9)
    close(name + " TWV = 1 - P_miss - 9.9 P_FA", tw["twv"], 1 - tw["p_miss"] - 9.9 * tw["p_fa"], 1e-9)


def ch3(run):
    r = load_results(run, "results.results", "results.analysis", "results.embedding")
    res = r["results"]
    window, hop = 300, 150
    for s, systems in res["results"].items():
        pdir = os.path.join(run, "predictions", s)
        ref = {p: arrays(os.path.join(pdir, "reference", p)) for p in ("train", "valid", "test")}
        if not ref["test"] or not ref["train"]:
            fail("subject %s: no saved reference motion" % s)
        # A still prediction (the reference's own mean) scores NMSE 1 under this definition.
        for i, y in ref["test"].items():
            assert abs(nmse(y, np.tile(y.mean(0), (len(y), 1))) - 1) < 1e-9
        # Table 3.3: NMSE and local CCA of every system, regressor output (filter "none") and
        # after the post-filter, from the saved predictions.
        for sysname, by_filter in systems.items():
            for part in ("train", "test"):
                check_scores("%s %s %s (table 3.3)" % (s, sysname, part), by_filter["none"][part], ref[part],
                             arrays(os.path.join(pdir, sysname), ref[part]), window, hop)
            check_scores("%s %s test after the post-filter" % (s, sysname), by_filter["postfilter"]["test"],
                         ref["test"], arrays(os.path.join(pdir, sysname, "postfiltered"), ref["test"]), window, hop)
            # Table 3.5: TWV from its counts.
            check_twv("%s %s" % (s, sysname), by_filter["postfilter"]["test"]["twv"])
        # Table 3.1: local CCA of the CCCAE bottleneck with head motion.
        for name, parts in res["embedding"][s]["table"].items():
            for part, cell in parts.items():
                embs = arrays(os.path.join(run, "embeddings", s, name), ref[part])
                ccas = [local_cca(embs[i], ref[part][i], window, hop, reg=1e-6) for i in ref[part]]
                ccas = [c for c in ccas if c is not None]
                if ccas:
                    close("%s %s %s bottleneck local CCA (table 3.1)" % (s, name, part), cell["cca"], float(np.mean(ccas)), 2e-3)
    # Table 3.4: chance level = local CCA of subject i's first test recording against the last
    # test recording of the next subject (unsynchronised), truncated to the shorter.
    subjects = sorted(res["results"])
    if len(subjects) > 1:
        for k, s in enumerate(subjects):
            t = subjects[(k + 1) % len(subjects)]
            a = [np.load(p) for p in sorted(glob.glob(os.path.join(run, "predictions", s, "reference", "test", "*.npy")))][0]
            b = [np.load(p) for p in sorted(glob.glob(os.path.join(run, "predictions", t, "reference", "test", "*.npy")))][-1]
            n = min(len(a), len(b))
            want = local_cca(a[:n], b[:n], window, hop, reg=1e-6)
            close("%s chance local CCA (table 3.4)" % s, res["analysis"]["chance"][s], want, 2e-3)
            if not abs(want) < 0.5:
                fail("%s: unsynchronised local CCA %r is not near chance" % (s, want))


def ch4(run):
    r = load_results(run, "evaluation")
    window, hop = 300, 150
    for corpus, subjects in r["evaluation"].items():
        for s, ev in subjects.items():
            pdir = os.path.join(run, corpus, "predictions", s)
            for part in ("train", "test"):
                ref = arrays(os.path.join(pdir, "reference", part))
                if not ref:
                    fail("%s %s: no saved %s reference motion" % (corpus, s, part))
                for sysname, parts in ev["systems"].items():
                    name = "%s %s %s %s" % (corpus, s, sysname, part)
                    check_scores(name, parts[part], ref, arrays(os.path.join(pdir, sysname), ref), window, hop)
                    check_twv(name, parts[part]["twv"])
            # The anchor is natural but unsynchronised motion: its local CCA is near chance.
            a = ev["anchor"]["test"]
            if a["local_cca"] is not None and not abs(a["local_cca"]) < 0.5:
                fail("%s %s: anchor local CCA %r is not near chance" % (corpus, s, a["local_cca"]))


def ch5(run):
    r = load_results(run, "results")
    pdir = os.path.join(run, "predictions")
    for part in ("train", "valid"):
        ref = arrays(os.path.join(pdir, "reference", part))
        if not ref:
            fail("no saved %s reference motion" % part)
        for sysname, by_filter in r["results"].items():
            preds = arrays(os.path.join(pdir, sysname, part), ref)
            # Table 5.3's MSE: standardised motion, mean over the sequences of the part.
            got = by_filter["none"][part]["mse"]
            close("%s %s MSE (table 5.3)" % (sysname, part), got,
                  float(np.mean([((preds[i].astype(np.float64) - ref[i]) ** 2).mean() for i in ref])), 1e-5)
            # A still prediction of standardised motion (zeros) has MSE ≈ 1 on training data;
            # a system scored far beyond that has diverged.
            if part == "train":
                still = float(np.mean([(ref[i].astype(np.float64) ** 2).mean() for i in ref]))
                if not 0.5 < still < 1.5:
                    fail("standardised training motion has mean square %r, not about 1" % still)
            if not 0 <= got < 20:
                fail("%s %s MSE %r outside [0, 20)" % (sysname, part, got))


if __name__ == "__main__":
    kind, run = sys.argv[1], sys.argv[2]
    {"ch3": ch3, "ch4": ch4, "ch5": ch5}[kind](run)
    print("%s numbers recomputed from the saved predictions: ok" % kind)
