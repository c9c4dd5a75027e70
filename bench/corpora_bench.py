#!/usr/bin/python3
"""Python counterpart of bench/corpora_bench.cpp (WindowEpoch): one epoch of shuffled batches
of 512 context windows (±25 or ±3 frames of [T, 100] float32 features, clamped at the
recording edges, plus the anchor's 3 motion values) over 20 recordings x 6000 frames.

- torch DataLoader: a map-style torch.utils.data.Dataset whose __getitem__ cuts one window
  (numpy fancy indexing with clamped indices), default collate, batch 512, shuffle with a
  seeded generator, num_workers=0 -- the usual way to write it in PyTorch.
- torch DataLoader, batched: a sampler of index batches and a __getitems__-style dataset that
  cuts the 512 windows of a batch with one fancy-indexing gather (batch_size=None).
Rates: windows per wall second and per CPU second (time.process_time), median of 3 after a
warm-up; the per-item loader is timed over 40 batches, the batched one over whole epochs.
"""
import statistics
import sys
import time

import numpy as np
import torch
from torch.utils.data import BatchSampler, DataLoader, Dataset, RandomSampler

R, T, F, D, B = 20, 6000, 100, 3, 512


class Windows(Dataset):
    def __init__(self, feats, motion, context):
        self.feats, self.motion, self.c = feats, motion, context
        self.offsets = np.arange(-context, context + 1)

    def __len__(self):
        return R * T

    def __getitem__(self, i):
        r, t = divmod(i, T)
        idx = np.clip(t + self.offsets, 0, T - 1)
        return torch.from_numpy(self.feats[r, idx].reshape(-1)), torch.from_numpy(self.motion[r, t])


class BatchWindows(Windows):
    def __getitem__(self, batch):
        b = np.asarray(batch)
        r, t = np.divmod(b, T)
        idx = np.clip(t[:, None] + self.offsets[None, :], 0, T - 1)
        f = self.feats[r[:, None], idx].reshape(len(b), -1)
        return torch.from_numpy(f), torch.from_numpy(self.motion[r, t])


def epoch(loader, max_batches=None):
    n = 0
    for k, (f, m) in enumerate(loader):
        n += f.shape[0]
        if max_batches and k + 1 == max_batches:
            break
    return n


def timed(fn, reps=3):
    """Median wall and CPU (process) seconds of fn() after a warm-up, and fn()'s count."""
    fn()
    ws, cs = [], []
    for _ in range(reps):
        w0, c0 = time.perf_counter(), time.process_time()
        n = fn()
        ws.append(time.perf_counter() - w0)
        cs.append(time.process_time() - c0)
    return statistics.median(ws), statistics.median(cs), n


def main():
    torch.set_num_threads(1)
    rng = np.random.default_rng(3)
    feats = rng.standard_normal((R, T, F), dtype=np.float32)
    motion = rng.standard_normal((R, T, D), dtype=np.float32)
    print(f"torch {torch.__version__}, numpy {np.__version__}; {R} x {T} frames, F={F}, batch {B}")
    for c in (25, 3):
        g = torch.Generator().manual_seed(7)
        per_item = DataLoader(Windows(feats, motion, c), batch_size=B, shuffle=True, generator=g)
        w, cpu, n = timed(lambda: epoch(per_item, 40))
        print(f"python torch DataLoader per-item ±{c} (40 batches): {n / w:.3g} windows/s wall, "
              f"{n / cpu:.3g} windows per CPU s")
        g = torch.Generator().manual_seed(7)
        sampler = BatchSampler(RandomSampler(range(R * T), generator=g), B, drop_last=False)
        batched = DataLoader(BatchWindows(feats, motion, c), sampler=sampler, batch_size=None)
        w, cpu, n = timed(lambda: epoch(batched))
        print(f"python torch DataLoader batched ±{c} (epoch): {n / w:.3g} windows/s wall, "
              f"{n / cpu:.3g} windows per CPU s")
    sys.stdout.flush()


if __name__ == "__main__":
    main()
