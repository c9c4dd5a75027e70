#include "libmotion/nn/network.h"

#include <torch/torch.h>

#include <algorithm>
#include <vector>

#include "libmotion/core/error.h"
#include "libmotion/core/parallel.h"

namespace motion::nn {

namespace {

// Per-dimension weights 1 / max(var_d, 1e-12) in double (all 1 without a variance).
std::vector<double> inverse_variance(const torch::Tensor& variance, int64_t d) {
  std::vector<double> w(static_cast<size_t>(d), 1.0);
  if (!variance.defined()) return w;
  const auto v = variance.detach().to(torch::kCPU, torch::kFloat64).contiguous();
  const double* pv = v.data_ptr<double>();
  for (int64_t j = 0; j < d; ++j) w[static_cast<size_t>(j)] = 1.0 / std::max(pv[j], 1e-12);
  return w;
}

// Σ_{r,j} (p − t)²·w_j over rows r of D contiguous values; each row summed in double over four
// lanes, the row sums added in row order (the same result for any number of threads).
template <typename T>
double weighted_square_sum(const T* p, const T* t, const double* w, int64_t rows, int64_t d) {
  std::vector<double> row(static_cast<size_t>(rows));
  core::parallel_for(0, rows, std::max<int64_t>(1, 16384 / std::max<int64_t>(d, 1)),
                     [&](int64_t r0, int64_t r1) {
    for (int64_t r = r0; r < r1; ++r) {
      const T* pr = p + r * d;
      const T* tr = t + r * d;
      double acc[4] = {0, 0, 0, 0};
      int64_t j = 0;
      for (; j + 4 <= d; j += 4)
        for (int k = 0; k < 4; ++k) {
          const double e = static_cast<double>(pr[j + k]) - static_cast<double>(tr[j + k]);
          acc[k] += e * e * w[j + k];
        }
      for (; j < d; ++j) {
        const double e = static_cast<double>(pr[j]) - static_cast<double>(tr[j]);
        acc[0] += e * e * w[j];
      }
      row[static_cast<size_t>(r)] = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    }
  });
  double sum = 0;
  for (double v : row) sum += v;
  return sum;
}

// out = (p − t)·c_j over rows of D contiguous values.
template <typename T>
void scaled_difference(const T* p, const T* t, const T* c, T* out, int64_t rows, int64_t d) {
  core::parallel_for(0, rows, std::max<int64_t>(1, 16384 / std::max<int64_t>(d, 1)),
                     [&](int64_t r0, int64_t r1) {
    for (int64_t r = r0; r < r1; ++r) {
      const T* pr = p + r * d;
      const T* tr = t + r * d;
      T* o = out + r * d;
      for (int64_t j = 0; j < d; ++j) o[j] = (pr[j] - tr[j]) * c[j];
    }
  });
}

// mean((pred − target)² / var) in one pass over pred and target, and its gradient in one more
// (the autograd graph of the plain expression makes about nine passes over [N, D] and keeps
// three [N, D] temporaries). pred and target contiguous, same float dtype, CPU.
struct FusedNormalizedMse : public torch::autograd::Function<FusedNormalizedMse> {
  // w: the D weights 1 / max(var_d, 1e-12).
  static torch::Tensor forward(torch::autograd::AutogradContext* ctx, const torch::Tensor& pred,
                               const torch::Tensor& target, const std::vector<double>& w) {
    const int64_t d = pred.size(-1), n = pred.numel();
    const int64_t rows = d > 0 ? n / d : 0;
    double sum = 0;
    AT_DISPATCH_FLOATING_TYPES(pred.scalar_type(), "normalized_mse", [&] {
      sum = weighted_square_sum(pred.data_ptr<scalar_t>(), target.data_ptr<scalar_t>(), w.data(),
                                rows, d);
    });
    ctx->save_for_backward({pred, target});
    ctx->saved_data["w"] = c10::List<double>(w);
    return torch::scalar_tensor(sum / static_cast<double>(n), pred.options());
  }

  static torch::autograd::tensor_list backward(torch::autograd::AutogradContext* ctx,
                                               torch::autograd::tensor_list grads) {
    const auto saved = ctx->get_saved_variables();
    const auto& pred = saved[0];
    const auto& target = saved[1];
    const auto wl = ctx->saved_data["w"].toDoubleList();
    const std::vector<double> w(wl.begin(), wl.end());
    const int64_t d = pred.size(-1), n = pred.numel();
    torch::Tensor g;
    if (torch::GradMode::is_enabled()) {
      // create_graph: the same gradient as differentiable tensor operations.
      auto c = torch::tensor(w, torch::kFloat64).to(pred.dtype()) * (2.0 / static_cast<double>(n));
      g = (pred - target) * c * grads[0];
    } else {
      const double s = 2.0 * grads[0].item<double>() / static_cast<double>(n);
      g = torch::empty_like(pred, torch::MemoryFormat::Contiguous);
      AT_DISPATCH_FLOATING_TYPES(pred.scalar_type(), "normalized_mse_backward", [&] {
        std::vector<scalar_t> c(static_cast<size_t>(d));
        for (int64_t j = 0; j < d; ++j)
          c[static_cast<size_t>(j)] = static_cast<scalar_t>(s * w[static_cast<size_t>(j)]);
        scaled_difference(pred.data_ptr<scalar_t>(), target.data_ptr<scalar_t>(), c.data(),
                          g.data_ptr<scalar_t>(), d > 0 ? n / d : 0, d);
      });
    }
    return {g, target.requires_grad() ? -g : torch::Tensor(), torch::Tensor()};
  }
};

}  // namespace

torch::Tensor normalized_mse(const torch::Tensor& pred, const torch::Tensor& target,
                             const torch::Tensor& variance) {
  if (!pred.sizes().equals(target.sizes()))
    throw ShapeError("normalized_mse: prediction " + c10::str(pred.sizes()) + " vs target " +
                     c10::str(target.sizes()));
  if (variance.defined() && (variance.dim() != 1 || variance.size(0) != pred.size(-1)))
    throw ShapeError("normalized_mse: variance " + c10::str(variance.sizes()) +
                     " does not match " + std::to_string(pred.size(-1)) + " target dims");
  const bool fused = pred.dim() >= 1 && pred.device().is_cpu() && target.device().is_cpu() &&
                     pred.scalar_type() == target.scalar_type() &&
                     (pred.scalar_type() == torch::kFloat32 ||
                      pred.scalar_type() == torch::kFloat64) &&
                     (!variance.defined() || !variance.requires_grad());
  if (fused)
    return FusedNormalizedMse::apply(pred.contiguous(), target.contiguous(),
                                     inverse_variance(variance, pred.size(-1)));
  auto err = (pred - target).pow(2);
  if (!variance.defined()) return err.mean();
  return (err / variance.to(err.dtype()).clamp_min(1e-12)).mean();
}

torch::Tensor normalized_mse(const torch::Tensor& pred, const torch::Tensor& target,
                             const torch::Tensor& variance, const torch::Tensor& mask) {
  if (!pred.sizes().equals(target.sizes()) || pred.dim() < 2 || !mask.defined() ||
      !mask.sizes().equals(pred.sizes().slice(0, pred.dim() - 1)))
    throw ShapeError("normalized_mse: prediction " + c10::str(pred.sizes()) + ", target " +
                     c10::str(target.sizes()) + " and mask " +
                     (mask.defined() ? c10::str(mask.sizes()) : std::string("none")) +
                     " must be [..., D], [..., D] and [...]");
  auto err = (pred - target).pow(2);
  if (variance.defined()) {
    if (variance.dim() != 1 || variance.size(0) != pred.size(-1))
      throw ShapeError("normalized_mse: variance " + c10::str(variance.sizes()) +
                       " does not match " + std::to_string(pred.size(-1)) + " target dims");
    err = err / variance.to(err.dtype()).clamp_min(1e-12);
  }
  auto w = mask.to(err.dtype());
  // Listening / padding positions get weight 0: no gradient flows to their outputs.
  return (err.mean(-1) * w).sum() / w.sum().clamp_min(1.0);
}

LossTerms NetworkImpl::masked_loss(const torch::Tensor&, const torch::Tensor&,
                                   const torch::Tensor&) {
  throw ShapeError(kind() + ": takes no per-frame loss mask (its items are single frames)");
}

}  // namespace motion::nn
