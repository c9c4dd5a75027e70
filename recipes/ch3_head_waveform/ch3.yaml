# Chapter 3 of the thesis: head motion from the speech waveform with an FNN.
# Sizes as in the thesis where it gives them; (ours) marks our choices. This is the full
# configuration; demo.yaml (the main job) and tiny.yaml (CTest) shrink it.
corpus:
  layout: uoe
  root: ""                  # a UoE-style corpus; empty: generate the synthetic one below
  synthetic: {subjects: 6, recordings: 10, minutes: 5.0, seed: 1}
split: {mode: per_subject, train: 6, valid: 2, test: 2}   # thesis: 6 / 2 / 2 recordings
fps: 100                    # head motion frames per second (Optitrack, 100 Hz)
protocol:                   # choices the thesis leaves open (docs/fidelity.md)
  head_reference: recording_mean   # first_frame | recording_mean | subject_neutral
  twv_false_alarms: every_unmatched  # Table 3.5's counting; outside_guard: the 21-frame guard
  subject_scaling: pooled          # Table 3.2 / t-SNE features: pooled | none | per_subject
cccae:
  model: cccae.yaml         # models/cccae.yaml: 100 -> 512 -> 256 -> width, mirrored
  widths: [15, 30, 60]      # table 3.1
  width: 30                 # the width of Wav_AE and Wav_CCCAE downstream (thesis: best)
  train: {epochs: 50, batch_size: 256, learning_rate: 2.0e-4, pretrain_epochs: 5, patience: 5}
regressor:
  model: m.yaml             # models/m.yaml: in -> 4096 -> 2048 -> 1024 -> 512 -> 256 -> 64 -> 3
  hidden: [4096, 2048, 1024, 512, 256, 64]
  train: {epochs: 50, batch_size: 256, learning_rate: 2.0e-4, pretrain_epochs: 2, patience: 5, restore_best: false}   # the last epoch's weights (docs/fidelity.md)
postfilter:
  model: postfilter.yaml    # models/postfilter.yaml: 150 -> 256 -> 64 -> 256 -> 150
  train: {epochs: 50, batch_size: 256, learning_rate: 2.0e-4, patience: 5}
  moving_average: 11        # frames (classical baselines, same interface)
  gaussian_sigma: 3.0       # frames
  savgol_window: 21         # frames, 3rd-order polynomial
eval:
  cca_window: 300
  cca_hop: 150
  tsne: {points_per_subject: 300, perplexity: 30, iterations: 1000, seed: 0}
threads: {intra_op: 1, inter_op: 1}
