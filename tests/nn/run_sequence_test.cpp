// nn::run_sequence against the obvious definitions: a frame network applied to each frame's
// clamped context window built by hand, and a recurrent regressor run over the whole sequence
// in one call from a zero state (chunking and carried state must not change a value).
#include <torch/torch.h>

#include <catch2/catch.hpp>

#include <algorithm>

#include "libmotion/core/error.h"
#include "libmotion/nn/regressor.h"
#include "libmotion/nn/run_sequence.h"

using namespace motion;
using namespace motion::nn;

TEST_CASE("run_sequence: a frame network sees each frame's clamped context window", "[run_sequence]") {
  torch::manual_seed(3);
  RegressorImpl net(RegressorOptions(4).context(2).output_dim(3).hidden({LayerSpec::linear(8)}));
  net.eval();
  const int64_t t = 11;
  const auto x = torch::randn({t, 4});
  const auto y = run_sequence(net, x, /*batch=*/4);  // batches of 4, 4 and 3 frames
  REQUIRE(y.sizes() == torch::IntArrayRef({t, 3}));
  torch::NoGradGuard ng;
  for (int64_t f = 0; f < t; ++f) {
    std::vector<torch::Tensor> w;
    for (int64_t k = f - 2; k <= f + 2; ++k) w.push_back(x[std::clamp<int64_t>(k, 0, t - 1)]);
    const auto expected = net.forward(torch::cat(w).unsqueeze(0)).squeeze(0);
    CHECK(torch::allclose(y[f], expected, 1e-6, 1e-6));
  }
}

TEST_CASE("run_sequence: a recurrent regressor carries its state across chunks", "[run_sequence]") {
  torch::manual_seed(4);
  RegressorImpl net(RegressorOptions(5).context(1).output_dim(2).hidden({LayerSpec::lstm(6), LayerSpec::linear(4)}));
  net.eval();
  const int64_t t = 37;
  const auto x = torch::randn({t, 5});
  // The reference: the whole sequence as one batch item, one call, zero initial state.
  torch::Tensor whole;
  {
    torch::NoGradGuard ng;
    std::vector<torch::Tensor> rows;
    for (int64_t f = 0; f < t; ++f)
      rows.push_back(torch::cat({x[std::max<int64_t>(f - 1, 0)], x[f], x[std::min<int64_t>(f + 1, t - 1)]}));
    whole = net.forward(torch::stack(rows).unsqueeze(0)).squeeze(0);
  }
  for (int64_t batch : {1, 5, 36, 37, 1024}) {
    INFO("batch " << batch);
    CHECK(torch::allclose(run_sequence(net, x, batch), whole, 1e-5, 1e-6));
  }
}

TEST_CASE("run_sequence: bad input is an error", "[run_sequence]") {
  RegressorImpl net(RegressorOptions(4).context(0).output_dim(1).hidden({LayerSpec::linear(2)}));
  CHECK_THROWS_AS(run_sequence(net, torch::zeros({5})), ShapeError);
  CHECK_THROWS_AS(run_sequence(net, torch::zeros({5, 4}), 0), UsageError);
}
