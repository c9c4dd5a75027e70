// Spectral-flux onsets of hand-built signals: noise bursts at known times in near-silence are
// found once each, within the frame's reach; silence has none; bad input fails clearly.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/audio/onsets.h"
#include "libmotion/core/error.h"

using namespace motion::audio;

TEST_CASE("Onsets of noise bursts are found at the bursts", "[onsets]") {
  torch::manual_seed(2);
  const double sr = 16000;
  const std::vector<double> at{0.5, 1.3, 2.1, 2.6};
  auto x = torch::randn({static_cast<int64_t>(3 * sr)}, torch::kFloat64) * 1e-4;
  for (double t : at) {
    const auto s0 = static_cast<int64_t>(t * sr);
    x.slice(0, s0, s0 + 160) += torch::randn({160}, torch::kFloat64) * 0.3;  // 10 ms
  }
  OnsetOptions o;
  const auto r = spectral_flux_onsets(x, sr, o);
  CHECK(r.frame_rate == Approx(100.0));
  REQUIRE(r.times.size() == at.size());
  // The flux of frame n (centre (nH + W/2)/sr) sees the burst while it lies in the frame:
  // within W/2 + H of the burst.
  const double reach = (o.window_ms / 2 + o.hop_ms) / 1000;
  for (size_t i = 0; i < at.size(); ++i) CHECK(std::abs(r.times[i] - at[i]) <= reach);
  CHECK(r.flux.size(0) > 250);
}

TEST_CASE("Silence has no onsets; bad input is refused", "[onsets]") {
  CHECK(spectral_flux_onsets(torch::zeros({16000}), 16000).times.empty());
  CHECK_THROWS_AS(spectral_flux_onsets(torch::zeros({2, 100}), 16000), motion::ShapeError);
  CHECK_THROWS_AS(spectral_flux_onsets(torch::zeros({0}), 16000), motion::ShapeError);
  CHECK_THROWS_AS(spectral_flux_onsets(torch::zeros({100}), 0), motion::UsageError);
  OnsetOptions o;
  o.hop_ms = -1;
  CHECK_THROWS_AS(spectral_flux_onsets(torch::zeros({100}), 16000, o), motion::UsageError);
}
