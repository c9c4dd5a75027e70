"""Checks pages of `motion view` in headless Chromium, driven over WebDriver (chromedriver).

usage: viewer_browser.py SCRATCH [--only head|body|errors] | SCRATCH --docs FOLDER
SCRATCH holds the fixtures (viewer_fixtures.py), the pages head.html / body.html /
bad_json.html / bad_frame.html and fk_pred.csv / fk_ref.csv (libmotion's forward kinematics:
`motion bvh positions`). Each check prints one line; any failure raises.
"""
import base64
import io
import json
import os
import socket
import subprocess
import sys
import tempfile
import time
import urllib.request

import numpy as np
from PIL import Image
from scipy.spatial.transform import Rotation

FPS = 20


class Browser:
    """A WebDriver session of headless Chromium in a fresh profile (extra_args: more flags)."""

    def __init__(self, folder, extra_args=()):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            self.port = s.getsockname()[1]
        self.profile = tempfile.mkdtemp(prefix="profile.", dir=folder)
        self.driver = subprocess.Popen(["/usr/bin/chromedriver", "--port=%d" % self.port],
                                       stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        for _ in range(200):
            try:
                self.call("GET", "/status")
                break
            except OSError:
                time.sleep(0.05)
        args = ["--headless=new", "--no-sandbox", "--disable-gpu", "--enable-unsafe-swiftshader",
                "--disable-background-networking",
                "--disable-component-update", "--disable-sync", "--no-first-run",
                "--user-data-dir=" + self.profile, "--window-size=1000,720",
                "--autoplay-policy=no-user-gesture-required"] + list(extra_args)
        caps = {"capabilities": {"alwaysMatch": {"browserName": "chrome", "goog:chromeOptions": {
            "binary": "/usr/bin/chromium", "args": args}}}}
        self.session = self.call("POST", "/session", caps)["sessionId"]

    def call(self, method, path, body=None):
        data = None if body is None else json.dumps(body).encode()
        req = urllib.request.Request("http://127.0.0.1:%d%s" % (self.port, path), data=data, method=method,
                                     headers={"Content-Type": "application/json"})
        with urllib.request.urlopen(req, timeout=120) as r:
            return json.loads(r.read().decode())["value"]

    def s(self, method, path, body=None):
        return self.call(method, "/session/%s%s" % (self.session, path), body)

    def open(self, path, fragment=""):
        self.s("POST", "/url", {"url": "file://" + os.path.abspath(path) + fragment})

    def js(self, script, *args):
        return self.s("POST", "/execute/sync", {"script": script, "args": list(args)})

    def screenshot(self):
        png = base64.b64decode(self.s("GET", "/screenshot"))
        return np.asarray(Image.open(io.BytesIO(png)).convert("RGB")).astype(int)

    def close(self):
        try:
            self.call("DELETE", "/session/" + self.session)
        finally:
            self.driver.terminate()
            self.driver.wait(timeout=30)


def wait_ready(b):
    for _ in range(200):
        if b.js("return !!(window.motionViewer && motionViewer.state().tracks.length)"
                " || !document.getElementById('error').hidden"):
            return
        time.sleep(0.05)
    raise AssertionError("the page did not start")


def no_error(b):
    err = b.js("const e = document.getElementById('error'); return e.hidden ? null : e.textContent")
    assert err is None, "the page shows an error: %s" % err


def seek(b, t):
    b.js("motionViewer.pause(); motionViewer.seek(arguments[0]);", t)
    return b.js("return motionViewer.state()")


def load_csv(path):
    with open(path) as f:
        cols = f.readline().strip().split(",")
    return cols, np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def stage_pixels(img, b):
    r = b.js("const r = document.getElementById('canvas').getBoundingClientRect();"
             "return [r.left, r.top, r.width, r.height, window.devicePixelRatio];")
    x, y, w, h, dpr = [v * r[4] for v in r[:4]] + [r[4]]
    return img[int(y) + 2:int(y + h) - 2, int(x) + 2:int(x + w) - 2]


def check_head(b):
    b.open(scratch + "/head.html")
    wait_ready(b)
    no_error(b)
    refs = {"reference": load_csv(scratch + "/head_ref.csv")[1][:, 1:],
            "prediction": load_csv(scratch + "/head_pred.csv")[1][:, 1:]}
    worst = 0.0
    for t in [0.0, 0.8, 1.27, 2.38, 3.05, 4.5, 5.85]:
        st = seek(b, t)
        frame = int(np.floor(t * FPS + 1e-9))
        assert abs(st["time"] - t) < 1e-6, st
        for name, rv in refs.items():
            p = b.js("return motionViewer.pose(arguments[0])", name)
            assert p["frame"] == frame, (name, t, p["frame"], frame)
            want = Rotation.from_rotvec(rv[frame])
            got = Rotation.from_quat(p["quaternion"])  # scipy's order is x, y, z, w too
            angle = (got.inv() * want).magnitude()
            worst = max(worst, angle)
    assert worst < 1e-5, "head rotation differs from the rotation vector by %g rad" % worst
    print("head: rotations at 7 times x 2 tracks match the rotation vectors (worst %.2g rad)" % worst)

    # Screenshots: drawn (head pixels present) and different where the head moves.
    seek(b, 0.5)
    a = stage_pixels(b.screenshot(), b)
    seek(b, 2.0)
    c = stage_pixels(b.screenshot(), b)
    drawn = (np.abs(a - 255).sum(2) > 60).mean()
    blue = ((a[:, :, 2] > a[:, :, 0] + 60) & (a[:, :, 2] > 120)).mean()  # the reference head's colour
    changed = (np.abs(a - c).sum(2) > 30).mean()
    assert drawn > 0.03 and blue > 0.01, (drawn, blue)
    assert changed > 0.005, changed
    print("head: screenshots at 0.5 s and 2.0 s: %.1f %% drawn, %.1f %% head colour, %.1f %% changed"
          % (100 * drawn, 100 * blue, 100 * changed))

    # The media fragment: opens paused at 2.5 s (frame 50).
    b.open(scratch + "/head.html", "#t=2.5")
    wait_ready(b)
    st = b.js("return motionViewer.state()")
    assert st["playing"] is False and abs(st["time"] - 2.5) < 1e-6 and st["renderedFrames"] == [50, 50], st
    assert "2.500 s" in b.js("return document.getElementById('clock').textContent")
    print("head: #t=2.5 opens paused at 2.5 s, frame 50")

    # Playback on the audio clock at 1x and 2x. At every display refresh (sampled in a
    # requestAnimationFrame callback, after the page's own for that refresh) for 1.5 s and at
    # least 12 refreshes (a loaded machine refreshes slowly; the audio loops meanwhile), the frame
    # drawn is compared with the audio's currentTime read then.
    # A smaller window: software WebGL draws faster, so the refreshes come more often.
    b.s("POST", "/window/rect", {"width": 640, "height": 480})
    for speed in [1, 2]:
        for attempt in range(3):
            try:
                playback(b, speed, refs)
                break
            except AssertionError as e:
                # One refresh drawn later than a frame (a machine busy elsewhere) fails an attempt.
                print("head: audio at %gx, attempt %d: %s" % (speed, attempt + 1, str(e)[:300]))
                if attempt == 2:
                    raise
    b.s("POST", "/window/rect", {"width": 1000, "height": 720})


def playback(b, speed, refs):
    if True:
        samples = b.js("""
            const speed = arguments[0], a = document.getElementById('audio');
            motionViewer.pause(); motionViewer.seek(0.2); motionViewer.setSpeed(speed); motionViewer.setLoop(true);
            motionViewer.play();
            return new Promise((ok) => {
              const out = [], t0 = performance.now();
              function sample() {
                const s = motionViewer.state();
                out.push([a.currentTime, s.renderedTime, s.renderedFrames[0], performance.now(), s.playing,
                          a.playbackRate, a.paused]);
                const more = performance.now() - t0 < 1500 || out.length < 12;
                if (more && performance.now() - t0 < 30000) requestAnimationFrame(sample);
                else { motionViewer.pause(); motionViewer.setLoop(false); ok(out); }
              }
              requestAnimationFrame(sample);
            });""", speed)
        ct = np.array([s[0] for s in samples])
        drawn_t = np.array([s[1] for s in samples])
        frames = np.array([s[2] for s in samples])
        wall = np.array([s[3] for s in samples]) / 1000
        assert all(s[4] and not s[6] for s in samples), "not playing: %s" % samples
        assert all(abs(s[5] - speed) < 1e-9 for s in samples), samples
        last = len(refs["prediction"]) - 1
        assert (frames == np.minimum(np.floor(drawn_t * FPS + 1e-6), last)).all(), list(zip(drawn_t, frames))
        lag = np.abs(frames - np.minimum(np.floor(ct * FPS + 1e-6), last))
        # The clock's rate over the refreshes after it started, leaving out the steps that wrap.
        k0 = np.argmax(ct > ct[0])
        step, dt = np.diff(ct[k0:]), np.diff(wall[k0:])
        assert ct[k0] > ct[0] and (step > 0).sum() >= 5, "the audio clock did not run: %s" % ct
        rate = step[step > 0].sum() / dt[step > 0].sum()
        assert lag.max() <= 1, "frame drawn vs floor(currentTime * fps): %s" % list(zip(ct, frames))
        assert abs(rate - speed) < 0.25 * speed, "audio clock ran at %.2f x, expected %g x" % (rate, speed)
        print("head: audio at %gx (currentTime ran at %.2fx of the wall clock): %d refreshes, %.0f ms apart "
              "(median), the frame drawn within %d frame of floor(currentTime * fps)"
              % (speed, rate, len(samples), 1000 * np.median(np.diff(wall)), lag.max()))


def check_body(b):
    b.open(scratch + "/body.html")
    wait_ready(b)
    no_error(b)
    fks = {"reference": load_csv(scratch + "/fk_ref.csv"), "prediction": load_csv(scratch + "/fk_pred.csv")}
    cols, fk = fks["prediction"]
    pts = fk[0].reshape(-1, 3)
    scale = np.linalg.norm(pts.max(0) - pts.min(0))
    worst = 0.0
    for t in [0.0, 1.1, 2.38, 4.0, 5.85]:
        seek(b, t)
        frame = int(np.floor(t * FPS + 1e-9))
        for name, (cols, fk) in fks.items():
            p = b.js("return motionViewer.pose(arguments[0])", name)
            assert p["frame"] == frame, (name, t, p["frame"])
            assert [c[:-2] for c in cols[::3]] == p["joints"], (cols[::3], p["joints"])
            err = np.abs(np.array(p["positions"]) - fk[frame].reshape(-1, 3)).max()
            worst = max(worst, err)
    assert worst < 1e-3 * scale, "joint positions differ from libmotion's FK by %g (scale %g)" % (worst, scale)
    print("body: joint world positions at 5 times x 2 tracks match libmotion's forward kinematics "
          "(worst %.3g cm, %.2g of the skeleton's scale %.1f cm)" % (worst, worst / scale, scale))

    seek(b, 0.5)
    a = stage_pixels(b.screenshot(), b)
    seek(b, 3.0)
    c = stage_pixels(b.screenshot(), b)
    drawn = (np.abs(a - 255).sum(2) > 60).mean()
    # The GENEA joints' red (0xc0392b, any shade: green and blue below 0.4 of red) in the
    # reference's view (the left half), whose other bones are blue; the prediction's are orange.
    left = a[:, :a.shape[1] // 2]
    red = ((left[:, :, 0] > 90) & (left[:, :, 1] < 0.4 * left[:, :, 0]) & (left[:, :, 2] < 0.4 * left[:, :, 0])).mean()
    changed = (np.abs(a - c).sum(2) > 30).mean()
    assert drawn > 0.005 and red > 0.001, (drawn, red)
    assert changed > 0.002, changed
    print("body: screenshots at 0.5 s and 3.0 s: %.2f %% drawn, %.2f %% GENEA-joint colour, %.2f %% changed"
          % (100 * drawn, 100 * red, 100 * changed))

    # The live input: a frame pushed through the API (the reference's last) is shown.
    n = b.js("return motionViewer.state().tracks[1].frames")
    with open(scratch + "/body_ref.bvh") as f:
        last = [float(v) for v in f.read().strip().split("\n")[-1].split()]
    b.js("motionViewer.pushFrames('prediction', [arguments[0]]); motionViewer.seek(arguments[1]);",
         last, (n + 0.5) / FPS)
    p = b.js("return motionViewer.pose('prediction')")
    err = np.abs(np.array(p["positions"]) - fks["reference"][1][-1].reshape(-1, 3)).max()
    assert p["frame"] == n and err < 1e-3 * scale, (p["frame"], n, err)
    print("body: a frame pushed through motionViewer.pushFrames is shown as frame %d (%.2g cm from FK)" % (n, err))


def check_errors(b):
    for page, want in [("bad_json.html", "Cannot read the motion data"),
                       ("bad_frame.html", "frame 3 has 2 values, expected 3")]:
        b.open(scratch + "/" + page)
        wait_ready(b)
        msg = b.js("const e = document.getElementById('error');"
                   "return e.hidden || e.getBoundingClientRect().height === 0 ? null : e.textContent")
        assert msg is not None and want in msg, (page, msg)
        print("%s: the page shows \"%s\"" % (page, msg))


def save_docs(b, folder):
    """Screenshots for docs/: the head and body pages at 2.0 s."""
    for name in ["head", "body"]:
        b.open(scratch + "/%s.html" % name, "#t=2")
        wait_ready(b)
        png = base64.b64decode(b.s("GET", "/screenshot"))
        with open(os.path.join(folder, "viewer_%s.png" % name), "wb") as f:
            f.write(png)


if __name__ == "__main__":
    scratch = sys.argv[1]
    CHECKS = {"head": check_head, "body": check_body, "errors": check_errors}
    options = sys.argv[2:]
    if options and not (len(options) == 2 and options[0] in ("--only", "--docs")
                        and (options[0] == "--docs" or options[1] in CHECKS)):
        sys.exit(__doc__)
    b = Browser(scratch)
    try:
        if options and options[0] == "--docs":
            save_docs(b, options[1])
        else:
            for name, check in CHECKS.items():
                if not options or options[1] == name:
                    check(b)
    finally:
        b.close()
