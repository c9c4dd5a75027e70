#include "libmotion/cpu/lstm.h"

#include <torch/torch.h>

#include "libmotion/cpu/blas_threads.h"

namespace motion::cpu {

namespace {

using torch::Tensor;
using torch::autograd::AutogradContext;
using torch::autograd::variable_list;

// The four gate blocks [B, H] of a [B, 4H] row block, in LibTorch's order i, f, g, o.
struct Gates {
  Tensor i, f, g, o;
  Gates(const Tensor& a, int64_t h)
      : i(a.narrow(1, 0, h)), f(a.narrow(1, h, h)), g(a.narrow(1, 2 * h, h)), o(a.narrow(1, 3 * h, h)) {}
};

struct LstmLayer : public torch::autograd::Function<LstmLayer> {
  static variable_list forward(AutogradContext* ctx, const Tensor& x, const Tensor& h0,
                               const Tensor& c0, const Tensor& w_ih, const Tensor& w_hh,
                               const Tensor& b_ih, const Tensor& b_hh) {
    const int64_t b = x.size(0), l = x.size(1), h = w_hh.size(1);
    const auto opt = x.options();
    // The input's share of every step's gates, both biases included: one product, [B, L, 4H].
    const Tensor xw = torch::addmm(b_ih + b_hh, x.reshape({b * l, x.size(2)}), w_ih.t()).view({b, l, 4 * h});
    Tensor acts = torch::empty({l, b, 4 * h}, opt);  // σ(i), σ(f), tanh(g), σ(o) of every step
    Tensor hs = torch::empty({l + 1, b, h}, opt);    // h_0 … h_L
    Tensor cs = torch::empty({l + 1, b, h}, opt);    // c_0 … c_L
    hs[0].copy_(h0);
    cs[0].copy_(c0);
    {
      BlasThreadsGuard one(1);
      for (int64_t t = 0; t < l; ++t) {
        Tensor a = acts[t];
        torch::addmm_out(a, xw.select(1, t), hs[t], w_hh.t());
        Gates q(a, h);
        q.i.sigmoid_();
        q.f.sigmoid_();
        q.g.tanh_();
        q.o.sigmoid_();
        Tensor c = cs[t + 1];
        torch::mul_out(c, q.f, cs[t]);
        c.addcmul_(q.i, q.g);
        Tensor ht = hs[t + 1];
        torch::mul_out(ht, q.o, torch::tanh(c));
      }
    }
    ctx->save_for_backward({x, w_ih, w_hh, acts, hs, cs});
    ctx->saved_data["bias"] = b_ih.requires_grad() || b_hh.requires_grad();
    return {hs.narrow(0, 1, l).transpose(0, 1).clone(torch::MemoryFormat::Contiguous), hs[l].clone(),
            cs[l].clone()};
  }

  static variable_list backward(AutogradContext* ctx, variable_list grads) {
    TORCH_CHECK(!torch::GradMode::is_enabled(),
                "cpu::lstm_layer: no second derivatives (backward with create_graph)");
    const auto saved = ctx->get_saved_variables();
    const Tensor &x = saved[0], &w_ih = saved[1], &w_hh = saved[2], &acts = saved[3], &hs = saved[4],
                 &cs = saved[5];
    const int64_t b = x.size(0), l = x.size(1), h = w_hh.size(1);
    const auto opt = x.options();
    const Tensor& gy = grads[0];
    Tensor dh = grads[1].defined() ? grads[1].clone() : torch::zeros({b, h}, opt);
    Tensor dc = grads[2].defined() ? grads[2].clone() : torch::zeros({b, h}, opt);
    Tensor da = torch::empty({l, b, 4 * h}, opt);  // gradients of every step's gate inputs a_t
    {
      BlasThreadsGuard one(1);
      for (int64_t t = l - 1; t >= 0; --t) {
        if (gy.defined()) dh.add_(gy.select(1, t));
        Gates q(acts[t], h), d(da[t], h);
        const Tensor tc = torch::tanh(cs[t + 1]);
        // dc_t = dc from step t+1 (through f) + dh·o·(1 − tanh²(c_t))
        dc.addcmul_(dh * q.o, 1 - tc * tc);
        torch::mul_out(d.o, dh * tc, q.o * (1 - q.o));
        torch::mul_out(d.i, dc * q.g, q.i * (1 - q.i));
        torch::mul_out(d.f, dc * cs[t], q.f * (1 - q.f));
        torch::mul_out(d.g, dc * q.i, 1 - q.g * q.g);
        dc.mul_(q.f);
        dh = da[t].mm(w_hh);
      }
    }
    // The weight, bias and input gradients of all steps at once.
    const Tensor da_steps = da.view({l * b, 4 * h});
    const Tensor g_hh = da_steps.t().mm(hs.narrow(0, 0, l).reshape({l * b, h}));
    const Tensor da_rows = da.transpose(0, 1).reshape({b * l, 4 * h});  // batch-first, as x
    const Tensor g_ih = ctx->needs_input_grad(3) ? da_rows.t().mm(x.reshape({b * l, x.size(2)})) : Tensor();
    const Tensor gb = ctx->saved_data["bias"].toBool() ? da_steps.sum(0) : Tensor();
    const Tensor gx = ctx->needs_input_grad(0) ? da_rows.mm(w_ih).view(x.sizes()) : Tensor();
    return {gx, dh, dc, g_ih, g_hh, gb, gb.defined() ? gb.clone() : gb};
  }
};

}  // namespace

std::tuple<Tensor, Tensor, Tensor> lstm_layer(const Tensor& x, const Tensor& h0, const Tensor& c0,
                                              const Tensor& w_ih, const Tensor& w_hh,
                                              const Tensor& b_ih, const Tensor& b_hh) {
  TORCH_CHECK(x.dim() == 3, "cpu::lstm_layer: input must be [B, L, in], got ", x.sizes());
  TORCH_CHECK(x.device().is_cpu() && (x.scalar_type() == torch::kFloat || x.scalar_type() == torch::kDouble),
              "cpu::lstm_layer: a CPU float32 or float64 input is required");
  const int64_t h = w_hh.size(1);
  TORCH_CHECK(w_ih.dim() == 2 && w_ih.size(0) == 4 * h && w_ih.size(1) == x.size(2) &&
                  w_hh.size(0) == 4 * h && b_ih.numel() == 4 * h && b_hh.numel() == 4 * h,
              "cpu::lstm_layer: weights [4H, in], [4H, H] and biases [4H] required for input ",
              x.sizes(), ", got ", w_ih.sizes(), ", ", w_hh.sizes(), ", ", b_ih.sizes(), ", ", b_hh.sizes());
  auto state = [&](const Tensor& s) {
    if (!s.defined()) return torch::zeros({x.size(0), h}, x.options());
    TORCH_CHECK(s.dim() == 2 && s.size(0) == x.size(0) && s.size(1) == h,
                "cpu::lstm_layer: state must be [", x.size(0), ", ", h, "], got ", s.sizes());
    return s;
  };
  auto out = LstmLayer::apply(x, state(h0), state(c0), w_ih, w_hh, b_ih, b_hh);
  return {out[0], out[1], out[2]};
}

}  // namespace motion::cpu
