// YIN F0, voicing and smoothing on signals with known answers, and against SPTK's RAPT.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <fstream>

#include "libmotion/audio/io.h"
#include "libmotion/audio/prosody.h"
#include "libmotion/core/error.h"

using namespace motion;

namespace {

// A harmonic tone: f0 with 6 harmonics at 1/k amplitude, random phases.
torch::Tensor harmonic(double f0, double rate, double seconds, double amp = 0.3) {
  const int64_t n = static_cast<int64_t>(rate * seconds);
  torch::Tensor t = torch::arange(n, torch::kFloat64) / rate;
  torch::Tensor x = torch::zeros({n}, torch::kFloat64);
  for (int k = 1; k <= 6; ++k) {
    if (k * f0 >= rate / 2) break;
    x += (1.0 / k) * torch::sin(2 * M_PI * k * f0 * t + 0.7 * k);
  }
  return (amp * x / x.abs().max()).to(torch::kFloat32);
}

}  // namespace

TEST_CASE("YIN F0 of harmonic tones 80-400 Hz is within 2 %", "[audio][prosody]") {
  for (double rate : {16000.0, 44100.0}) {
    for (double f0 : {80.0, 97.0, 110.0, 150.0, 200.0, 233.0, 300.0, 355.0, 400.0}) {
      torch::Tensor x = harmonic(f0, rate, 0.5);
      torch::Tensor p = audio::yin(x, rate, 100);
      REQUIRE(p.size(0) == 50);
      // Inner frames (whole windows inside the tone).
      torch::Tensor inner = p.slice(0, 3, 47);
      INFO("f0 " << f0 << " at " << rate << " Hz");
      CHECK((inner.select(1, 0) > 0).all().item<bool>());
      const double worst = ((inner.select(1, 0) - f0).abs() / f0).max().item<double>();
      CHECK(worst < 0.02);
      CHECK(inner.select(1, 1).min().item<double>() > 0.8);
    }
  }
  // A pure sine too (no harmonics).
  torch::Tensor t = torch::arange(8000, torch::kFloat64) / 16000.0;
  torch::Tensor s = (0.5 * torch::sin(2 * M_PI * 123.0 * t)).to(torch::kFloat32);
  torch::Tensor p = audio::yin(s, 16000, 100).slice(0, 3, 47);
  CHECK(((p.select(1, 0) - 123.0).abs() / 123.0).max().item<double>() < 0.02);
}

TEST_CASE("silence and white noise are unvoiced", "[audio][prosody]") {
  torch::manual_seed(7);
  torch::Tensor silence = torch::zeros({16000});
  torch::Tensor p = audio::prosody(silence, 16000, 100);
  CHECK((p.select(1, 0) == 0).all().item<bool>());
  CHECK((p.select(1, 1) == 0).all().item<bool>());
  CHECK(p.select(1, 2).max().item<double>() == Approx(std::log(1e-10)));
  for (double level : {0.01, 0.1, 0.5}) {
    torch::Tensor noise = level * torch::randn({32000});
    torch::Tensor q = audio::yin(noise, 16000, 100);
    INFO("noise level " << level);
    CHECK((q.select(1, 0) == 0).all().item<bool>());
    CHECK(q.select(1, 1).max().item<double>() < 0.85);
  }
  // Very quiet tone: below silence_db -> unvoiced.
  torch::Tensor quiet = harmonic(150, 16000, 0.3, 1e-4);
  CHECK((audio::yin(quiet, 16000, 100).select(1, 0) == 0).all().item<bool>());
}

TEST_CASE("tone, silence, tone: voicing follows, smoothing is a 10-frame moving average",
          "[audio][prosody]") {
  torch::Tensor x = torch::cat({harmonic(200, 16000, 0.3), torch::zeros({4800}), harmonic(120, 16000, 0.3)});
  torch::Tensor raw = audio::yin(x, 16000, 100);
  REQUIRE(raw.size(0) == 90);
  CHECK(raw[15][0].item<double>() == Approx(200).epsilon(0.02));
  CHECK(raw[45][0].item<double>() == 0);
  CHECK(raw[75][0].item<double>() == Approx(120).epsilon(0.02));
  torch::Tensor sm = audio::smooth_prosody(raw, 10);
  // Closed form for voicing and energy: mean over [t-5, t+5).
  for (int64_t t : {0, 4, 27, 33, 60, 89}) {
    const int64_t lo = std::max<int64_t>(0, t - 5), hi = std::min<int64_t>(90, t + 5);
    CHECK(sm[t][1].item<double>() == Approx(raw.slice(0, lo, hi).select(1, 1).mean().item<double>()).margin(1e-5));
    CHECK(sm[t][2].item<double>() == Approx(raw.slice(0, lo, hi).select(1, 2).mean().item<double>()).margin(1e-4));
    // f0: mean over the voiced frames of the window; 0 stays 0.
    torch::Tensor w = raw.slice(0, lo, hi).select(1, 0);
    torch::Tensor v = w.masked_select(w > 0);
    const double want = raw[t][0].item<double>() > 0 ? v.mean().item<double>() : 0.0;
    CHECK(sm[t][0].item<double>() == Approx(want).margin(1e-3));
  }
  CHECK(torch::equal(audio::prosody(x, 16000, 100), sm));
}

TEST_CASE("F0 of espeak-ng speech agrees with SPTK's RAPT where both are voiced", "[audio][prosody]") {
  auto a = audio::read_audio(std::string(MOTION_TEST_FIXTURES_DIR) + "/audio/speech16k.wav");
  torch::Tensor ours = audio::yin(audio::channel(a, 0), a.sample_rate, 100).select(1, 0);
  std::ifstream in(std::string(MOTION_TEST_FIXTURES_DIR) + "/audio/speech16k.pitch_rapt_p160.f32", std::ios::binary);
  std::vector<char> bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
  torch::Tensor rapt = torch::from_blob(bytes.data(), {static_cast<int64_t>(bytes.size() / 4)}, torch::kFloat32).clone();
  const int64_t T = std::min(ours.size(0), rapt.size(0));
  ours = ours.slice(0, 0, T);
  rapt = rapt.slice(0, 0, T);
  torch::Tensor both = (ours > 0) & (rapt > 0);
  const int64_t nb = both.sum().item<int64_t>();
  const int64_t nv = (rapt > 0).sum().item<int64_t>();
  INFO("frames voiced in both: " << nb << " of RAPT's " << nv);
  REQUIRE(nb > nv / 2);
  // Median relative difference on jointly voiced frames below 3 %; voicing decisions agree on
  // most frames.
  torch::Tensor rel = ((ours.masked_select(both) - rapt.masked_select(both)).abs() / rapt.masked_select(both));
  CHECK(rel.median().item<double>() < 0.03);
  const double agree = ((ours > 0) == (rapt > 0)).to(torch::kFloat64).mean().item<double>();
  CHECK(agree > 0.8);
}

TEST_CASE("prosody config is strict", "[audio][prosody]") {
  auto n = core::ConfigNode::load_string("p:\n  f0_min: 70\n  smooth_frames: 5\n", "p.yaml");
  auto c = audio::ProsodyConfig::from_config(n.child("p"));
  CHECK(c.f0_min == 70);
  CHECK(c.smooth_frames == 5);
  CHECK_THROWS_AS(audio::ProsodyConfig::from_config(
                      core::ConfigNode::load_string("p:\n  f0min: 70\n").child("p")),
                  ConfigError);
  CHECK_THROWS_AS(audio::ProsodyConfig::from_config(
                      core::ConfigNode::load_string("p:\n  f0_min: 300\n  f0_max: 200\n").child("p")),
                  ConfigError);
}
