// Deep-CCA loss: values against an independent QR/SVD reference, gradients against central
// finite differences, and the traps of docs/cca.md (constant / duplicated columns, repeated and
// zero eigenvalues, extreme scales, small batches, ascending-order and element-wise-sqrt
// mistakes).
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <string>

#include "common/cca_reference.h"
#include "libmotion/core/error.h"
#include "libmotion/linalg/cca.h"
#include "libmotion/nn/cca_loss.h"

using motion::nn::cca_loss;
using motion::nn::CcaLossOptions;
using torch::Tensor;

namespace {

// Reference canonical correlations (no regulariser): tests/common/cca_reference.h.
Tensor qr_reference(const Tensor& x, const Tensor& y) { return motion::test::qr_canonical_correlations(x, y); }

Tensor randn(int64_t m, int64_t n, torch::Dtype dtype = torch::kDouble) {
  return torch::randn({m, n}, torch::TensorOptions().dtype(dtype));
}

double max_abs(const Tensor& t) { return t.abs().max().item<double>(); }

// Autograd gradients of the loss w.r.t. both views.
std::pair<Tensor, Tensor> grads(const Tensor& h1, const Tensor& h2, const CcaLossOptions& o) {
  Tensor a = h1.detach().clone().requires_grad_(true);
  Tensor b = h2.detach().clone().requires_grad_(true);
  Tensor loss = cca_loss(a, b, o);
  loss.backward();
  return {a.grad(), b.grad()};
}

// Central finite-difference gradient of the loss w.r.t. one view (double precision).
Tensor fd_grad(const Tensor& h1, const Tensor& h2, const CcaLossOptions& o, int view,
               double step) {
  torch::NoGradGuard ng;
  Tensor base = (view == 0 ? h1 : h2).clone();
  Tensor g = torch::zeros_like(base);
  auto acc = base.accessor<double, 2>();
  auto gacc = g.accessor<double, 2>();
  for (int64_t i = 0; i < base.size(0); ++i)
    for (int64_t j = 0; j < base.size(1); ++j) {
      const double v = acc[i][j];
      acc[i][j] = v + step;
      const double fp = view == 0 ? cca_loss(base, h2, o).item<double>()
                                  : cca_loss(h1, base, o).item<double>();
      acc[i][j] = v - step;
      const double fm = view == 0 ? cca_loss(base, h2, o).item<double>()
                                  : cca_loss(h1, base, o).item<double>();
      acc[i][j] = v;
      gacc[i][j] = (fp - fm) / (2 * step);
    }
  return g;
}

void require_finite(const Tensor& t) { REQUIRE(torch::isfinite(t).all().item<bool>()); }

// Correlated pair: y mixes x's first columns with noise, so correlations are spread out.
std::pair<Tensor, Tensor> correlated(int64_t m, int64_t o1, int64_t o2) {
  Tensor x = randn(m, o1);
  Tensor y = randn(m, o2);
  const int64_t s = std::min(o1, o2);
  y.narrow(1, 0, s).add_(x.narrow(1, 0, s).mm(randn(s, s)));
  return {x.mm(randn(o1, o1)), y};
}

}  // namespace

TEST_CASE("cca_loss with r = 0 equals minus the sum of QR/SVD canonical correlations",
          "[cca]") {
  torch::manual_seed(1);
  for (auto dims : {std::pair<int64_t, int64_t>{5, 3}, {3, 5}, {8, 8}, {30, 3}}) {
    auto [x, y] = correlated(200, dims.first, dims.second);
    const Tensor ref = qr_reference(x, y);
    CcaLossOptions o;
    o.r1 = o.r2 = 0;
    REQUIRE(cca_loss(x, y, o).item<double>() ==
            Approx(-ref.sum().item<double>()).margin(1e-8).epsilon(0));
    const auto d = motion::linalg::cca_decompose(x, y, 0, 0, 0);
    REQUIRE(d.correlations.size(0) == std::min(dims.first, dims.second));
    REQUIRE(max_abs(d.correlations - ref) < 1e-8);
    // Top-k sums the LARGEST k (the ascending-sort trap would pick the smallest).
    for (int64_t k = 1; k <= ref.size(0); ++k) {
      o.k = k;
      REQUIRE(cca_loss(x, y, o).item<double>() ==
              Approx(-ref.narrow(0, 0, k).sum().item<double>()).margin(1e-8).epsilon(0));
    }
  }
}

TEST_CASE("cca_loss is not the element-wise sqrt of TᵀT", "[cca]") {
  // Views whose T is far from diagonal: the nuclear norm of T differs from Σ sqrt((TᵀT)_ij).
  torch::manual_seed(2);
  auto [x, y] = correlated(500, 4, 4);
  CcaLossOptions o;
  o.r1 = o.r2 = 0;
  const double loss = cca_loss(x, y, o).item<double>();
  const Tensor cx = x - x.mean(0, true), cy = y - y.mean(0, true);
  const Tensor c11 = cx.t().mm(cx), c22 = cy.t().mm(cy), c12 = cx.t().mm(cy);
  // Whitening by Cholesky factors gives T up to orthogonal factors: same singular values.
  const Tensor l1 = torch::linalg_cholesky(c11), l2 = torch::linalg_cholesky(c22);
  const Tensor t = torch::linalg_solve_triangular(
      l1, torch::linalg_solve_triangular(l2, c12.t(), /*upper=*/false).t(), /*upper=*/false);
  const double nuclear = torch::linalg_svdvals(t).sum().item<double>();
  REQUIRE(loss == Approx(-nuclear).margin(1e-9));
  const double elementwise = t.t().mm(t).abs().sqrt().sum().item<double>();
  REQUIRE(std::abs(elementwise - nuclear) > 0.1);
}

TEST_CASE("cca_loss gradient equals central finite differences (double)", "[cca]") {
  torch::manual_seed(3);
  for (int64_t k : {0, 1, 2}) {
    for (double r : {0.0, 1e-4, 0.1}) {
      auto [x, y] = correlated(40, 4, 3);
      CcaLossOptions o;
      o.k = k;
      o.r1 = r;
      o.r2 = 2 * r;
      auto [g1, g2] = grads(x, y, o);
      const Tensor f1 = fd_grad(x, y, o, 0, 1e-6), f2 = fd_grad(x, y, o, 1, 1e-6);
      INFO("k=" << k << " r=" << r);
      REQUIRE(max_abs(g1 - f1) < 1e-7 * std::max(1.0, max_abs(f1)));
      REQUIRE(max_abs(g2 - f2) < 1e-7 * std::max(1.0, max_abs(f2)));
    }
  }
}

TEST_CASE("cca_loss returns the input dtype and is usable as a module", "[cca]") {
  torch::manual_seed(4);
  auto [x, y] = correlated(100, 6, 3);
  const Tensor xf = x.to(torch::kFloat).requires_grad_(true);
  const Tensor yf = y.to(torch::kFloat).requires_grad_(true);
  motion::nn::CcaLoss module(CcaLossOptions{2, 1e-3, 1e-3});
  const Tensor lf = module(xf, yf);
  REQUIRE(lf.scalar_type() == torch::kFloat);
  REQUIRE(lf.dim() == 0);
  lf.backward();
  REQUIRE(xf.grad().scalar_type() == torch::kFloat);
  const Tensor ld = cca_loss(xf.detach().to(torch::kDouble), yf.detach().to(torch::kDouble),
                             CcaLossOptions{2, 1e-3, 1e-3});
  REQUIRE(lf.item<double>() == Approx(ld.item<double>()).epsilon(1e-6));
  auto [g1, g2] = grads(xf.detach().to(torch::kDouble), yf.detach().to(torch::kDouble),
                        CcaLossOptions{2, 1e-3, 1e-3});
  REQUIRE(max_abs(xf.grad().to(torch::kDouble) - g1) < 1e-5 * max_abs(g1));
  REQUIRE(max_abs(yf.grad().to(torch::kDouble) - g2) < 1e-5 * max_abs(g2));
  // Only one view needing a gradient (e.g. motion targets as data).
  const Tensor xa = x.clone().requires_grad_(true);
  cca_loss(xa, y, CcaLossOptions{2, 1e-3, 1e-3}).backward();
  auto [h1, h2] = grads(x, y, CcaLossOptions{2, 1e-3, 1e-3});
  REQUIRE(max_abs(xa.grad() - h1) < 1e-12);
}

TEST_CASE("cca_loss is invariant to invertible linear maps of either view (r = 0)", "[cca]") {
  torch::manual_seed(5);
  auto [x, y] = correlated(300, 5, 4);
  CcaLossOptions o;
  o.r1 = o.r2 = 0;
  const double base = cca_loss(x, y, o).item<double>();
  const Tensor mx = randn(5, 5) + 3 * torch::eye(5, torch::kDouble);
  const Tensor my = randn(4, 4) + 3 * torch::eye(4, torch::kDouble);
  REQUIRE(cca_loss(x.mm(mx) + 7.0, y, o).item<double>() == Approx(base).margin(1e-9));
  REQUIRE(cca_loss(x, y.mm(my) - 2.0, o).item<double>() == Approx(base).margin(1e-9));
  REQUIRE(cca_loss(x.mm(mx), y.mm(my), o).item<double>() == Approx(base).margin(1e-9));
}

TEST_CASE("cca_loss recovers planted correlations", "[cca]") {
  torch::manual_seed(6);
  const int64_t m = 100000;
  const std::vector<double> rho{0.9, 0.6, 0.3};
  Tensor x = randn(m, 3), y = randn(m, 3);
  for (int i = 0; i < 3; ++i)
    y.select(1, i).mul_(std::sqrt(1 - rho[i] * rho[i])).add_(x.select(1, i), rho[i]);
  x = x.mm(randn(3, 3) + 2 * torch::eye(3, torch::kDouble));
  y = y.mm(randn(3, 3) + 2 * torch::eye(3, torch::kDouble));
  const auto d = motion::linalg::cca_decompose(x, y);
  for (int i = 0; i < 3; ++i) REQUIRE(d.correlations[i].item<double>() == Approx(rho[i]).margin(0.01));
  REQUIRE(cca_loss(x, y).item<double>() == Approx(-1.8).margin(0.03));
}

TEST_CASE("cca_loss stress: constant, duplicated, repeated, zero, scaled, small m", "[cca]") {
  torch::manual_seed(7);
  auto check = [](const Tensor& x, const Tensor& y, const CcaLossOptions& o) {
    const Tensor loss = cca_loss(x, y, o);
    require_finite(loss);
    auto [g1, g2] = grads(x, y, o);
    require_finite(g1);
    require_finite(g2);
    return loss.item<double>();
  };
  CcaLossOptions r0;
  r0.r1 = r0.r2 = 0;
  const CcaLossOptions rdef;

  SECTION("constant column") {
    auto [x, y] = correlated(64, 5, 3);
    Tensor xc = x.clone();
    xc.select(1, 2).fill_(0.1);
    for (const auto& o : {r0, rdef}) check(xc, y, o);
    // With r = 0 the constant column adds nothing: same as CCA without it.
    const Tensor x4 = torch::cat({xc.narrow(1, 0, 2), xc.narrow(1, 3, 2)}, 1);
    REQUIRE(check(xc, y, r0) == Approx(-qr_reference(x4, y).sum().item<double>()).margin(1e-8));
  }
  SECTION("duplicated columns") {
    auto [x, y] = correlated(64, 4, 3);
    const Tensor xd = torch::cat({x, x.narrow(1, 0, 2)}, 1);  // 6 columns, rank 4
    for (const auto& o : {r0, rdef}) check(xd, y, o);
    REQUIRE(check(xd, y, r0) == Approx(-qr_reference(x, y).sum().item<double>()).margin(1e-8));
  }
  SECTION("repeated eigenvalues: whitened views, identical views") {
    Tensor q = std::get<0>(torch::linalg_qr(randn(50, 4)));
    q = (q - q.mean(0, true));
    q = std::get<0>(torch::linalg_qr(q)) * 7.0;  // Σ11 = 49/(m−1)·I: one repeated eigenvalue
    for (const auto& o : {r0, rdef}) {
      const double l = check(q, q, o);  // all correlations equal (1 with r = 0)
      REQUIRE(l <= -3.99);
      check(q, q.narrow(1, 0, 2) * 3.0, o);
    }
  }
  SECTION("zero eigenvalues: an all-constant view") {
    const Tensor x = randn(40, 4);
    const Tensor y = torch::full({40, 3}, 2.5, torch::kDouble);
    for (const auto& o : {r0, rdef}) REQUIRE(check(x, y, o) == Approx(0).margin(1e-12));
    REQUIRE(check(torch::zeros({40, 4}, torch::kDouble), y, r0) == Approx(0).margin(1e-12));
  }
  SECTION("inputs scaled by 1e6 and 1e-6") {
    auto [x, y] = correlated(128, 6, 3);
    const double base = check(x, y, r0);
    for (double s : {1e6, 1e-6}) {
      REQUIRE(check(x * s, y, r0) == Approx(base).margin(1e-8));
      REQUIRE(check(x * s, y * s, r0) == Approx(base).margin(1e-8));
      check(x * s, y * s, rdef);
      check(x * s, y / s, rdef);
    }
    // float32 input of scale 1e6: still finite.
    const Tensor xf = (x * 1e6).to(torch::kFloat), yf = (y * 1e-6).to(torch::kFloat);
    require_finite(cca_loss(xf, yf));
  }
  SECTION("m barely above o1 + o2") {
    for (int64_t extra : {1, 2, 5}) {
      auto [x, y] = correlated(10 + 6 + extra, 10, 6);
      for (const auto& o : {r0, rdef}) {
        const double l = check(x, y, o);
        REQUIRE(l >= -6.0 - 1e-9);
        REQUIRE(l <= 0);
      }
    }
    // Between max(o1, o2) and o1 + o2 the spans meet: correlations of 1, still finite.
    auto [x, y] = correlated(12, 10, 6);
    REQUIRE(check(x, y, r0) < -1.0);
  }
}

TEST_CASE("cca_loss rejects bad shapes with the sizes in the message", "[cca]") {
  const Tensor x = randn(8, 10), y = randn(8, 3);
  try {
    cca_loss(x, y);
    FAIL("no error for m <= o1");
  } catch (const motion::ShapeError& e) {
    const std::string msg = e.what();
    REQUIRE(msg.find("8 rows") != std::string::npos);
    REQUIRE(msg.find("10") != std::string::npos);
    REQUIRE(msg.find("3 columns") != std::string::npos);
  }
  REQUIRE_THROWS_AS(cca_loss(randn(20, 3), randn(21, 3)), motion::ShapeError);
  REQUIRE_THROWS_AS(cca_loss(randn(20, 3), randn(20, 2), CcaLossOptions{3, 0, 0}),
                    motion::ShapeError);
  REQUIRE_THROWS_AS(cca_loss(randn(20, 3), randn(20, 2), CcaLossOptions{-1, 0, 0}),
                    motion::ShapeError);
  REQUIRE_THROWS_AS(cca_loss(randn(20, 3), randn(20, 2), CcaLossOptions{0, -1e-3, 0}),
                    motion::ShapeError);
  REQUIRE_THROWS_AS(cca_loss(torch::randn({20}), randn(20, 2)), motion::ShapeError);
  Tensor bad = randn(20, 3);
  bad[4][1] = std::nan("");
  REQUIRE_THROWS_AS(cca_loss(bad, randn(20, 2)), motion::ShapeError);
}

TEST_CASE("cca_loss on views wider than 128 columns (Cholesky whitening) equals the eigh expression",
          "[cca]") {
  // The regularised loss written out with LibTorch's eigh (and its autograd) as the reference:
  // −Σ svd(Σ11^{-1/2}·Σ12·Σ22^{-1/2}) with Σii = CᵢᵀCᵢ/(m−1) + rᵢ·I.
  torch::manual_seed(21);
  auto inv_sqrt = [](const Tensor& s) {
    Tensor e, v;
    std::tie(e, v) = torch::linalg_eigh(s);
    return (v * e.rsqrt()).mm(v.t());
  };
  auto reference = [&](const Tensor& h1, const Tensor& h2, double r1, double r2) {
    const Tensor c1 = h1 - h1.mean(0, true), c2 = h2 - h2.mean(0, true);
    const double m = static_cast<double>(h1.size(0));
    const Tensor s11 = c1.t().mm(c1) / (m - 1) + r1 * torch::eye(h1.size(1), h1.options());
    const Tensor s22 = c2.t().mm(c2) / (m - 1) + r2 * torch::eye(h2.size(1), h2.options());
    const Tensor s12 = c1.t().mm(c2) / (m - 1);
    return -torch::linalg_svdvals(inv_sqrt(s11).mm(s12).mm(inv_sqrt(s22))).sum();
  };
  for (auto shape : {std::pair<int64_t, int64_t>{6, 300}, {200, 9}, {150, 180}}) {
    INFO("views of " << shape.first << " and " << shape.second << " columns");
    auto [x, y] = correlated(900, shape.first, shape.second);
    CcaLossOptions o;
    o.r1 = 1e-3;
    o.r2 = 2e-3;
    const double want = reference(x, y, o.r1, o.r2).item<double>();
    const double got = cca_loss(x, y, o).item<double>();
    CHECK(got == Approx(want).epsilon(1e-10));
    auto [g1, g2] = grads(x, y, o);
    Tensor a = x.clone().requires_grad_(true), b = y.clone().requires_grad_(true);
    reference(a, b, o.r1, o.r2).backward();
    INFO("gradient differences " << max_abs(g1 - a.grad()) << ", " << max_abs(g2 - b.grad()));
    CHECK(max_abs(g1 - a.grad()) <= 1e-8 * max_abs(a.grad()));
    CHECK(max_abs(g2 - b.grad()) <= 1e-8 * max_abs(b.grad()));
  }
}
