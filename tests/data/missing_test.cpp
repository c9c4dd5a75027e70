#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/data/missing.h"

using namespace motion::data;

namespace {
const double kNan = std::nan("");
}

TEST_CASE("gap filling: rotations slerped, long and edge gaps masked, counts", "[missing]") {
  // Rotation about z growing 0.1 rad per frame; frames 3..5 lost (short), 10..17 lost (long),
  // frame 0 lost (edge).
  const int64_t T = 20;
  auto x = torch::zeros({T, 3}, torch::kFloat64);
  for (int64_t t = 0; t < T; ++t) x[t][2] = 0.1 * double(t);
  auto y = x.clone();
  for (int64_t t : {0, 3, 4, 5}) y[t][0] = kNan;
  for (int64_t t = 10; t < 18; ++t) y[t].fill_(kNan);
  GapConfig cfg;
  cfg.max_gap_frames = 3;
  auto r = fill_gaps(y, GapInterpolation::kRotvec, cfg);
  // Slerp about one axis is linear in the angle: the lost frames come back exactly.
  CHECK(torch::allclose(r.data.slice(0, 3, 6), x.slice(0, 3, 6), 0, 1e-12));
  CHECK(r.valid.sum().item<int64_t>() == T - 1 - 8);
  CHECK_FALSE(r.valid[0].item<bool>());
  CHECK_FALSE(r.valid[10].item<bool>());
  CHECK(r.valid[18].item<bool>());
  CHECK_FALSE(torch::isnan(r.data).any().item<bool>());
  CHECK(r.data[12].abs().sum().item<double>() == 0);
  CHECK(r.stats.gaps == 3);
  CHECK(r.stats.missing_frames == 12);
  CHECK(r.stats.filled_gaps == 1);
  CHECK(r.stats.filled_frames == 3);
  CHECK(r.stats.masked_gaps == 2);
  CHECK(r.stats.masked_frames == 9);
  CHECK(r.stats.missing_ratio() == Approx(12.0 / 20.0));
}

TEST_CASE("gap filling: slerp across axes stays on the geodesic", "[missing]") {
  // Endpoints: 0.8 rad about x and 1.2 rad about y; 4 lost frames between (u = k/5).
  auto y = torch::full({6, 3}, kNan, torch::kFloat64);
  y[0] = torch::tensor({0.8, 0.0, 0.0}, torch::kFloat64);
  y[5] = torch::tensor({0.0, 1.2, 0.0}, torch::kFloat64);
  auto r = fill_gaps(y, GapInterpolation::kRotvec, {});
  // Closed form: with q0, q1 unit quaternions and Omega = acos(q0.q1), the slerp at u is
  // (sin((1-u)Omega) q0 + sin(u Omega) q1) / sin(Omega); its rotation vector is 2 acos(w) * v/|v|.
  const double c0 = std::cos(0.4), s0 = std::sin(0.4), c1 = std::cos(0.6), s1 = std::sin(0.6);
  const double dot = c0 * c1;
  const double om = std::acos(dot);
  for (int k = 1; k < 5; ++k) {
    const double u = k / 5.0;
    const double a = std::sin((1 - u) * om) / std::sin(om), b = std::sin(u * om) / std::sin(om);
    const double w = a * c0 + b * c1, qx = a * s0, qy = b * s1;
    const double n = std::sqrt(qx * qx + qy * qy), ang = 2 * std::atan2(n, w);
    CHECK(r.data[k][0].item<double>() == Approx(ang * qx / n).margin(1e-12));
    CHECK(r.data[k][1].item<double>() == Approx(ang * qy / n).margin(1e-12));
    CHECK(std::abs(r.data[k][2].item<double>()) < 1e-12);
  }
  CHECK(r.stats.filled_frames == 4);
  // Linear mode interpolates positions per column.
  auto p = torch::tensor({{0.0, 10.0}, {kNan, kNan}, {4.0, 30.0}}, torch::kFloat64);
  auto lin = fill_gaps(p, GapInterpolation::kLinear, {});
  CHECK(lin.data[1][0].item<double>() == Approx(2.0));
  CHECK(lin.data[1][1].item<double>() == Approx(20.0));
  CHECK_THROWS_AS(fill_gaps(torch::zeros({4, 4}), GapInterpolation::kRotvec, {}), motion::ShapeError);
  GapConfig none;
  none.max_gap_frames = 0;
  CHECK(fill_gaps(p, GapInterpolation::kLinear, none).stats.masked_frames == 1);
}
