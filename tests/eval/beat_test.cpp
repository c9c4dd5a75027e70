// Beat alignment on hand-built signals whose answer is known: kinematic beats of motion that
// slows down at chosen frames, the score's closed form in both directions, and the end cases.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/eval/beat.h"

using namespace motion::eval;

namespace {
// One joint moving along x by 1 unit per frame, except by `slow` at the given frame steps;
// a second joint that never moves. Steps of 1 and 0.25 keep every position and difference exact
// in float64 (with 0.2, 11.2 − 10.2 < 1 would be a strict minimum of rounding size).
torch::Tensor slowing_motion(int64_t T, const std::vector<int64_t>& slow_steps, double slow = 0.25) {
  auto x = torch::zeros({T, 6}, torch::kFloat64);
  double pos = 0;
  for (int64_t t = 1; t < T; ++t) {
    const bool s = std::find(slow_steps.begin(), slow_steps.end(), t - 1) != slow_steps.end();
    pos += s ? slow : 1.0;
    x[t][0] = pos;
  }
  return x;
}
}  // namespace

TEST_CASE("Kinematic beats are the strict minima of the mean joint speed", "[beat]") {
  const double fps = 20;
  const auto x = slowing_motion(80, {10, 30, 55});
  BeatOptions o;
  const auto s = mean_joint_speed(x, fps, o);
  REQUIRE(s.size(0) == 79);
  CHECK(s[0].item<double>() == Approx(0.5 * fps));   // mean of 1 unit/frame and 0
  CHECK(s[10].item<double>() == Approx(0.125 * fps));
  const auto b = kinematic_beats(x, fps, o);
  REQUIRE(b.size() == 3);
  CHECK(b[0] == Approx(10.5 / fps));
  CHECK(b[1] == Approx(30.5 / fps));
  CHECK(b[2] == Approx(55.5 / fps));
  // Constant speed: no minimum (a plateau is not a strict minimum).
  CHECK(kinematic_beats(slowing_motion(40, {}), fps, o).empty());
  // Smoothing keeps well-separated minima where they are.
  o.smooth_seconds = 1.0 / fps;
  const auto bs = kinematic_beats(x, fps, o);
  for (double t : b)
    CHECK(std::any_of(bs.begin(), bs.end(), [&](double u) { return std::abs(u - t) < 1e-9; }));
  CHECK_THROWS_AS(kinematic_beats(torch::zeros({2, 3}, torch::kFloat64), fps, o), motion::ShapeError);
  CHECK_THROWS_AS(kinematic_beats(torch::zeros({10, 4}, torch::kFloat64), fps, o), motion::ShapeError);
}

TEST_CASE("Beat alignment: the closed form in both directions", "[beat]") {
  BeatOptions o;
  o.sigma = 0.1;
  const std::vector<double> m{1.0, 2.0, 3.5}, a{2.0, 1.05};
  const double g = 2 * 0.1 * 0.1;
  auto r = beat_alignment(m, a, o);
  REQUIRE(r.score);
  CHECK(*r.score == Approx((std::exp(-0.05 * 0.05 / g) + 1.0 + std::exp(-1.5 * 1.5 / g)) / 3).epsilon(1e-12));
  CHECK(r.motion_beats == 3);
  CHECK(r.onsets == 2);
  o.direction = BeatDirection::kPerOnset;
  r = beat_alignment(m, a, o);
  REQUIRE(r.score);
  CHECK(*r.score == Approx((1.0 + std::exp(-0.05 * 0.05 / g)) / 2).epsilon(1e-12));
}

TEST_CASE("Beat alignment of motion beats on the onsets is 1; shifted by δ it is exp(−δ²/2σ²)", "[beat]") {
  const double fps = 20;
  const auto x = slowing_motion(80, {10, 30, 55});
  BeatOptions o;
  o.sigma = 0.2;
  const std::vector<double> onsets{10.5 / fps, 30.5 / fps, 55.5 / fps};
  const auto beats = kinematic_beats(x, fps, o);
  CHECK(*beat_alignment(beats, onsets, o).score == Approx(1.0).epsilon(1e-12));
  const double d = 0.07;
  std::vector<double> shifted;
  for (double t : onsets) shifted.push_back(t + d);
  CHECK(*beat_alignment(beats, shifted, o).score == Approx(std::exp(-d * d / (2 * 0.04))).epsilon(1e-12));
}

TEST_CASE("Beat alignment end cases", "[beat]") {
  BeatOptions o;
  CHECK(*beat_alignment({1.0, 2.0}, {}, o).score == 0.0);
  CHECK_FALSE(beat_alignment({}, {1.0}, o).score.has_value());
  o.sigma = 0;
  CHECK_THROWS_AS(beat_alignment({1.0}, {1.0}, o), motion::UsageError);
}
