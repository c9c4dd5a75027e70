#include "libmotion/nn/network.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"

namespace motion::nn {

torch::Tensor normalized_mse(const torch::Tensor& pred, const torch::Tensor& target,
                             const torch::Tensor& variance) {
  if (!pred.sizes().equals(target.sizes()))
    throw ShapeError("normalized_mse: prediction " + c10::str(pred.sizes()) + " vs target " +
                     c10::str(target.sizes()));
  auto err = (pred - target).pow(2);
  if (!variance.defined()) return err.mean();
  if (variance.dim() != 1 || variance.size(0) != pred.size(-1))
    throw ShapeError("normalized_mse: variance " + c10::str(variance.sizes()) +
                     " does not match " + std::to_string(pred.size(-1)) + " target dims");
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
