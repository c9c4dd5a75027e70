#include "libmotion/eval/cca.h"

#include <torch/torch.h>

#include <cmath>

#include <string>

#include "libmotion/core/error.h"
#include "libmotion/linalg/cca.h"

namespace motion::eval {
namespace {

using torch::Tensor;

void check_columns(const Tensor& t, const Tensor& mean, const char* name) {
  if (!mean.defined()) throw UsageError("LinearCca: transform before fit");
  if (!t.defined() || t.dim() != 2 || t.size(1) != mean.size(0))
    throw ShapeError(std::string("LinearCca: ") + name + " must be [rows, " +
                     std::to_string(mean.size(0)) + "], got " +
                     (t.defined() ? std::to_string(t.dim()) + "-D with " +
                                        std::to_string(t.dim() == 2 ? t.size(1) : 0) + " columns"
                                  : std::string("an undefined tensor")));
}

}  // namespace

LinearCca& LinearCca::fit(const Tensor& x, const Tensor& y, int64_t k, double reg) {
  linalg::CcaDecomposition d = linalg::cca_decompose(x, y, k, reg, reg);
  a_ = d.a;
  b_ = d.b;
  mean_x_ = d.mean1;
  mean_y_ = d.mean2;
  correlations_ = d.correlations;
  return *this;
}

int64_t LinearCca::k() const { return correlations_.defined() ? correlations_.size(0) : 0; }

Tensor LinearCca::transform_x(const Tensor& x) const {
  check_columns(x, mean_x_, "x");
  torch::NoGradGuard no_grad;
  return (x.to(torch::kDouble) - mean_x_).mm(a_);
}

Tensor LinearCca::transform_y(const Tensor& y) const {
  check_columns(y, mean_y_, "y");
  torch::NoGradGuard no_grad;
  return (y.to(torch::kDouble) - mean_y_).mm(b_);
}

std::pair<Tensor, Tensor> LinearCca::transform(const Tensor& x, const Tensor& y) const {
  return {transform_x(x), transform_y(y)};
}

void LocalCcaOptions::validate() const {
  if (window < 2) throw UsageError("local CCA: window must be >= 2 frames, got " +
                                   std::to_string(window));
  if (hop < 1) throw UsageError("local CCA: hop must be >= 1 frame, got " + std::to_string(hop));
  if (k < 0) throw UsageError("local CCA: k must be >= 0, got " + std::to_string(k));
  if (!(reg >= 0)) throw UsageError("local CCA: reg must be >= 0, got " + std::to_string(reg));
}

LocalCcaResult local_cca(const Tensor& x, const Tensor& y, const LocalCcaOptions& options) {
  options.validate();
  if (x.defined() && y.defined() && x.dim() == 2 && y.dim() == 2 && x.size(0) == y.size(0) &&
      x.size(0) < options.window)
    throw ShapeError("local CCA: sequences of " + std::to_string(x.size(0)) +
                     " frames are shorter than one window of " + std::to_string(options.window));
  // One float64 copy serves both the fit and the projections.
  const Tensor xd = x.defined() ? x.to(torch::kDouble) : x;
  const Tensor yd = y.defined() ? y.to(torch::kDouble) : y;
  LinearCca cca;
  cca.fit(xd, yd, options.k, options.reg);
  return local_cca(cca, xd, yd, options);
}

LocalCcaResult local_cca(const LinearCca& fitted, const Tensor& x, const Tensor& y,
                         const LocalCcaOptions& options) {
  options.validate();
  torch::NoGradGuard no_grad;
  Tensor px, py;
  std::tie(px, py) = fitted.transform(x, y);  // [T, k] each
  const int64_t n = px.size(0);
  if (py.size(0) != n)
    throw ShapeError("local CCA: x has " + std::to_string(n) + " rows, y has " +
                     std::to_string(py.size(0)));
  if (n < options.window)
    throw ShapeError("local CCA: sequences of " + std::to_string(n) +
                     " frames are shorter than one window of " + std::to_string(options.window));
  // unfold gives exactly the full windows starting at 0, hop, 2·hop, ...: [W, k, window].
  Tensor wx = px.unfold(0, options.window, options.hop);
  Tensor wy = py.unfold(0, options.window, options.hop);
  wx = wx - wx.mean(-1, /*keepdim=*/true);
  wy = wy - wy.mean(-1, /*keepdim=*/true);
  const Tensor sxy = (wx * wy).sum(-1);
  const Tensor sxx = wx.square().sum(-1);
  const Tensor syy = wy.square().sum(-1);
  // A window is "constant" for a pair when its spread is negligible next to the pair's spread
  // over the whole sequence (relative 1e-20 in squared units, i.e. rounding level).
  const double w = static_cast<double>(options.window);
  const Tensor tiny_x = px.var(0, /*unbiased=*/false).mul(w * 1e-20);
  const Tensor tiny_y = py.var(0, /*unbiased=*/false).mul(w * 1e-20);
  const Tensor ok = (sxx > tiny_x) & (syy > tiny_y);
  const Tensor r = torch::where(ok, sxy / (sxx * syy).clamp_min(1e-300).sqrt(),
                                torch::zeros_like(sxy));
  LocalCcaResult out;
  out.per_window = r.clamp(-1.0, 1.0);
  out.windows = r.size(0);
  out.score = out.per_window.mean().item<double>();
  out.correlations = fitted.correlations();
  return out;
}

}  // namespace motion::eval
