#include "libmotion/train/optim.h"

#include <c10/util/string_utils.h>
#include <torch/torch.h>

#include <cmath>
#include <vector>

#include "libmotion/core/parallel.h"
#include "libmotion/cpu/adam_kernel.h"

namespace motion::train {

namespace {

// Below this many elements per thread, core::parallel_for uses fewer threads.
constexpr int64_t kMinElementsPerThread = int64_t{1} << 18;

template <typename T>
void update(const std::vector<cpu::AdamSpan<T>>& spans) {
  int64_t total = 0;
  for (const auto& s : spans) total += s.n;
  core::parallel_for(0, total, kMinElementsPerThread,
                     [&spans](int64_t b, int64_t e) { cpu::adam_update(spans, b, e); });
}

}  // namespace

torch::Tensor FusedAdam::step(LossClosure closure) {
  torch::NoGradGuard no_grad;
  torch::Tensor loss;
  if (closure) {
    at::AutoGradMode enable_grad(true);
    loss = closure();
  }
  std::vector<cpu::AdamSpan<float>> f32;
  std::vector<cpu::AdamSpan<double>> f64;
  for (auto& group : param_groups_) {
    auto& o = static_cast<torch::optim::AdamOptions&>(group.options());
    for (auto& p : group.params()) {
      if (!p.grad().defined()) continue;
      const auto& grad = p.grad();
      const bool fusable = !o.amsgrad() && !grad.is_sparse() && p.device().is_cpu() &&
                           p.is_contiguous() && grad.is_contiguous() &&
                           grad.scalar_type() == p.scalar_type() &&
                           (p.scalar_type() == torch::kFloat || p.scalar_type() == torch::kDouble);
      const std::string key = c10::guts::to_string(p.unsafeGetTensorImpl());
      auto it = state_.find(key);
      if (it == state_.end()) {
        auto s = std::make_unique<torch::optim::AdamParamState>();
        s->step(0);
        s->exp_avg(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        s->exp_avg_sq(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        if (o.amsgrad()) s->max_exp_avg_sq(torch::zeros_like(p, torch::MemoryFormat::Preserve));
        it = state_.emplace(key, std::move(s)).first;
      }
      auto& s = static_cast<torch::optim::AdamParamState&>(*it->second);
      if (!fusable || !s.exp_avg().is_contiguous() || !s.exp_avg_sq().is_contiguous()) {
        // The reference implementation, one tensor at a time (same state, same key).
        s.step(s.step() + 1);
        const double b1 = std::get<0>(o.betas()), b2 = std::get<1>(o.betas());
        const double bc1 = 1 - std::pow(b1, static_cast<double>(s.step()));
        const double bc2 = 1 - std::pow(b2, static_cast<double>(s.step()));
        auto g = o.weight_decay() != 0 ? grad.add(p, o.weight_decay()) : grad;
        s.exp_avg().mul_(b1).add_(g, 1 - b1);
        s.exp_avg_sq().mul_(b2).addcmul_(g, g, 1 - b2);
        torch::Tensor denom;
        if (o.amsgrad()) {
          torch::max_out(s.max_exp_avg_sq(), s.exp_avg_sq(), s.max_exp_avg_sq());
          denom = (s.max_exp_avg_sq().sqrt() / std::sqrt(bc2)).add_(o.eps());
        } else {
          denom = (s.exp_avg_sq().sqrt() / std::sqrt(bc2)).add_(o.eps());
        }
        p.addcdiv_(s.exp_avg(), denom, -o.lr() / bc1);
        continue;
      }
      s.step(s.step() + 1);
      const double b1 = std::get<0>(o.betas()), b2 = std::get<1>(o.betas());
      const double bc1 = 1 - std::pow(b1, static_cast<double>(s.step()));
      const double bc2 = 1 - std::pow(b2, static_cast<double>(s.step()));
      const double step_size = o.lr() / bc1;
      const double inv = 1 / std::sqrt(bc2);
      if (p.scalar_type() == torch::kFloat)
        f32.push_back({p.data_ptr<float>(), grad.data_ptr<float>(), s.exp_avg().data_ptr<float>(),
                       s.exp_avg_sq().data_ptr<float>(), p.numel(), float(b1), float(b2),
                       float(step_size), float(inv), float(o.eps()), float(o.weight_decay())});
      else
        f64.push_back({p.data_ptr<double>(), grad.data_ptr<double>(),
                       s.exp_avg().data_ptr<double>(), s.exp_avg_sq().data_ptr<double>(),
                       p.numel(), b1, b2, step_size, inv, o.eps(), o.weight_decay()});
    }
  }
  // All fusable parameters in one go, so that the threads split the whole update evenly.
  if (!f32.empty()) update(f32);
  if (!f64.empty()) update(f64);
  return loss;
}

void FusedAdam::zero_grad_to_none() {
  for (auto& group : param_groups_)
    for (auto& p : group.params())
      if (p.mutable_grad().defined()) p.mutable_grad().reset();
}

}  // namespace motion::train
