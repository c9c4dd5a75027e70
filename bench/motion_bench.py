#!/usr/bin/python3
"""Python counterpart of bench/motion_bench.cpp: the same work with numpy/scipy (Debian's
python3-numpy, python3-scipy), the usual Python tooling for BVH and rotations.

- read_bvh: numpy.loadtxt of the MOTION block of the same 10x-tiled walk (hierarchy parsing
  is negligible), i.e. a lower bound for a Python BVH reader.
- forward kinematics: per joint, scipy Rotation.from_euler(intrinsic order) over all frames,
  then G_j = G_parent L_j, p_j = p_parent + G_parent t_j (the same formula).
- resample 120 -> 20: scipy Slerp per joint, as_euler back in its order, positions by np.interp.
- rotvec <-> matrix and ZXY Euler round trips on 100 000 rotations.
- rigid fit: batched numpy SVD Kabsch on 30 000 frames x 5 markers, 10 % lost (masked).
Times: wall per call, median of 5 calls after one warm-up. Threads: OMP/OPENBLAS threads as
set by the caller (motion_bench.sh sets 1).
"""
import os
import re
import statistics
import sys
import tempfile
import time

import numpy as np
from scipy.spatial.transform import Rotation, Slerp


def timeit(fn, n=5):
    fn()
    ts = []
    for _ in range(n):
        t0 = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t0)
    return statistics.median(ts)


def parse_hierarchy(text):
    joints = []  # name, parent, offset, channels
    stack = []
    tokens = iter(text[:text.index("MOTION")].split())
    for tok in tokens:
        if tok in ("ROOT", "JOINT"):
            joints.append([next(tokens), stack[-1] if stack else -1, None, []])
            pending = len(joints) - 1
        elif tok == "End":
            next(tokens)
            pending = None
        elif tok == "{":
            stack.append(pending if pending is not None else stack[-1])
            if pending is None:
                stack[-1] = -2  # end site marker
        elif tok == "}":
            stack.pop()
        elif tok == "OFFSET":
            off = [float(next(tokens)) for _ in range(3)]
            if stack[-1] >= 0 and joints[stack[-1]][2] is None:
                joints[stack[-1]][2] = np.array(off)
        elif tok == "CHANNELS":
            n = int(next(tokens))
            joints[stack[-1]][3] = [next(tokens) for _ in range(n)]
    return joints


def main():
    walk = os.environ.get("MOTION_WALK_BVH", "tests/fixtures/motion/pymo_walk_120fps.bvh")
    text = open(walk).read()
    joints = parse_hierarchy(text)
    head, body = text.split("Frame Time:")
    frame_time = float(body.split()[0])
    motion = np.loadtxt(body.splitlines()[1:])
    tiled = tempfile.NamedTemporaryFile("w", suffix=".bvh", delete=False)
    tiled.write(head + "Frame Time: %g\n" % frame_time)
    np.savetxt(tiled, np.tile(motion, (10, 1)), fmt="%.7g")
    tiled.close()
    tiled_lines = open(tiled.name).read().split("Frame Time:")[1].splitlines()[1:]

    cols = []
    c = 0
    for j in joints:
        cols.append(c)
        c += len(j[3])

    def fk(m):
        T = m.shape[0]
        G, P = [None] * len(joints), [None] * len(joints)
        for ji, (name, parent, off, ch) in enumerate(joints):
            rot = [k for k, n in enumerate(ch) if n.endswith("rotation")]
            order = "".join(ch[k][0] for k in rot)
            L = Rotation.from_euler(order, m[:, [cols[ji] + k for k in rot]], degrees=True).as_matrix()
            t = np.tile(off, (T, 1))
            for k, n in enumerate(ch):
                if n.endswith("position"):
                    t[:, "XYZ".index(n[0])] = m[:, cols[ji] + k]
            if parent < 0:
                G[ji], P[ji] = L, t
            else:
                G[ji] = G[parent] @ L
                P[ji] = P[parent] + np.einsum("tij,tj->ti", G[parent], t)
        return np.stack(P, 1)

    def resample(m, fps):
        T = m.shape[0]
        T2 = int(np.floor(T * fps * frame_time + 1e-9))
        src = np.arange(T) * frame_time
        dst = np.minimum(np.arange(T2) / fps, src[-1])
        out = np.empty((T2, m.shape[1]))
        for ji, (name, parent, off, ch) in enumerate(joints):
            rot = [k for k, n in enumerate(ch) if n.endswith("rotation")]
            order = "".join(ch[k][0] for k in rot)
            idx = [cols[ji] + k for k in rot]
            s = Slerp(src, Rotation.from_euler(order, m[:, idx], degrees=True))
            out[:, idx] = s(dst).as_euler(order, degrees=True)
            for k, n in enumerate(ch):
                if n.endswith("position"):
                    out[:, cols[ji] + k] = np.interp(dst, src, m[:, cols[ji] + k])
        return out

    rng = np.random.default_rng(0)
    rv = rng.normal(size=(100000, 3))
    mats = Rotation.from_rotvec(rv).as_matrix()

    T = 30000
    ref = rng.normal(size=(5, 3)) * 80
    R = Rotation.from_rotvec(rng.normal(size=(T, 3)) * 0.3).as_matrix()
    X = np.einsum("tij,mj->tmi", R, ref) + rng.normal(size=(T, 5, 3)) * 0.2
    X[rng.random((T, 5)) < 0.1] = np.nan

    def kabsch():
        w = np.isfinite(X).all(2)[..., None].astype(float)
        X0 = np.where(w > 0, X, 0.0)
        n = np.maximum(w.sum(1), 1)
        cp = (w * ref).sum(1) / n
        cx = (w * X0).sum(1) / n
        H = np.einsum("tmi,tmj->tij", (ref - cp[:, None]) * w, (X0 - cx[:, None]) * w)
        U, S, Vt = np.linalg.svd(H)
        d = np.sign(np.linalg.det(np.einsum("tji,tkj->tik", Vt, U)))
        D = np.zeros((T, 3, 3))
        D[:, 0, 0] = D[:, 1, 1] = 1
        D[:, 2, 2] = d
        return np.einsum("tji,tjk,tlk->til", Vt, D, U)

    results = [
        ("read_bvh (10640 frames, loadtxt)", timeit(lambda: np.loadtxt(tiled_lines))),
        ("forward_kinematics (1064 frames)", timeit(lambda: fk(motion))),
        ("resample 120->20 (1064 frames)", timeit(lambda: resample(motion, 20.0))),
        ("rotvec->matrix->rotvec (100000)", timeit(lambda: Rotation.from_matrix(Rotation.from_rotvec(rv).as_matrix()).as_rotvec())),
        ("matrix->ZXY->matrix (100000)", timeit(lambda: Rotation.from_euler("ZXY", Rotation.from_matrix(mats).as_euler("ZXY")).as_matrix())),
        ("rigid_fit (30000 x 5 markers)", timeit(kabsch)),
    ]
    os.unlink(tiled.name)
    for name, t in results:
        print("%-40s %10.2f ms" % (name, t * 1e3))


if __name__ == "__main__":
    sys.exit(main())
