# Regressor MR2 (thesis ch. 4): LSTMs replace the 4096- and the 64-unit layers.
type: regressor
feature_dim: 30
context: 25                   # (ours) the same input as M
output_dim: 3
hidden: [lstm256, 2048, 1024, 512, 256, lstm64]  # LSTM hidden 256 and 64 (ours)
activation: tanh              # (ours)
sequence_length: 100          # (ours)
