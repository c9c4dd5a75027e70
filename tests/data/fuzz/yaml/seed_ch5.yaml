# Chapter 5 of the thesis: upper-body gesture from the speech waveform with the double
# DCCCAE, on a Trinity-style corpus. Sizes as in the thesis where it gives them; (ours) marks our
# choices. tiny.yaml (CTest) shrinks it. On the real corpus: --root /path/to/Trinity (GENEA 2020
# layout: Audio/, Motion/, Transcripts/) and list the held-out takes under split.test.
corpus:
  layout: trinity
  root: ""                  # a Trinity root; empty: generate the synthetic corpus below
  synthetic: {subjects: 1, recordings: 24, minutes: 10.6, seed: 1}   # ~ 23 takes, 244 min + 1 held out
split: {mode: middle, valid_seconds: 25, test: [Recording_024]}      # thesis: 25 s from the middle of each take
data:                       # data::LoadConfig (libmotion/data/corpus.h)
  fps: 20                   # every take resampled to 20 fps
  features:
    wave: {sample_rate: 4000, window_ms: 125}                        # 500 samples per frame
    mfcc: {sample_rate: 16000, window_ms: 100, mel_bands: 26, order: 12, lifter: 22}  # 39 dims, 50 ms hop at 20 fps
  body_representation: position   # global positions of the 15 joints (thesis tables); rotvec: local rotations
  hip_centric: true
  speaking: all             # (ours) the actor speaks throughout; train on every frame
analysis:
  widths: [1, 3, 5, 7]      # table 5.2 stacking widths
  fit_frames: 20000         # (ours) training frames (evenly spaced) the linear CCA is fitted on
  reg: 1.0e-3               # (ours) covariance regulariser of that fit
dcccae:                     # single CCCAE over stacked waveform frames (table 5.2 DCCCAE rows)
  model: cccae.yaml
  set: {hidden: [1024, 512], bottleneck: 256}
  widths: [1, 7]            # the last one feeds M_DCCCAE
  train: {epochs: 500, batch_size: 4096, learning_rate: 2.0e-4, patience: 20}
ddcccae:
  model: double_dcccae.yaml # 7 x 500 -> 256, 30 x 45 -> 90
  set: {}
  beta_variant: 1.0         # (ours) weight of the cross-embedding CCA term in the variant
  train: {epochs: 500, batch_size: 4096, learning_rate: 2.0e-4, patience: 20}
regressor:                  # M_MFCC and M_DCCCAE: FNN to one motion frame
  model: m.yaml
  set: {hidden: [4096, 2048, 1024, 512, 256, 64]}
  mfcc_context: 3           # t±3 MFCC frames (7), as the waveform stack
  train: {epochs: 500, batch_size: 4096, learning_rate: 2.0e-4, patience: 20}
frame_to_sequence:          # M_D-DCCCAE: wave embedding -> motion embedding -> 30-frame block
  model: frame_to_sequence.yaml
  set: {hidden: [512, 512]}
  train: {epochs: 500, batch_size: 4096, learning_rate: 2.0e-4, patience: 20}
postfilter:
  model: postfilter_body.yaml   # 30 x 45 = 1350 values
  set: {}
  train: {epochs: 500, batch_size: 4096, learning_rate: 2.0e-4, patience: 20}
synthesis:
  representation: rotvec    # BVH output needs joint rotations
  audio: []                 # extra audio files to synthesise (besides split.test and audio-only takes)
eval: {cca_window: 60, cca_hop: 30}   # (ours) 3 s windows at 20 fps, 50 % overlap
threads: {intra_op: 2, inter_op: 1}
