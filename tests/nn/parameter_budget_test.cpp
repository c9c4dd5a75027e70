// nn::ParameterBudget (nn/parameter_budget.h): the parameter count of a module, known before it
// allocates anything, and the limit a model definition from a file must stay under.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <chrono>

#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/layers.h"
#include "libmotion/nn/parameter_budget.h"

using namespace motion;
using motion::nn::ParameterBudget;

namespace {

int64_t numel(const std::vector<torch::Tensor>& ps) {
  int64_t n = 0;
  for (const auto& p : ps) n += p.numel();
  return n;
}

struct LimitScope {
  explicit LimitScope(int64_t parameters) : saved(core::input_limits()) {
    auto l = saved;
    l.network_parameters = parameters;
    core::set_input_limits(l);
  }
  ~LimitScope() { core::set_input_limits(saved); }
  core::InputLimits saved;
};

std::string build_error(const std::string& yaml) {
  try {
    nn::build_network(core::ConfigNode::load_string(yaml, "model.yaml"));
  } catch (const ConfigError& e) {
    return e.what();
  }
  return "built";
}

}  // namespace

TEST_CASE("the budget counts what LibTorch's layers allocate", "[nn][limits]") {
  // The reference: the parameters of the layers LibTorch builds.
  CHECK(ParameterBudget("x").linear(7, 5).count() == numel(torch::nn::Linear(7, 5)->parameters()));
  CHECK(ParameterBudget("x").lstm(6, 4).count() == numel(torch::nn::LSTM(6, 4)->parameters()));
  CHECK(ParameterBudget("x").lstm(1, 64).count() == numel(torch::nn::LSTM(1, 64)->parameters()));
  ParameterBudget mlp("Mlp");
  mlp.linear(9, 8).linear(8, 3).linear(3, 11);
  CHECK(mlp.count() == numel(nn::Mlp(nn::MlpOptions({9, 8, 3, 11}))->parameters()));
  // Every thesis network from a model definition: the regressor's count, budgeted as a whole,
  // equals what it allocates (its LSTM, dense, output and pretraining-head layers).
  const auto reg = nn::build_network(core::ConfigNode::load_string(
      "type: regressor\nfeature_dim: 3\ncontext: 2\noutput_dim: 4\noutput_context: 1\nhidden: [16, 8]\n"));
  CHECK(numel(reg->parameters()) ==
        ParameterBudget("r").linear(15, 16).linear(16, 8).linear(8, 12).linear(16, 12).count());
  const auto rec = nn::build_network(core::ConfigNode::load_string(
      "type: regressor\nfeature_dim: 3\ncontext: 0\noutput_dim: 4\nhidden: [lstm5, 6]\nsequence_length: 4\n"));
  CHECK(numel(rec->parameters()) == ParameterBudget("r").lstm(3, 5).linear(5, 6).linear(6, 4).count());
}

TEST_CASE("a module over the parameter limit is refused before it allocates", "[nn][limits]") {
  {
    LimitScope small(1000);
    CHECK_NOTHROW(nn::Mlp(nn::MlpOptions({10, 10})));  // 110 parameters
    CHECK_THROWS_WITH(nn::Mlp(nn::MlpOptions({100, 100})),
                      "Mlp: parameter count 10100 exceeds the limit of 1000 (set "
                      "MOTION_MAX_NETWORK_PARAMETERS to allow more)");
  }
  // The default limit (200 000 000 per module) against definitions asking for 10^10 and more
  // weights: one ConfigError at the model, at once (allocating 40 GB would not be).
  const auto start = std::chrono::steady_clock::now();
  CHECK_THAT(build_error("type: regressor\nfeature_dim: 100000\ncontext: 0\noutput_dim: 3\nhidden: [100000]\n"),
             Catch::StartsWith("model.yaml:1: regressor: parameter count 10000400003 exceeds the limit of 200000000"));
  CHECK_THAT(build_error("type: cccae\ninput_dim: 4000000000\nhidden: [4000000000]\nbottleneck: 2\n"),
             Catch::Contains("Mlp: parameter count (over 2^63)"));  // (4e9 + 1) x 4e9 saturates
  CHECK_THAT(build_error("type: postfilter\nwindow: 100000\ndim: 100000\n"),
             Catch::Contains("Mlp: parameter count"));
  // Sizes whose product does not fit in 64 bits are refused, not wrapped.
  CHECK_THAT(build_error("type: regressor\nfeature_dim: 4611686018427387904\ncontext: 1\noutput_dim: 3\nhidden: [4]\n"),
             Catch::Contains("regressor: feature_dim x context frames: 4611686018427387904 x 3 is not a layer size"));
  CHECK_THAT(build_error("type: regressor\nfeature_dim: 3\ncontext: 4611686018427387904\noutput_dim: 3\nhidden: [4]\n"),
             Catch::Contains("regressor: context: 2 x 4611686018427387904 is not a layer size"));
  CHECK_THAT(build_error("type: double_dcccae\nwave_frame_dim: 4611686018427387904\nwave_context: 1\n"),
             Catch::Contains("is not a layer size"));
  CHECK_THAT(build_error("type: frame_to_sequence\nmotion_frames: 4611686018427387904\nmotion_dim: 4\n"),
             Catch::Contains("is not a layer size"));
  CHECK(std::chrono::steady_clock::now() - start < std::chrono::seconds(10));
}
