#include "libmotion/nn/postfilter.h"

#include <torch/torch.h>

#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/nn/parameter_budget.h"

namespace motion::nn {

PostFilterAeImpl::PostFilterAeImpl(const PostFilterOptions& o) : options_(o) {
  if (o.window() < 1 || o.dim() < 1 || o.hop() < 1 || o.hop() > o.window())
    throw UsageError("postfilter: need window, dim >= 1 and 1 <= hop <= window");
  checked_size(o.window(), o.dim(), "postfilter: window x dim");  // values(); the Mlp counts the rest
  std::vector<int64_t> s{o.values()};
  for (auto h : o.hidden()) s.push_back(h);
  s.push_back(o.bottleneck());
  for (auto it = o.hidden().rbegin(); it != o.hidden().rend(); ++it) s.push_back(*it);
  s.push_back(o.values());
  mlp_ = register_module("network", Mlp(MlpOptions(s).activation(o.activation())));
  target_variance_ = register_buffer("target_variance", torch::ones({o.values()}));
}

DataLayout PostFilterAeImpl::layout() const {
  DataLayout l;
  l.target_is_input = true;
  l.input_before = l.target_before = (options_.window() - 1) / 2;
  l.input_after = l.target_after = options_.window() - 1 - l.input_before;
  return l;
}

torch::Tensor PostFilterAeImpl::forward(const torch::Tensor& x) {
  if (x.dim() != 2 || x.size(1) != options_.values())
    throw ShapeError("postfilter: input must be [B, " + std::to_string(options_.values()) +
                     "], got " + c10::str(x.sizes()));
  return mlp_->forward(x);
}

torch::Tensor PostFilterAeImpl::encode(const torch::Tensor& x) {
  if (x.dim() != 2 || x.size(1) != options_.values())
    throw ShapeError("postfilter: input must be [B, " + std::to_string(options_.values()) +
                     "], got " + c10::str(x.sizes()));
  return mlp_->forward_range(x, 0, static_cast<int64_t>(options_.hidden().size()) + 1);
}

LossTerms PostFilterAeImpl::loss(const torch::Tensor& input, const torch::Tensor& target) {
  auto in = input;
  if (options_.input_noise() > 0 && is_training())
    in = input + options_.input_noise() * torch::randn_like(input);
  LossTerms out;
  out.total = normalized_mse(forward(in), target, target_variance_);
  out.terms.emplace_back("nmse", out.total.detach());
  return out;
}

core::ChunkEncoder PostFilterAeImpl::chunk_encoder() {
  auto self = std::dynamic_pointer_cast<PostFilterAeImpl>(shared_from_this());
  eval();
  core::ChunkEncoder e;
  e.window = options_.window();
  e.dims = options_.dim();
  e.codes = options_.bottleneck();
  e.encode = [self](const torch::Tensor& chunks) {
    torch::NoGradGuard ng;
    const auto dtype = self->network()->layer(0)->weight.scalar_type();
    return self->encode(chunks.to(dtype)).to(torch::kFloat64);
  };
  return e;
}

void PostFilterAeImpl::set_target_variance(const torch::Tensor& variance) {
  if (variance.dim() != 1 || variance.size(0) != options_.values())
    throw ShapeError("postfilter: target variance must be [" +
                     std::to_string(options_.values()) + "]");
  torch::NoGradGuard g;
  target_variance_.copy_(variance);
}

torch::Tensor PostFilterAeImpl::filter(const torch::Tensor& x) {
  if (x.dim() != 2 || x.size(1) != options_.dim())
    throw ShapeError("postfilter: stream must be [T, " + std::to_string(options_.dim()) +
                     "], got " + c10::str(x.sizes()));
  torch::NoGradGuard g;
  const auto w = options_.window();
  const auto d = options_.dim();
  return motion::overlap_add(x, w, options_.hop(), [&](const torch::Tensor& win) {
    auto param = mlp_->layer(0)->weight;
    return forward(win.reshape({win.size(0), w * d}).to(param.dtype()))
        .reshape({win.size(0), w, d})
        .to(win.dtype());
  });
}

}  // namespace motion::nn
