#!/usr/bin/env python3
"""Writes a small random pipeline (YAML + NPY tensors) and a numpy reference of its output.

usage: make_pipeline.py DIR [lstm] [body]

DIR/pipeline.yaml, DIR/*.npy, DIR/wave.npy (4 kHz samples) and DIR/expect.npy: the motion
the pipeline must produce for wave.npy, computed here with numpy alone (framing, normalising,
dense and LSTM layers, +-25 context, the 50/25 sine^2 overlap-add post-filter) as an
independent reference for `motion export` + `motion synth`. With `body` it gives 9 channels, the
rotation vectors of the joints Spine, LeftArm and RightForeArm (<joint>_rx, _ry, _rz), instead of
a head's rx, ry, rz.
"""
import os
import sys

import numpy as np

out = sys.argv[1]
lstm = "lstm" in sys.argv[2:]
body = "body" in sys.argv[2:]
D = 9 if body else 3
channels = ["%s_%s" % (j, a) for j in ("Spine", "LeftArm", "RightForeArm") for a in ("rx", "ry", "rz")] if body else ["rx", "ry", "rz"]
os.makedirs(out, exist_ok=True)
rng = np.random.default_rng(7)


def save(name, a):
    np.save(os.path.join(out, name), np.asarray(a, dtype=np.float32))
    return name


def dense(name, n_in, n_out, act):
    w = rng.standard_normal((n_out, n_in)) / np.sqrt(n_in)
    b = rng.standard_normal(n_out) * 0.1
    return {"type": "dense", "weight": save(name + "_w.npy", w), "bias": save(name + "_b.npy", b), "activation": act}, (w.astype(np.float32), b.astype(np.float32), act)


def lstm_layer(name, n_in, h):
    s = 1 / np.sqrt(h)
    p = [rng.uniform(-s, s, shape) for shape in ((4 * h, n_in), (4 * h, h), (4 * h,), (4 * h,))]
    keys = ["w_ih", "w_hh", "b_ih", "b_hh"]
    d = {"type": "lstm"}
    for k, a in zip(keys, p):
        d[k] = save("%s_%s.npy" % (name, k), a)
    return d, ("lstm",) + tuple(a.astype(np.float32) for a in p)


ACT = {"identity": lambda x: x, "relu": lambda x: np.maximum(x, 0), "tanh": np.tanh}


def sig(x):
    return 1 / (1 + np.exp(-x))


def run_layers(layers, x):
    for l in layers:
        if isinstance(l[0], str):
            _, wih, whh, bih, bhh = l
            hdim = whh.shape[1]
            h = np.zeros(hdim)
            c = np.zeros(hdim)
            ys = []
            for t in range(x.shape[0]):
                g = wih @ x[t] + bih + whh @ h + bhh
                i, f, gg, o = sig(g[:hdim]), sig(g[hdim:2 * hdim]), np.tanh(g[2 * hdim:3 * hdim]), sig(g[3 * hdim:])
                c = f * c + i * gg
                h = o * np.tanh(c)
                ys.append(h)
            x = np.array(ys)
        else:
            w, b, act = l
            x = ACT[act](x @ w.T + b)
    return x


E = 5
in_mean, in_std = rng.standard_normal(100) * 0.01, rng.uniform(0.05, 0.25, 100)
e_mean, e_std = rng.standard_normal(E) * 0.1, rng.uniform(0.5, 1.5, E)
o_mean, o_std = rng.standard_normal(D) * 0.05, rng.uniform(0.05, 0.25, D)
enc = [dense("enc0", 100, 16, "tanh"), dense("enc1", 16, E, "identity")]
if lstm:
    reg = [lstm_layer("reg0", 51 * E, 12), dense("reg1", 12, 8, "tanh"), dense("reg2", 8, D, "identity")]
else:
    reg = [dense("reg0", 51 * E, 24, "tanh"), dense("reg1", 24, 8, "tanh"), dense("reg2", 8, D, "identity")]
pf = [dense("pf0", 50 * D, 16, "tanh"), dense("pf1", 16, 50 * D, "identity")]

yaml = """sample_rate: 4000
fps: 100
channels: [%s]
representation: rotvec
info: {source: make_pipeline.py}
stages:
  - {kind: framing, window: 100}
  - {kind: normalize, name: input, mean: %s, std: %s}
  - kind: network
    name: encoder
    layers:
%s
  - {kind: normalize, name: embedding, mean: %s, std: %s}
  - {kind: context, left: 25, right: 25, pad: edge}
  - kind: network
    name: regressor
    layers:
%s
  - kind: window_filter
    window: 50
    hop: 25
    weights: sine2
    layers:
%s
  - {kind: denormalize, name: motion, mean: %s, std: %s}
"""


def layer_yaml(layers):
    return "\n".join("      - {%s}" % ", ".join("%s: %s" % kv for kv in d.items()) for d, _ in layers)


with open(os.path.join(out, "pipeline.yaml"), "w") as f:
    f.write(yaml % (", ".join(channels), save("in_mean.npy", in_mean), save("in_std.npy", in_std), layer_yaml(enc),
                    save("e_mean.npy", e_mean), save("e_std.npy", e_std), layer_yaml(reg), layer_yaml(pf),
                    save("o_mean.npy", o_mean), save("o_std.npy", o_std)))

# The reference: float64 numpy throughout.
n = 9013
t = np.arange(n) / 4000.0
wave = (0.4 * np.sin(2 * np.pi * 170 * t) + 0.2 * np.sin(2 * np.pi * 530 * t)) * (0.6 + 0.4 * np.sin(2 * np.pi * 2 * t))
wave = (wave + 0.05 * rng.standard_normal(n)).astype(np.float32)
np.save(os.path.join(out, "wave.npy"), wave)
x = wave.astype(np.float64)
T = int(np.floor(n * 100 / 4000 + 1e-6))
padded = np.concatenate([np.zeros(50), x, np.zeros(100)])
frames = np.stack([padded[40 * i:40 * i + 100] for i in range(T)])  # sample 40t-50 .. 40t+49
f32 = lambda a: a.astype(np.float32).astype(np.float64)
z = (frames - f32(in_mean)) / f32(in_std)
z = run_layers([l for _, l in enc], z)
z = (z - f32(e_mean)) / f32(e_std)
ctx = np.stack([np.concatenate([z[min(max(i + j, 0), T - 1)] for j in range(-25, 26)]) for i in range(T)])
y = run_layers([l for _, l in reg], ctx)
K = 1 if T <= 50 else 1 + (T - 50 + 24) // 25
L = (K - 1) * 25 + 50
yp = np.concatenate([y, np.repeat(y[-1:], L - T, 0)])
wts = np.sin((np.arange(50) + 0.5) * np.pi / 50) ** 2
acc = np.zeros((L, D))
ws = np.zeros(L)
for k in range(K):
    win = run_layers([l for _, l in pf], yp[25 * k:25 * k + 50].reshape(1, 50 * D)).reshape(50, D)
    acc[25 * k:25 * k + 50] += wts[:, None] * win
    ws[25 * k:25 * k + 50] += wts
y = (acc / ws[:, None])[:T]
y = y * f32(o_std) + f32(o_mean)
np.save(os.path.join(out, "expect.npy"), y)
print("wrote %s: %d frames" % (out, T))
