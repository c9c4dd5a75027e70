// dense(): one dense layer and its activation, with tanh's passes fused (nn/layers.h).
#include <torch/torch.h>

#include "libmotion/core/threads.h"
#include "libmotion/nn/dense_kernel.h"
#include "libmotion/nn/grad_buffers.h"
#include "libmotion/nn/layers.h"

namespace motion::nn {

namespace {

using torch::Tensor;
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

bool fusable(const Tensor& x, const Tensor& w, const Tensor& b) {
  const auto dt = x.scalar_type();
  auto plain = [dt](const Tensor& t) {
    return t.scalar_type() == dt && t.device().is_cpu() && t.layout() == torch::kStrided;
  };
  return (dt == torch::kFloat || dt == torch::kDouble) && x.dim() >= 1 && w.dim() == 2 &&
         plain(x) && plain(w) && (!b.defined() || (b.dim() == 1 && plain(b)));
}

// tanh(x2·wᵀ + b) for 2-D x2 as a new contiguous tensor: the bias rows are written first and
// the product accumulated onto them (LibTorch's addmm does the same: one copy, then the BLAS
// product with β = 1), so the values equal torch::tanh(torch::addmm(b, x2, wᵀ)).
Tensor tanh_values(const Tensor& x2, const Tensor& w, const Tensor& b, int threads) {
  auto y = torch::empty({x2.size(0), w.size(0)}, x2.options());
  if (b.defined()) {
    auto bc = b.contiguous();
    if (y.scalar_type() == torch::kFloat)
      detail::fill_rows(y.data_ptr<float>(), bc.data_ptr<float>(), y.size(0), y.size(1), threads);
    else
      detail::fill_rows(y.data_ptr<double>(), bc.data_ptr<double>(), y.size(0), y.size(1), threads);
    y.addmm_(x2, w.t());
  } else {
    torch::mm_out(y, x2, w.t());
  }
  if (y.scalar_type() == torch::kFloat)
    detail::tanh_inplace(y.data_ptr<float>(), y.numel(), threads);
  else
    detail::tanh_inplace(y.data_ptr<double>(), y.numel(), threads);
  return y;
}

struct DenseTanh : public torch::autograd::Function<DenseTanh> {
  static Tensor forward(AutogradContext* ctx, const Tensor& x2, const Tensor& w, const Tensor& b) {
    auto y = tanh_values(x2, w, b, core::elementwise_threads());
    ctx->save_for_backward({x2, w, y});
    ctx->saved_data["bias"] = b.defined();
    return y;
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    const auto saved = ctx->get_saved_variables();
    const Tensor& x2 = saved[0];
    const Tensor& w = saved[1];
    const Tensor& y = saved[2];
    const bool want_b = ctx->saved_data["bias"].toBool() && ctx->needs_input_grad(2);
    const bool create_graph = torch::GradMode::is_enabled();
    Tensor gz, gb;
    if (create_graph) {
      // create_graph: differentiable expressions, so that second derivatives exist.
      gz = grads[0] * (1 - y * y);
      if (want_b) gb = gz.sum(0);
    } else {
      const Tensor gy = grads[0].contiguous();
      gz = torch::empty_like(gy, torch::MemoryFormat::Contiguous);
      if (want_b) gb = torch::empty({y.size(1)}, gy.options());
      const int threads = core::elementwise_threads();
      if (gy.scalar_type() == torch::kFloat)
        detail::tanh_backward(gy.data_ptr<float>(), y.data_ptr<float>(), gz.data_ptr<float>(),
                              want_b ? gb.data_ptr<float>() : nullptr, y.size(0), y.size(1), threads);
      else
        detail::tanh_backward(gy.data_ptr<double>(), y.data_ptr<double>(), gz.data_ptr<double>(),
                              want_b ? gb.data_ptr<double>() : nullptr, y.size(0), y.size(1), threads);
    }
    // The products LibTorch's addmm backward makes for linear(): gz·w and gzᵀ·x2. Outside
    // create_graph, gzᵀ·x2 is added onto the zeroed buffer the optimiser gave back for this
    // weight, if any (nn/grad_buffers.h): the same values without the BLAS's zeroing pass.
    Tensor gx = ctx->needs_input_grad(0) ? gz.mm(w) : Tensor();
    Tensor gw;
    if (ctx->needs_input_grad(1)) {
      if (!create_graph) gw = grad_buffers::take(w);
      if (gw.defined())
        gw.addmm_(gz.t(), x2);
      else
        gw = gz.t().mm(x2);
    }
    return {gx, gw, gb};
  }
};

}  // namespace

torch::Tensor dense(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b,
                    Activation a) {
  if (a != Activation::kTanh || !fusable(x, w, b))
    return apply_activation(a, torch::nn::functional::linear(x, w, b));
  TORCH_CHECK(x.size(-1) == w.size(1), "dense: input has ", x.size(-1), " features, the weight ",
              w.size(1));
  TORCH_CHECK(!b.defined() || b.size(0) == w.size(0), "dense: bias has ", b.size(0),
              " entries, the weight ", w.size(0), " rows");
  const Tensor x2 = x.reshape({-1, x.size(-1)});
  const bool grad = torch::GradMode::is_enabled() &&
                    (x.requires_grad() || w.requires_grad() || (b.defined() && b.requires_grad()));
  Tensor y = grad ? DenseTanh::apply(x2, w, b) : tanh_values(x2, w, b, core::elementwise_threads());
  auto sizes = x.sizes().vec();
  sizes.back() = w.size(0);
  return y.view(sizes);
}

}  // namespace motion::nn
