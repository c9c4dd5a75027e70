# Wav_AE (thesis ch. 3): the CCCAE with α = 0, a plain autoencoder of the waveform frames.
type: cccae
input_dim: 100
hidden: [512, 256]            # (ours)
bottleneck: 30
activation: tanh              # (ours)
bottleneck_activation: linear # (ours)
alpha: 0.0
reconstruction: sum           # eq. 3.1 sums the squared errors; mean: per element
