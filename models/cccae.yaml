# Wav_CCCAE (thesis ch. 3, eq. 3.1): 100-sample 4 kHz waveform frames → 30-dim
# bottleneck, pushed to be canonically correlated with the 3-D head rotation (α = 1).
type: cccae
input_dim: 100                # 25 ms at 4 kHz
hidden: [512, 256]            # (ours) encoder side; decoder mirrored
bottleneck: 30                # thesis: best of 15/30/60
activation: tanh              # (ours)
bottleneck_activation: linear # (ours)
alpha: 1.0                    # weight of the CCA term
reconstruction: sum           # eq. 3.1: sum of squared errors; mean: per element (α then weighs B·dx more)
cca: {k: 0, r1: 1.0e-4, r2: 1.0e-4}  # k = 0: all min(30, 3) correlations
dropout: 0.0
context: 0
target_context: 0
