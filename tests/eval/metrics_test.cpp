// NMSE, MSE, position error, kinematics of known polynomials, histograms, Hellinger distance
// and symmetric KL, against closed forms.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/eval/divergence.h"
#include "libmotion/eval/kinematics.h"
#include "libmotion/eval/metrics.h"

using namespace motion::eval;

TEST_CASE("NMSE of a still prediction is 1; of the reference 0", "[metrics]") {
  torch::manual_seed(1);
  auto ref = torch::randn({2000, 3}, torch::kFloat64) * torch::tensor({1.0, 5.0, 0.1}, torch::kFloat64) + 2;
  auto still = ref.mean(0, true).expand_as(ref);
  auto r = nmse(ref, still);
  CHECK(r.nmse == Approx(1.0).epsilon(1e-12));
  for (double v : r.per_dim) CHECK(v == Approx(1.0).epsilon(1e-12));
  CHECK(nmse(ref, ref).nmse == 0.0);
  // Zero prediction of a zero-mean signal: ≈ 1 (1 + mean²/var).
  auto z = torch::randn({5000, 2}, torch::kFloat64);
  auto rz = nmse(z, torch::zeros_like(z));
  auto mean = z.mean(0), var = z.var(0, false);
  CHECK(rz.nmse == Approx((1 + mean.pow(2) / var).mean().item<double>()).epsilon(1e-12));
  CHECK(rz.nmse == Approx(1.0).margin(0.01));
  // Closed form on a tiny case: ref column [0, 2] (var 1), pred [1, 1] → MSE 1 → NMSE 1;
  // pred [0, 0] → MSE 2 → NMSE 2.
  auto tiny = torch::tensor({0.0, 2.0}, torch::kFloat64);
  CHECK(nmse(tiny, torch::tensor({0.0, 0.0}, torch::kFloat64)).nmse == Approx(2.0));
}

TEST_CASE("NMSE refuses mismatched shapes; constant reference dimensions are left out", "[metrics]") {
  CHECK_THROWS_AS(nmse(torch::randn({10, 3}), torch::randn({11, 3})), motion::ShapeError);
  CHECK_THROWS_WITH(nmse(torch::randn({10, 3}), torch::randn({11, 3})), Catch::Contains("[11, 3]"));
  auto c = torch::randn({10, 2});
  c.select(1, 1).fill_(3);
  auto p = c.clone();
  p.select(1, 0).fill_(c.select(1, 0).mean().item<double>());
  p.select(1, 1).fill_(0);
  auto r = nmse(c, p);
  CHECK(r.constant_dims == std::vector<int64_t>{1});
  CHECK(std::isnan(r.per_dim[1]));
  CHECK(r.nmse == Approx(1.0));
  CHECK(r.mse[1] == Approx(9.0));
  CHECK_THROWS_AS(nmse(torch::ones({10, 2}), torch::ones({10, 2})), motion::ShapeError);
}

TEST_CASE("MSE and position error", "[metrics]") {
  auto ref = torch::zeros({2, 6}, torch::kFloat64);
  auto pred = torch::zeros({2, 6}, torch::kFloat64);
  pred[0][0] = 3; pred[0][1] = 4;   // joint 0, frame 0: distance 5
  pred[1][5] = -2;                  // joint 1, frame 1: distance 2
  CHECK(mse(ref, pred) == Approx((9.0 + 16 + 4) / 12));
  auto e = position_error(ref, pred, 3);
  CHECK(e.mae == Approx(9.0 / 12));
  CHECK(e.mean_distance == Approx(7.0 / 4));
  REQUIRE(e.per_joint.size() == 2);
  CHECK(e.per_joint[0] == Approx(2.5));
  CHECK(e.per_joint[1] == Approx(1.0));
  CHECK_THROWS_AS(position_error(torch::zeros({2, 5}), torch::zeros({2, 5}), 3), motion::ShapeError);
}

TEST_CASE("Kinematics of known polynomials", "[kinematics]") {
  const double fps = 20;
  auto t = torch::arange(40, torch::kFloat64) / fps;  // seconds
  // Column 0: x = 3t (v = 3, a = 0, j = 0); column 1: x = 2t² (a = 4); column 2: x = t³/6 … (j = 1·5).
  auto x = torch::stack({3 * t, 2 * t.pow(2), 5 * t.pow(3) / 6}, 1);
  auto v = finite_difference(x, 1, fps);
  auto a = finite_difference(x, 2, fps);
  auto j = finite_difference(x, 3, fps);
  CHECK(torch::allclose(v.select(1, 0), torch::full({39}, 3.0, torch::kFloat64), 0, 1e-9));
  // Forward difference of 2t²: 2(2t h + h²)/h = 4t + 2h.
  auto tv = t.slice(0, 0, 39);
  CHECK(torch::allclose(v.select(1, 1), 4 * tv + 2 / fps, 0, 1e-9));
  CHECK(torch::allclose(a.select(1, 1), torch::full({38}, 4.0, torch::kFloat64), 0, 1e-7));
  CHECK(torch::allclose(a.select(1, 0), torch::zeros({38}, torch::kFloat64), 0, 1e-7));
  CHECK(torch::allclose(j.select(1, 2), torch::full({37}, 5.0, torch::kFloat64), 0, 1e-4));
  CHECK(torch::allclose(j.select(1, 1), torch::zeros({37}, torch::kFloat64), 0, 1e-4));

  // One 3-D joint moving along (3, 4, 0)·t: speed 5 everywhere, acceleration 0.
  auto joint = torch::stack({3 * t, 4 * t, torch::zeros_like(t)}, 1);
  KinematicsOptions o;
  o.fps = fps;
  o.joint_dims = 3;
  auto k = kinematics(joint, o);
  CHECK(k.velocity.mean == Approx(5.0));
  CHECK(k.velocity.per_joint.size() == 1);
  CHECK(k.acceleration.mean == Approx(0.0).margin(1e-9));
  CHECK(k.jerk.mean == Approx(0.0).margin(1e-6));
  CHECK_THROWS_AS(kinematics(joint.slice(0, 0, 3), o), motion::ShapeError);
}

TEST_CASE("Histograms and the Hellinger distance", "[kinematics]") {
  auto h = histogram(torch::tensor({0.0, 0.1, 0.5, 1.0}), 0, 1, 2);
  REQUIRE(h.p.size() == 2);
  CHECK(h.p[0] == Approx(0.5));
  CHECK(h.p[1] == Approx(0.5));  // 0.5 and the right edge 1.0 fall in the last bin
  CHECK(hellinger({0.5, 0.5}, {0.5, 0.5}) == Approx(0.0).margin(1e-8));
  CHECK(hellinger({1, 0}, {0, 1}) == Approx(1.0));
  // H² = 1 − Σ sqrt(p q) = 1 − (sqrt(0.25·0.5) + sqrt(0.75·0.5)).
  CHECK(hellinger({0.25, 0.75}, {0.5, 0.5}) ==
        Approx(std::sqrt(1 - std::sqrt(0.125) - std::sqrt(0.375))));
  // Identical streams: distance 0; a stream against its double-speed copy: > 0.
  torch::manual_seed(2);
  auto x = torch::randn({300, 6}, torch::kFloat64).cumsum(0);
  KinematicsOptions o;
  o.joint_dims = 3;
  auto same = compare_kinematics(x, x, o);
  CHECK(same.hellinger_speed == Approx(0.0).margin(1e-7));
  auto fast = compare_kinematics(x, 2 * x, o);
  CHECK(fast.hellinger_speed > 0.2);
  CHECK(fast.pred.velocity.mean == Approx(2 * fast.ref.velocity.mean));
}

TEST_CASE("Kinematics and histograms per joint agree with tensor ops", "[kinematics]") {
  // Reference path: torch::diff and torch's norm over each joint's columns; per-joint
  // histograms through histogram() on one joint at a time; the pooled one by torch::histc.
  torch::manual_seed(6);
  const double fps = 25;
  auto ref = torch::randn({400, 9}, torch::kFloat64).cumsum(0);
  auto pred = ref.clone();
  pred.slice(1, 3, 9) = torch::randn({400, 6}, torch::kFloat64).cumsum(0) * 1.5;  // joints 1, 2 differ
  KinematicsOptions o;
  o.fps = fps;
  o.joint_dims = 3;
  o.bins = 20;
  auto c = compare_kinematics(ref, pred, o);
  for (int64_t order = 1; order <= 3; ++order) {
    auto mag = (torch::diff(ref, order, 0) * std::pow(fps, order)).reshape({400 - order, 3, 3}).norm(2, 2);
    const auto& s = order == 1 ? c.ref.velocity : order == 2 ? c.ref.acceleration : c.ref.jerk;
    CHECK(torch::allclose(s.magnitude, mag, 1e-12, 0));
    CHECK(s.mean == Approx(mag.mean().item<double>()).epsilon(1e-12));
    CHECK(s.max == mag.max().item<double>());
    for (int64_t j = 0; j < 3; ++j) {
      CHECK(s.per_joint[j] == Approx(mag.select(1, j).mean().item<double>()).epsilon(1e-12));
      CHECK(s.per_joint_max[j] == mag.select(1, j).max().item<double>());
    }
  }
  REQUIRE(c.hellinger_speed_per_joint.size() == 3);
  CHECK(c.hellinger_speed_per_joint[0] == Approx(0.0).margin(1e-7));
  for (int64_t j = 0; j < 3; ++j) {
    auto a = c.ref.velocity.magnitude.select(1, j), b = c.pred.velocity.magnitude.select(1, j);
    const double hi = std::max(a.max().item<double>(), b.max().item<double>());
    const double h = hellinger(histogram(a, 0, hi, 20).p, histogram(b, 0, hi, 20).p);
    CHECK(c.hellinger_speed_per_joint[j] == Approx(h).margin(1e-12));
    if (j > 0) CHECK(h > 0.1);
  }
  // Pooled speed histogram against numpy-style counting of all magnitudes.
  const double hi = std::max(c.ref.velocity.max, c.pred.velocity.max);
  auto counts = torch::histc(c.ref.velocity.magnitude, 20, 0, hi);
  CHECK(torch::allclose(torch::tensor(c.speed_ref.p, torch::kFloat64), counts / counts.sum(), 0, 1e-12));
}

TEST_CASE("Symmetric KL: identical sets 0, closed form on two bins, symmetric", "[divergence]") {
  torch::manual_seed(4);
  auto p = torch::randn({500, 4}, torch::kFloat64);
  CHECK(symmetric_kl(p, p).mean == 0.0);
  auto q = torch::randn({700, 4}, torch::kFloat64) + 1.5;
  CHECK(symmetric_kl(p, q).mean == Approx(symmetric_kl(q, p).mean).epsilon(1e-12));
  CHECK(symmetric_kl(p, q).mean > 0.5);
  // Two bins over [0, 1], α = 0.5: P = {0,0,0,1} → (3.5/5, 1.5/5); Q = {1,1} → (0.5/3, 2.5/3).
  SymmetricKlOptions o;
  o.bins = 2;
  auto a = torch::tensor({0.0, 0.0, 0.0, 1.0}, torch::kFloat64).unsqueeze(1);
  auto b = torch::tensor({1.0, 1.0}, torch::kFloat64).unsqueeze(1);
  const double p0 = 0.7, p1 = 0.3, q0 = 0.5 / 3, q1 = 2.5 / 3;
  const double expected = (p0 - q0) * std::log(p0 / q0) + (p1 - q1) * std::log(p1 / q1);
  CHECK(symmetric_kl(a, b, o).mean == Approx(expected));
  CHECK(mean_symmetric_kl({a, b, a}, o) == Approx(2 * expected / 3));
  CHECK_THROWS_AS(symmetric_kl(p, torch::randn({5, 3})), motion::ShapeError);
}
