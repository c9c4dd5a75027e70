"""Checks the viewer links of a recipe's report (eval::Report::add_viewer, docs/viewer.md).

usage: report_viewers.py RUN KIND MIN_PAGES TRACKS...
RUN/results.md must link at least MIN_PAGES pages viewers/NAME.html, and RUN/viewers must hold
exactly the linked pages. Each page's embedded data: KIND ("head" or "body") tracks, the track
names TRACKS in order (a body page of an audio-only take may have the last one alone), frames
of the track's width; the embedded audio a WAV whose length is the motion's within a frame (a
page of a segment holds the segment's audio). Then every page is opened in headless Chromium
(tests/cli/viewer_browser.py): it starts without an error and its scene shows each track.
Prints one line per page.
"""
import base64
import io
import json
import os
import re
import sys
import wave

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from viewer_browser import Browser, no_error, wait_ready  # noqa: E402

run, kind, min_pages, names = sys.argv[1], sys.argv[2], int(sys.argv[3]), sys.argv[4:]
md = open(os.path.join(run, "results.md")).read()
linked = re.findall(r"\]\(viewers/([^)]+\.html)\)", md)
assert len(linked) >= min_pages, "results.md links %d viewers, expected >= %d" % (len(linked), min_pages)
assert len(set(linked)) == len(linked), "a viewer linked twice: %s" % linked
on_disk = sorted(f for f in os.listdir(os.path.join(run, "viewers")) if not f.startswith("."))
assert sorted(linked) == on_disk, "linked %s, written %s" % (sorted(linked), on_disk)

DATA = '<script id="motion-data" type="application/json">'
AUDIO = 'src="data:audio/wav;base64,'
for page in linked:
    html = open(os.path.join(run, "viewers", page)).read()
    a = html.index(DATA) + len(DATA)
    d = json.loads(html[a:html.index("</script>", a)])
    got = [t["name"] for t in d["tracks"]]
    assert got == names or (kind == "body" and got == names[-1:]), (page, got, names)
    fps = d["fps"]
    frames = 0
    for t in d["tracks"]:
        assert t["kind"] == kind, (page, t["name"], t["kind"])
        width = 3 if kind == "head" else sum(len(j["channels"]) for j in t["joints"])
        assert t["frames"] and all(len(f) == width for f in t["frames"]), (page, t["name"], width)
        frames = max(frames, len(t["frames"]))
    b = html.index(AUDIO) + len(AUDIO)
    with wave.open(io.BytesIO(base64.b64decode(html[b:html.index('"', b)]))) as w:
        assert w.getsampwidth() == 2 and w.getnchannels() == 1, (page, w.getparams())
        seconds = w.getnframes() / w.getframerate()
    assert abs(seconds - frames / fps) <= 1.0 / fps + 1e-9, (page, seconds, frames, fps)
    print("%s: %d %s tracks (%s), %d frames at %g fps, %.2f s of audio"
          % (page, len(got), kind, ", ".join(got), frames, fps, seconds))

browser = Browser(os.getcwd())  # its profile in the working folder (a test's scratch)
try:
    for page in linked:
        browser.open(os.path.join(run, "viewers", page), "#t=0.5")
        wait_ready(browser)
        no_error(browser)
        st = browser.js("return motionViewer.state()")
        assert st["audio"] and not st["playing"] and abs(st["time"] - 0.5) < 1e-6, (page, st)
        for t in st["tracks"]:
            p = browser.js("return motionViewer.pose(arguments[0])", t["name"])
            assert p["frame"] == min(int(0.5 * st["fps"] + 1e-6), t["frames"] - 1), (page, t, p["frame"])
    print("%d pages open in Chromium without an error, each track posed at 0.5 s" % len(linked))
finally:
    browser.close()
