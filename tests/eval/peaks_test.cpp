// AMPD against a plain O(N²) scalogram implementation written here from the paper's steps
// (Scholkmann et al. 2012; SPEC §6), on random, periodic and real motion signals.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>
#include <string>
#include <vector>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/peaks.h"

using motion::eval::ampd;
using motion::eval::AmpdOptions;

namespace {

// The paper's algorithm with the whole L×N scalogram in memory.
std::vector<int64_t> naive_ampd(const std::vector<double>& x, int64_t* scale = nullptr) {
  const int64_t n = static_cast<int64_t>(x.size());
  const int64_t L = (n + 1) / 2 - 1;
  if (scale) *scale = 0;
  if (L < 1) return {};
  std::vector<std::vector<double>> m(static_cast<size_t>(L), std::vector<double>(static_cast<size_t>(n), 1.0));
  for (int64_t k = 1; k <= L; ++k)
    for (int64_t i = k; i <= n - 1 - k; ++i)
      if (x[i] > x[i - k] && x[i] > x[i + k]) m[k - 1][i] = 0.0;
  std::vector<double> gamma(static_cast<size_t>(L), 0.0);
  for (int64_t k = 0; k < L; ++k)
    for (int64_t i = 0; i < n; ++i) gamma[k] += m[k][i];
  int64_t lambda = 0;  // argmin, first on ties (0-based row)
  for (int64_t k = 1; k < L; ++k)
    if (gamma[k] < gamma[lambda]) lambda = k;
  if (gamma[lambda] == static_cast<double>(n)) {  // no maximum anywhere
    if (scale) *scale = 0;
    return {};
  }
  if (scale) *scale = lambda + 1;
  std::vector<int64_t> peaks;
  for (int64_t i = 0; i < n; ++i) {
    bool all = true;
    for (int64_t k = 0; k <= lambda && all; ++k) all = m[k][i] == 0.0;
    if (all) peaks.push_back(i);
  }
  return peaks;
}

std::vector<double> to_vec(const torch::Tensor& t) {
  auto c = t.to(torch::kFloat64).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

void check_against_naive(const torch::Tensor& x) {
  auto r = ampd(x);
  int64_t scale = -1;
  auto expected = naive_ampd(to_vec(motion::eval::detrend_linear(x)), &scale);
  CHECK(r.peaks == expected);
  CHECK(r.scale == scale);
  // Without detrending, on the raw samples.
  auto raw = ampd(x, AmpdOptions{false, 0});
  CHECK(raw.peaks == naive_ampd(to_vec(x)));
}

}  // namespace

TEST_CASE("detrend_linear removes the least-squares line", "[peaks]") {
  torch::manual_seed(3);
  auto x = torch::randn({257}, torch::kFloat64) + 0.3 * torch::arange(257, torch::kFloat64) - 4;
  auto t = torch::arange(257, torch::kFloat64);
  auto a = torch::stack({torch::ones_like(t), t}, 1);
  auto coef = std::get<0>(torch::linalg_lstsq(a, x.unsqueeze(1)));
  auto expected = x - a.mm(coef).squeeze(1);
  CHECK(torch::allclose(motion::eval::detrend_linear(x), expected, 0, 1e-10));
}

TEST_CASE("AMPD equals the O(N^2) scalogram on random signals", "[peaks]") {
  torch::manual_seed(7);
  for (int64_t n : {0, 1, 2, 3, 4, 5, 10, 37, 200, 1001, 4000}) {
    INFO("n = " << n);
    check_against_naive(torch::randn({n}, torch::kFloat64));
    // Random walks: long-range structure, larger λ.
    check_against_naive(torch::randn({n}, torch::kFloat64).cumsum(0));
  }
  // Integer-valued signals have many ties (strict comparisons must be kept).
  check_against_naive(torch::randint(0, 4, {999}, torch::kFloat64));
}

TEST_CASE("AMPD equals the O(N^2) scalogram on periodic signals", "[peaks]") {
  const double pi = std::acos(-1.0);
  auto t = torch::arange(3000, torch::kFloat64);
  for (double period : {7.0, 25.0, 50.0, 123.4}) {
    INFO("period " << period);
    auto x = torch::sin(2 * pi * t / period);
    check_against_naive(x);
    auto r = ampd(x);
    // One peak per period (endpoints aside).
    CHECK(std::abs(static_cast<double>(r.peaks.size()) - 3000.0 / period) <= 2.0);
    check_against_naive(x + 0.5 * torch::sin(2 * pi * t / (period * 3.1)) + 0.001 * t);
  }
  // Noisy periodic signal.
  torch::manual_seed(11);
  check_against_naive(torch::sin(2 * pi * t / 40) + 0.3 * torch::randn({3000}, torch::kFloat64));
}

TEST_CASE("AMPD equals the O(N^2) scalogram on real motion channels", "[peaks]") {
  auto m = motion::core::read_csv(std::string(MOTION_TEST_DATA_DIR) + "/eval/walk_channels.csv").data;
  REQUIRE(m.size(0) == 1064);
  for (int64_t c = 0; c < m.size(1); ++c) {
    INFO("channel " << c);
    check_against_naive(m.select(1, c));
  }
}

TEST_CASE("AMPD of constant and monotone signals has no peaks; bad input is refused", "[peaks]") {
  CHECK(ampd(torch::ones({100})).peaks.empty());
  CHECK(ampd(torch::arange(100).to(torch::kFloat64), AmpdOptions{false, 0}).peaks.empty());
  // Valley-shaped signals (the O(N) shortcut) and near-valleys (the full search) against the
  // scalogram: a parabola, a V with plateaus, and each with one spike (a maximum at every
  // scale up to its distance from the ends, the search's worst case).
  auto t = torch::arange(301, torch::kFloat64);
  auto parabola = (t - 120).pow(2);
  auto vee = torch::clamp((t - 150).abs() - 20, 0, 1e9).round();
  for (const auto& v : {parabola, vee, torch::zeros({301}, torch::kFloat64)}) {
    check_against_naive(v);
    auto spiked = v.clone();
    spiked[77] += 5000;
    check_against_naive(spiked);
    CHECK(!ampd(spiked, AmpdOptions{false, 0}).peaks.empty());
  }
  CHECK_THROWS_AS(ampd(torch::ones({3, 3})), motion::ShapeError);
  auto nan = torch::ones({10});
  nan[3] = NAN;
  CHECK_THROWS_AS(ampd(nan), motion::ShapeError);
}

TEST_CASE("AMPD max_scale bounds the search like a truncated scalogram", "[peaks]") {
  torch::manual_seed(5);
  auto x = torch::randn({500}, torch::kFloat64).cumsum(0);
  auto full = to_vec(motion::eval::detrend_linear(x));
  // Truncated naive: only rows 1..S.
  const int64_t S = 9;
  auto r = ampd(x, AmpdOptions{true, S});
  CHECK(r.max_scale == S);
  CHECK(r.scale >= 1);
  CHECK(r.scale <= S);
  for (int64_t i : r.peaks)
    for (int64_t k = 1; k <= r.scale; ++k) CHECK((full[i] > full[i - k] && full[i] > full[i + k]));
}

TEST_CASE("select_peaks keeps peaks inside a mask", "[peaks]") {
  auto mask = torch::zeros({10}, torch::kBool);
  mask.slice(0, 2, 5).fill_(true);
  CHECK(motion::eval::select_peaks({1, 2, 4, 5, 9}, mask) == std::vector<int64_t>{2, 4});
  CHECK_THROWS_AS(motion::eval::select_peaks({10}, mask), motion::ShapeError);
}
