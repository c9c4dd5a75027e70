"""The live page of `motion serve` (docs/serve.md, "Live page") in headless Chromium with a fake
microphone playing a WAV file, driven over WebDriver (viewer_browser.Browser).

usage: serve_live_browser.py SCRATCH PORT SPEECH.WAV MOTION
The server at 127.0.0.1:PORT serves the head model head.pt (in SCRATCH). The page streams the
microphone for about 3 s, then ends its session. Checks: the frames the page received are those
of `motion synth --stream` of the very samples the page sent (1e-6); their indices run 0..N-1 and
N is the end message's count; every pose the page showed is the rotation of the frame it received
(scipy, 1e-5 rad) at that frame's index.
"""
import json
import os
import subprocess
import sys
import time

import numpy as np
from scipy.io import wavfile
from scipy.spatial.transform import Rotation

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from viewer_browser import Browser  # noqa: E402


def wait(b, cond, what, timeout_s):
    t0 = time.time()
    while time.time() - t0 < timeout_s:
        st = b.js("return window.motionLive ? motionLive.state() : null")
        if st and st["status"] == "error":
            raise AssertionError("the live page failed: %s" % st["error"])
        if st and cond(st):
            return st
        time.sleep(0.1)
    raise AssertionError("the live page: no %s within %d s (state %s)" % (what, timeout_s, json.dumps(st)[:500]))


def main(scratch, port, wav, motion):
    b = Browser(scratch, ["--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
                          "--use-file-for-fake-audio-capture=" + wav])
    try:
        b.s("POST", "/url", {"url": "http://127.0.0.1:%d/live" % port})
        st = wait(b, lambda s: s["status"] == "streaming", "session", 60)
        rate = st["ready"]["input_rate"]
        print("live: streaming at %g Hz, announced latency %.4f s" % (rate, st["ready"]["latency_s"]))
        st = wait(b, lambda s: s["sent"] >= 3 * rate and len(s["frames"]) > 0, "3 s of microphone audio", 120)
        b.js("motionLive.stop()")
        st = wait(b, lambda s: s["status"] == "ended", "end message", 60)
        n = st["sent"]
        x = np.concatenate([np.array(b.js("return motionLive.samples(arguments[0], arguments[1])", a, min(n, a + 48000)),
                                     dtype=np.float32) for a in range(0, n, 48000)])
    finally:
        b.close()
    assert x.shape == (n,), (x.shape, n)
    rms = float(np.sqrt(np.mean(x.astype(np.float64) ** 2)))
    assert rms > 1e-3, "the fake microphone sent silence (rms %g)" % rms

    frames, poses, end = st["frames"], st["poses"], st["end"]
    index = np.array([f["index"] for f in frames])
    assert (index == np.arange(len(frames))).all(), "frame indices are not 0..N-1"
    assert end["frames"] == len(frames) and end["samples"] == n, (end, len(frames), n)
    fps = st["ready"]["fps"]
    assert np.abs(np.array([f["time"] for f in frames]) - index / fps).max() < 1e-9
    got = np.array([f["values"] for f in frames])

    # The reference: motion synth --stream of the samples the page sent, at the page's rate.
    sent_wav = os.path.join(scratch, "live_sent.wav")
    wavfile.write(sent_wav, int(rate), x)
    ref_npy = os.path.join(scratch, "live_ref.npy")
    subprocess.run([motion, "-q", "synth", "--model", os.path.join(scratch, "head.pt"), "--audio", sent_wav,
                    "--out", ref_npy, "--stream", "--chunk-ms", "40"], check=True, stdout=subprocess.DEVNULL)
    ref = np.load(ref_npy)
    assert got.shape == ref.shape, (got.shape, ref.shape)
    d = float(np.abs(got - ref).max())
    assert d <= 1e-6, "the page's frames differ from motion synth --stream of its audio by %g" % d
    print("live: %d samples (%.2f s, rms %.3f) sent, %d frames received, max |diff| vs synth --stream %.3g"
          % (n, n / rate, rms, len(frames), d))

    assert len(poses) >= 5, "only %d poses shown" % len(poses)
    worst = 0.0
    for p in poses:
        assert p["frame"] == p["index"], p
        want = Rotation.from_rotvec(ref[p["index"]])
        worst = max(worst, (Rotation.from_quat(p["quaternion"]).inv() * want).magnitude())
    assert worst < 1e-5, "the page's head differs from the server's frames by %g rad" % worst
    print("live: %d poses shown, each the rotation of its frame (worst %.2g rad)" % (len(poses), worst))


if __name__ == "__main__":
    if len(sys.argv) != 5:
        sys.exit(__doc__)
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4])
