// cpu::lstm_layer against LibTorch's own LSTM (torch::lstm through torch::nn::LSTM, autograd
// for its gradients) and against central finite differences in float64.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/cpu/blas_threads.h"
#include "libmotion/cpu/lstm.h"

namespace {

struct Case {
  torch::nn::LSTM ref{nullptr};
  torch::Tensor x, h0, c0, gy, gh, gc;
  Case(int64_t b, int64_t l, int64_t in, int64_t h, torch::Dtype dt) {
    torch::manual_seed(7);
    ref = torch::nn::LSTM(torch::nn::LSTMOptions(in, h).batch_first(true));
    ref->to(dt);
    auto o = torch::TensorOptions().dtype(dt);
    x = torch::randn({b, l, in}, o).requires_grad_(true);
    h0 = (0.5 * torch::randn({b, h}, o)).requires_grad_(true);
    c0 = (0.5 * torch::randn({b, h}, o)).requires_grad_(true);
    gy = torch::randn({b, l, h}, o);
    gh = torch::randn({b, h}, o);
    gc = torch::randn({b, h}, o);
  }
  std::vector<torch::Tensor> params() { return ref->all_weights(); }
  // The scalar whose gradients are compared: Σ y·gy + h_L·gh + c_L·gc.
  torch::Tensor objective(bool ours) {
    auto w = params();
    torch::Tensor y, hn, cn;
    if (ours) {
      std::tie(y, hn, cn) = motion::cpu::lstm_layer(x, h0, c0, w[0], w[1], w[2], w[3]);
    } else {
      auto r = ref->forward(x, std::make_tuple(h0.unsqueeze(0), c0.unsqueeze(0)));
      y = std::get<0>(r);
      hn = std::get<0>(std::get<1>(r)).squeeze(0);
      cn = std::get<1>(std::get<1>(r)).squeeze(0);
    }
    return (y * gy).sum() + (hn * gh).sum() + (cn * gc).sum();
  }
  std::vector<torch::Tensor> inputs() {
    auto v = params();
    v.insert(v.begin(), {x, h0, c0});
    return v;
  }
};

}  // namespace

TEST_CASE("lstm_layer: outputs and final state equal torch::nn::LSTM's", "[cpu][lstm]") {
  Case c(3, 7, 5, 4, torch::kFloat);
  auto w = c.params();
  auto [y, hn, cn] = motion::cpu::lstm_layer(c.x, c.h0, c.c0, w[0], w[1], w[2], w[3]);
  auto r = c.ref->forward(c.x, std::make_tuple(c.h0.unsqueeze(0), c.c0.unsqueeze(0)));
  CHECK(y.sizes() == std::get<0>(r).sizes());
  CHECK(torch::allclose(y, std::get<0>(r), 1e-5, 1e-6));
  CHECK(torch::allclose(hn, std::get<0>(std::get<1>(r)).squeeze(0), 1e-5, 1e-6));
  CHECK(torch::allclose(cn, std::get<1>(std::get<1>(r)).squeeze(0), 1e-5, 1e-6));
  // No state given: zeros, as torch::nn::LSTM without one.
  auto [y0, h0n, c0n] = motion::cpu::lstm_layer(c.x, {}, {}, w[0], w[1], w[2], w[3]);
  CHECK(torch::allclose(y0, std::get<0>(c.ref->forward(c.x)), 1e-5, 1e-6));
}

TEST_CASE("lstm_layer: gradients of every input equal LibTorch's autograd of torch::lstm",
          "[cpu][lstm]") {
  Case c(4, 9, 6, 5, torch::kDouble);
  auto ours = torch::autograd::grad({c.objective(true)}, c.inputs());
  auto ref = torch::autograd::grad({c.objective(false)}, c.inputs());
  const char* names[7] = {"x", "h0", "c0", "w_ih", "w_hh", "b_ih", "b_hh"};
  for (size_t i = 0; i < ours.size(); ++i) {
    INFO(names[i]);
    CHECK(torch::allclose(ours[i], ref[i], 1e-10, 1e-12));
  }
}

TEST_CASE("lstm_layer: float64 gradients agree with central finite differences", "[cpu][lstm]") {
  Case c(2, 4, 3, 2, torch::kDouble);
  auto ins = c.inputs();
  auto grads = torch::autograd::grad({c.objective(true)}, ins);
  torch::NoGradGuard ng;
  const double eps = 1e-6;
  for (size_t k = 0; k < ins.size(); ++k) {
    auto flat = ins[k].view({-1});
    auto g = grads[k].reshape({-1});
    for (int64_t j = 0; j < flat.numel(); ++j) {
      const double v = flat[j].item<double>();
      flat[j] = v + eps;
      const double up = c.objective(true).item<double>();
      flat[j] = v - eps;
      const double down = c.objective(true).item<double>();
      flat[j] = v;
      INFO("input " << k << " element " << j);
      CHECK(g[j].item<double>() == Approx((up - down) / (2 * eps)).margin(1e-7));
    }
  }
}

TEST_CASE("lstm_layer: the BLAS thread count is restored after forward and backward", "[cpu][lstm]") {
  const int before = motion::cpu::blas_threads();
  Case c(2, 3, 4, 3, torch::kFloat);
  c.objective(true).backward();
  CHECK(motion::cpu::blas_threads() == before);
}

TEST_CASE("lstm_layer: bad shapes are named", "[cpu][lstm]") {
  Case c(2, 3, 4, 3, torch::kFloat);
  auto w = c.params();
  CHECK_THROWS_WITH(motion::cpu::lstm_layer(c.x[0], {}, {}, w[0], w[1], w[2], w[3]),
                    Catch::Contains("input must be [B, L, in]"));
  CHECK_THROWS_WITH(motion::cpu::lstm_layer(c.x, torch::zeros({3, 3}), {}, w[0], w[1], w[2], w[3]),
                    Catch::Contains("state must be [2, 3]"));
  CHECK_THROWS_WITH(motion::cpu::lstm_layer(c.x, {}, {}, w[1], w[1], w[2], w[3]),
                    Catch::Contains("weights [4H, in]"));
}
