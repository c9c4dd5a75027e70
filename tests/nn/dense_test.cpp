// The fused dense + tanh layer (nn/layers.h dense(), nn/dense_kernel.h) against the plain
// LibTorch expression torch::tanh(linear(x, w, b)) and its autograd gradients, and against
// central finite differences in float64.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cstring>

#include "libmotion/core/threads.h"
#include "libmotion/nn/dense_kernel.h"
#include "libmotion/nn/layers.h"

using namespace motion::nn;

namespace {

bool same_bits(const torch::Tensor& a, const torch::Tensor& b) {
  if (a.sizes() != b.sizes() || a.scalar_type() != b.scalar_type()) return false;
  auto ac = a.contiguous(), bc = b.contiguous();
  return std::memcmp(ac.data_ptr(), bc.data_ptr(), ac.numel() * ac.element_size()) == 0;
}

double max_rel(const torch::Tensor& a, const torch::Tensor& b) {
  return ((a - b).abs().max() / b.abs().max().clamp_min(1e-30)).item<double>();
}

struct ThreadsGuard {
  int saved = motion::core::elementwise_threads();
  ~ThreadsGuard() { motion::core::set_elementwise_threads(saved); }
};

torch::Tensor plain(const torch::Tensor& x, const torch::Tensor& w, const torch::Tensor& b) {
  return torch::tanh(torch::nn::functional::linear(x, w, b));
}

}  // namespace

TEST_CASE("tanh_inplace gives torch::tanh's values bit for bit, on any thread count",
          "[nn][dense]") {
  torch::manual_seed(11);
  // Several scales (saturation, the small-|x| branch), and a length that is no multiple of 16 or
  // 8, ending in ordinary values, so that the padded last vector is exercised.
  auto x = torch::cat({torch::tensor({0.f, -0.f, 1e-30f, -88.f, 9.5f}), torch::randn({100000}) * 3,
                       torch::randn({40000}) * 1e-3, torch::randn({20000}) * 20,
                       torch::randn({15}) * 0.7});
  const auto want = torch::tanh(x);
  for (int threads : {1, 2, 3}) {
    auto y = x.clone();
    motion::nn::detail::tanh_inplace(y.data_ptr<float>(), y.numel(), threads);
    INFO("threads " << threads);
    CHECK(same_bits(y, want));
  }
  auto xd = x.to(torch::kDouble);
  auto yd = xd.clone();
  motion::nn::detail::tanh_inplace(yd.data_ptr<double>(), yd.numel(), 2);
  CHECK(same_bits(yd, torch::tanh(xd)));
}

TEST_CASE("dense with tanh: values equal torch::tanh(linear(...)) bit for bit", "[nn][dense]") {
  ThreadsGuard guard;
  torch::manual_seed(12);
  auto w = torch::randn({300, 70}) * 0.2, b = torch::randn({300});
  for (int threads : {1, 2}) {
    motion::core::set_elementwise_threads(threads);
    INFO("threads " << threads);
    for (auto x : {torch::randn({517, 70}), torch::randn({9, 31, 70}), torch::randn({70})}) {
      INFO("input " << x.sizes());
      CHECK(same_bits(dense(x, w, b, Activation::kTanh), plain(x, w, b)));
      CHECK(same_bits(dense(x, w, torch::Tensor(), Activation::kTanh), plain(x, w, {})));
      // The autograd path computes the same values.
      auto wg = w.clone().requires_grad_(true);
      CHECK(same_bits(dense(x, wg, b, Activation::kTanh).detach(), plain(x, w, b)));
    }
  }
  // Other activations are the plain expression.
  auto x = torch::randn({40, 70});
  CHECK(same_bits(dense(x, w, b, Activation::kRelu), torch::relu(torch::nn::functional::linear(x, w, b))));
  CHECK(same_bits(dense(x, w, b, Activation::kLinear), torch::nn::functional::linear(x, w, b)));
}

TEST_CASE("dense with tanh: gradients match autograd of the plain expression", "[nn][dense]") {
  ThreadsGuard guard;
  torch::manual_seed(13);
  auto x0 = torch::randn({600, 90}), w0 = torch::randn({250, 90}) * 0.1, b0 = torch::randn({250});
  auto g = torch::randn({600, 250});
  auto grads = [&](bool fused) {
    auto x = x0.clone().requires_grad_(true), w = w0.clone().requires_grad_(true),
         b = b0.clone().requires_grad_(true);
    auto y = fused ? dense(x, w, b, Activation::kTanh) : plain(x, w, b);
    y.backward(g);
    return std::vector<torch::Tensor>{x.grad(), w.grad(), b.grad()};
  };
  const auto want = grads(false);
  motion::core::set_elementwise_threads(1);
  const auto one = grads(true);
  motion::core::set_elementwise_threads(2);
  const auto two = grads(true);
  const char* names[] = {"input", "weight", "bias"};
  for (int i = 0; i < 3; ++i) {
    INFO(names[i] << " gradient, max relative difference " << max_rel(one[i], want[i]));
    CHECK(max_rel(one[i], want[i]) < 1e-5);
    CHECK(same_bits(one[i], two[i]));  // the bias sums are blocked the same on any thread count
  }
  // Only what is asked for: a frozen weight gets no gradient, the input none when not required.
  auto x = x0.clone(), w = w0.clone(), b = b0.clone().requires_grad_(true);
  dense(x, w, b, Activation::kTanh).backward(g);
  CHECK(b.grad().defined());
  CHECK_FALSE(w.grad().defined());
}

TEST_CASE("dense with tanh: float64 gradients agree with central finite differences",
          "[nn][dense]") {
  torch::manual_seed(14);
  auto opts = torch::TensorOptions().dtype(torch::kDouble);
  auto x = torch::randn({5, 4}, opts).requires_grad_(true);
  auto w = (torch::randn({3, 4}, opts) * 0.5).requires_grad_(true);
  auto b = torch::randn({3}, opts).requires_grad_(true);
  auto c = torch::randn({5, 3}, opts);  // a fixed projection, so the loss is not symmetric
  auto loss = [&](const torch::Tensor& xx, const torch::Tensor& ww, const torch::Tensor& bb) {
    return (dense(xx, ww, bb, Activation::kTanh) * c).sum();
  };
  loss(x, w, b).backward();
  const double h = 1e-6;
  torch::NoGradGuard no_grad;
  for (auto* p : {&x, &w, &b}) {
    auto flat = p->view({-1});
    auto grad = p->grad().view({-1});
    for (int64_t i = 0; i < flat.numel(); ++i) {
      const double v = flat[i].item<double>();
      flat[i] = v + h;
      const double up = loss(x, w, b).item<double>();
      flat[i] = v - h;
      const double down = loss(x, w, b).item<double>();
      flat[i] = v;
      CHECK(grad[i].item<double>() == Approx((up - down) / (2 * h)).epsilon(1e-7).margin(1e-9));
    }
  }
}

TEST_CASE("dense with tanh: second derivatives match the plain expression", "[nn][dense]") {
  torch::manual_seed(15);
  auto opts = torch::TensorOptions().dtype(torch::kDouble);
  auto x0 = torch::randn({7, 6}, opts), w0 = torch::randn({4, 6}, opts) * 0.4,
       b0 = torch::randn({4}, opts);
  auto run = [&](bool fused) {
    auto x = x0.clone().requires_grad_(true), w = w0.clone().requires_grad_(true),
         b = b0.clone().requires_grad_(true);
    auto y = fused ? dense(x, w, b, Activation::kTanh) : plain(x, w, b);
    auto gx = torch::autograd::grad({y.pow(2).sum()}, {x}, {}, true, true)[0];
    gx.pow(2).sum().backward();  // through the gradient: needs the backward's own graph
    return std::vector<torch::Tensor>{w.grad(), b.grad()};
  };
  auto want = run(false), got = run(true);
  CHECK(torch::allclose(got[0], want[0], 1e-10, 1e-12));
  CHECK(torch::allclose(got[1], want[1], 1e-10, 1e-12));
}
