// linalg/cca.h: the closed-form CCA shared by the CCCAE loss and the local-CCA metric, against
// the QR/SVD canonical correlations of tests/common/cca_reference.h (Björck & Golub 1973) and
// the defining properties of its projections (docs/cca.md).
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "common/cca_reference.h"
#include "libmotion/core/error.h"
#include "libmotion/linalg/cca.h"

using motion::linalg::cca_decompose;
using torch::Tensor;

namespace {
Tensor randn(int64_t m, int64_t n) { return torch::randn({m, n}, torch::kDouble); }
double max_abs(const Tensor& t) { return t.abs().max().item<double>(); }
}  // namespace

TEST_CASE("cca_decompose: correlations equal the QR/SVD reference, projections whiten and pair", "[linalg][cca]") {
  torch::manual_seed(21);
  for (auto dims : {std::pair<int64_t, int64_t>{5, 3}, {3, 5}, {8, 8}, {30, 3}}) {
    INFO("o1 " << dims.first << " o2 " << dims.second);
    const int64_t m = 400, k = std::min(dims.first, dims.second);
    Tensor x = randn(m, dims.first), y = randn(m, dims.second);
    y.narrow(1, 0, k).add_(x.narrow(1, 0, k).mm(randn(k, k)));
    const auto d = cca_decompose(x.to(torch::kFloat), y.to(torch::kFloat));  // any dtype in, float64 out
    const auto ref = motion::test::qr_canonical_correlations(x.to(torch::kFloat), y.to(torch::kFloat));
    REQUIRE(d.correlations.scalar_type() == torch::kFloat64);
    REQUIRE(d.correlations.size(0) == k);
    CHECK(max_abs(d.correlations - ref) < 1e-8);
    // The projected views have identity covariance and correlate pairwise by the correlations.
    const Tensor px = (x - d.mean1).mm(d.a), py = (y - d.mean2).mm(d.b);
    const auto eye = torch::eye(k, torch::kDouble);
    CHECK(max_abs(px.t().mm(px) / (m - 1) - eye) < 1e-6);
    CHECK(max_abs(py.t().mm(py) / (m - 1) - eye) < 1e-6);
    CHECK(max_abs(px.t().mm(py) / (m - 1) - torch::diag(d.correlations)) < 1e-6);
    // Top-k keeps the largest k, descending.
    const auto d1 = cca_decompose(x, y, 1);
    CHECK(d1.correlations.size(0) == 1);
    CHECK(d1.correlations[0].item<double>() == Approx(ref[0].item<double>()).margin(1e-8));
  }
}

TEST_CASE("cca_decompose recovers planted correlations through invertible mixing", "[linalg][cca]") {
  torch::manual_seed(6);
  const int64_t m = 50000;
  const std::vector<double> rho{0.9, 0.6, 0.3};
  Tensor x = randn(m, 3), y = randn(m, 3);
  for (int i = 0; i < 3; ++i) y.select(1, i).mul_(std::sqrt(1 - rho[i] * rho[i])).add_(x.select(1, i), rho[i]);
  x = x.mm(randn(3, 3) + 2 * torch::eye(3, torch::kDouble));
  y = y.mm(randn(3, 3) + 2 * torch::eye(3, torch::kDouble));
  const auto d = cca_decompose(x, y);
  for (int i = 0; i < 3; ++i) CHECK(d.correlations[i].item<double>() == Approx(rho[i]).margin(0.015));
}

TEST_CASE("cca_decompose: a constant or duplicated column adds nothing; bad shapes are named", "[linalg][cca]") {
  torch::manual_seed(3);
  Tensor x = randn(300, 3), y = randn(300, 2);
  y.select(1, 0).add_(x.select(1, 0));
  const auto base = cca_decompose(x, y).correlations;
  const Tensor xc = torch::cat({x, torch::full({300, 1}, 7.0, torch::kDouble), x.narrow(1, 0, 1)}, 1);
  const auto d = cca_decompose(xc, y).correlations;
  REQUIRE(torch::isfinite(d).all().item<bool>());
  CHECK(max_abs(d - base) < 1e-8);
  CHECK_THROWS_AS(cca_decompose(randn(4, 5), randn(4, 2)), motion::ShapeError);  // m <= o1
  CHECK_THROWS_AS(cca_decompose(randn(50, 3), randn(49, 2)), motion::ShapeError);
}
