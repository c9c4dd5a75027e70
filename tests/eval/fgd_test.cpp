// Fréchet distance against closed forms (diagonal, commuting and 2×2 covariances, singular
// ones included), chunking, diversity, and the learned feature space against the network's
// own layers.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/eval/fgd.h"
#include "libmotion/nn/postfilter.h"

using namespace motion::eval;

namespace {
GaussianStats gauss(const torch::Tensor& mean, const torch::Tensor& cov) {
  GaussianStats g;
  g.mean = mean.to(torch::kFloat64);
  g.cov = cov.to(torch::kFloat64);
  g.count = 100;
  return g;
}
torch::Tensor random_rotation(int64_t d) {
  auto q = std::get<0>(torch::linalg_qr(torch::randn({d, d}, torch::kFloat64)));
  return q;
}
}  // namespace

TEST_CASE("Fréchet distance of diagonal and commuting covariances: |Δμ|² + Σ(√a − √b)²", "[fgd]") {
  torch::manual_seed(3);
  const auto a = torch::tensor({4.0, 1.0, 0.25, 9.0, 0.0}, torch::kFloat64);  // one singular direction
  const auto b = torch::tensor({1.0, 1.0, 1.0, 0.0, 0.0}, torch::kFloat64);
  const auto ma = torch::tensor({1.0, 0.0, 2.0, 0.0, 0.0}, torch::kFloat64);
  const auto mb = torch::tensor({0.0, 0.0, 0.0, 3.0, 0.0}, torch::kFloat64);
  const double expected = (ma - mb).pow(2).sum().item<double>() + (a.sqrt() - b.sqrt()).pow(2).sum().item<double>();
  CHECK(frechet_distance(gauss(ma, torch::diag(a)), gauss(mb, torch::diag(b))) == Approx(expected).epsilon(1e-12));
  // The same Gaussians in a rotated basis: the covariances commute, the distance is unchanged.
  // (Zero eigenvalues come out of rounding size, ε, whose square roots √ε ≈ 1e-8 bound the
  // agreement near singular covariances.)
  const auto q = random_rotation(5);
  const auto ra = torch::matmul(torch::matmul(q, torch::diag(a)), q.t());
  const auto rb = torch::matmul(torch::matmul(q, torch::diag(b)), q.t());
  CHECK(frechet_distance(gauss(torch::matmul(q, ma), ra), gauss(torch::matmul(q, mb), rb)) ==
        Approx(expected).epsilon(1e-6));
  // Symmetric, and zero for identical Gaussians.
  CHECK(frechet_distance(gauss(mb, rb), gauss(ma, ra)) == Approx(expected).epsilon(1e-6));
  CHECK(frechet_distance(gauss(ma, ra), gauss(ma, ra)) == Approx(0.0).margin(1e-6));
}

TEST_CASE("Fréchet distance of 2×2 covariances: tr √(AB) = √(tr AB + 2√det AB)", "[fgd]") {
  const auto A = torch::tensor({{2.0, 0.6}, {0.6, 0.5}}, torch::kFloat64);
  const auto B = torch::tensor({{1.0, -0.3}, {-0.3, 3.0}}, torch::kFloat64);
  const auto AB = torch::matmul(A, B);
  const double tr_sqrt = std::sqrt(AB.trace().item<double>() + 2 * std::sqrt(torch::det(AB).item<double>()));
  const auto z = torch::zeros({2}, torch::kFloat64);
  const double expected = A.trace().item<double>() + B.trace().item<double>() - 2 * tr_sqrt;
  CHECK(frechet_distance(gauss(z, A), gauss(z, B)) == Approx(expected).epsilon(1e-12));
  // Rank-one A: det AB = 0, tr √(AB) = √(tr AB).
  const auto v = torch::tensor({{1.0}, {2.0}}, torch::kFloat64);
  const auto A1 = torch::matmul(v, v.t());
  const double e1 = A1.trace().item<double>() + B.trace().item<double>() -
                    2 * std::sqrt(torch::matmul(A1, B).trace().item<double>());
  CHECK(frechet_distance(gauss(z, A1), gauss(z, B)) == Approx(e1).epsilon(1e-6));
}

TEST_CASE("Gaussian statistics divide by N − 1; errors name the problem", "[fgd]") {
  const auto f = torch::tensor({{0.0, 1.0}, {2.0, 1.0}, {4.0, 4.0}}, torch::kFloat64);
  const auto g = gaussian_stats(f);
  CHECK(g.mean[0].item<double>() == Approx(2.0));
  CHECK(g.mean[1].item<double>() == Approx(2.0));
  // x: deviations −2, 0, 2 → 8/2 = 4; y: −1, −1, 2 → 6/2 = 3; xy: (2 + 0 + 4)/2 = 3.
  CHECK(g.cov[0][0].item<double>() == Approx(4.0));
  CHECK(g.cov[1][1].item<double>() == Approx(3.0));
  CHECK(g.cov[0][1].item<double>() == Approx(3.0));
  CHECK_THROWS_AS(gaussian_stats(f.slice(0, 0, 1)), motion::ShapeError);
  CHECK_THROWS_AS(frechet_distance(f, torch::zeros({3, 3}, torch::kFloat64)), motion::ShapeError);
  auto bad = f.clone();
  bad[1][1] = std::nan("");
  CHECK_THROWS_AS(gaussian_stats(bad), motion::ShapeError);
}

TEST_CASE("Chunks are whole, frame-major, every hop frames", "[fgd]") {
  const int64_t T = 23, D = 2;
  const auto x = torch::arange(T * D, torch::kFloat64).reshape({T, D});  // x[t][d] = 2t + d
  const auto c = motion_chunks(x, 5, 3);
  REQUIRE(c.size(0) == (T - 5) / 3 + 1);
  REQUIRE(c.size(1) == 10);
  for (int64_t i = 0; i < c.size(0); ++i)
    for (int64_t l = 0; l < 5; ++l)
      for (int64_t d = 0; d < D; ++d) CHECK(c[i][l * D + d].item<double>() == 2.0 * (3 * i + l) + d);
  CHECK(motion_chunks(x, 30, 15).size(0) == 0);
  CHECK_THROWS_AS(motion_chunks(x, 0, 1), motion::UsageError);
  CHECK_THROWS_AS(motion_chunks(x, 5, 0), motion::UsageError);
}

TEST_CASE("Diversity is the mean pairwise distance", "[fgd]") {
  // Points 0, 1, 3 on a line: distances 1, 3, 2.
  const auto p = torch::tensor({{0.0, 5.0}, {1.0, 5.0}, {3.0, 5.0}}, torch::kFloat64);
  CHECK(mean_pairwise_distance(p) == Approx(2.0).epsilon(1e-15));
  // Identical items: exactly 0 (no Gram-matrix cancellation).
  CHECK(mean_pairwise_distance(torch::full({4, 3}, 1e6, torch::kFloat64)) == 0.0);
  CHECK_THROWS_AS(mean_pairwise_distance(p.slice(0, 0, 1)), motion::ShapeError);
}

TEST_CASE("Learned features are the autoencoder's bottleneck of standardised chunks", "[fgd]") {
  torch::manual_seed(5);
  auto o = motion::nn::PostFilterOptions().window(6).hop(3).dim(2).hidden({16}).bottleneck(4);
  auto net = std::make_shared<motion::nn::PostFilterAeImpl>(o);
  net->to(torch::kFloat64);
  const auto x = torch::randn({40, 2}, torch::kFloat64) * 3 + 1;
  const motion::core::Normalizer norm(torch::tensor({1.0, -1.0}, torch::kFloat64), torch::tensor({2.0, 4.0}, torch::kFloat64));
  FgdExtractor fx(net->chunk_encoder(), norm);
  CHECK(fx.chunk_length() == 6);
  CHECK(fx.feature_dims() == 4);
  const auto f = fx.features(x, 3);
  REQUIRE(f.size(0) == (40 - 6) / 3 + 1);
  REQUIRE(f.size(1) == 4);
  // By hand: standardise, cut, run the encoder's two layers (tanh after each).
  const auto z = (x - torch::tensor({1.0, -1.0}, torch::kFloat64)) / torch::tensor({2.0, 4.0}, torch::kFloat64);
  auto& mlp = net->network();
  for (int64_t i = 0; i < f.size(0); ++i) {
    const auto chunk = z.slice(0, 3 * i, 3 * i + 6).reshape({1, 12});
    const auto h = torch::tanh(mlp->layer(0)(chunk));
    const auto code = torch::tanh(mlp->layer(1)(h));
    CHECK(torch::allclose(f[i], code[0], 1e-12, 1e-12));
  }
  // encode then the decoder half is the whole autoencoder.
  const auto w = z.slice(0, 0, 6).reshape({1, 12});
  CHECK(torch::allclose(mlp->forward_range(net->encode(w), 2, 4), net->forward(w), 1e-12, 1e-12));
  CHECK_THROWS_AS(fx.features(torch::zeros({40, 3}, torch::kFloat64), 3), motion::ShapeError);
  // An encoder returning the wrong code size is named, not trusted.
  auto bad = net->chunk_encoder();
  bad.codes = 5;
  CHECK_THROWS_AS(FgdExtractor(bad, norm).features(x, 3), motion::ShapeError);
  CHECK_THROWS_AS(FgdExtractor(motion::core::ChunkEncoder{}, norm), motion::UsageError);
}
