#pragma once
// The learned post-filter of predicted motion (thesis ch. 3): an autoencoder over 50-frame
// windows (0.5 s at 100 fps, "one complete head movement") with overlap-add synthesis at a
// 25-frame hop, behind the MotionFilter interface of the classical smoothers it is compared
// with (motion/smoothing.h). Streams are [T, D], any floating dtype.
#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "libmotion/core/config.h"
#include "libmotion/core/chunk_encoder.h"
#include "libmotion/motion/smoothing.h"
#include "libmotion/nn/layers.h"
#include "libmotion/nn/network.h"

namespace motion::nn {

struct PostFilterOptions {
  TORCH_ARG(int64_t, window) = 50;  // frames per window
  TORCH_ARG(int64_t, hop) = 25;     // overlap-add hop at synthesis
  TORCH_ARG(int64_t, dim) = 3;      // motion dims per frame (3 = head rotation vector)
  TORCH_ARG(std::vector<int64_t>, hidden) = std::vector<int64_t>{256};  // (ours)
  TORCH_ARG(int64_t, bottleneck) = 64;                                  // (ours)
  TORCH_ARG(Activation, activation) = Activation::kTanh;
  // Std of Gaussian noise added to the training input (0 = clean, as the thesis trains it).
  TORCH_ARG(double, input_noise) = 0.0;
 public:
  int64_t values() const { return window_ * dim_; }
};

// Feed-forward AE over flattened windows: [B, window·dim] → [B, window·dim]
// (150 → 256 → 64 → 256 → 150 for head motion). Trained on clean ground-truth windows
// (input = target), MSE normalised by the per-value variance.
class PostFilterAeImpl : public NetworkImpl {
 public:
  explicit PostFilterAeImpl(const PostFilterOptions& options);
  torch::Tensor forward(const torch::Tensor& x);
  std::string kind() const override { return "postfilter"; }
  DataLayout layout() const override;
  LossTerms loss(const torch::Tensor& input, const torch::Tensor& target) override;
  torch::Tensor predict(const torch::Tensor& input) override { return forward(input); }
  // The bottleneck code of flattened windows: [B, window·dim] → [B, bottleneck] (the first
  // half of forward, its activations included; the feature space of FGD, eval/fgd.h).
  torch::Tensor encode(const torch::Tensor& x);
  // encode() as a core::ChunkEncoder (window, dim, bottleneck; float64 in and out, the
  // network in eval mode, no gradient) sharing this network: FGD's learned space (eval/fgd.h).
  // The network must be owned by a shared_ptr.
  core::ChunkEncoder chunk_encoder();
  void set_target_variance(const torch::Tensor& variance) override;
  // Filters a whole stream [T, dim] by overlap-add of the AE over windows (no gradient).
  torch::Tensor filter(const torch::Tensor& x);
  Mlp& network() { return mlp_; }
  const PostFilterOptions& options() const { return options_; }

 private:
  PostFilterOptions options_;
  Mlp mlp_{nullptr};
  torch::Tensor target_variance_;
};
TORCH_MODULE(PostFilterAe);

// The learned post-filter behind the MotionFilter interface.
class AutoencoderFilter : public motion::MotionFilter {
 public:
  explicit AutoencoderFilter(PostFilterAe model) : model_(std::move(model)) {}
  torch::Tensor apply(const torch::Tensor& x) override { return model_->filter(x); }
  std::string name() const override { return "autoencoder"; }

 private:
  PostFilterAe model_;
};

}  // namespace motion::nn
