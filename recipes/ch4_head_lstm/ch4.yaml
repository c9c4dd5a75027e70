# Chapter 4 of the thesis: LSTM regressors MR and MR2 against the FNN M, each on the
# chapter-3 features Wav_AE, Wav_CCCAE and MFCC; subjects A and D of a UoE-style corpus and one
# IEMOCAP speaker. Sizes as in the thesis where it gives them; (ours) marks our choices. This is
# the full configuration; demo.yaml and tiny.yaml (CTest) shrink it.
corpora:
  uoe:
    corpus:
      layout: uoe
      root: ""              # a UoE-style corpus; empty: generate the synthetic one below
      synthetic: {subjects: 6, recordings: 10, minutes: 5.0, seed: 1}
    split: {mode: per_subject, train: 6, valid: 2, test: 2, subjects: [A, D]}   # thesis: A and D
  iemocap:
    corpus:
      layout: iemocap
      root: ""              # an IEMOCAP root (Session1..5); empty: synthetic (one session)
      synthetic: {subjects: 1, recordings: 28, minutes: 4.0, seed: 2}
    split: {mode: per_subject, train: 10, valid: 2, test: 2, subjects: [Ses01F]}  # (ours) one speaker
fps: 100                    # head motion frames per second
features: [AE, CCCAE, MFCC] # the chapter-3 features (Wav_AE, Wav_CCCAE, MFCC-39)
cccae:
  model: cccae.yaml         # models/cccae.yaml: 100 -> 512 -> 256 -> width, mirrored
  width: 30                 # chapter 3's best width
  train: {epochs: 50, batch_size: 256, learning_rate: 2.0e-4, pretrain_epochs: 5, patience: 5}
regressors:
  M:                        # models/m.yaml: in -> 4096 -> 2048 -> 1024 -> 512 -> 256 -> 64 -> 3
    model: m.yaml
    hidden: [4096, 2048, 1024, 512, 256, 64]
    train: {epochs: 50, batch_size: 256, learning_rate: 2.0e-4, pretrain_epochs: 2, patience: 5}
  MR:                       # an LSTM (256, ours) in place of the 4096-unit layer
    model: mr.yaml
    hidden: [lstm256, 2048, 1024, 512, 256, 64]
    train: {epochs: 50, batch_size: 32, learning_rate: 2.0e-4, patience: 5}   # 32 runs of 1 s (ours)
  MR2:                      # LSTMs (256, 64; ours) in place of the 4096- and 64-unit layers
    model: mr2.yaml
    hidden: [lstm256, 2048, 1024, 512, 256, lstm64]
    train: {epochs: 50, batch_size: 32, learning_rate: 2.0e-4, patience: 5}
eval: {cca_window: 300, cca_hop: 150, histogram_bins: 50}
stimuli:
  per_subject: 10           # thesis: 10 samples of 8-12 s per subject
  seconds: [8.0, 12.0]      # each clip's length drawn at random in this range
  seed: 1                   # the clips drawn (and the study's page orders) follow from it
  systems: [M_AE, M_CCCAE, M_MFCC, MR2_AE, MR2_CCCAE, MR2_MFCC]   # the thesis's MUSHRA systems
threads: {intra_op: 1, inter_op: 1}
