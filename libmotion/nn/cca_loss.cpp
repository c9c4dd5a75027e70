#include "libmotion/nn/cca_loss.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include "libmotion/core/error.h"
#include "libmotion/linalg/cca.h"

namespace motion::nn {
namespace {

using torch::Tensor;

// Custom autograd function: inputs are float64 [m, o1], [m, o2]; output 0-dim float64.
class CcaLossFunction : public torch::autograd::Function<CcaLossFunction> {
 public:
  static Tensor forward(torch::autograd::AutogradContext* ctx, const Tensor& h1,
                        const Tensor& h2, int64_t k, double r1, double r2) {
    const Tensor c1 = h1 - h1.mean(0, /*keepdim=*/true);
    const Tensor c2 = h2 - h2.mean(0, /*keepdim=*/true);
    linalg::CentredCca s = linalg::cca_of_centred(c1, c2, k, r1, r2, "cca_loss", /*fast=*/true);
    ctx->save_for_backward({c1, c2, s.a, s.b, s.rho});
    return -s.rho.sum();
  }

  static torch::autograd::variable_list backward(torch::autograd::AutogradContext* ctx,
                                                 torch::autograd::variable_list grad_out) {
    const auto saved = ctx->get_saved_variables();
    const Tensor &c1 = saved[0], &c2 = saved[1], &a = saved[2], &b = saved[3], &rho = saved[4];
    const double m = static_cast<double>(c1.size(0));
    const Tensor p1 = c1.mm(a);  // [m, k] canonical variates of view 1
    const Tensor p2 = c2.mm(b);
    // d(Σρ)/dH1 = (P2 − P1·D)·Aᵀ/(m−1); the loss is −Σρ. Already column-centred.
    const Tensor g = grad_out[0].neg().div(m - 1);
    Tensor g1, g2;
    if (ctx->needs_input_grad(0)) g1 = (p2 - p1 * rho).mm(a.t()).mul_(g);
    if (ctx->needs_input_grad(1)) g2 = (p1 - p2 * rho).mm(b.t()).mul_(g);
    return {g1, g2, Tensor(), Tensor(), Tensor()};
  }
};

}  // namespace

Tensor cca_loss(const Tensor& h1, const Tensor& h2, const CcaLossOptions& options) {
  const int64_t k = linalg::cca_check(h1, h2, options.k, options.r1, options.r2, "cca_loss");
  const Tensor loss = CcaLossFunction::apply(h1.to(torch::kDouble), h2.to(torch::kDouble), k,
                                             options.r1, options.r2);
  return loss.to(h1.scalar_type());
}

CcaLossImpl::CcaLossImpl(const CcaLossOptions& options) : options_(options) {}

Tensor CcaLossImpl::forward(const Tensor& h1, const Tensor& h2) {
  return cca_loss(h1, h2, options_);
}

}  // namespace motion::nn
