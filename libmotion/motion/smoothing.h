#pragma once
// Smoothing of motion streams [T, D] (frames × dims, any floating dtype; the output has the
// input's shape and dtype): the classical smoothers the thesis compares its learned post-filter
// with (ch. 3: moving average, Gaussian, Savitzky–Golay of 3rd order) behind one MotionFilter
// interface, and the overlap-add of a window-wise transform the learned post-filter
// synthesises with (nn/postfilter.h). Also used by the metrics (eval/beat.h's smoothed speed).
#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <memory>
#include <string>

#include "libmotion/core/config.h"

namespace motion::motion {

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

// The widest kernel a classical filter may have (9 minutes at 120 fps) and the highest
// Savitzky–Golay order: each factory refuses more with a UsageError before allocating it.
inline constexpr int64_t kMaxFilterWidth = 65535;
inline constexpr int64_t kMaxSavitzkyGolayOrder = 16;

// Mean over `width` frames centred on t (width odd, >= 1).
std::unique_ptr<KernelFilter> moving_average_filter(int64_t width);
// Gaussian of standard deviation `sigma` frames, truncated at radius round(truncate·sigma)
// (scipy.ndimage.gaussian_filter1d's rule), normalised to sum 1.
std::unique_ptr<KernelFilter> gaussian_filter(double sigma, double truncate = 4.0);
// Savitzky–Golay smoothing: least-squares polynomial of `order` over `window` frames
// (odd, > order), evaluated at the centre (Savitzky & Golay 1964; thesis: order 3).
std::unique_ptr<KernelFilter> savitzky_golay_filter(int64_t window, int64_t order = 3);

// A classical filter from configuration: {type: moving_average, width: 5},
// {type: gaussian, sigma: 2.0[, truncate: 4]}, {type: savitzky_golay, window: 11[, order: 3]},
// {type: none}. ConfigError naming the file and key for unknown types or keys and for values
// the factories above refuse.
std::unique_ptr<MotionFilter> make_filter(const core::ConfigNode& node);

}  // namespace motion::motion
