#pragma once
// Post-filtering of predicted motion (thesis ch. 3): a learned autoencoder over 50-frame windows
// (0.5 s at 100 fps, "one complete head movement") with overlap-add synthesis at a 25-frame
// hop, and the classical smoothers it is compared with — moving average, Gaussian and
// Savitzky–Golay (3rd order) — all behind one MotionFilter interface. Streams are [T, D]
// (frames × dims), any floating dtype; the output has the input's shape and dtype.
#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "libmotion/core/config.h"
#include "libmotion/nn/layers.h"
#include "libmotion/nn/network.h"

namespace motion::nn {

// Overlap-add of a window-wise transform. x [T, D] is padded at the end by repeating its last
// frame until windows of `window` frames starting at 0, hop, 2·hop, ... cover it; `fn` maps the
// stacked windows [N, window, D] to [N, window, D]; the results are weighted by
// w[n] = sin²(π(n+½)/window) (positive everywhere, summing to 1 at hop = window/2), summed,
// divided by the summed weights and cut back to T frames. With fn = identity the output is the
// input (up to rounding). ShapeError if x is not 2-D or empty; UsageError for hop ∉ [1, window].
torch::Tensor overlap_add(const torch::Tensor& x, int64_t window, int64_t hop,
                          const std::function<torch::Tensor(const torch::Tensor&)>& fn);

class MotionFilter {
 public:
  virtual ~MotionFilter() = default;
  virtual torch::Tensor apply(const torch::Tensor& x) = 0;  // [T, D] -> [T, D]
  virtual std::string name() const = 0;
};

// Classical smoothers: a symmetric kernel applied along time per dimension, the ends padded
// by repeating the first/last frame (scipy's mode="nearest").
class KernelFilter : public MotionFilter {
 public:
  KernelFilter(std::string name, torch::Tensor kernel);  // kernel [2r+1], float64
  torch::Tensor apply(const torch::Tensor& x) override;
  std::string name() const override { return name_; }
  const torch::Tensor& kernel() const { return kernel_; }

 private:
  std::string name_;
  torch::Tensor kernel_;
};

// Mean over `width` frames centred on t (width odd, >= 1).
std::unique_ptr<KernelFilter> moving_average_filter(int64_t width);
// Gaussian of standard deviation `sigma` frames, truncated at radius round(truncate·sigma)
// (scipy.ndimage.gaussian_filter1d's rule), normalised to sum 1.
std::unique_ptr<KernelFilter> gaussian_filter(double sigma, double truncate = 4.0);
// Savitzky–Golay smoothing: least-squares polynomial of `order` over `window` frames
// (odd, > order), evaluated at the centre (Savitzky & Golay 1964; thesis: order 3).
std::unique_ptr<KernelFilter> savitzky_golay_filter(int64_t window, int64_t order = 3);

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
class AutoencoderFilter : public MotionFilter {
 public:
  explicit AutoencoderFilter(PostFilterAe model) : model_(std::move(model)) {}
  torch::Tensor apply(const torch::Tensor& x) override { return model_->filter(x); }
  std::string name() const override { return "autoencoder"; }

 private:
  PostFilterAe model_;
};

// A classical filter from configuration: {type: moving_average, width: 5},
// {type: gaussian, sigma: 2.0[, truncate: 4]}, {type: savitzky_golay, window: 11[, order: 3]},
// {type: none}. ConfigError naming the key for unknown types or keys.
std::unique_ptr<MotionFilter> make_filter(const core::ConfigNode& node);

}  // namespace motion::nn
