#include "libmotion/motion/smoothing.h"

#include <torch/torch.h>

#include <cmath>

#include "libmotion/core/error.h"

namespace motion::motion {

torch::Tensor overlap_add(const torch::Tensor& x, int64_t window, int64_t hop,
                          const std::function<torch::Tensor(const torch::Tensor&)>& fn) {
  if (x.dim() != 2 || x.size(0) == 0)
    throw ShapeError("overlap_add: expected a non-empty [T, D] stream, got " +
                     c10::str(x.sizes()));
  if (window < 1 || hop < 1 || hop > window)
    throw UsageError("overlap_add: need window >= 1 and 1 <= hop <= window (window " +
                     std::to_string(window) + ", hop " + std::to_string(hop) + ")");
  const int64_t t = x.size(0);
  const int64_t n = t <= window ? 1 : (t - window + hop - 1) / hop + 1;
  const int64_t padded = (n - 1) * hop + window;
  auto xp = x;
  if (padded > t) xp = torch::cat({x, x.slice(0, t - 1, t).expand({padded - t, x.size(1)})});
  auto starts = torch::arange(n, torch::kLong) * hop;
  auto idx = starts.unsqueeze(1) + torch::arange(window, torch::kLong).unsqueeze(0);  // [N, W]
  auto windows = xp.index_select(0, idx.reshape(-1)).reshape({n, window, x.size(1)});
  auto y = fn(windows);
  if (!y.sizes().equals(windows.sizes()))
    throw ShapeError("overlap_add: the window transform returned " + c10::str(y.sizes()) +
                     " for " + c10::str(windows.sizes()));
  auto w = torch::sin((torch::arange(window, torch::kDouble) + 0.5) * (M_PI / window)).pow(2);
  auto wy = (y.to(torch::kDouble) * w.view({1, window, 1})).reshape({n * window, x.size(1)});
  auto acc = torch::zeros({padded, x.size(1)}, torch::kDouble).index_add_(0, idx.reshape(-1), wy);
  auto norm = torch::zeros({padded}, torch::kDouble)
                  .index_add_(0, idx.reshape(-1), w.repeat({n}));
  return (acc / norm.unsqueeze(1)).slice(0, 0, t).to(x.dtype());
}

KernelFilter::KernelFilter(std::string name, torch::Tensor kernel)
    : name_(std::move(name)), kernel_(kernel.to(torch::kDouble).contiguous()) {
  if (kernel_.dim() != 1 || kernel_.size(0) % 2 != 1)
    throw ShapeError(name_ + ": the kernel must be 1-D with an odd length");
}

torch::Tensor KernelFilter::apply(const torch::Tensor& x) {
  if (x.dim() != 2 || x.size(0) == 0)
    throw ShapeError(name_ + ": expected a non-empty [T, D] stream, got " + c10::str(x.sizes()));
  const int64_t r = kernel_.size(0) / 2;
  auto xd = x.to(torch::kDouble).t().unsqueeze(1);  // [D, 1, T]
  auto padded = torch::cat({xd.slice(2, 0, 1).expand({-1, -1, r}), xd,
                            xd.slice(2, -1).expand({-1, -1, r})},
                           2);
  auto y = torch::conv1d(padded, kernel_.view({1, 1, -1}));  // cross-correlation
  return y.squeeze(1).t().contiguous().to(x.dtype());
}

std::unique_ptr<KernelFilter> moving_average_filter(int64_t width) {
  if (width < 1 || width % 2 == 0 || width > kMaxFilterWidth)
    throw UsageError("moving_average: width must be odd, >= 1 and <= " + std::to_string(kMaxFilterWidth) +
                     ", got " + std::to_string(width));
  return std::make_unique<KernelFilter>("moving_average",
                                        torch::full({width}, 1.0 / width, torch::kDouble));
}

std::unique_ptr<KernelFilter> gaussian_filter(double sigma, double truncate) {
  if (!(sigma > 0) || !(truncate > 0) || !std::isfinite(sigma) || !std::isfinite(truncate))
    throw UsageError("gaussian: sigma and truncate must be positive and finite");
  // The kernel has 2r + 1 taps.
  if (!(truncate * sigma + 0.5 < (kMaxFilterWidth + 1) / 2))
    throw UsageError("gaussian: truncate x sigma must stay under " + std::to_string(kMaxFilterWidth / 2) +
                     " frames (the kernel's radius)");
  const auto r = static_cast<int64_t>(truncate * sigma + 0.5);
  auto n = torch::arange(-r, r + 1, torch::kDouble);
  auto k = torch::exp(-0.5 * n.pow(2) / (sigma * sigma));
  return std::make_unique<KernelFilter>("gaussian", k / k.sum());
}

std::unique_ptr<KernelFilter> savitzky_golay_filter(int64_t window, int64_t order) {
  if (window < 1 || window % 2 == 0 || order < 0 || order >= window || window > kMaxFilterWidth ||
      order > kMaxSavitzkyGolayOrder)
    throw UsageError("savitzky_golay: window must be odd, larger than order and <= " +
                     std::to_string(kMaxFilterWidth) + ", order in [0, " +
                     std::to_string(kMaxSavitzkyGolayOrder) + "] (window " + std::to_string(window) +
                     ", order " + std::to_string(order) + ")");
  const int64_t m = window / 2;
  auto j = torch::arange(-m, m + 1, torch::kDouble).unsqueeze(1);       // [W, 1]
  auto v = j.pow(torch::arange(order + 1, torch::kDouble).unsqueeze(0));  // [W, p+1]
  // Least-squares fit c = (VᵀV)⁻¹Vᵀy; the smoothed value is c0, so the kernel is row 0.
  auto coeff = torch::linalg::pinv(v).select(0, 0);
  return std::make_unique<KernelFilter>("savitzky_golay", coeff);
}

namespace {
class IdentityFilter : public MotionFilter {
 public:
  torch::Tensor apply(const torch::Tensor& x) override { return x; }
  std::string name() const override { return "none"; }
};

std::unique_ptr<MotionFilter> make_filter_of_type(const core::ConfigNode& node, const std::string& type) {
  if (type == "none") {
    node.check_keys({"type"});
    return std::make_unique<IdentityFilter>();
  }
  if (type == "moving_average") {
    node.check_keys({"type", "width"});
    return moving_average_filter(node.required<int64_t>("width"));
  }
  if (type == "gaussian") {
    node.check_keys({"type", "sigma", "truncate"});
    double truncate = 4.0;
    node.get("truncate", truncate);
    return gaussian_filter(node.required<double>("sigma"), truncate);
  }
  if (type == "savitzky_golay") {
    node.check_keys({"type", "window", "order"});
    int64_t order = 3;
    node.get("order", order);
    return savitzky_golay_filter(node.required<int64_t>("window"), order);
  }
  node.fail("type", "unknown filter '" + type +
                        "' (expected none, moving_average, gaussian or savitzky_golay)");
}

}  // namespace

std::unique_ptr<MotionFilter> make_filter(const core::ConfigNode& node) {
  const auto type = node.required<std::string>("type");
  try {
    return make_filter_of_type(node, type);
  } catch (const ConfigError&) {
    throw;
  } catch (const UsageError& e) {
    node.fail("", e.what());  // a value the factory refuses: locate it at the filter's node
  }
}

}  // namespace motion::motion
