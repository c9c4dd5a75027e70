#include "libmotion/nn/run_sequence.h"

#include <torch/torch.h>

#include <algorithm>
#include <vector>

#include "libmotion/core/error.h"
#include "libmotion/data/windows.h"
#include "libmotion/nn/regressor.h"

namespace motion::nn {

torch::Tensor run_sequence(NetworkImpl& net, const torch::Tensor& x_in, int64_t batch) {
  if (!x_in.defined() || x_in.dim() != 2)
    throw ShapeError("run_sequence: expected frames [T, F]");
  if (batch < 1) throw UsageError("run_sequence: batch must be >= 1");
  torch::NoGradGuard no_grad;
  const auto layout = net.layout();
  const auto x = x_in.to(torch::kFloat32);
  const int64_t t = x.size(0);
  const data::WindowSpec window{layout.input_before, layout.input_after};
  // The input window of frames [b, e), flattened frame-major as the training items are.
  auto inputs = [&](int64_t b, int64_t e) {
    return data::gather_windows(x, torch::arange(b, e, torch::kLong), window, data::EdgeRule::kClamp)
        .reshape({e - b, -1});
  };
  std::vector<torch::Tensor> out;
  if (layout.sequence_length > 0) {
    auto* reg = dynamic_cast<RegressorImpl*>(&net);
    if (!reg)
      throw ShapeError("run_sequence: sequence network of kind '" + net.kind() +
                       "' (only recurrent regressors run over whole sequences)");
    RecurrentState state;
    for (int64_t b = 0; b < t; b += batch) {
      auto r = reg->forward_with_state(inputs(b, std::min(t, b + batch)).unsqueeze(0), state);
      out.push_back(r.first.squeeze(0));
      state = std::move(r.second);
    }
  } else {
    for (int64_t b = 0; b < t; b += batch) out.push_back(net.predict(inputs(b, std::min(t, b + batch))));
  }
  return torch::cat(out, 0);
}

}  // namespace motion::nn
