#pragma once
// Double DCCCAE (thesis ch. 5, eq. 5.6; Lu et al., ICASSP 2021): two CCCAEs trained together.
//  - wave AE: encodes the stack of waveform frames X_{t±3} (7 × 500 = 3500 values) to a
//    256-dim embedding, with a CCA term towards the stacked motion of the same frames;
//  - motion AE: encodes a block of motion (30 frames × 45 dims = 1350 values) to a 90-dim
//    embedding, with a CCA term towards the stacked waveform;
//  - optionally (the thesis's future-work variant) a CCA term between the two embeddings.
//   Obj = recon_w + recon_m − α_w·CCA(f_w(X), Y) − α_m·CCA(f_m(Y), X) − β·CCA(f_w(X), f_m(Y))
// Hidden sizes (ours): wave 3500 → 1024 → 512 → 256, motion 1350 → 512 → 256 → 90.
// Both CCA terms need batches larger than the stacked views (thesis batch 4096 > 3500).
#include <torch/types.h>

#include "libmotion/nn/cccae.h"
#include "libmotion/nn/network.h"

namespace motion::nn {

struct DoubleDcccaeOptions {
  TORCH_ARG(int64_t, wave_frame_dim) = 500;   // samples per waveform frame (125 ms at 4 kHz)
  TORCH_ARG(int64_t, wave_context) = 3;       // t±3 → 7 frames
  TORCH_ARG(std::vector<int64_t>, wave_hidden) = std::vector<int64_t>{1024, 512};
  TORCH_ARG(int64_t, wave_embedding) = 256;
  TORCH_ARG(int64_t, motion_dim) = 45;        // 15 joints × 3
  TORCH_ARG(int64_t, motion_frames) = 30;     // block length (frames at 20 fps)
  TORCH_ARG(std::vector<int64_t>, motion_hidden) = std::vector<int64_t>{512, 256};
  TORCH_ARG(int64_t, motion_embedding) = 90;
  TORCH_ARG(Activation, activation) = Activation::kTanh;
  TORCH_ARG(double, alpha_wave) = 1.0;        // α_w
  TORCH_ARG(double, alpha_motion) = 1.0;      // α_m
  TORCH_ARG(double, beta_embedding) = 0.0;    // β; 0 = the thesis's model
  TORCH_ARG(CcaLossOptions, cca) = CcaLossOptions{};
 public:
  int64_t wave_input_dim() const { return wave_frame_dim_ * (2 * wave_context_ + 1); }
  int64_t motion_input_dim() const { return motion_dim_ * motion_frames_; }
};

// Batches: input = stacked waveform [B, wave_input_dim], target = motion block
// [B, motion_input_dim] (frames t−15 .. t+14 for a 30-frame block, flattened frame-major).
class DoubleDcccaeImpl : public NetworkImpl {
 public:
  explicit DoubleDcccaeImpl(const DoubleDcccaeOptions& options);
  std::string kind() const override { return "double_dcccae"; }
  DataLayout layout() const override;
  // Terms: recon_wave, recon_motion, cca_wave, cca_motion, cca_embedding (sums of
  // correlations, positive; present when their weight is > 0).
  LossTerms loss(const torch::Tensor& input, const torch::Tensor& target) override;
  // The wave embedding [B, wave_embedding] of a stacked-waveform batch.
  torch::Tensor predict(const torch::Tensor& input) override { return wave_->encode(input); }

  Cccae& wave() { return wave_; }
  Cccae& motion() { return motion_; }
  const DoubleDcccaeOptions& options() const { return options_; }

 private:
  DoubleDcccaeOptions options_;
  Cccae wave_{nullptr};
  Cccae motion_{nullptr};
};
TORCH_MODULE(DoubleDcccae);

}  // namespace motion::nn
