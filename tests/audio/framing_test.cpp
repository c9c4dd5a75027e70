// The frame-count rule, frame placement and libsoxr resampling.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "libmotion/audio/features.h"
#include "libmotion/audio/framing.h"
#include "libmotion/audio/resample.h"
#include "libmotion/core/error.h"

using namespace motion;

TEST_CASE("frame count equals the motion frame count over the same duration", "[audio][framing]") {
  // Motion of T frames at fps lasts T / fps seconds; audio of that duration at any rate must
  // give T frames again.
  for (double rate : {4000.0, 8000.0, 16000.0, 22050.0, 44100.0, 48000.0, 11025.0}) {
    for (double fps : {100.0, 20.0, 60.0, 120.0, 25.0, 29.97}) {
      for (int64_t T : {0, 1, 2, 7, 99, 100, 101, 1234, 30000, 360000}) {
        // The exact sample count of T/fps seconds may be fractional; a recording holds the
        // rounded count (up to half a sample short or long).
        const double exact = double(T) * rate / fps;
        const int64_t n_up = static_cast<int64_t>(std::ceil(exact - 1e-9));
        INFO("rate " << rate << " fps " << fps << " T " << T);
        CHECK(audio::frame_count(n_up, rate, fps) == T);
        // One sample less than the exact duration is less than T frames' worth (when T > 0 and
        // the count is exact).
        if (T > 0 && std::abs(exact - std::round(exact)) < 1e-9)
          CHECK(audio::frame_count(n_up - 1, rate, fps) == T - 1);
      }
    }
  }
  // Worked examples from docs/audio.md.
  CHECK(audio::frame_count(44100 * 3, 44100, 100) == 300);
  CHECK(audio::frame_count(44100 * 3 - 1, 44100, 100) == 299);
  CHECK(audio::frame_count(68545, 48000, 100) == 142);  // Front_Center.wav: 1.428 s
  CHECK(audio::frame_count(95253, 16000, 20) == 119);
  CHECK_THROWS_AS(audio::frame_count(10, 0, 100), ShapeError);
  CHECK_THROWS_AS(audio::frame_count(-1, 16000, 100), ShapeError);
}

TEST_CASE("frame t is centred on sample round(t * rate / fps), zero-padded", "[audio][framing]") {
  torch::Tensor x = torch::arange(1, 1001, torch::kFloat64);  // x[i] = i + 1
  // 4 kHz, 100 fps, 100-sample windows: frame t covers [40 t - 50, 40 t + 50).
  torch::Tensor f = audio::frame_signal(x, 4000, 100, 100);
  REQUIRE(f.size(0) == 25);
  REQUIRE(f.size(1) == 100);
  for (int64_t t : {0, 1, 12, 24}) {
    for (int64_t j : {0, 49, 50, 99}) {
      const int64_t i = 40 * t - 50 + j;
      const double want = (i >= 0 && i < 1000) ? double(i + 1) : 0.0;
      CHECK(f[t][j].item<double>() == want);
    }
  }
  // Odd window: centre is the middle sample.
  torch::Tensor g = audio::frame_signal(x, 4000, 100, 5, 3, 2);
  CHECK(g[0][2].item<double>() == 121.0);  // sample 120
  CHECK(g[1][2].item<double>() == 161.0);
  // Non-integer hop (44.1 kHz at 60 fps: 735 samples) and (16 kHz at 60 fps: 266.67).
  torch::Tensor h = audio::frame_signal(x, 16000, 60, 3, 0, -1);
  REQUIRE(h.size(0) == audio::frame_count(1000, 16000, 60));
  for (int64_t t = 0; t < h.size(0); ++t) {
    const int64_t c = std::llround(t * 16000.0 / 60.0);
    CHECK(h[t][1].item<double>() == (c < 1000 ? double(c + 1) : 0.0));
  }
  // Chunked extraction equals the whole.
  torch::Tensor all = audio::frame_signal(x, 4000, 100, 100);
  CHECK(torch::equal(audio::frame_signal(x, 4000, 100, 100, 10, 5), all.slice(0, 10, 15)));
}

TEST_CASE("every feature kind yields the same frame count", "[audio][framing]") {
  torch::manual_seed(1);
  for (double rate : {44100.0, 16000.0, 22050.0}) {
    for (double fps : {100.0, 20.0}) {
      torch::Tensor x = 0.1 * torch::randn({static_cast<int64_t>(rate * 0.73)});
      const int64_t T = audio::frame_count(x.size(0), rate, fps);
      for (auto k : {audio::FeatureKind::kWave, audio::FeatureKind::kMfcc, audio::FeatureKind::kFbank,
                     audio::FeatureKind::kProsody}) {
        audio::FeatureConfig c;
        c.kind = k;
        c.fps = fps;
        torch::Tensor f = audio::compute_features(c, x, rate);
        INFO(audio::to_string(k) << " rate " << rate << " fps " << fps);
        CHECK(f.size(0) == T);
        CHECK(f.size(1) == c.dims(rate));
        CHECK(torch::isfinite(f).all().item<bool>());
      }
    }
  }
}

TEST_CASE("waveform vectors: chapter 3 and chapter 5 sizes", "[audio][wave]") {
  // A 97 Hz tone at 44.1 kHz: at 4 kHz it is sin(2π·97·j/4000) whatever the resampler (97 Hz
  // is far inside its pass band), so the frames have a closed form. A one-sample shift of
  // the framing would move them by up to 0.5·2π·97/4000 ≈ 0.076.
  const double f0 = 97;
  torch::Tensor x = 0.5 * torch::sin(2 * M_PI * f0 * torch::arange(44100 * 2, torch::kFloat64) / 44100.0);
  x = x.to(torch::kFloat32);
  auto tone_4k = [&](int64_t first, int64_t n) {
    return 0.5 * torch::sin(2 * M_PI * f0 * torch::arange(first, first + n, torch::kFloat64) / 4000.0);
  };
  audio::WaveConfig ch3;  // 4 kHz, 25 ms
  torch::Tensor a = audio::wave_features(x, 44100, 100, ch3);
  CHECK(a.size(0) == 200);
  CHECK(a.size(1) == 100);
  audio::WaveConfig ch5;
  ch5.window_ms = 125;
  torch::Tensor b = audio::wave_features(x, 44100, 20, ch5);
  CHECK(b.size(0) == 40);
  CHECK(b.size(1) == 500);
  // Row t holds the 4 kHz samples [t·hop − W/2, t·hop + W/2): hop 40, W 100 (ch. 3) and
  // hop 200, W 500 (ch. 5).
  for (int64_t t : {10, 57, 180}) {
    INFO("ch. 3 row " << t);
    CHECK((a[t].to(torch::kFloat64) - tone_4k(t * 40 - 50, 100)).abs().max().item<double>() < 5e-3);
  }
  for (int64_t t : {3, 20, 36}) {
    INFO("ch. 5 row " << t);
    CHECK((b[t].to(torch::kFloat64) - tone_4k(t * 200 - 250, 500)).abs().max().item<double>() < 5e-3);
  }
}

namespace {

// Peak level (dB re the input amplitude) of the output spectrum outside +-bw Hz of `keep`
// (keep < 0: everywhere), measured with a Blackman-Harris window.
double spur_db(const torch::Tensor& y, double rate, double keep, double amplitude, double bw = 20) {
  const int64_t n = y.size(0);
  torch::Tensor j = torch::arange(n, torch::kFloat64) / double(n - 1);
  torch::Tensor w = 0.35875 - 0.48829 * torch::cos(2 * M_PI * j) + 0.14128 * torch::cos(4 * M_PI * j) -
                    0.01168 * torch::cos(6 * M_PI * j);
  torch::Tensor spec = torch::fft::rfft(y.to(torch::kFloat64) * w).abs() * 2.0 / w.sum();
  torch::Tensor f = torch::arange(spec.size(0), torch::kFloat64) * rate / double(n);
  torch::Tensor mask = keep < 0 ? torch::ones_like(f, torch::kBool) : (f - keep).abs() > bw;
  const double peak = spec.masked_select(mask).max().item<double>();
  return 20 * std::log10(peak / amplitude + 1e-300);
}

}  // namespace

TEST_CASE("resampled sines are clean: images and aliases below -60 dB", "[audio][resample]") {
  for (double from : {44100.0, 48000.0, 22050.0, 16000.0}) {
    const int64_t n = static_cast<int64_t>(from * 2);
    torch::Tensor t = torch::arange(n, torch::kFloat64) / from;
    // In band: 1 kHz survives, everything else is below -60 dB.
    torch::Tensor in = 0.5 * torch::sin(2 * M_PI * 1000.0 * t);
    torch::Tensor y = audio::resample(in, from, 4000);
    REQUIRE(y.size(0) == 8000);
    torch::Tensor mid = y.slice(0, 1000, 7000);  // skip the filter's edge transients
    INFO("from " << from);
    CHECK(spur_db(mid, 4000, 1000, 0.5) < -60);
    // Level kept within 0.1 dB.
    CHECK(std::abs(mid.square().mean().sqrt().item<double>() * std::sqrt(2.0) / 0.5 - 1) < 0.012);
    // Out of band: a 3.1 kHz sine (above the new 2 kHz Nyquist) must not alias to 900 Hz.
    torch::Tensor hi = 0.5 * torch::sin(2 * M_PI * 3100.0 * t);
    CHECK(spur_db(audio::resample(hi, from, 4000).slice(0, 1000, 7000), 4000, -1, 0.5) < -60);
  }
  // Shapes, multi-channel, identity and errors.
  torch::Tensor m = torch::randn({3, 4410});
  CHECK(audio::resample(m, 44100, 4000).sizes() == std::vector<int64_t>{3, 400});
  CHECK(torch::equal(audio::resample(m, 16000, 16000), m));
  CHECK(audio::resampled_length(44101, 44100, 4000) == 4000);
  CHECK_THROWS_AS(audio::resample(m, 0, 4000), ShapeError);
  CHECK_THROWS_AS(audio::resample(torch::zeros({1, 2, 3}), 8000, 4000), ShapeError);
}
