#pragma once
// Double DCCCAE (thesis ch. 5, eq. 5.6; Lu et al., ICASSP 2021): two CCCAEs trained together.
//  - wave AE: encodes the stack of waveform frames X_{t±3} (7 × 500 = 3500 values) to a
//    256-dim embedding, with a CCA term towards the stacked motion of the same frames,
//    Y_{t±3} (eq. 5.6; 7 × 45 = 315 values);
//  - motion AE: encodes a block of motion to a 90-dim embedding, with a CCA term towards the
//    stacked waveform;
//  - optionally (the thesis's future-work variant) a CCA term between the two embeddings.
//   Obj = recon_w + recon_m − α_w·CCA(f_w(X), Y_{t±3}) − α_m·CCA(f_m(Y), X) − β·CCA(f_w(X), f_m(Y))
// The block: the thesis contradicts itself. Eq. 5.6 and Table 5.3's "7to7" systems use 7
// frames (t ± 3, 7 × 45 = 315 values), the default; §5.4.2.2 speaks of 30 frames (1350
// values): motion_frames = 30 (docs/fidelity.md). With either, the wave AE's CCA view is
// Y_{t±wave_context} taken from the middle of the block (WaveView::kStack); WaveView::kBlock
// correlates with the whole block instead. Reconstruction errors are reduced as
// `reconstruction` (eq. 5.6 sums them; cccae.h).
// Hidden sizes (ours): wave 3500 → 1024 → 512 → 256, motion 315 (or 1350) → 512 → 256 → 90.
// Both CCA terms need batches larger than the stacked views (thesis batch 4096 > 3500).
#include <torch/types.h>

#include <string>

#include "libmotion/nn/cccae.h"
#include "libmotion/nn/network.h"

namespace motion::nn {

// The wave AE's CCA view: the motion frames of the waveform stack (eq. 5.6), or the whole block.
enum class WaveView { kStack, kBlock };
std::string to_string(WaveView v);                  // "stack", "block"
WaveView wave_view_from_string(const std::string& s);  // UsageError naming both

struct DoubleDcccaeOptions {
  TORCH_ARG(int64_t, wave_frame_dim) = 500;   // samples per waveform frame (125 ms at 4 kHz)
  TORCH_ARG(int64_t, wave_context) = 3;       // t±3 → 7 frames
  TORCH_ARG(std::vector<int64_t>, wave_hidden) = std::vector<int64_t>{1024, 512};
  TORCH_ARG(int64_t, wave_embedding) = 256;
  TORCH_ARG(int64_t, motion_dim) = 45;        // 15 joints × 3
  TORCH_ARG(int64_t, motion_frames) = 7;      // block length (frames at 20 fps): 7 or 30
  TORCH_ARG(std::vector<int64_t>, motion_hidden) = std::vector<int64_t>{512, 256};
  TORCH_ARG(int64_t, motion_embedding) = 90;
  TORCH_ARG(Activation, activation) = Activation::kTanh;
  TORCH_ARG(double, alpha_wave) = 1.0;        // α_w
  TORCH_ARG(double, alpha_motion) = 1.0;      // α_m
  TORCH_ARG(double, beta_embedding) = 0.0;    // β; 0 = the thesis's model
  TORCH_ARG(CcaLossOptions, cca) = CcaLossOptions{};
  TORCH_ARG(Reconstruction, reconstruction) = Reconstruction::kSum;  // eq. 5.6
  TORCH_ARG(WaveView, wave_view) = WaveView::kStack;                 // eq. 5.6: Y_{t±3}
 public:
  int64_t wave_input_dim() const { return wave_frame_dim_ * (2 * wave_context_ + 1); }
  int64_t motion_input_dim() const { return motion_dim_ * motion_frames_; }
  int64_t block_before() const { return motion_frames_ / 2; }  // block = t − before .. t + after
  int64_t block_after() const { return motion_frames_ - 1 - motion_frames_ / 2; }
  // Values of the wave AE's CCA view: 7 × 45 = 315 with kStack, the block's with kBlock.
  int64_t wave_view_dim() const {
    return wave_view_ == WaveView::kStack ? motion_dim_ * (2 * wave_context_ + 1) : motion_input_dim();
  }
};

// Batches: input = stacked waveform [B, wave_input_dim], target = motion block
// [B, motion_input_dim] (frames t−3 .. t+3 for a 7-frame block, t−15 .. t+14 for a 30-frame
// one, flattened frame-major).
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
  // The wave AE's CCA view of a block batch [B, motion_input_dim] -> [B, wave_view_dim].
  torch::Tensor wave_view(const torch::Tensor& block) const;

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
