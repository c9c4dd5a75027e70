#!/usr/bin/env python3
"""One hour of 16 kHz int16 speech-like audio for `motion synth` memory runs
(docs/performance.md, "Memory"): a harmonic tone whose pitch moves between 110 and 170 Hz,
a 4 Hz syllable envelope, pauses, and noise. Usage: /usr/bin/python3 bench/hour_wav.py OUT.wav"""
import sys

import numpy as np
import scipy.io.wavfile

sr = 16000
n = sr * 3600
rng = np.random.default_rng(1)
t = np.arange(n) / sr
f0 = 140 + 30 * np.sin(2 * np.pi * 0.3 * t)
phase = 2 * np.pi * np.cumsum(f0) / sr
envelope = (0.5 + 0.5 * np.sin(2 * np.pi * 4 * t)) ** 2 * (np.sin(2 * np.pi * 0.05 * t) > -0.6)
x = envelope * (0.5 * np.sin(phase) + 0.25 * np.sin(2 * phase) + 0.1 * rng.standard_normal(n))
scipy.io.wavfile.write(sys.argv[1], sr, (x / np.abs(x).max() * 20000).astype(np.int16))
