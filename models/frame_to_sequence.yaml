# Chapter-5 regressor (thesis ch. 5): wave embedding (256) → motion embedding (90) by an FNN, then
# the double DCCCAE's motion decoder → 7 frames × 45 dims; the decoder is fine-tuned jointly.
type: frame_to_sequence
wave_embedding: 256
hidden: [512, 512]            # (ours)
motion_embedding: 90
decoder_hidden: [512, 256]    # must mirror the motion AE of double_dcccae.yaml
motion_dim: 45
motion_frames: 7              # must match double_dcccae.yaml (7 or 30)
activation: tanh              # (ours)
train_decoder: true
