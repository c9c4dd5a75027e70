#include "libmotion/nn/regressor.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/cpu/lstm.h"
#include "libmotion/nn/parameter_budget.h"

namespace motion::nn {

std::string LayerSpec::to_string() const {
  return (kind == Kind::kLstm ? "lstm" : "") + std::to_string(units);
}

std::vector<LayerSpec> RegressorOptions::default_hidden() {
  return {LayerSpec::linear(4096), LayerSpec::linear(2048), LayerSpec::linear(1024),
          LayerSpec::linear(512),  LayerSpec::linear(256),  LayerSpec::linear(64)};
}

bool RegressorOptions::recurrent() const {
  for (const auto& l : hidden_)
    if (l.kind == LayerSpec::Kind::kLstm) return true;
  return false;
}

RegressorOptions RegressorOptions::m(int64_t feature_dim) { return RegressorOptions(feature_dim); }

RegressorOptions RegressorOptions::mr(int64_t feature_dim) {
  auto o = RegressorOptions(feature_dim);
  o.hidden()[0] = LayerSpec::lstm(256);
  return o;
}

RegressorOptions RegressorOptions::mr2(int64_t feature_dim) {
  auto o = mr(feature_dim);
  o.hidden()[5] = LayerSpec::lstm(64);
  return o;
}

RegressorImpl::RegressorImpl(const RegressorOptions& options) : options_(options) {
  const auto& o = options_;
  if (o.feature_dim() <= 0 || o.output_dim() <= 0 || o.context() < 0 || o.output_context() < 0)
    throw UsageError("regressor: feature_dim, output_dim > 0 and context, output_context >= 0 required");
  if (o.recurrent() && o.output_context() > 0)
    throw UsageError("regressor: a recurrent regressor predicts one frame per step (output_context 0)");
  if (o.hidden().empty()) throw UsageError("regressor: needs at least one hidden layer");
  if (o.recurrent() && o.sequence_length() < 1)
    throw UsageError("regressor: sequence_length must be >= 1 for a recurrent regressor");
  // Every size counted before anything is allocated (nn/parameter_budget.h); the option
  // products below cannot overflow once input_dim and output_values have been checked here.
  {
    const int64_t in0 = checked_size(o.feature_dim(), window_frames(o.context(), "regressor: context"),
                                     "regressor: feature_dim x context frames");
    const int64_t out = checked_size(o.output_dim(), window_frames(o.output_context(), "regressor: output_context"),
                                     "regressor: output_dim x output frames");
    ParameterBudget budget("regressor");
    int64_t width = in0;
    for (const auto& spec : o.hidden()) {
      if (spec.units <= 0) throw UsageError("regressor: layer sizes must be positive");
      if (spec.kind == LayerSpec::Kind::kLstm) budget.lstm(width, spec.units);
      else budget.linear(width, spec.units);
      width = spec.units;
    }
    budget.linear(width, out);
    if (!o.recurrent())
      for (size_t i = 0; i + 1 < o.hidden().size(); ++i) budget.linear(o.hidden()[i].units, out);
    budget.check();
  }
  int64_t in = o.input_dim();
  for (size_t i = 0; i < o.hidden().size(); ++i) {
    const auto& spec = o.hidden()[i];  // sizes checked with the budget above
    const std::string name = "hidden" + std::to_string(i);
    if (spec.kind == LayerSpec::Kind::kLstm) {
      lstm_.push_back(register_module(
          name, torch::nn::LSTM(torch::nn::LSTMOptions(in, spec.units).batch_first(true))));
      linear_.emplace_back(nullptr);
    } else {
      linear_.push_back(register_module(name, torch::nn::Linear(in, spec.units)));
      lstm_.emplace_back(nullptr);
    }
    in = spec.units;
  }
  output_ = register_module("output", torch::nn::Linear(in, o.output_values()));
  if (!o.recurrent())
    for (size_t i = 0; i + 1 < o.hidden().size(); ++i)
      heads_.push_back(register_module("pretrain_head" + std::to_string(i),
                                       torch::nn::Linear(o.hidden()[i].units, o.output_values())));
  target_variance_ = register_buffer("target_variance", torch::ones({o.output_values()}));
}

DataLayout RegressorImpl::layout() const {
  DataLayout l;
  l.input_before = l.input_after = options_.context();
  l.target_before = l.target_after = options_.output_context();
  if (options_.recurrent()) l.sequence_length = options_.sequence_length();
  return l;
}

std::pair<torch::Tensor, RecurrentState> RegressorImpl::forward_with_state(
    const torch::Tensor& x, const RecurrentState& state) {
  const auto& o = options_;
  const bool rec = o.recurrent();
  if (rec && x.dim() != 3)
    throw ShapeError("regressor: a recurrent regressor takes [B, L, " +
                     std::to_string(o.input_dim()) + "], got " + c10::str(x.sizes()));
  if ((x.dim() != 2 && x.dim() != 3) || x.size(-1) != o.input_dim())
    throw ShapeError("regressor: input must be [B, " + std::to_string(o.input_dim()) +
                     "] or [B, L, " + std::to_string(o.input_dim()) + "], got " +
                     c10::str(x.sizes()));
  size_t n_lstm = 0;
  for (const auto& l : lstm_) n_lstm += l ? 1 : 0;
  if (!state.empty() && state.size() != n_lstm)
    throw ShapeError("regressor: state has " + std::to_string(state.size()) + " layers, the network " +
                     std::to_string(n_lstm));
  const int64_t layers = stage_ >= 0 ? stage_ + 1 : static_cast<int64_t>(o.hidden().size());
  RecurrentState next;
  torch::Tensor h = x;
  size_t k = 0;
  for (int64_t i = 0; i < layers; ++i) {
    const auto idx = static_cast<size_t>(i);
    if (lstm_[idx]) {
      if (!h.device().is_cpu()) {
        torch::optional<std::tuple<torch::Tensor, torch::Tensor>> s;
        if (!state.empty()) s = state[k];
        auto r = lstm_[idx]->forward(h, s);
        h = std::get<0>(r);
        next.push_back(std::get<1>(r));
      } else {
        // cpu/lstm.h: the same layer with batched weight gradients (libmotion/cpu/README.md).
        const auto w = lstm_[idx]->all_weights();  // w_ih, w_hh, b_ih, b_hh
        torch::Tensor h0, c0;
        if (!state.empty()) {
          h0 = std::get<0>(state[k]).squeeze(0);
          c0 = std::get<1>(state[k]).squeeze(0);
        }
        auto [y, hn, cn] = cpu::lstm_layer(h, h0, c0, w[0], w[1], w[2], w[3]);
        h = y;
        next.emplace_back(hn.unsqueeze(0), cn.unsqueeze(0));
      }
      ++k;
    } else {
      h = apply_activation(o.activation(), linear_[idx]->forward(h));
      if (o.dropout() > 0) h = torch::dropout(h, o.dropout(), is_training());
    }
  }
  auto y = stage_ >= 0 && stage_ + 1 < static_cast<int64_t>(o.hidden().size())
               ? heads_[static_cast<size_t>(stage_)]->forward(h)
               : output_->forward(h);
  return {y, next};
}

torch::Tensor RegressorImpl::forward(const torch::Tensor& x) {
  return forward_with_state(x, {}).first;
}

LossTerms RegressorImpl::loss(const torch::Tensor& input, const torch::Tensor& target) {
  auto pred = forward(input);
  LossTerms out;
  out.total = normalized_mse(pred, target, target_variance_);
  out.terms.emplace_back("nmse", out.total.detach());
  return out;
}

LossTerms RegressorImpl::masked_loss(const torch::Tensor& input, const torch::Tensor& target,
                                     const torch::Tensor& mask) {
  if (input.dim() != 3)
    throw ShapeError("regressor: a masked loss needs runs of frames [B, L, in], got " +
                     c10::str(input.sizes()));
  auto pred = forward(input);
  LossTerms out;
  out.total = normalized_mse(pred, target, target_variance_, mask);
  out.terms.emplace_back("nmse", out.total.detach());
  return out;
}

void RegressorImpl::set_target_variance(const torch::Tensor& variance) {
  if (variance.dim() != 1 || variance.size(0) != options_.output_values())
    throw ShapeError("regressor: target variance must be [" +
                     std::to_string(options_.output_values()) + "], got " +
                     c10::str(variance.sizes()));
  torch::NoGradGuard g;
  target_variance_.copy_(variance);
}

int64_t RegressorImpl::pretrain_stages() const {
  return static_cast<int64_t>(heads_.size());
}

std::vector<torch::Tensor> RegressorImpl::stage_parameters() {
  if (stage_ < 0 || heads_.empty()) {
    std::vector<torch::Tensor> ps;
    for (auto& p : named_parameters())
      if (p.key().rfind("pretrain_head", 0) != 0) ps.push_back(p.value());
    return ps;
  }
  std::vector<torch::Tensor> ps;
  for (int64_t i = 0; i <= stage_; ++i)
    for (auto& p : linear_[static_cast<size_t>(i)]->parameters()) ps.push_back(p);
  auto& head = stage_ + 1 < static_cast<int64_t>(options_.hidden().size())
                   ? heads_[static_cast<size_t>(stage_)]
                   : output_;
  for (auto& p : head->parameters()) ps.push_back(p);
  return ps;
}

}  // namespace motion::nn
