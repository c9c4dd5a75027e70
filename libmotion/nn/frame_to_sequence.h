#pragma once
// The frame-to-sequence regressor of thesis ch. 5: an FNN maps one wave embedding (from the
// double DCCCAE's wave encoder, 256 dims) to one motion embedding (90 dims); the motion AE's
// decoder turns it into a block of motion_frames × 45 dims (7 by default, the "7to7" reading of
// Table 5.3; 30 in §5.4.2.2's reading: double_dcccae.h). The decoder is fine-tuned jointly
// (`train_decoder`), seeded from a trained double DCCCAE with `load_decoder`.
// Hidden sizes of the FNN (ours): 256 → 512 → 512 → 90.
#include <torch/types.h>

#include "libmotion/nn/double_dcccae.h"
#include "libmotion/nn/layers.h"
#include "libmotion/nn/network.h"

namespace motion::nn {

struct FrameToSequenceOptions {
  TORCH_ARG(int64_t, wave_embedding) = 256;
  TORCH_ARG(std::vector<int64_t>, hidden) = std::vector<int64_t>{512, 512};
  TORCH_ARG(int64_t, motion_embedding) = 90;
  // Motion decoder: motion_embedding → reversed(decoder_hidden) → motion_frames·motion_dim,
  // i.e. the mirror of a motion AE with encoder hidden sizes `decoder_hidden`.
  TORCH_ARG(std::vector<int64_t>, decoder_hidden) = std::vector<int64_t>{512, 256};
  TORCH_ARG(int64_t, motion_dim) = 45;
  TORCH_ARG(int64_t, motion_frames) = 7;   // as DoubleDcccaeOptions::motion_frames
  TORCH_ARG(Activation, activation) = Activation::kTanh;
  TORCH_ARG(bool, train_decoder) = true;
};

// input wave embedding [B, wave_embedding] → motion block [B, motion_frames·motion_dim]
// (frame-major: frame j of the block is columns j·motion_dim ..).
class FrameToSequenceImpl : public NetworkImpl {
 public:
  explicit FrameToSequenceImpl(const FrameToSequenceOptions& options);
  torch::Tensor forward(const torch::Tensor& x);
  torch::Tensor motion_embedding(const torch::Tensor& x);  // [B, motion_embedding]
  std::string kind() const override { return "frame_to_sequence"; }
  DataLayout layout() const override;
  // Normalised MSE over the decoded block against the target block [B, frames·dim].
  LossTerms loss(const torch::Tensor& input, const torch::Tensor& target) override;
  torch::Tensor predict(const torch::Tensor& input) override { return forward(input); }
  void set_target_variance(const torch::Tensor& variance) override;
  std::vector<torch::Tensor> stage_parameters() override;
  // Copies a trained double DCCCAE's motion decoder (sizes must match).
  void load_decoder(DoubleDcccaeImpl& model);

  Mlp& regressor() { return fnn_; }
  Mlp& decoder() { return decoder_; }
  const FrameToSequenceOptions& options() const { return options_; }

 private:
  FrameToSequenceOptions options_;
  Mlp fnn_{nullptr};
  Mlp decoder_{nullptr};
  torch::Tensor target_variance_;
};
TORCH_MODULE(FrameToSequence);

// Overlap-add of per-frame motion blocks (thesis ch. 5 synthesis: decode to 30-frame blocks,
// overlap-add). blocks [T, length·dim] (a frame-to-sequence network's output for every frame
// t, frame-major), block t holding frames t − before .. t − before + length − 1 (before =
// layout().target_before); returns [T, dim] float32, each frame the mean of the block frames
// that fall on it (block frames outside 0..T−1 are dropped; frame t is always covered by block
// t when 0 ≤ before < length). ShapeError for blocks not [T, length·dim] or before outside
// [0, length).
torch::Tensor overlap_blocks(const torch::Tensor& blocks, int64_t length, int64_t dim,
                             int64_t before);

}  // namespace motion::nn
