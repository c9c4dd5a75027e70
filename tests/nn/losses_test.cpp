// The fused normalised MSE (libmotion/nn/network.cpp) against the plain LibTorch expression
// mean((pred − target)² / max(var, 1e-12)) and central finite differences.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/nn/network.h"

using namespace motion::nn;

namespace {

torch::Tensor plain_nmse(const torch::Tensor& p, const torch::Tensor& t, const torch::Tensor& v) {
  auto err = (p - t).pow(2);
  return v.defined() ? (err / v.to(err.dtype()).clamp_min(1e-12)).mean() : err.mean();
}

// The value and the gradient with respect to pred of f at p.
std::pair<double, torch::Tensor> value_and_grad(
    const std::function<torch::Tensor(const torch::Tensor&)>& f, const torch::Tensor& p0) {
  auto p = p0.detach().clone().requires_grad_(true);
  auto l = f(p);
  l.backward();
  return {l.item<double>(), p.grad()};
}

}  // namespace

TEST_CASE("Normalised MSE: fused value and gradient match the plain expression",
          "[nn][loss]") {
  torch::manual_seed(3);
  for (auto dtype : {torch::kFloat32, torch::kFloat64}) {
    for (bool with_variance : {true, false}) {
      // D = 7 exercises the four-lane loop's tail; [5, 6, 7] a batch of runs.
      auto p = torch::randn({5, 6, 7}, dtype);
      auto t = torch::randn({5, 6, 7}, dtype);
      torch::Tensor v;
      if (with_variance) {
        v = torch::rand({7}, torch::kFloat64) + 0.1;
        v[2] = 0.0;  // clamped to 1e-12: a huge weight, as in the plain expression
      }
      const double tol = dtype == torch::kFloat32 ? 1e-5 : 1e-12;
      auto fused = value_and_grad([&](const torch::Tensor& x) { return normalized_mse(x, t, v); }, p);
      auto plain = value_and_grad([&](const torch::Tensor& x) { return plain_nmse(x, t, v); }, p);
      CHECK(fused.first == Approx(plain.first).epsilon(tol));
      CHECK(torch::allclose(fused.second, plain.second, tol, 0));
      CHECK(normalized_mse(p, t, v).scalar_type() == dtype);
    }
  }
}

TEST_CASE("Normalised MSE: gradient by central finite differences", "[nn][loss]") {
  torch::manual_seed(4);
  auto p = torch::randn({4, 3}, torch::kFloat64);
  auto t = torch::randn({4, 3}, torch::kFloat64);
  auto v = torch::tensor({0.5, 2.0, 1.5}, torch::kFloat64);
  auto g = value_and_grad([&](const torch::Tensor& x) { return normalized_mse(x, t, v); }, p).second;
  const double h = 1e-6;
  for (int64_t i = 0; i < p.numel(); ++i) {
    auto up = p.clone(), down = p.clone();
    up.view(-1)[i] += h;
    down.view(-1)[i] -= h;
    const double fd = (normalized_mse(up, t, v).item<double>() -
                       normalized_mse(down, t, v).item<double>()) / (2 * h);
    CHECK(g.view(-1)[i].item<double>() == Approx(fd).epsilon(1e-6));
  }
}

TEST_CASE("Normalised MSE: non-contiguous inputs, a target with a gradient, second order",
          "[nn][loss]") {
  torch::manual_seed(5);
  auto base = torch::randn({6, 4}, torch::kFloat64);
  auto t = torch::randn({4, 6}, torch::kFloat64);
  auto v = torch::rand({6}, torch::kFloat64) + 0.5;
  auto pf = base.clone().requires_grad_(true);
  auto pp = base.clone().requires_grad_(true);
  auto tf = t.clone().requires_grad_(true);
  auto tp = t.clone().requires_grad_(true);
  REQUIRE_FALSE(pf.t().is_contiguous());
  // pred [4, 6] a transposed view: the fused path takes a contiguous copy.
  auto lf = normalized_mse(pf.t(), tf, v);
  auto lp = plain_nmse(pp.t(), tp, v);
  CHECK(lf.item<double>() == Approx(lp.item<double>()).epsilon(1e-12));
  // create_graph: first and second derivatives as the plain expression's.
  auto gf = torch::autograd::grad({lf}, {pf, tf}, {}, true, true);
  auto gp = torch::autograd::grad({lp}, {pp, tp}, {}, true, true);
  CHECK(torch::allclose(gf[0], gp[0], 1e-12, 0));
  CHECK(torch::allclose(gf[1], gp[1], 1e-12, 0));
  auto w = torch::randn({6, 4}, torch::kFloat64);
  auto hf = torch::autograd::grad({(gf[0] * w).sum()}, {pf})[0];
  auto hp = torch::autograd::grad({(gp[0] * w).sum()}, {pp})[0];
  CHECK(torch::allclose(hf, hp, 1e-12, 1e-15));
}
