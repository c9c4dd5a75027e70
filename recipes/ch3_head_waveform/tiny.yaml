# CTest configuration: every stage, table and figure of the recipe on a corpus of seconds.
corpus:
  layout: uoe
  root: ""
  synthetic: {subjects: 2, recordings: 3, minutes: 0.2, seed: 3}   # 0.2: enough t ± 20 speaking contexts (Fig. 3.2) for the width-60 CCA batch
split: {mode: per_subject, train: 1, valid: 1, test: 1}
fps: 100
protocol:                   # choices the thesis leaves open (docs/fidelity.md)
  head_reference: recording_mean   # first_frame | recording_mean | subject_neutral
  twv_false_alarms: every_unmatched  # Table 3.5's counting; outside_guard: the 21-frame guard
  subject_scaling: pooled          # Table 3.2 / t-SNE features: pooled | none | per_subject
benchmarks:                 # corpora analysed beside the main one (§3.6.2): Table 3.4, fig. 3.5
  IEMOCAP:                  # a synthetic IEMOCAP-layout session (root: a real one), both actors
    corpus: {layout: iemocap, root: "", synthetic: {subjects: 1, recordings: 6, minutes: 0.2, seed: 4}}
    split: {mode: per_subject, train: 1, valid: 1, test: 1}
cccae:
  model: cccae.yaml
  widths: [15, 30, 60]
  width: 30
  train: {epochs: 2, batch_size: 128, learning_rate: 1.0e-3, pretrain_epochs: 1, patience: 0, deterministic: true}
regressor:
  model: m.yaml
  hidden: [64, 32]
  train: {epochs: 2, batch_size: 128, learning_rate: 1.0e-3, pretrain_epochs: 0, patience: 0, deterministic: true, restore_best: false}   # the last epoch's weights (docs/fidelity.md)
postfilter:
  model: postfilter.yaml
  train: {epochs: 3, batch_size: 16, learning_rate: 1.0e-3, patience: 0, deterministic: true}
  moving_average: 11
  gaussian_sigma: 3.0
  savgol_window: 21
eval:
  cca_window: 300
  cca_hop: 150
  tsne: {points_per_subject: 40, perplexity: 10, iterations: 250, seed: 0}
threads: {intra_op: 1, inter_op: 1}
