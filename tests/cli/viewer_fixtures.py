"""Motion fixtures for the viewer tests, written into a folder (argv[1]).

head_ref.csv, head_pred.csv   time,rx,ry,rz at 20 fps, 118 frames (5.9 s, the length of
                              tests/fixtures/audio/speech16k.wav): pitch, yaw and roll sinusoids
head_25fps.csv                the same layout at 25 fps (a mismatched frame rate)
layout.csv                    time,a,b,c (an unknown column layout)
head.npy                      [118, 3] rotation vectors
turns.csv                     speaking turns start,end,speaker
body_ref.bvh, body_pred.bvh   a GENEA-style skeleton (Hips root, Spine..Spine3, Neck, Neck1,
                              Head, shoulders, arms, hands, legs), 20 fps, 118 frames, ZXY
                              rotation channels (Hips also XYZ position), smooth random angles
"""
import math
import sys

import numpy as np

out = sys.argv[1]
fps, T = 20, 118
t = np.arange(T) / fps


def head(phase):
    return np.stack([0.35 * np.sin(2 * np.pi * 0.4 * t + phase),        # pitch (x)
                     0.6 * np.sin(2 * np.pi * 0.25 * t + 2 * phase),    # yaw (y)
                     0.25 * np.cos(2 * np.pi * 0.55 * t + phase)], 1)   # roll (z)


def write_head(path, rv, rate):
    with open(path, "w") as f:
        f.write("time,rx,ry,rz\n")
        for k, r in enumerate(rv):
            f.write("%.6f,%.9f,%.9f,%.9f\n" % (k / rate, r[0], r[1], r[2]))


write_head(out + "/head_ref.csv", head(0.0), fps)
write_head(out + "/head_pred.csv", head(0.9), fps)
write_head(out + "/head_25fps.csv", head(0.0), 25)
with open(out + "/layout.csv", "w") as f:
    f.write("time,a,b,c\n")
    for k in range(T):
        f.write("%.6f,0,0,0\n" % (k / fps))
np.save(out + "/head.npy", head(0.3))
with open(out + "/turns.csv", "w") as f:
    f.write("start,end,speaker\n0.4,2.1,0\n2.4,3.6,1\n3.9,5.5,0\n")

# name, parent, offset (cm)
JOINTS = [
    ("Hips", None, (0, 95, 0)),
    ("Spine", "Hips", (0, 8, 0)), ("Spine1", "Spine", (0, 9, 0)), ("Spine2", "Spine1", (0, 9, 0)),
    ("Spine3", "Spine2", (0, 9, 0)), ("Neck", "Spine3", (0, 10, 1)), ("Neck1", "Neck", (0, 5, 0)),
    ("Head", "Neck1", (0, 8, 1)),
    ("RightShoulder", "Spine3", (-4, 7, 0)), ("RightArm", "RightShoulder", (-14, 0, 0)),
    ("RightForeArm", "RightArm", (-28, 0, 0)), ("RightHand", "RightForeArm", (-25, 0, 0)),
    ("LeftShoulder", "Spine3", (4, 7, 0)), ("LeftArm", "LeftShoulder", (14, 0, 0)),
    ("LeftForeArm", "LeftArm", (28, 0, 0)), ("LeftHand", "LeftForeArm", (25, 0, 0)),
    ("RightUpLeg", "Hips", (-9, -3, 0)), ("RightLeg", "RightUpLeg", (0, -43, 0)),
    ("RightFoot", "RightLeg", (0, -42, 0)),
    ("LeftUpLeg", "Hips", (9, -3, 0)), ("LeftLeg", "LeftUpLeg", (0, -43, 0)),
    ("LeftFoot", "LeftLeg", (0, -42, 0)),
]
ENDS = {"Head": (0, 18, 0), "RightHand": (-18, 0, 0), "LeftHand": (18, 0, 0),
        "RightFoot": (0, -6, 14), "LeftFoot": (0, -6, 14)}


def smooth(rng, n, scale):
    x = rng.standard_normal((T + 40, n))
    k = np.hanning(31)
    k /= k.sum()
    y = np.stack([np.convolve(x[:, i], k, mode="same") for i in range(n)], 1)[20:20 + T]
    return y / (y.std(0) + 1e-9) * scale


def write_bvh(path, seed):
    rng = np.random.default_rng(seed)
    children = {}
    for name, parent, _ in JOINTS:
        children.setdefault(parent, []).append(name)
    offsets = {name: off for name, _, off in JOINTS}
    lines = ["HIERARCHY"]

    def emit(name, depth):
        ind = "\t" * depth
        lines.append(ind + ("ROOT " if depth == 0 else "JOINT ") + name)
        lines.append(ind + "{")
        lines.append(ind + "\tOFFSET %g %g %g" % offsets[name])
        if depth == 0:
            lines.append(ind + "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation")
        else:
            lines.append(ind + "\tCHANNELS 3 Zrotation Xrotation Yrotation")
        for c in children.get(name, []):
            emit(c, depth + 1)
        if name in ENDS:
            lines.append(ind + "\tEnd Site")
            lines.append(ind + "\t{")
            lines.append(ind + "\t\tOFFSET %g %g %g" % ENDS[name])
            lines.append(ind + "\t}")
        lines.append(ind + "}")

    emit("Hips", 0)
    n = 3 + 3 * len(JOINTS)
    motion = np.zeros((T, n))
    motion[:, 0:3] = np.array([0, 95, 0]) + smooth(rng, 3, 2.0)
    # Degrees: the arms move most, the spine and legs a little.
    amplitude = np.repeat([25.0 if ("Arm" in n or "Shoulder" in n or "Hand" in n) else
                           12.0 if n in ("Neck", "Neck1", "Head") else 4.0 for n, _, _ in JOINTS], 3)
    motion[:, 3:] = smooth(rng, 3 * len(JOINTS), 1.0) * amplitude
    lines += ["MOTION", "Frames: %d" % T, "Frame Time: %.10f" % (1.0 / fps)]
    lines += [" ".join("%.6f" % v for v in row) for row in motion]
    with open(path, "w") as f:
        f.write("\n".join(lines) + "\n")


write_bvh(out + "/body_ref.bvh", 1)
write_bvh(out + "/body_pred.bvh", 2)
