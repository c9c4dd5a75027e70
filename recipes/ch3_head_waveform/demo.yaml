# The main job: chapter 3 on a small synthetic UoE-style corpus generated on the fly, sized to
# finish in minutes on 2 cores. Same systems and tables as ch3.yaml; smaller corpus, narrower
# regressor (ours), fewer epochs.
corpus:
  layout: uoe
  root: ""
  synthetic: {subjects: 2, recordings: 4, minutes: 1.0, seed: 1}
split: {mode: per_subject, train: 2, valid: 1, test: 1}
fps: 100
protocol:                   # choices the thesis leaves open (docs/fidelity.md)
  head_reference: recording_mean   # first_frame | recording_mean | subject_neutral
  twv_false_alarms: every_unmatched  # Table 3.5's counting; outside_guard: the 21-frame guard
  subject_scaling: pooled          # Table 3.2 / t-SNE features: pooled | none | per_subject
benchmarks:                 # corpora analysed beside the main one (§3.6.2): Table 3.4, fig. 3.5
  IEMOCAP:                  # a synthetic IEMOCAP-layout session (root: a real one), both actors
    corpus: {layout: iemocap, root: "", synthetic: {subjects: 1, recordings: 6, minutes: 1.0, seed: 2}}
    split: {mode: per_subject, train: 1, valid: 1, test: 1}
cccae:
  model: cccae.yaml
  widths: [15, 30, 60]
  width: 30
  train: {epochs: 8, batch_size: 256, learning_rate: 1.0e-3, pretrain_epochs: 1, patience: 0}
regressor:
  model: m.yaml
  hidden: [512, 256, 64]
  train: {epochs: 8, batch_size: 256, learning_rate: 5.0e-4, pretrain_epochs: 0, patience: 0, restore_best: false}   # the last epoch's weights (docs/fidelity.md)
postfilter:
  model: postfilter.yaml
  train: {epochs: 15, batch_size: 64, learning_rate: 1.0e-3, patience: 0}
  moving_average: 11
  gaussian_sigma: 3.0
  savgol_window: 21
eval:
  cca_window: 300
  cca_hop: 150
  tsne: {points_per_subject: 250, perplexity: 30, iterations: 1000, seed: 0}
threads: {intra_op: 1, inter_op: 1}
