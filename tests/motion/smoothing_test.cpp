// motion/smoothing.h: overlap-add and the classical filters, against scipy's outputs kept in
// tests/fixtures/nn (tests/fixtures/nn/make_filters.py regenerates them).
#include <catch2/catch.hpp>
#include <limits>
#include <torch/torch.h>

#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/motion/smoothing.h"

using namespace motion;
using namespace ::motion::motion;

namespace {
torch::Tensor fixture(const std::string& name) {
  return core::read_npy(std::string(MOTION_TEST_FIXTURES_DIR) + "/nn/" + name);
}
}  // namespace

TEST_CASE("overlap_add with an identity transform reconstructs its input", "[smoothing]") {
  auto identity = [](const torch::Tensor& w) { return w; };
  for (int64_t t : {1, 7, 49, 50, 51, 75, 100, 237, 1000}) {
    for (auto wh : {std::pair<int64_t, int64_t>{50, 25}, {50, 50}, {50, 1}, {8, 3}}) {
      INFO("T " << t << " window " << wh.first << " hop " << wh.second);
      auto x = torch::randn({t, 3}, torch::kDouble);
      auto y = overlap_add(x, wh.first, wh.second, identity);
      REQUIRE(y.sizes() == x.sizes());
      CHECK((y - x).abs().max().item<double>() < 1e-12);
    }
  }
  // float32 keeps its dtype and is exact to rounding.
  auto xf = torch::randn({300, 45});
  auto yf = overlap_add(xf, 50, 25, identity);
  CHECK(yf.dtype() == torch::kFloat);
  CHECK((yf - xf).abs().max().item<double>() < 1e-6);
  // A transform is really applied window by window: doubling every window doubles the stream.
  auto y2 = overlap_add(xf, 50, 25, [](const torch::Tensor& w) { return 2 * w; });
  CHECK(torch::allclose(y2, 2 * xf, 1e-5, 1e-6));
  CHECK_THROWS_AS(overlap_add(xf, 50, 51, identity), UsageError);
  CHECK_THROWS_AS(overlap_add(torch::randn({0, 3}), 50, 25, identity), ShapeError);
}

TEST_CASE("overlap_add blends neighbouring windows with sin² weights", "[smoothing]") {
  // Window i replaced by the constant i: at frame f the output is the weighted mean of the
  // window indices covering f, computed here directly.
  const int64_t t = 100, w = 50, hop = 25;
  auto x = torch::zeros({t, 1}, torch::kDouble);
  auto y = overlap_add(x, w, hop, [](const torch::Tensor& win) {
    return torch::arange(win.size(0), torch::kDouble).view({-1, 1, 1}).expand_as(win).clone();
  });
  for (int64_t f : {0, 10, 30, 60, 99}) {
    double num = 0, den = 0;
    for (int64_t i = 0; i * hop + w <= 100; ++i) {
      int64_t n = f - i * hop;
      if (n < 0 || n >= w) continue;
      double wt = std::pow(std::sin(M_PI * (n + 0.5) / w), 2);
      num += wt * i;
      den += wt;
    }
    CHECK(y[f][0].item<double>() == Approx(num / den));
  }
}

TEST_CASE("Classical filters match scipy (mode nearest)", "[smoothing]") {
  auto x = fixture("filters_input.npy");
  REQUIRE(x.sizes() == std::vector<int64_t>{200, 3});
  CHECK(torch::allclose(moving_average_filter(7)->apply(x),
                        fixture("filters_moving_average_7.npy"), 1e-10, 1e-12));
  CHECK(torch::allclose(gaussian_filter(2.5)->apply(x), fixture("filters_gaussian_2.5.npy"),
                        1e-10, 1e-12));
  CHECK(torch::allclose(savitzky_golay_filter(11, 3)->apply(x),
                        fixture("filters_savgol_11_3.npy"), 1e-9, 1e-11));
  // Savitzky–Golay of order 3 keeps a cubic exactly away from the ends.
  auto n = torch::arange(100, torch::kDouble).unsqueeze(1) / 10.0;
  auto cubic = n.pow(3) - 2 * n.pow(2) + n;
  auto sg = savitzky_golay_filter(9, 3)->apply(cubic);
  CHECK(torch::allclose(sg.slice(0, 4, 96), cubic.slice(0, 4, 96), 1e-9, 1e-9));
  // dtype preserved
  CHECK(gaussian_filter(1.0)->apply(x.to(torch::kFloat)).dtype() == torch::kFloat);
}

TEST_CASE("Filter configuration is strict", "[smoothing]") {
  auto f = make_filter(core::ConfigNode::load_string("type: savitzky_golay\nwindow: 11\n"));
  CHECK(f->name() == "savitzky_golay");
  CHECK(make_filter(core::ConfigNode::load_string("type: none\n"))->name() == "none");
  CHECK_THROWS_AS(make_filter(core::ConfigNode::load_string("type: gaussian\nsigam: 2\n")),
                  ConfigError);
  CHECK_THROWS_AS(make_filter(core::ConfigNode::load_string("type: median\n")), ConfigError);
  CHECK_THROWS_AS(moving_average_filter(4), UsageError);
  CHECK_THROWS_AS(savitzky_golay_filter(3, 3), UsageError);
  // A value the factory refuses is a ConfigError naming the file and the filter's line.
  CHECK_THROWS_WITH(make_filter(core::ConfigNode::load_string("x: 1\nf: {type: moving_average, width: 4}\n",
                                                              "smooth.yaml")
                                    .child("f")),
                    Catch::Contains("smooth.yaml:2") && Catch::Contains("width must be odd"));
}

TEST_CASE("Filter kernels are bounded before they are allocated", "[smoothing]") {
  // The widest kernel is kMaxFilterWidth taps; one more (or a radius that would need more) is
  // refused, whatever the width, sigma or truncation asks for.
  CHECK(moving_average_filter(kMaxFilterWidth)->kernel().size(0) == kMaxFilterWidth);
  CHECK_THROWS_AS(moving_average_filter(kMaxFilterWidth + 2), UsageError);
  CHECK_THROWS_AS(moving_average_filter(int64_t{1} << 40), UsageError);
  CHECK(gaussian_filter(8000, 4.0)->kernel().size(0) == 64001);  // radius round(4 x 8000)
  CHECK_THROWS_AS(gaussian_filter(8192, 4.0), UsageError);      // radius 32768
  CHECK_THROWS_AS(gaussian_filter(1e300, 4.0), UsageError);
  CHECK_THROWS_AS(gaussian_filter(2.0, std::numeric_limits<double>::infinity()), UsageError);
  CHECK_THROWS_AS(savitzky_golay_filter(kMaxFilterWidth + 2, 3), UsageError);
  CHECK_THROWS_AS(savitzky_golay_filter(101, kMaxSavitzkyGolayOrder + 1), UsageError);
  CHECK(savitzky_golay_filter(101, kMaxSavitzkyGolayOrder)->kernel().size(0) == 101);
}
