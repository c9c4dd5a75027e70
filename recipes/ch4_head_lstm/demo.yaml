# A demonstration in minutes on 2 cores: both corpora synthetic and small (two UoE-style
# subjects, one IEMOCAP-style speaker, one-minute recordings), narrower regressors (ours) and a
# few epochs. Same systems, tables, figures and stimuli as ch4.yaml.
corpora:
  uoe:
    corpus: {layout: uoe, root: "", synthetic: {subjects: 2, recordings: 4, minutes: 1.0, seed: 1}}
    split: {mode: per_subject, train: 2, valid: 1, test: 1}
  iemocap:
    corpus: {layout: iemocap, root: "", synthetic: {subjects: 1, recordings: 8, minutes: 1.0, seed: 2}}
    split: {mode: per_subject, train: 2, valid: 1, test: 1, subjects: [Ses01F]}
fps: 100
features: [AE, CCCAE, MFCC]
cccae:
  model: cccae.yaml
  width: 30
  train: {epochs: 8, batch_size: 256, learning_rate: 1.0e-3, pretrain_epochs: 1, patience: 0}
regressors:
  M:
    model: m.yaml
    hidden: [512, 256, 64]
    train: {epochs: 8, batch_size: 256, learning_rate: 5.0e-4, patience: 0}
  MR:
    model: mr.yaml
    hidden: [lstm128, 256, 64]
    train: {epochs: 8, batch_size: 8, learning_rate: 5.0e-4, patience: 0, drop_last: false}
  MR2:
    model: mr2.yaml
    hidden: [lstm128, 256, lstm64]
    train: {epochs: 8, batch_size: 8, learning_rate: 5.0e-4, patience: 0, drop_last: false}
eval: {cca_window: 300, cca_hop: 150, histogram_bins: 40}
stimuli: {per_subject: 3, seconds: [8.0, 12.0], seed: 1, systems: [M_AE, M_CCCAE, M_MFCC, MR2_AE, MR2_CCCAE, MR2_MFCC]}
threads: {intra_op: 1, inter_op: 1}
