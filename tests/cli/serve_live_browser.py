"""The live page of `motion serve` (docs/serve.md, "Live page") in headless Chromium with a fake
microphone playing a WAV file, driven over WebDriver (viewer_browser.Browser).

usage: serve_live_browser.py SCRATCH PORT SPEECH.WAV MOTION SKELETON.BVH
The server at 127.0.0.1:PORT serves, from SCRATCH, head.pt (a head model), body.pt (a body model
whose file records SKELETON.BVH) and bare.pt (the same body without a skeleton). For head and
body, /live?model=NAME streams the microphone for about 3 s, then ends its session. Checks: the
frames the page received are those of `motion synth --stream` of the very samples the page sent
(1e-6); their indices run 0..N-1 and N is the end message's count; every pose the page showed is
that of the frame the server sent: the head's rotation, or for the body every driven joint's local rotation (channels
<joint>_rx, _ry, _rz) and every other joint's rotation in the skeleton's first frame (scipy; 1e-6
rad). For bare, the page shows a clear error and sends nothing.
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


def wait(b, cond, what, timeout_s, error_ok=False):
    t0 = time.time()
    while time.time() - t0 < timeout_s:
        st = b.js("return window.motionLive ? motionLive.state() : null")
        if st and st["status"] == "error" and not error_ok:
            raise AssertionError("the live page failed: %s" % st["error"])
        if st and cond(st):
            return st
        time.sleep(0.1)
    raise AssertionError("the live page: no %s within %d s (state %s)" % (what, timeout_s, json.dumps(st)[:500]))


def bvh_first_frame(path):
    """{joint: local rotation} of a BVH's first frame: each joint's rotation channels compose in
    the order listed, intrinsic (docs/motion.md), degrees."""
    tokens = open(path).read().split()
    joints, i = [], 0
    while tokens[i] != "MOTION":
        if tokens[i] in ("ROOT", "JOINT"):
            joints.append([tokens[i + 1], []])
        elif tokens[i] == "CHANNELS":
            n = int(tokens[i + 1])
            joints[-1][1] = tokens[i + 2:i + 2 + n]
            i += 1 + n
        i += 1
    i = tokens.index("Time:", i) + 2
    values = [float(v) for v in tokens[i:i + sum(len(c) for _, c in joints)]]
    rest, pos = {}, 0
    for name, channels in joints:
        v = dict(zip(channels, values[pos:pos + len(channels)]))
        pos += len(channels)
        axes = "".join(c[0] for c in channels if c.endswith("rotation"))
        rest[name] = Rotation.from_euler(axes, [v[a + "rotation"] for a in axes], degrees=True) if axes else Rotation.identity()
    return rest


def stream(b, scratch, port, model, motion):
    """Runs the page for `model`, checks the frames it received against motion synth --stream of
    the samples it sent; returns the page's state and those frames (the server's)."""
    b.s("POST", "/url", {"url": "http://127.0.0.1:%d/live?model=%s" % (port, model)})
    st = wait(b, lambda s: s["status"] == "streaming", "session", 60)
    rate = st["ready"]["input_rate"]
    print("live %s: streaming at %g Hz, announced latency %.4f s" % (model, rate, st["ready"]["latency_s"]))
    st = wait(b, lambda s: s["sent"] >= 3 * rate and len(s["frames"]) > 0, "3 s of microphone audio", 120)
    b.js("motionLive.stop()")
    st = wait(b, lambda s: s["status"] == "ended", "end message", 60)
    n = st["sent"]
    x = np.concatenate([np.array(b.js("return motionLive.samples(arguments[0], arguments[1])", a, min(n, a + 48000)),
                                 dtype=np.float32) for a in range(0, n, 48000)])
    assert x.shape == (n,), (x.shape, n)
    rms = float(np.sqrt(np.mean(x.astype(np.float64) ** 2)))
    assert rms > 1e-3, "the fake microphone sent silence (rms %g)" % rms

    frames, end = st["frames"], st["end"]
    index = np.array([f["index"] for f in frames])
    assert (index == np.arange(len(frames))).all(), "frame indices are not 0..N-1"
    assert end["frames"] == len(frames) and end["samples"] == n, (end, len(frames), n)
    fps = st["ready"]["fps"]
    assert np.abs(np.array([f["time"] for f in frames]) - index / fps).max() < 1e-9
    got = np.array([f["values"] for f in frames])

    # The reference: motion synth --stream of the samples the page sent, at the page's rate.
    sent_wav = os.path.join(scratch, "live_sent_%s.wav" % model)
    wavfile.write(sent_wav, int(rate), x)
    ref_npy = os.path.join(scratch, "live_ref_%s.npy" % model)
    subprocess.run([motion, "-q", "synth", "--model", os.path.join(scratch, model + ".pt"), "--audio", sent_wav,
                    "--out", ref_npy, "--stream", "--chunk-ms", "40"], check=True, stdout=subprocess.DEVNULL)
    ref = np.load(ref_npy)
    assert got.shape == ref.shape, (got.shape, ref.shape)
    d = float(np.abs(got - ref).max())
    assert d <= 1e-6, "the page's frames differ from motion synth --stream of its audio by %g" % d
    print("live %s: %d samples (%.2f s, rms %.3f) sent, %d frames received, max |diff| vs synth --stream %.3g"
          % (model, n, n / rate, rms, len(frames), d))
    assert len(st["poses"]) >= 5, "only %d poses shown" % len(st["poses"])
    for p in st["poses"]:
        assert p["frame"] == p["index"], p
    return st, got


def main(scratch, port, wav, motion, skeleton):
    b = Browser(scratch, ["--use-fake-ui-for-media-stream", "--use-fake-device-for-media-stream",
                          "--use-file-for-fake-audio-capture=" + wav])
    try:
        st, got = stream(b, scratch, port, "head", motion)
        worst = max((Rotation.from_quat(p["quaternion"]).inv() * Rotation.from_rotvec(got[p["index"]])).magnitude()
                    for p in st["poses"])
        assert worst < 1e-6, "the page's head differs from the server's frames by %g rad" % worst
        print("live head: %d poses shown, each the rotation of its frame (worst %.2g rad)" % (len(st["poses"]), worst))

        st, got = stream(b, scratch, port, "body", motion)
        channels = st["ready"]["channels"]
        driven = [c[:-3] for c in channels[::3]]
        rest = bvh_first_frame(skeleton)
        assert set(driven) < set(rest), (driven, sorted(rest))
        worst_driven = worst_rest = 0.0
        for p in st["poses"]:
            assert set(p["rotations"]) == set(rest), sorted(p["rotations"])
            for name, q in p["rotations"].items():
                if name in driven:
                    k = driven.index(name)
                    want = Rotation.from_rotvec(got[p["index"], 3 * k:3 * k + 3])
                    worst_driven = max(worst_driven, (Rotation.from_quat(q).inv() * want).magnitude())
                else:
                    worst_rest = max(worst_rest, (Rotation.from_quat(q).inv() * rest[name]).magnitude())
        assert worst_driven < 1e-6, "the page's driven joints differ from the server's frames by %g rad" % worst_driven
        assert worst_rest < 1e-6, "the page's other joints differ from the skeleton's frame by %g rad" % worst_rest
        print("live body: %d poses shown; joints %s each the rotation of its channels (worst %.2g rad), the other %d "
              "joints the skeleton's first frame (worst %.2g rad)"
              % (len(st["poses"]), " ".join(driven), worst_driven, len(rest) - len(driven), worst_rest))

        b.s("POST", "/url", {"url": "http://127.0.0.1:%d/live?model=bare" % port})
        st = wait(b, lambda s: s["status"] == "error", "error for a body model without a skeleton", 60, error_ok=True)
        assert "records no skeleton" in st["error"] and st["sent"] == 0, st
        shown = b.js("return document.getElementById('error').textContent")
        assert "records no skeleton" in shown, shown
        print("live bare: the page says: %s" % shown)
    finally:
        b.close()


if __name__ == "__main__":
    if len(sys.argv) != 6:
        sys.exit(__doc__)
    main(sys.argv[1], int(sys.argv[2]), sys.argv[3], sys.argv[4], sys.argv[5])
