# Post-filter for upper-body motion (thesis ch. 5): as the head post-filter but on 30-frame blocks
# of 45 dims (1350 values).
type: postfilter
window: 30
hop: 15
dim: 45
hidden: [512]                 # (ours)
bottleneck: 128               # (ours)
activation: tanh              # (ours)
input_noise: 0.0
