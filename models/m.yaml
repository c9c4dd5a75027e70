# Regressor M (thesis ch. 3): FNN on a ±25-frame context of a per-frame feature,
# one frame of head rotation out. The thesis names the 4096- and 64-unit layers; the rest ours.
type: regressor
feature_dim: 30               # e.g. the CCCAE bottleneck; 100 raw waveform, 39 MFCC
context: 25                   # 51 frames
output_dim: 3
hidden: [4096, 2048, 1024, 512, 256, 64]
activation: tanh              # (ours)
dropout: 0.0
