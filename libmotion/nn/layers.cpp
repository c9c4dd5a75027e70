#include "libmotion/nn/layers.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/nn/parameter_budget.h"

namespace motion::nn {

Activation parse_activation(const std::string& name) {
  if (name == "linear" || name == "identity") return Activation::kLinear;
  if (name == "relu") return Activation::kRelu;
  if (name == "tanh") return Activation::kTanh;
  if (name == "sigmoid") return Activation::kSigmoid;
  if (name == "elu") return Activation::kElu;
  if (name == "leaky_relu") return Activation::kLeakyRelu;
  throw UsageError("unknown activation '" + name +
                   "' (expected linear, relu, tanh, sigmoid, elu or leaky_relu)");
}

std::string activation_name(Activation a) {
  switch (a) {
    case Activation::kLinear: return "linear";
    case Activation::kRelu: return "relu";
    case Activation::kTanh: return "tanh";
    case Activation::kSigmoid: return "sigmoid";
    case Activation::kElu: return "elu";
    case Activation::kLeakyRelu: return "leaky_relu";
  }
  return "linear";
}

torch::Tensor apply_activation(Activation a, const torch::Tensor& x) {
  switch (a) {
    case Activation::kLinear: return x;
    case Activation::kRelu: return torch::relu(x);
    case Activation::kTanh: return torch::tanh(x);
    case Activation::kSigmoid: return torch::sigmoid(x);
    case Activation::kElu: return torch::elu(x);
    case Activation::kLeakyRelu: return torch::leaky_relu(x, 0.01);
  }
  return x;
}

MlpImpl::MlpImpl(const MlpOptions& options) : options_(options) {
  const auto& s = options_.sizes();
  if (s.size() < 2) throw ShapeError("Mlp: needs at least input and output sizes");
  for (int64_t v : s)
    if (v <= 0) throw ShapeError("Mlp: layer sizes must be positive, got " + std::to_string(v));
  if (options_.dropout() < 0 || options_.dropout() >= 1)
    throw UsageError("Mlp: dropout must be in [0, 1)");
  ParameterBudget budget("Mlp");
  for (size_t i = 0; i + 1 < s.size(); ++i) budget.linear(s[i], s[i + 1]);
  budget.check();
  for (size_t i = 0; i + 1 < s.size(); ++i)
    layers_.push_back(
        register_module("layer" + std::to_string(i), torch::nn::Linear(s[i], s[i + 1])));
}

torch::Tensor MlpImpl::forward_range(const torch::Tensor& x, int64_t begin, int64_t end) {
  TORCH_CHECK(0 <= begin && begin <= end && end <= num_layers(), "Mlp: bad layer range");
  TORCH_CHECK(begin == end || x.size(-1) == layers_[static_cast<size_t>(begin)]->weight.size(1),
              "Mlp: input has ", x.size(-1), " features, layer ", begin, " expects ",
              layers_[static_cast<size_t>(begin)]->weight.size(1));
  torch::Tensor h = x;
  for (int64_t i = begin; i < end; ++i) {
    auto& l = layers_[static_cast<size_t>(i)];
    if (i + 1 == num_layers()) {
      h = apply_activation(options_.output_activation(), l->forward(h));
    } else {
      h = apply_activation(options_.activation(), l->forward(h));
      if (options_.dropout() > 0) h = torch::dropout(h, options_.dropout(), is_training());
    }
  }
  return h;
}

torch::Tensor MlpImpl::forward(const torch::Tensor& x) { return forward_range(x, 0, num_layers()); }

int64_t parameter_count(const torch::nn::Module& module) {
  int64_t n = 0;
  for (const auto& p : module.parameters()) n += p.numel();
  return n;
}

void copy_parameters(const torch::nn::Module& from, torch::nn::Module& to) {
  auto src = from.named_parameters();
  auto dst = to.named_parameters();
  if (src.size() != dst.size())
    throw ShapeError("copy_parameters: source has " + std::to_string(src.size()) +
                     " parameters, destination " + std::to_string(dst.size()));
  torch::NoGradGuard guard;
  for (auto& item : dst) {
    const torch::Tensor* s = src.find(item.key());
    if (s == nullptr) throw ShapeError("copy_parameters: source lacks '" + item.key() + "'");
    if (!s->sizes().equals(item.value().sizes()))
      throw ShapeError("copy_parameters: '" + item.key() + "' has shape " +
                       c10::str(s->sizes()) + " in the source, " +
                       c10::str(item.value().sizes()) + " in the destination");
    item.value().copy_(*s);
  }
}

}  // namespace motion::nn
