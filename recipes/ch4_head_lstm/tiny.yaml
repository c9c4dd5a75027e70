# CTest configuration: every stage, table, figure and stimulus of the recipe on corpora of
# seconds (two UoE-style subjects, one IEMOCAP-style speaker), narrow networks, two epochs.
corpora:
  uoe:
    corpus: {layout: uoe, root: "", synthetic: {subjects: 2, recordings: 3, minutes: 0.12, seed: 3}}
    split: {mode: per_subject, train: 1, valid: 1, test: 1}
  iemocap:
    corpus: {layout: iemocap, root: "", synthetic: {subjects: 1, recordings: 6, minutes: 0.12, seed: 4}}
    split: {mode: per_subject, train: 1, valid: 1, test: 1, subjects: [Ses01F]}
fps: 100
features: [AE, CCCAE, MFCC]
cccae:
  model: cccae.yaml
  width: 30
  train: {epochs: 2, batch_size: 128, learning_rate: 1.0e-3, pretrain_epochs: 1, patience: 0, deterministic: true}
regressors:
  M:
    model: m.yaml
    hidden: [64, 32]
    train: {epochs: 2, batch_size: 128, learning_rate: 1.0e-3, patience: 0, deterministic: true}
  MR:
    model: mr.yaml
    hidden: [lstm32, 32]
    train: {epochs: 2, batch_size: 4, learning_rate: 1.0e-3, patience: 0, drop_last: false, deterministic: true}
  MR2:
    model: mr2.yaml
    hidden: [lstm32, 32, lstm16]
    train: {epochs: 2, batch_size: 4, learning_rate: 1.0e-3, patience: 0, drop_last: false, deterministic: true}
eval: {cca_window: 300, cca_hop: 150, histogram_bins: 20}
stimuli: {per_subject: 1, seconds: 3.0}
threads: {intra_op: 1, inter_op: 1}
