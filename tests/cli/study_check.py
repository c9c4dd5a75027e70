"""Checks of `motion study` (tests/cli/study_test.sh), one subcommand each; any failure raises.

  fixtures DIR                 a study of 3 clips and 4 conditions (tone audio, head motion CSV)
  browser URL DB OUT           two raters complete every page in headless Chromium (WebDriver);
                               the database's rows must equal what was entered
  security URL STUDY_DIR       refusals over HTTP: traversal, bad ratings, a page twice, oversize
                               and garbage requests; no served page names a condition
  half URL OUT                 a rater submits two pages over HTTP (then the server is killed)
  resumed URL DB OUT           after a restart the two pages are stored and the rater goes on at page 2
  synth CSV STUDY STRICT       a larger answers CSV (and STRICT, the study with max_difference 30) with ties, zero differences and one inattentive rater
  scipy CSV STUDY RESULTS      results.json against scipy.stats (ttest_rel, wilcoxon, binomtest,
                               t.interval) and Holm by hand, to 1e-9 (the t intervals to 1e-7)
"""
import csv
import http.client
import json
import math
import os
import random
import re
import socket
import sqlite3
import sys
import time
import urllib.parse
import urllib.request
import wave

import numpy as np
import yaml

HERE = os.path.dirname(os.path.abspath(__file__))
CONDITIONS = ["ground_truth", "anchor", "sysA", "sysB"]


def fixtures(folder):
    os.makedirs(folder, exist_ok=True)
    clips = []
    for c in range(3):
        cid = "clip%d" % c
        os.makedirs(os.path.join(folder, cid), exist_ok=True)
        rate, n = 4000, 4000
        t = np.arange(n) / rate
        pcm = (0.3 * np.sin(2 * np.pi * (200 + 40 * c) * t) * 32767).astype("<i2")
        with wave.open(os.path.join(folder, cid, "audio.wav"), "wb") as w:
            w.setnchannels(1)
            w.setsampwidth(2)
            w.setframerate(rate)
            w.writeframes(pcm.tobytes())
        motion = {}
        for k, name in enumerate(CONDITIONS + ["reference"]):
            tt = np.arange(20) / 20.0
            rot = 0.1 * np.sin(tt[:, None] * (1 + k) + c + np.arange(3))
            path = os.path.join(cid, name + ".csv")
            np.savetxt(os.path.join(folder, path), np.column_stack([tt, rot]), delimiter=",",
                       header="time,rx,ry,rz", comments="", fmt="%.9f")
            motion[name] = path
        ref = motion.pop("reference")
        clips.append({"id": cid, "subject": "A", "audio": cid + "/audio.wav", "reference": ref, "motion": motion})
    study = {"study": "cli", "title": "CLI study", "seed": 5, "consent": "Consent text.",
             "instructions": "Rate each sample.",
             "mushra": {"question": "How appropriate are the head motions for the speech?", "conditions": CONDITIONS,
                        # The browser's raters rate at random: the attention check is left lenient here and
                        # made strict in the synthetic answers' copy of the study (synth).
                        "duplicate": "ground_truth", "max_difference": 100, "max_failures": 0,
                        "pairs": [["sysA", "sysB"], ["ground_truth", "sysA"]]},
             "ab": {"question": "Which head motion looks more natural?", "no_preference": True,
                    "pairs": [["sysA", "sysB"]]},
             "clips": clips}
    with open(os.path.join(folder, "study.yaml"), "w") as f:
        yaml.safe_dump(study, f, sort_keys=False)


def post_form(url, fields):
    data = urllib.parse.urlencode(fields).encode()
    with urllib.request.urlopen(urllib.request.Request(url, data=data, method="POST"), timeout=60) as r:
        return r.geturl(), r.read().decode()


def raw(port, method, target, body=b"", headers=None):
    c = http.client.HTTPConnection("127.0.0.1", port, timeout=30)
    c.putrequest(method, target, skip_accept_encoding=True)
    for k, v in (headers or {}).items():
        c.putheader(k, v)
    if body:
        c.putheader("Content-Length", str(len(body)))
    c.endheaders()
    if body:
        c.send(body)
    r = c.getresponse()
    out = (r.status, r.read().decode(errors="replace"), r.getheader("Location"))
    c.close()
    return out


def stored(db, token):
    con = sqlite3.connect(db)
    pages = {i: (k, s.split(","), a, b) for i, k, s, a, b in
             con.execute("SELECT idx, kind, shown, pair_a, pair_b FROM pages WHERE token = ?", (token,))}
    ratings = {}
    for idx, cond, score in con.execute("SELECT idx, condition, score FROM ratings WHERE token = ? ORDER BY idx, rowid",
                                        (token,)):
        ratings.setdefault(idx, []).append((cond, score))
    choices = {idx: (left, ch) for idx, left, ch in
               con.execute("SELECT idx, left, choice FROM choices WHERE token = ?", (token,))}
    submitted = {i for (i,) in con.execute("SELECT idx FROM submitted WHERE token = ?", (token,))}
    con.close()
    return pages, ratings, choices, submitted


def browser(url, db, out):
    sys.path.insert(0, HERE)
    from viewer_browser import Browser
    b = Browser(os.path.dirname(os.path.abspath(out)))
    rng = random.Random(11)
    entered = {}

    def click(css):
        el = b.s("POST", "/element", {"using": "css selector", "value": css})
        b.s("POST", "/element/%s/click" % list(el.values())[0], {})

    def current():
        return b.s("GET", "/url")

    def wait_url(pred):
        for _ in range(600):
            u = current()
            if pred(u):
                return u
            time.sleep(0.05)
        raise AssertionError("page did not change from " + current())

    try:
        for rater in range(2):
            b.s("POST", "/url", {"url": url + "/"})
            click("#consent")
            click("#start")
            u = wait_url(lambda u: "/page/" in u)
            token = re.search(r"/r/([0-9a-f]{32})/", u).group(1)
            mine = entered.setdefault(token, {})
            while "/done" not in u:
                idx = int(u.rsplit("/", 1)[1])
                sliders = b.js("return Array.from(document.querySelectorAll('input[type=range]')).map(e => e.id)")
                if sliders:
                    # The page refuses a submission without a 100.
                    b.js("document.querySelectorAll('input[type=range]').forEach(e => { e.value = 50; })")
                    click("#submit")
                    assert b.js("return document.getElementById('need100').hidden") is False, "no 100 accepted"
                    assert current() == u, "the page was submitted without a 100"
                    values = [rng.randint(0, 100) for _ in sliders]
                    values[rng.randrange(len(values))] = 100
                    for sid, v in zip(sliders, values):
                        b.js("var e = document.getElementById(arguments[0]); e.value = arguments[1];"
                             "e.dispatchEvent(new Event('input'));", sid, v)
                    shown = [b.js("return document.getElementById(arguments[0]).value", s) for s in
                             ["o" + s[1:] for s in sliders]]
                    assert shown == [str(v) for v in values], (shown, values)
                    mine[idx] = ("mushra", values)
                else:
                    choice = rng.choice(["left", "right", "none"])
                    click("#choice_" + choice)
                    mine[idx] = ("ab", choice)
                click("#submit")
                u = wait_url(lambda v, old=u: v != old)
            code = b.js("return document.getElementById('code').textContent")
            assert re.fullmatch(r"[0-9a-f]{8}", code), code
            print("rater %s...: %d pages, completion code %s" % (token[:8], len(mine), code))
    finally:
        b.close()
    # The database holds exactly what was entered.
    for token, mine in entered.items():
        pages, ratings, choices, submitted = stored(db, token)
        assert submitted == set(pages) == set(mine), (submitted, set(pages), set(mine))
        for idx, (kind, value) in mine.items():
            k, shown, a, bb = pages[idx]
            assert k == kind, (idx, k, kind)
            if kind == "mushra":
                assert [c for c, _ in ratings[idx]] == shown, (ratings[idx], shown)
                assert [s for _, s in ratings[idx]] == value, (ratings[idx], value)
            else:
                left, ch = choices[idx]
                assert left == shown[0]
                want = "none" if value == "none" else ("a" if shown[0 if value == "left" else 1] == a else "b")
                assert ch == want, (idx, ch, want)
    json.dump(entered, open(out, "w"))
    print("browser: 2 raters, every row equals what was entered")


def security(url, study_dir):
    port = int(urllib.parse.urlparse(url).port)
    final, page = post_form(url + "/start", {"consent": "yes"})
    token = re.search(r"/r/([0-9a-f]{32})/page/0", final).group(1)
    base = "/r/%s/page/" % token
    frames = re.findall(r'src="(/stimulus/[0-9a-f]{32}\.html)"', page)
    assert len(frames) == 6, frames
    n = len(re.findall(r'type="range"', page))
    texts = [page] + [raw(port, "GET", f)[1] for f in frames]
    for t in texts:
        for c in CONDITIONS + ["clip0", "clip1", "clip2", "study.yaml", "pages.json"]:
            assert c not in t, "a served page names " + c
    for target in ["/stimulus/../study.yaml", "/stimulus/..%2fstudy.yaml", "/stimulus/%2e%2e/private/pages.json",
                   "/private/pages.json", "/study.yaml", "/answers.sqlite", "/pages/", "/stimulus/",
                   "/stimulus/" + "a" * 32 + ".html", "/../study.yaml", "/r/%s/../../study.yaml" % token,
                   "/r/" + "0" * 32 + "/page/0"]:
        st = raw(port, "GET", target)[0]
        assert st == 404, (target, st)
    form = lambda vals: urllib.parse.urlencode({"s%d" % i: v for i, v in enumerate(vals)}).encode()
    hdr = {"Content-Type": "application/x-www-form-urlencoded"}
    for vals in ([101] + [100] * (n - 1), [-1] + [100] * (n - 1), ["50.5"] + [100] * (n - 1), [100] * (n - 1),
                 [0] * n):
        st = raw(port, "POST", base + "0", form(vals), hdr)[0]
        assert st == 400, (vals, st)
    assert raw(port, "POST", base + "99", form([100] * n), hdr)[0] == 404
    assert raw(port, "POST", base + "0", form([100] + [0] * (n - 1)), hdr)[0] == 303
    assert raw(port, "POST", base + "0", form([100] + [0] * (n - 1)), hdr)[0] == 409, "a page accepted twice"
    # Oversize body: 413, the connection closed; garbage bytes: 400; the server keeps serving.
    st = raw(port, "POST", base + "1", b"s0=" + b"1" * 200000, hdr)[0]
    assert st == 413, st
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(b"\x00\xff garbage \r\n\r\n")
        reply = s.recv(1000)
        assert reply.startswith(b"HTTP/1.1 400"), reply[:40]
    with socket.create_connection(("127.0.0.1", port), timeout=30) as s:
        s.sendall(b"GET /health HTTP/1.1\r\nHost: x\r\n")  # never finished: the server must not wait for it
        assert raw(port, "GET", "/health")[0] == 200
    con = sqlite3.connect(os.path.join(study_dir, "answers.sqlite"))
    got = con.execute("SELECT COUNT(*) FROM ratings WHERE token = ?", (token,)).fetchone()[0]
    assert got == n, got  # only the one accepted page
    print("security: traversal, bad ratings, a page twice, oversize and garbage requests refused; no names leak")


def half(url, out):
    final, page = post_form(url + "/start", {"consent": "yes"})
    token = re.search(r"/r/([0-9a-f]{32})/page/0", final).group(1)
    answers = []
    for idx in range(2):
        n = len(re.findall(r'type="range"', page))
        vals = [(7 * idx + 3 * i) % 100 for i in range(n)]
        vals[idx % n] = 100
        final, page = post_form(url + "/r/%s/page/%d" % (token, idx), {"s%d" % i: v for i, v in enumerate(vals)})
        answers.append(vals)
    assert final.endswith("/page/2"), final
    json.dump({"token": token, "answers": answers}, open(out, "w"))
    print("half: rater %s... submitted pages 0 and 1" % token[:8])


def resumed(url, db, out):
    d = json.load(open(out))
    token = d["token"]
    pages, ratings, _, submitted = stored(db, token)
    assert submitted == {0, 1}, submitted
    for idx in (0, 1):
        assert [s for _, s in ratings[idx]] == d["answers"][idx], (ratings[idx], d["answers"][idx])
    with urllib.request.urlopen(url + "/r/%s/" % token, timeout=60) as r:
        assert r.geturl().endswith("/page/2"), r.geturl()
    print("resumed: both pages submitted before SIGKILL are stored; the rater continues at page 2")


def synth(out, study_path, strict_path):
    s = yaml.safe_load(open(study_path))
    s["mushra"]["max_difference"] = 30
    with open(strict_path, "w") as f:
        yaml.safe_dump(s, f, sort_keys=False)
    rng = random.Random(3)
    conds = s["mushra"]["conditions"]
    base = {"ground_truth": 70, "anchor": 30, "sysA": 55, "sysB": 50}
    rows = []
    for r in range(24):
        rater = "r%02d" % r
        for p in range(6):
            scores = {c: min(100, max(0, base.get(c, 50) + rng.randint(-25, 25))) for c in conds}
            if p % 3 == 0:
                scores["sysB"] = scores["sysA"]  # zero differences
            scores[max(scores, key=scores.get)] = 100
            # The hidden duplicate: within 5 of the ground truth, except for the inattentive r00.
            dup = scores["ground_truth"] + rng.choice([0, 5, -5])
            if r == 0:
                dup = scores["ground_truth"] - 60 if scores["ground_truth"] >= 60 else scores["ground_truth"] + 40
            scores["ground_truth~duplicate"] = max(0, min(100, dup))
            for c, v in scores.items():
                rows.append([rater, "mushra", p, "clip%d" % (p % 3), c, max(0, min(100, v)), "", "", ""])
        for p in range(6, 9):
            left = rng.choice(["sysA", "sysB"])
            ch = rng.choices(["a", "b", "none"], weights=[5, 3, 1])[0]
            rows.append([rater, "ab", p, "clip%d" % (p % 3), "sysA", "", "sysB", left, ch])
    with open(out, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(["rater", "kind", "page", "clip", "condition", "score", "condition_b", "left", "choice"])
        w.writerows(rows)


def holm(ps):
    idx = [i for i, p in enumerate(ps) if not math.isnan(p)]
    idx.sort(key=lambda i: ps[i])
    out, run, m = [float("nan")] * len(ps), 0.0, len(idx)
    for r, i in enumerate(idx):
        run = max(run, min(1.0, ps[i] * (m - r)))
        out[i] = run
    return out


def close(got, want, what, tol=1e-9):
    if want is None or (isinstance(want, float) and math.isnan(want)):
        assert got is None, (what, got, want)
        return
    assert abs(got - want) <= tol * max(1.0, abs(want)), (what, got, want, got - want)


def scipy_check(path, study_path, results):
    from scipy import stats
    s = yaml.safe_load(open(study_path))
    m = s["mushra"]
    res = json.load(open(results))
    rows = list(csv.DictReader(open(path)))
    pages = {}
    for r in rows:
        if r["kind"] == "mushra":
            pages.setdefault((r["rater"], int(r["page"])), {})[r["condition"]] = float(r["score"])
    fails = {}
    for (rater, _), sc in pages.items():
        fails.setdefault(rater, 0)
        dup = m["duplicate"] + "~duplicate"
        if m["duplicate"] in sc and dup in sc and abs(sc[m["duplicate"]] - sc[dup]) > m["max_difference"]:
            fails[rater] += 1
    excluded = sorted(r for r, n in fails.items() if n > m["max_failures"])
    assert res["excluded"] == excluded, (res["excluded"], excluded)
    kept = {k: v for k, v in pages.items() if k[0] not in excluded}
    for c in res["conditions"]:
        x = np.array([sc[c["condition"]] for sc in kept.values() if c["condition"] in sc])
        assert c["n"] == len(x)
        close(c["mean"], float(np.mean(x)), "mean " + c["condition"])
        close(c["median"], float(np.median(x)), "median " + c["condition"])
        lo, hi = stats.t.interval(0.95, len(x) - 1, loc=np.mean(x), scale=stats.sem(x))
        # The t quantile comes from Boost.Math's inverse incomplete beta in C++ and from
        # scipy's stdtrit here: they agree to about 1e-9, not to the last bits (a run gave
        # 2.0e-09 on a bound near 1), so the bounds are compared to 1e-7; a wrong level or
        # degrees of freedom moves them by percent.
        close(c["ci95"][0], lo, "ci low " + c["condition"], tol=1e-7)
        close(c["ci95"][1], hi, "ci high " + c["condition"], tol=1e-7)
    tps, wps = [], []
    for pr, got in zip(m["pairs"], res["pairs"]):
        a = np.array([sc[pr[0]] for sc in kept.values() if pr[0] in sc and pr[1] in sc])
        b = np.array([sc[pr[1]] for sc in kept.values() if pr[0] in sc and pr[1] in sc])
        t = stats.ttest_rel(a, b)
        close(got["t"]["statistic"], t.statistic, "t " + str(pr))
        close(got["t"]["p"], t.pvalue, "t p " + str(pr))
        d = a - b
        nz = d[d != 0]
        exact = len(d) <= 50 and len(nz) == len(d) and len(np.unique(np.abs(nz))) == len(nz)
        w = stats.wilcoxon(a, b, method="exact" if exact else "approx")
        assert got["wilcoxon"]["method"] == ("wilcoxon exact" if exact else "wilcoxon normal"), got["wilcoxon"]
        close(got["wilcoxon"]["statistic"], w.statistic, "W " + str(pr))
        close(got["wilcoxon"]["p"], w.pvalue, "W p " + str(pr))
        tps.append(t.pvalue)
        wps.append(w.pvalue)
    for got, h in zip(res["pairs"], holm(tps)):
        close(got["t_holm"], h, "t Holm")
    for got, h in zip(res["pairs"], holm(wps)):
        close(got["wilcoxon_holm"], h, "W Holm")
    bps = []
    for pr, got in zip(s.get("ab", {}).get("pairs", []), res.get("preferences", [])):
        sel = [r for r in rows if r["kind"] == "ab" and r["rater"] not in excluded and r["condition"] == pr[0]
               and r["condition_b"] == pr[1]]
        ka = sum(r["choice"] == "a" for r in sel)
        kb = sum(r["choice"] == "b" for r in sel)
        assert (got["prefer_a"], got["prefer_b"]) == (ka, kb), (got, ka, kb)
        p = stats.binomtest(ka, ka + kb, 0.5).pvalue
        close(got["binomial"]["p"], p, "binomial " + str(pr))
        bps.append(p)
    for got, h in zip(res.get("preferences", []), holm(bps)):
        close(got["holm"], h, "binomial Holm")
    print("scipy: %d conditions, %d pairs, %d A/B pairs agree to 1e-9 (%d raters excluded)" %
          (len(res["conditions"]), len(res["pairs"]), len(res.get("preferences", [])), len(excluded)))


if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    {"fixtures": fixtures, "browser": browser, "security": security, "half": half, "resumed": resumed,
     "synth": synth, "scipy": scipy_check}[cmd](*args)
