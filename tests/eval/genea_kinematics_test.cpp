// GENEA 2020's kinematic conventions on motion with known speeds and accelerations: the speed
// histogram in units per frame on numpy.arange edges (values past the range not counted), the
// Hellinger distance of known histograms, and per-joint acceleration of quadratic motion.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/eval/kinematics.h"

using namespace motion::eval;

namespace {
// One joint along x whose displacement per frame is steps[t % steps.size()].
torch::Tensor stepping(int64_t T, const std::vector<double>& steps) {
  auto x = torch::zeros({T, 3}, torch::kFloat64);
  double p = 0;
  for (int64_t t = 1; t < T; ++t) {
    p += steps[static_cast<size_t>((t - 1) % static_cast<int64_t>(steps.size()))];
    x[t][0] = p;
  }
  return x;
}
}  // namespace

TEST_CASE("numpy.arange edges", "[kinematics][genea]") {
  const auto e = numpy_arange(0, 1.05, 0.05);
  CHECK(e.size() == static_cast<size_t>(std::ceil(1.05 / 0.05)));
  CHECK(e[3] == 3 * 0.05);
  CHECK(numpy_arange(0, 1, 0.25) == std::vector<double>{0, 0.25, 0.5, 0.75});
}

TEST_CASE("GENEA speed histogram and Hellinger distance on known speeds", "[kinematics][genea]") {
  GeneaKinematicsOptions o;  // bins of 0.05 units per frame up to 1, at 20 fps
  // 0.125 per frame → bin [0.10, 0.15); 0.375 → [0.35, 0.40); 2.0 → past the range.
  const auto a = stepping(101, {0.125});
  const auto b = stepping(101, {0.375});
  auto g = genea_kinematics(a, b, o);
  CHECK(g.speed_counts_ref[2] == 100);
  CHECK(g.speed_counts_pred[7] == 100);
  CHECK(g.hellinger_speed == Approx(1.0));
  CHECK(genea_kinematics(a, a, o).hellinger_speed == Approx(0.0).margin(1e-12));
  // Half the frames at 0.125 and half at 0.375 against all at 0.125: BC = √½.
  const auto mixed = stepping(101, {0.125, 0.375});
  g = genea_kinematics(mixed, a, o);
  CHECK(g.hellinger_speed == Approx(std::sqrt(1 - std::sqrt(0.5))).epsilon(1e-12));
  // Speeds past the last edge are not counted, the rest is normalised by its own count.
  const auto fast = stepping(101, {0.125, 2.0});
  g = genea_kinematics(fast, a, o);
  CHECK(g.speed_beyond_ref == 50);
  CHECK(g.speed_counts_ref[2] == 50);
  CHECK(g.hellinger_speed == Approx(0.0).margin(1e-12));
  CHECK_THROWS_AS(genea_kinematics(stepping(50, {2.0}), a, o), motion::ShapeError);
  o.bin_width = 0;
  CHECK_THROWS_AS(genea_kinematics(a, a, o), motion::UsageError);
}

TEST_CASE("GENEA average acceleration and jerk per joint", "[kinematics][genea]") {
  // Joint 0: x = c·t² (acceleration 2c per frame², jerk 0); joint 1: y = t³ (jerk 6 per frame³).
  const int64_t T = 50;
  const double c = 0.25, fps = 20;  // c·t² exact in binary: jerk exactly 0
  auto x = torch::zeros({T, 6}, torch::kFloat64);
  for (int64_t t = 0; t < T; ++t) {
    x[t][0] = c * t * t;
    x[t][4] = static_cast<double>(t * t * t);
  }
  GeneaKinematicsOptions o;
  o.fps = fps;
  o.range = 1e6;
  o.bin_width = 1e4;
  const auto g = genea_kinematics(x, x, o);
  CHECK(g.acceleration_ref[0] == Approx(2 * c * fps * fps));
  CHECK(g.jerk_ref[0] == Approx(0.0).margin(1e-9));
  CHECK(g.jerk_ref[1] == Approx(6 * fps * fps * fps));
  // Acceleration of t³: 6t + 6 per frame², mean over t = 0..T−3.
  CHECK(g.acceleration_ref[1] == Approx((6.0 * (T - 3) / 2 + 6) * fps * fps));
  CHECK(g.mean_jerk_ref == Approx(3 * fps * fps * fps));
}
