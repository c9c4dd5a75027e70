// audio::StreamResampler: a signal resampled in chunks equals audio::resample of the whole.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <tuple>
#include <vector>

#include "libmotion/audio/resample.h"
#include "libmotion/core/error.h"

namespace au = motion::audio;

namespace {

torch::Tensor tone(int64_t n, double rate) {
  torch::Tensor t = torch::arange(n, torch::kFloat64) / rate;
  return (0.5 * torch::sin(2 * M_PI * 440 * t) + 0.2 * torch::sin(2 * M_PI * 1234 * t) + 0.05 * torch::randn({n}, torch::kFloat64))
      .to(torch::kFloat32);
}

torch::Tensor chunked(const torch::Tensor& x, double from, double to, int64_t chunk) {
  au::StreamResampler r(from, to);
  std::vector<torch::Tensor> parts;
  for (int64_t pos = 0; pos < x.size(0); pos += chunk) parts.push_back(r.push(x.slice(0, pos, std::min(pos + chunk, x.size(0)))));
  parts.push_back(r.finish());
  return torch::cat(parts);
}

}  // namespace

TEST_CASE("a signal resampled in chunks equals resample() of the whole signal", "[resample][stream]") {
  torch::manual_seed(3);
  for (auto [from, to] : std::vector<std::pair<double, double>>{{16000, 4000}, {44100, 4000}, {8000, 4000}, {4000, 16000}}) {
    const torch::Tensor x = tone(static_cast<int64_t>(from * 1.37), from);
    const torch::Tensor whole = au::resample(x, from, to);
    for (int64_t chunk : {1, 37, 640, 100000}) {
      CAPTURE(from, to, chunk);
      const torch::Tensor y = chunked(x, from, to, chunk);
      REQUIRE(y.size(0) == au::resampled_length(x.size(0), from, to));
      REQUIRE(y.size(0) == whole.size(0));
      CHECK((y - whole).abs().max().item<double>() <= 1e-6);
    }
  }
}

TEST_CASE("the stream resampler passes equal rates through and reports its delay", "[resample][stream]") {
  const torch::Tensor x = tone(1000, 4000);
  au::StreamResampler same(4000, 4000);
  CHECK(same.delay_seconds() == 0);
  CHECK(torch::equal(same.push(x), x));
  CHECK(same.finish().size(0) == 0);
  au::StreamResampler down(16000, 4000);
  // libsoxr releases its output in blocks: the input it holds back after one second is its
  // filter's look-ahead plus up to a block (0.18 s at 16 -> 4 kHz with the default runtime spec).
  CHECK(down.delay_seconds() > 0);
  CHECK(down.delay_seconds() < 0.5);
  // Nothing comes out before the filter has seen its delay of input.
  CHECK(down.push(tone(16, 16000)).size(0) == 0);
  down.finish();
  CHECK_THROWS_AS(down.push(x), motion::UsageError);
  CHECK_THROWS_AS(au::StreamResampler(0, 4000), motion::ShapeError);
}

TEST_CASE("the stream resampler releases its output within delay_seconds() of its input", "[resample][stream]") {
  // After n input samples at least n * to / from - delay_seconds() * to output samples are out,
  // whatever the chunks; the bound is also close: within 2 output samples of the largest hold
  // seen in one-sample pushes (libsoxr releases its output in blocks, so the hold peaks just
  // before a block comes out; the bound adds at most one input sample to the largest hold).
  torch::manual_seed(4);
  for (auto [from, to, chunk] : std::vector<std::tuple<double, double, int64_t>>{
           {16000, 4000, 1}, {16000, 4000, 640}, {44100, 4000, 37}, {44100, 4000, 1764}, {48000, 4000, 1920},
           {8000, 4000, 37}, {16000, 2000, 640}, {2000, 4000, 80}, {3000, 16000, 37}}) {
    CAPTURE(from, to, chunk);
    const double seconds = chunk == 1 ? 3 : 8;
    const torch::Tensor x = tone(static_cast<int64_t>(from * seconds), from);
    au::StreamResampler r(from, to);
    const double bound = r.delay_seconds() * to;  // output samples
    CHECK(bound > 0);
    double most = 0;
    int64_t out = 0;
    for (int64_t pos = 0; pos < x.size(0); pos += chunk) {
      const int64_t end = std::min(pos + chunk, x.size(0));
      out += r.push(x.slice(0, pos, end)).size(0);
      const double hold = static_cast<double>(end) * to / from - static_cast<double>(out);
      most = std::max(most, hold);
      if (hold > bound) FAIL("after " << end << " samples only " << out << " out, hold " << hold << " > " << bound);
    }
    if (chunk == 1) CHECK(bound - most <= std::max(1.0, to / from) + 1);
  }
}
