# FGD feature extractor (docs/metrics.md; Yoon et al. 2020, GENEA 2022): an autoencoder of
# 30-frame chunks of upper-body motion (45 dims), whose bottleneck is the feature space of the
# Fréchet Gesture Distance. It is the post-filter's network type (a feed-forward autoencoder of
# flattened windows) trained by `motion train` on motion alone; the chunk length follows
# `window` (GENEA used 30, 60 and 90: --set model.window=60).
type: postfilter
window: 30
hop: 15
dim: 45
hidden: [256]                 # (ours)
bottleneck: 32                # (ours)
activation: tanh              # (ours)
input_noise: 0.0
