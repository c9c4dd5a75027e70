"""Recomputes numbers of a recipe's tables from its saved predictions with numpy
(tests/cli/numpy_reference.py; RUN/config.yaml read with python3-yaml), rejects non-finite cells and checks plausibility bands.

usage: recipe_numbers.py ch3|ch4|ch5 RUN_DIR
Exit 1 with the first disagreement; prints what was recomputed.
"""
import glob
import json
import math
import os
import sys

import numpy as np
import yaml

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from numpy_reference import (local_cca, nmse, non_finite, pooled_twv, scale_subject_sets,  # noqa: E402
                             set_local_cca, stack_frames, standardise, symmetric_kl)


def fail(msg):
    raise SystemExit("FAIL: " + msg)


def close(name, got, want, tol, missing_ok=False):
    """got (results.json) within tol of want (numpy); with missing_ok, both missing (a score that
    cannot be computed, e.g. a per-sequence CCA fit on fewer frames than dims) also agree."""
    if missing_ok and got is None and want is None:
        print("%-60s results –  numpy – (not computable)" % name)
        return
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


def check_peaks_twv(name, tw, ref, preds, speaking, false_alarms):
    """TWV recomputed from the saved motion: AMPD peaks of the reference and the prediction on
    the speaking frames, their matching and the pooled counts (numpy_reference.pooled_twv), then
    TWV, against results.json (counts exactly, rates to 1e-9)."""
    want = pooled_twv([(ref[i], preds[i], speaking[i]) for i in sorted(ref)], false_alarms)
    for k in ("n_true", "n_correct", "n_spurious"):
        if tw[k] != want[k]:
            fail("%s TWV %s: results.json %r, numpy %r" % (name, k, tw[k], want[k]))
    for k in ("p_miss", "p_fa", "twv"):
        close("%s TWV %s from AMPD peaks (%d true, %d correct, %d spurious)" % (name, k, want["n_true"],
              want["n_correct"], want["n_spurious"]), tw[k], want[k], 1e-9)


def protocol(r, key, choices):
    """A protocol choice the run states in results.json ("protocol", docs/fidelity.md)."""
    v = r.get("protocol", {}).get(key)
    if v not in choices:
        fail("results.json states no protocol.%s among %s (got %r)" % (key, "/".join(choices), v))
    return v


def config(run):
    """The run's resolved configuration (RUN/config.yaml, written by the recipe)."""
    return yaml.safe_load(open(os.path.join(run, "config.yaml")))


def reference(run, subject):
    """{part: {recording: motion}} of a chapter-3 subject (predictions/<subject>/reference/)."""
    return {p: arrays(os.path.join(run, "predictions", subject, "reference", p)) for p in ("train", "valid", "test")}


def standardised(ref, part):
    """{recording: motion} of `part` standardised on the subject's training frames, as the
    recipe's motion normaliser does."""
    names = list(ref[part])
    return dict(zip(names, standardise(list(ref["train"].values()), [ref[part][i] for i in names])))


def check_analysis(label, analysis, folders, window, hop):
    """Fig. 3.5's feature CCA and Table 3.4's chance level of the subjects of one corpus's
    `analysis` (results.json), from the standardised features and motion the analysis saved
    (<folder>/<subject>/<kind>/<part>_<id>.npy; folders[0] is the corpus's own, the others hold
    chance partners)."""
    for s, kinds in analysis["feature_cca"].items():
        y = arrays(os.path.join(folders[0], s, "motion"))
        if not y:
            fail("%s %s: no saved analysis motion" % (label, s))
        for kind, got in kinds.items():
            x = arrays(os.path.join(folders[0], s, kind), y)
            ccas = [local_cca(x[i], y[i], window, hop, reg=1e-6) for i in sorted(y) if len(y[i]) >= window]
            close("%s %s %s feature local CCA (fig. 3.5)" % (label, s, kind), got, float(np.mean(ccas)), 1e-5)
    for s, partner in analysis.get("chance_partner", {}).items():
        mine = arrays(os.path.join(folders[0], s, "motion"))
        other = next(arrays(os.path.join(f, partner, "motion")) for f in folders
                     if os.path.isdir(os.path.join(f, partner, "motion")))
        a = mine[sorted(k for k in mine if k.startswith("test_"))[0]]
        b = other[sorted(k for k in other if k.startswith("test_"))[-1]]
        n = min(len(a), len(b))
        want = local_cca(a[:n], b[:n], window, hop, reg=1e-6)
        close("%s %s chance local CCA against %s (table 3.4)" % (label, s, partner), analysis["chance"][s], want, 1e-6)


def ch3(run):
    r = load_results(run, "results", "analysis", "embedding")
    false_alarms = protocol(r, "twv_false_alarms", ("every_unmatched", "outside_guard"))
    cfg = config(run)
    window, hop = cfg["eval"]["cca_window"], cfg["eval"]["cca_hop"]
    width = cfg["cccae"]["width"]
    for s, systems in r["results"].items():
        pdir = os.path.join(run, "predictions", s)
        ref = reference(run, s)
        if not ref["test"] or not ref["train"]:
            fail("subject %s: no saved reference motion" % s)
        speaking = {p: arrays(os.path.join(pdir, "speaking", p), ref[p]) for p in ("train", "test")}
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
            # Table 3.5: TWV from its counts, and from the peaks of the saved motion.
            check_twv("%s %s" % (s, sysname), by_filter["postfilter"]["test"]["twv"])
            check_peaks_twv("%s %s test after the post-filter (table 3.5)" % (s, sysname),
                            by_filter["postfilter"]["test"]["twv"], ref["test"],
                            arrays(os.path.join(pdir, sysname, "postfiltered"), ref["test"]), speaking["test"],
                            false_alarms)
            for part in ("train", "test"):
                check_peaks_twv("%s %s %s" % (s, sysname, part), by_filter["none"][part]["twv"], ref[part],
                                arrays(os.path.join(pdir, sysname), ref[part]), speaking[part], false_alarms)
        # Table 3.1: local CCA (covariance ridge 1e-6) of the CCCAE bottleneck with head motion
        # standardised on the subject's training frames.
        for name, parts in r["embedding"][s]["table"].items():
            for part, cell in parts.items():
                embs = arrays(os.path.join(run, "embeddings", s, name), ref[part])
                z = standardised(ref, part)
                ccas = [local_cca(embs[i], z[i], window, hop, reg=1e-6) for i in ref[part]]
                ccas = [c for c in ccas if c is not None]
                if ccas:
                    close("%s %s %s bottleneck local CCA (table 3.1)" % (s, name, part), cell["cca"],
                          float(np.mean(ccas)), 1e-6)
    # Fig. 3.5 and Table 3.4 of the main corpus and of every corpus under `benchmarks`.
    main = os.path.join(run, "analysis")
    check_analysis("main", r["analysis"], [main], window, hop)
    for name, b in r.get("benchmarks", {}).items():
        check_analysis(name, b["analysis"], [os.path.join(run, "benchmarks", name, "analysis"), main], window, hop)
        rows = {row[0]: row[1] for row in r["tables"]["table_3_4"]["rows"]}
        for s in b["subjects"]:
            if "%s %s" % (name, s) not in rows:
                fail("Table 3.4 has no row for %s %s" % (name, s))
    # Fig. 3.5 on the test recordings: the width-`width` AE and CCCAE embeddings (standardised on
    # their training segments, as the recipe attaches them) against the analysis's motion; the
    # feature kinds are the analysis's values.
    fig35 = r["figures"]["fig_3_5"]
    for s in r["results"]:
        y = {k[len("test_"):]: v for k, v in arrays(os.path.join(main, s, "motion")).items()}
        train_ids = stems(os.path.join(run, "predictions", s, "reference", "train"))
        for kind, name in (("wav_ae", "ae%d" % width), ("wav_cccae", "cccae%d" % width)):
            folder = os.path.join(run, "embeddings", s, name)
            train = [np.load(os.path.join(folder, i + ".npy")) for i in train_ids]
            x = dict(zip(sorted(y), standardise(train, [np.load(os.path.join(folder, i + ".npy")) for i in sorted(y)])))
            ccas = [local_cca(x[i], y[i], window, hop, reg=1e-6) for i in sorted(y) if len(y[i]) >= window]
            close("%s %s test local CCA (fig. 3.5)" % (s, kind), fig35[s][kind], float(np.mean(ccas)), 1e-4)
        for kind, v in r["analysis"]["feature_cca"][s].items():
            close("%s %s fig. 3.5 bar = analysis" % (s, kind), fig35[s][kind], v, 1e-12)
    # Fig. 3.7's training panels: every full-network epoch of each regressor's metrics.jsonl.
    for s, by_sys in r["figures"]["fig_3_7_training"].items():
        for sysname, curve in by_sys.items():
            lines = [json.loads(l) for l in open(os.path.join(run, "models", s, sysname, "metrics.jsonl"))]
            full = [m for m in lines if m["stage"] == "full"]
            if curve["epoch"] != [m["epoch"] for m in full] or not full:
                fail("%s %s: fig. 3.7 epochs %r, metrics.jsonl %r" % (s, sysname, curve["epoch"], [m["epoch"] for m in full]))
            for key in ("train_loss", "valid_loss"):
                for got, m in zip(curve[key], full):
                    close("%s %s epoch %d %s (fig. 3.7)" % (s, sysname, m["epoch"], key), got, m[key], 1e-12)
    # Figs. 3.8-3.11: the first test recording of every subject, every system post-filtered.
    for s, by_sys in r["figures"]["examples"].items():
        pdir = os.path.join(run, "predictions", s)
        ref = reference(run, s)["test"]
        for sysname, ex in by_sys.items():
            i = ex["recording"]
            if i != sorted(ref)[0]:
                fail("%s %s: the example is %s, not the first test recording" % (s, sysname, i))
            pred = arrays(os.path.join(pdir, sysname, "postfiltered"), [i])
            check_scores("%s %s example %s (figs. 3.8-3.11)" % (s, sysname, i), ex, {i: ref[i]}, pred, window, hop)
            check_peaks_twv("%s %s example %s" % (s, sysname, i), ex["twv"], {i: ref[i]}, pred,
                            arrays(os.path.join(pdir, "speaking", "test"), [i]), false_alarms)
    subjects = sorted(r["results"])
    if len(subjects) > 1:
        # Table 3.4: chance level = local CCA of subject i's first test recording against the
        # last test recording of the next subject (unsynchronised), cut to the shorter.
        for k, s in enumerate(subjects):
            t = subjects[(k + 1) % len(subjects)]
            a = standardised(reference(run, s), "test")
            b = standardised(reference(run, t), "test")
            a, b = a[sorted(a)[0]], b[sorted(b)[-1]]
            n = min(len(a), len(b))
            want = local_cca(a[:n], b[:n], window, hop, reg=1e-6)
            close("%s chance local CCA (table 3.4)" % s, r["analysis"]["chance"][s], want, 1e-6)
            if not abs(want) < 0.5:
                fail("%s: unsynchronised local CCA %r is not near chance" % (s, want))
        # Table 3.2: symmetric KL between the subjects' training frames of each feature and of
        # the width-`width` AE and CCCAE bottlenecks (in their own units, as saved), scaled as the
        # run's protocol.subject_scaling states.
        scaling = protocol(r, "subject_scaling", ("pooled", "none", "per_subject"))
        cells = {row[0]: row[1] for row in r["tables"]["table_3_2"]["rows"]}
        # The feature rows likewise, from each subject's training features in their own units
        # (features/<subject>/<kind>_train.npy).
        rows = [(label, None, kind) for label, kind in (("F0+Energy", "prosody"), ("FBank", "fbank"),
                                                          ("MFCC", "mfcc"), ("Waveform", "wave"))]
        rows += [("Wav_AE", "ae%d" % width, None), ("Wav_CCCAE", "cccae%d" % width, None)]
        for label, name, kind in rows:
            raw = []
            for s in subjects:
                if kind is not None:
                    raw.append(np.load(os.path.join(run, "features", s, kind + "_train.npy")))
                    continue
                train = list(arrays(os.path.join(run, "embeddings", s, name),
                                    stems(os.path.join(run, "predictions", s, "reference", "train"))).values())
                raw.append(np.concatenate(train))
            sets = scale_subject_sets(raw, scaling)
            kls = [symmetric_kl(sets[i], sets[j]) for i in range(len(sets)) for j in range(i + 1, len(sets))]
            close("%s symmetric KL, subjects scaled %s (table 3.2, 3 decimals)" % (label, scaling),
                  float(cells[label]), float(np.mean(kls)), 6e-4)


def ch4(run):
    r = load_results(run, "evaluation")
    cfg = config(run)
    window, hop = cfg["eval"]["cca_window"], cfg["eval"]["cca_hop"]
    for corpus, subjects in r["evaluation"].items():
        for s, ev in subjects.items():
            pdir = os.path.join(run, corpus, "predictions", s)
            for part in ("train", "test"):
                ref = arrays(os.path.join(pdir, "reference", part))
                if not ref:
                    fail("%s %s: no saved %s reference motion" % (corpus, s, part))
                speaking = arrays(os.path.join(pdir, "speaking", part), ref)
                for sysname, parts in ev["systems"].items():
                    name = "%s %s %s %s" % (corpus, s, sysname, part)
                    preds = arrays(os.path.join(pdir, sysname), ref)
                    check_scores(name, parts[part], ref, preds, window, hop)
                    check_twv(name, parts[part]["twv"])
                    check_peaks_twv(name, parts[part]["twv"], ref, preds, speaking, "every_unmatched")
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
    # Table 5.2, the stacked-feature rows: linear CCA of the stacked waveform or MFCC frames
    # with body motion, fitted as the run's analysis.cca_fit states, local CCA per part.
    cfg = config(run)
    an, ev = cfg["analysis"], cfg["eval"]
    fit = protocol(r, "cca_fit", ("per_sequence", "evaluated_set", "training_set"))
    ref = {p: arrays(os.path.join(pdir, "reference", p)) for p in ("train", "valid")}
    for kind in ("wave", "mfcc"):
        feats = {p: arrays(os.path.join(run, "features", kind, p), ref[p]) for p in ref}
        for w in an["widths"]:
            pairs = {p: [(stack_frames(feats[p][i], (w - 1) // 2), ref[p][i]) for i in ref[p]] for p in ref}
            for p in ref:
                want = set_local_cca(pairs[p], pairs["train"], fit, ev["cca_window"], ev["cca_hop"], an["reg"],
                                     an.get("fit_frames", 20000))
                close("%s x%d %s local CCA, fit on %s (table 5.2)" % (kind, w, p, fit),
                      r["stacking"][kind][str(w)][p], want, 1e-4, missing_ok=True)
    # Table 5.2, the DCCCAE and double-DCCCAE rows: the same local CCA of the saved embeddings
    # (features/<name>/<part>/) with body motion.
    rows = [("dcccae" + w, cells) for w, cells in r["dcccae"].items()] + list(r["ddcccae"].items())
    if not rows:
        fail("results.json has no DCCCAE rows")
    for name, cells in rows:
        pairs = {p: [(x, ref[p][i]) for i, x in arrays(os.path.join(run, "features", name, p), ref[p]).items()]
                 for p in ref}
        for p in ref:
            want = set_local_cca(pairs[p], pairs["train"], fit, ev["cca_window"], ev["cca_hop"], an["reg"],
                                 an.get("fit_frames", 20000))
            close("%s %s local CCA, fit on %s (table 5.2)" % (name, p, fit), cells.get(p), want, 1e-4,
                  missing_ok=True)


if __name__ == "__main__":
    kind, run = sys.argv[1], sys.argv[2]
    {"ch3": ch3, "ch4": ch4, "ch5": ch5}[kind](run)
    print("%s numbers recomputed from the saved predictions: ok" % kind)
