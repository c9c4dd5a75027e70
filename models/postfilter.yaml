# Post-filter for head motion (thesis ch. 3): AE over 50-frame windows (0.5 s at 100 fps) of the
# 3-D rotation vector, trained on clean ground truth, overlap-added with a 25-frame hop.
type: postfilter
window: 50
hop: 25
dim: 3                        # 150 values per window
hidden: [256]                 # (ours) 150 → 256 → 64 → 256 → 150
bottleneck: 64                # (ours)
activation: tanh              # (ours)
input_noise: 0.0              # the thesis trains on clean windows
