# Regressor MR (thesis ch. 4): a unidirectional LSTM replaces the 4096-unit layer.
type: regressor
feature_dim: 30
context: 25                   # (ours) the same input as M
output_dim: 3
hidden: [lstm256, 2048, 1024, 512, 256, 64]   # LSTM hidden 256 (ours)
activation: tanh              # (ours)
sequence_length: 100          # (ours) training runs of 1 s at 100 fps
