#!/usr/bin/env python3
"""Whether an int8 LSTM pays (docs/export.md "int8 models"): the thesis MR's LSTM layer
(1530 inputs, 256 units) in fp32 against PyTorch's dynamically quantized LSTM
(torch.ao.quantization.quantize_dynamic, int8 weights, engine onednn), one thread, on
sequences of 1 000 frames (the 10 s blocks of synthesis) and 4 frames (a 40 ms chunk);
interleaved rounds, CPU seconds, and the largest output difference.

usage: OMP_NUM_THREADS=1 python3 bench/int8_lstm.py
"""
import os
import time

import torch

torch.set_num_threads(1)
torch.backends.quantized.engine = "onednn"
torch.manual_seed(0)


class Net(torch.nn.Module):
    # quantize_dynamic swaps child modules only: the LSTM sits inside a module.
    def __init__(self):
        super().__init__()
        self.lstm = torch.nn.LSTM(1530, 256)

    def forward(self, x):
        return self.lstm(x)


fp32 = Net().eval()
int8 = torch.ao.quantization.quantize_dynamic(fp32, {torch.nn.LSTM}, dtype=torch.qint8)
assert type(int8.lstm).__module__.startswith("torch.ao.nn.quantized.dynamic"), type(int8.lstm)


def cpu(m, x, n):
    m(x)
    c = time.process_time()
    for _ in range(n):
        m(x)
    return (time.process_time() - c) / n


print(os.popen("uptime").read().strip())
with torch.no_grad():
    for frames, n in ((1000, 10), (4, 500)):
        x = torch.randn(frames, 1, 1530) * 0.5
        for r in range(3):
            a, b = cpu(fp32, x, n), cpu(int8, x, n)
            print("LSTM 1530 -> 256, %d frames, round %d: fp32 %.3f ms, int8 dynamic %.3f ms (x%.2f)"
                  % (frames, r, a * 1e3, b * 1e3, a / b))
    x = torch.randn(1000, 1, 1530) * 0.5
    print("max |int8 - fp32| %.2e (max |fp32| %.3f)"
          % ((int8(x)[0] - fp32(x)[0]).abs().max(), fp32(x)[0].abs().max()))
print(os.popen("uptime").read().strip())
