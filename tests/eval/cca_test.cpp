// Linear and local CCA against independent references: QR/SVD correlations, Cholesky-whitened
// projections, and a plain per-window loop of Pearson correlations (thesis eq. 3.7).
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <vector>

#include "libmotion/core/error.h"
#include "libmotion/eval/cca.h"

using motion::eval::LinearCca;
using motion::eval::local_cca;
using motion::eval::LocalCcaOptions;
using torch::Tensor;

namespace {

Tensor randn(int64_t m, int64_t n) { return torch::randn({m, n}, torch::kDouble); }
double max_abs(const Tensor& t) { return t.abs().max().item<double>(); }

Tensor centred(const Tensor& x) { return x - x.mean(0, true); }

// Independent CCA: Cholesky whitening. Returns A, B (columns = canonical directions) and ρ.
struct RefCca {
  Tensor a, b, rho;
};
RefCca cholesky_cca(const Tensor& x, const Tensor& y) {
  const Tensor cx = centred(x), cy = centred(y);
  const double n1 = static_cast<double>(x.size(0) - 1);
  const Tensor l1 = torch::linalg_cholesky(cx.t().mm(cx) / n1);
  const Tensor l2 = torch::linalg_cholesky(cy.t().mm(cy) / n1);
  const Tensor c12 = cx.t().mm(cy) / n1;
  const Tensor t = torch::linalg_solve_triangular(
      l1, torch::linalg_solve_triangular(l2, c12.t(), false).t(), false);
  auto [u, s, vh] = torch::linalg_svd(t, false);
  const int64_t k = s.size(0);
  RefCca r;
  r.a = torch::linalg_solve_triangular(l1.t(), u.narrow(1, 0, k), /*upper=*/true);
  r.b = torch::linalg_solve_triangular(l2.t(), vh.t().narrow(1, 0, k), /*upper=*/true);
  r.rho = s;
  return r;
}

// Pearson correlation of two 1-D ranges by explicit sums.
double pearson(const std::vector<double>& a, const std::vector<double>& b, size_t from,
               size_t n) {
  double ma = 0, mb = 0;
  for (size_t i = from; i < from + n; ++i) ma += a[i], mb += b[i];
  ma /= n, mb /= n;
  double sab = 0, saa = 0, sbb = 0;
  for (size_t i = from; i < from + n; ++i) {
    sab += (a[i] - ma) * (b[i] - mb);
    saa += (a[i] - ma) * (a[i] - ma);
    sbb += (b[i] - mb) * (b[i] - mb);
  }
  return sab / std::sqrt(saa * sbb);
}

std::vector<double> column(const Tensor& t, int64_t j) {
  const Tensor c = t.select(1, j).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

// Local CCA by the definition: windows at 0, hop, ... while start + window <= T.
std::pair<double, int64_t> loop_local_cca(const Tensor& x, const Tensor& y, int64_t window,
                                          int64_t hop) {
  const RefCca r = cholesky_cca(x, y);
  const Tensor px = centred(x).mm(r.a), py = centred(y).mm(r.b);
  double sum = 0;
  int64_t windows = 0, terms = 0;
  for (int64_t s = 0; s + window <= x.size(0); s += hop, ++windows)
    for (int64_t i = 0; i < r.rho.size(0); ++i, ++terms)
      sum += pearson(column(px, i), column(py, i), s, window);
  return {sum / terms, windows};
}

// A pair of sequences whose correlation drifts over time (so that local ≠ global).
std::pair<Tensor, Tensor> drifting_pair(int64_t n, int64_t dx, int64_t dy) {
  Tensor x = randn(n, dx);
  Tensor y = randn(n, dy);
  const Tensor w = (0.6 + 0.5 * torch::sin(torch::arange(n, torch::kDouble) / 200.0)).unsqueeze(1);
  const int64_t s = std::min(dx, dy);
  y.narrow(1, 0, s).add_(w * x.narrow(1, 0, s).mm(randn(s, s)));
  return {x.mm(randn(dx, dx)), y};
}

}  // namespace

TEST_CASE("LinearCca matches a Cholesky-whitening CCA and whitens the variates", "[cca]") {
  torch::manual_seed(11);
  auto [x, y] = drifting_pair(2000, 6, 3);
  LinearCca cca;
  cca.fit(x, y);
  REQUIRE(cca.k() == 3);
  REQUIRE(cca.a().sizes() == torch::IntArrayRef({6, 3}));
  REQUIRE(cca.b().sizes() == torch::IntArrayRef({3, 3}));
  const RefCca ref = cholesky_cca(x, y);
  REQUIRE(max_abs(cca.correlations() - ref.rho) < 1e-9);
  // Descending.
  REQUIRE((cca.correlations().diff() <= 0).all().item<bool>());
  // Same directions up to a joint sign per pair.
  for (int64_t i = 0; i < 3; ++i) {
    const double sgn = (cca.a().select(1, i).dot(ref.a.select(1, i))).item<double>() > 0 ? 1 : -1;
    REQUIRE(max_abs(cca.a().select(1, i) - sgn * ref.a.select(1, i)) < 1e-7);
    REQUIRE(max_abs(cca.b().select(1, i) - sgn * ref.b.select(1, i)) < 1e-7);
  }
  // Variates: unit variance, uncorrelated, cross-covariance diag(ρ).
  auto [px, py] = cca.transform(x, y);
  const double n1 = 1999;
  REQUIRE(max_abs(px.t().mm(px) / n1 - torch::eye(3, torch::kDouble)) < 1e-9);
  REQUIRE(max_abs(py.t().mm(py) / n1 - torch::eye(3, torch::kDouble)) < 1e-9);
  REQUIRE(max_abs(px.t().mm(py) / n1 - torch::diag(cca.correlations())) < 1e-9);
  REQUIRE(max_abs(cca.mean_x() - x.mean(0)) < 1e-12);

  LinearCca top1;
  top1.fit(x.to(torch::kFloat), y.to(torch::kFloat), 1);
  REQUIRE(top1.k() == 1);
  REQUIRE(top1.correlations()[0].item<double>() == Approx(ref.rho[0].item<double>()).margin(1e-5));
  REQUIRE_THROWS_AS(cca.transform_x(randn(10, 5)), motion::ShapeError);
  REQUIRE_THROWS_AS(LinearCca().transform_x(x), motion::UsageError);
  // Regularised fit: correlations shrink.
  LinearCca reg;
  reg.fit(x, y, 0, 10.0);
  REQUIRE((reg.correlations() < cca.correlations()).all().item<bool>());
}

TEST_CASE("local CCA equals the per-window loop of eq. 3.7", "[cca]") {
  torch::manual_seed(12);
  for (auto [n, window, hop] : std::vector<std::tuple<int64_t, int64_t, int64_t>>{
           {1000, 300, 150}, {999, 300, 150}, {1234, 100, 37}, {300, 300, 150}}) {
    auto [x, y] = drifting_pair(n, 5, 3);
    LocalCcaOptions o;
    o.window = window;
    o.hop = hop;
    const auto got = local_cca(x, y, o);
    const auto [score, windows] = loop_local_cca(x, y, window, hop);
    INFO("n=" << n << " window=" << window << " hop=" << hop);
    REQUIRE(got.windows == windows);
    REQUIRE(got.score == Approx(score).margin(1e-9));
    REQUIRE(got.per_window.sizes() == torch::IntArrayRef({windows, 3}));
  }
  // Window starts 0, 150, ..., 750 for 1050 frames (full windows only); 1049 loses the last.
  REQUIRE(local_cca(randn(1050, 2), randn(1050, 2)).windows == 6);
  REQUIRE(local_cca(randn(1049, 2), randn(1049, 2)).windows == 5);
}

TEST_CASE("local CCA of a signal with itself is 1; of independent signals near 0", "[cca]") {
  torch::manual_seed(13);
  const Tensor x = randn(3000, 4);
  REQUIRE(local_cca(x, x).score == Approx(1.0).margin(1e-9));
  REQUIRE(local_cca(x, x.mm(randn(4, 4)) + 3.0).score == Approx(1.0).margin(1e-9));
  const auto indep = local_cca(x, randn(3000, 3));
  REQUIRE(std::abs(indep.score) < 0.1);
}

TEST_CASE("local CCA: constant window counts as 0, errors on bad input", "[cca]") {
  torch::manual_seed(14);
  Tensor x = randn(900, 1), y = randn(900, 1);
  y.add_(x);
  x.narrow(0, 0, 300).fill_(1.5);  // the first window of x is constant
  const auto r = local_cca(x, y);
  REQUIRE(r.windows == 5);
  REQUIRE(r.per_window[0][0].item<double>() == 0.0);
  REQUIRE(torch::isfinite(r.per_window).all().item<bool>());
  REQUIRE(r.score == Approx(r.per_window.sum().item<double>() / 5).margin(1e-12));

  REQUIRE_THROWS_AS(local_cca(randn(200, 2), randn(200, 2)), motion::ShapeError);
  REQUIRE_THROWS_AS(local_cca(randn(400, 2), randn(401, 2)), motion::ShapeError);
  LocalCcaOptions bad;
  bad.hop = 0;
  REQUIRE_THROWS_AS(local_cca(randn(400, 2), randn(400, 2), bad), motion::UsageError);
}

