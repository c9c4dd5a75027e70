# Double DCCCAE (thesis ch. 5, eq. 5.6): wave AE over t±3 stacked 125 ms waveform
# frames (7 × 500) → 256, motion AE over 7-frame blocks of 45 joint coordinates → 90, each
# with a CCA term towards the other modality's stacked frames.
type: double_dcccae
wave_frame_dim: 500           # 125 ms at 4 kHz
wave_context: 3               # t±3
wave_hidden: [1024, 512]      # (ours)
wave_embedding: 256
motion_dim: 45                # 15 upper-body joints × xyz
motion_frames: 7              # 315 values per block (eq. 5.6, Table 5.3 "7to7"); 30: §5.4.2.2's 1350
wave_view: stack              # the wave AE's CCA view: Y_{t±3} (eq. 5.6); block: the whole block
reconstruction: sum           # eq. 5.6 sums the squared errors; mean: per element
motion_hidden: [512, 256]     # (ours)
motion_embedding: 90
activation: tanh              # (ours)
alpha_wave: 1.0
alpha_motion: 1.0
beta_embedding: 0.0           # > 0: the embedding-to-embedding variant (thesis future work)
cca: {k: 0, r1: 1.0e-4, r2: 1.0e-4}
