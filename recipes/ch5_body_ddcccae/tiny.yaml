# CTest configuration: every stage, table and figure of the chapter-5 recipe on a corpus of
# seconds. Networks and waveform frames are shrunk so that the CCA terms see batches larger
# than their views (50-sample frames at 2 kHz, 10-frame motion blocks).
corpus:
  layout: trinity
  root: ""
  synthetic: {subjects: 1, recordings: 3, minutes: 1.0, seed: 5}
split: {mode: middle, valid_seconds: 12, test: [Recording_003]}
data:
  fps: 20
  features:
    wave: {sample_rate: 2000, window_ms: 25}
    mfcc: {sample_rate: 4000, window_ms: 100, mel_bands: 26}
  body_representation: position
  hip_centric: true
  speaking: all
analysis: {widths: [1, 3, 5, 7], fit_frames: 20000, reg: 1.0e-3, cca_fit: evaluated_set, chance_repeats: 1}
dcccae:
  model: cccae.yaml
  set: {hidden: [64], bottleneck: 16}
  widths: [1, 7]
  train: {epochs: 3, batch_size: 256, learning_rate: 1.0e-3, deterministic: true}
ddcccae:
  model: double_dcccae.yaml
  set: {wave_hidden: [64], wave_embedding: 16, motion_hidden: [64], motion_embedding: 8, motion_frames: 10}
  beta_variant: 1.0
  train: {epochs: 3, batch_size: 512, learning_rate: 1.0e-3, deterministic: true}
regressor:
  model: m.yaml
  set: {hidden: [64, 32]}
  mfcc_context: 3
  train: {epochs: 3, batch_size: 128, learning_rate: 1.0e-3, deterministic: true}
frame_to_sequence:
  model: frame_to_sequence.yaml
  set: {hidden: [32]}
  train: {epochs: 3, batch_size: 128, learning_rate: 1.0e-3, deterministic: true}
postfilter:
  model: postfilter_body.yaml
  set: {window: 10, hop: 5, hidden: [64], bottleneck: 16}
  train: {epochs: 3, batch_size: 64, learning_rate: 1.0e-3, deterministic: true}
fgd:
  model: fgd_ae.yaml
  set: {window: 10, hop: 5, hidden: [32], bottleneck: 8}
  hop: 5
  beat_sigma: 0.1
  train: {epochs: 3, batch_size: 64, learning_rate: 1.0e-3, deterministic: true}
synthesis: {representation: rotvec, audio: []}
eval: {cca_window: 60, cca_hop: 30}
threads: {intra_op: 1, inter_op: 1}
