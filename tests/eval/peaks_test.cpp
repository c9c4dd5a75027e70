// AMPD against a plain O(N²) scalogram implementation written here from the paper's steps
// (Scholkmann et al. 2012; docs/metrics.md), on random, periodic and real motion signals.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <string>
#include <vector>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/peaks.h"

using motion::eval::ampd;
using motion::eval::AmpdOptions;

namespace {

// The paper's algorithm, plainly: the scalogram entry m_{k,i} (0 at a maximum at scale k, else
// 1) is evaluated on the fly rather than stored (O(N^2) time, O(N) memory, so large N fit), the
// row sums γ_k, their first argmin λ, and the columns that are 0 in every row 1..λ. No ranks, no
// bounds, no vectorisation: an independent reference for the library's search. max_scale > 0
// keeps only the rows 1..min(max_scale, L) (the truncated scalogram).
struct Naive {
  std::vector<int64_t> peaks;
  int64_t scale = 0;
  std::vector<int64_t> counts;  // c_k = N − γ_k, k = 0..L (entry 0 unused)
};

Naive naive_ampd(const std::vector<double>& x, int64_t max_scale = 0) {
  const int64_t n = static_cast<int64_t>(x.size());
  int64_t L = (n + 1) / 2 - 1;
  if (max_scale > 0) L = std::min(L, max_scale);
  Naive out;
  if (L < 1) return out;
  auto m = [&](int64_t k, int64_t i) {  // k = 1..L
    return (i >= k && i <= n - 1 - k && x[i] > x[i - k] && x[i] > x[i + k]) ? 0.0 : 1.0;
  };
  std::vector<double> gamma(static_cast<size_t>(L + 1), 0.0);
  for (int64_t k = 1; k <= L; ++k)
    for (int64_t i = 0; i < n; ++i) gamma[k] += m(k, i);
  int64_t lambda = 1;  // argmin, first on ties
  for (int64_t k = 2; k <= L; ++k)
    if (gamma[k] < gamma[lambda]) lambda = k;
  out.counts.assign(static_cast<size_t>(L + 1), 0);
  for (int64_t k = 1; k <= L; ++k) out.counts[k] = n - static_cast<int64_t>(gamma[k]);
  if (gamma[lambda] == static_cast<double>(n)) return out;  // no maximum anywhere
  out.scale = lambda;
  for (int64_t i = 0; i < n; ++i) {
    bool all = true;
    for (int64_t k = 1; k <= lambda && all; ++k) all = m(k, i) == 0.0;
    if (all) out.peaks.push_back(i);
  }
  return out;
}

std::vector<double> to_vec(const torch::Tensor& t) {
  auto c = t.to(torch::kFloat64).contiguous();
  return std::vector<double>(c.data_ptr<double>(), c.data_ptr<double>() + c.numel());
}

const motion::eval::AmpdKernel kKernels[] = {motion::eval::AmpdKernel::kAuto, motion::eval::AmpdKernel::kAvx512,
                                             motion::eval::AmpdKernel::kAvx2, motion::eval::AmpdKernel::kBaseline,
                                             motion::eval::AmpdKernel::kFloat64};

// Every kernel this CPU runs against the reference, with and without detrending; the search's
// bounds against the reference counts.
void check_against_naive(const torch::Tensor& x) {
  const auto detrended = to_vec(motion::eval::detrend_linear(x));
  const auto expected = naive_ampd(detrended);
  const auto expected_raw = naive_ampd(to_vec(x));
  for (auto kernel : kKernels) {
    if (!motion::eval::ampd_kernel_supported(kernel)) continue;
    INFO("kernel " << motion::eval::ampd_kernel_name(kernel));
    auto r = ampd(x, AmpdOptions{true, 0, kernel});
    CHECK(r.peaks == expected.peaks);
    CHECK(r.scale == expected.scale);
    auto raw = ampd(x, AmpdOptions{false, 0, kernel});
    CHECK(raw.peaks == expected_raw.peaks);
    CHECK(raw.scale == expected_raw.scale);
  }
  const auto bound = motion::eval::ampd_count_bounds(torch::tensor(detrended, torch::kFloat64));
  REQUIRE(bound.size() == std::max<size_t>(expected.counts.size(), 1));
  for (size_t k = 1; k < expected.counts.size(); ++k) {
    INFO("k = " << k);
    CHECK(expected.counts[k] <= bound[k]);
  }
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
  for (int64_t n : {0, 1, 2, 3, 4, 5, 10, 37, 200, 1001, 4000, 9000}) {
    INFO("n = " << n);
    check_against_naive(torch::randn({n}, torch::kFloat64));
    // Random walks: long-range structure, larger λ.
    check_against_naive(torch::randn({n}, torch::kFloat64).cumsum(0));
  }
  // Integer-valued signals have many ties (strict comparisons must be kept).
  check_against_naive(torch::randint(0, 4, {999}, torch::kFloat64));
}

TEST_CASE("AMPD equals the O(N^2) scalogram on signals with many ties", "[peaks]") {
  // Quantised signals: equal samples must compare equal (strict maxima), as on the ranks.
  torch::manual_seed(13);
  const double pi = std::acos(-1.0);
  auto t = torch::arange(2000, torch::kFloat64);
  check_against_naive(torch::round(2 * torch::randn({2000}, torch::kFloat64)));
  check_against_naive(torch::round(torch::randn({2000}, torch::kFloat64).cumsum(0) / 4));
  check_against_naive(torch::round(3 * torch::sin(2 * pi * t / 60) + torch::randn({2000}, torch::kFloat64)));
  // Plateaus of length 1..5 at three levels, kept raw by the no-detrend check.
  auto levels = torch::randint(0, 3, {400}, torch::kFloat64);
  auto lengths = torch::randint(1, 6, {400}, torch::kInt64);
  check_against_naive(torch::repeat_interleave(levels, lengths));
  // Signed zeros compare equal.
  auto z = torch::zeros({300}, torch::kFloat64);
  z.slice(0, 0, 300, 2).fill_(-0.0);
  z[100] = 1;
  z[201] = 1;
  check_against_naive(z);
}

TEST_CASE("AMPD equals the O(N^2) scalogram either side of the int16/int32 rank switch", "[peaks]") {
  // N < 32768 compares int16 ranks, N >= 32768 int32 ranks.
  torch::manual_seed(17);
  for (int64_t n : {32767, 32768}) {
    INFO("n = " << n);
    auto x = torch::round(4 * torch::randn({n}, torch::kFloat64)) +
             torch::sin(torch::arange(n, torch::kFloat64) / 500).mul(20).round();
    const auto expected = naive_ampd(to_vec(motion::eval::detrend_linear(x)));
    for (auto kernel : kKernels) {
      if (!motion::eval::ampd_kernel_supported(kernel)) continue;
      INFO("kernel " << motion::eval::ampd_kernel_name(kernel));
      auto r = ampd(x, AmpdOptions{true, 0, kernel});
      CHECK(r.scale == expected.scale);
      CHECK(r.peaks == expected.peaks);
    }
  }
}

TEST_CASE("AMPD scale bounds prune a line with one spike to one counted scale", "[peaks]") {
  // After detrending: a rising line (slope 1000·500/Σt² per sample, far above rounding) and one
  // spike, one maximum (the spike) at every scale up to 1000. Bound (a) alone (≈ (N − k)/2)
  // would count every scale; bound (b) leaves the spike as the only candidate, so the search
  // stops after k = 1.
  auto x = torch::arange(3001, torch::kFloat64) * 0.01;
  x[1000] += 1000;
  check_against_naive(x);
  auto r = ampd(x);
  CHECK(r.scale == 1);
  CHECK(r.peaks == std::vector<int64_t>{1000});
  CHECK(r.scales_counted == 1);
  CHECK(r.max_scale == 1500);
  const auto bound = motion::eval::ampd_count_bounds(motion::eval::detrend_linear(x));
  for (int64_t k = 1; k <= 1500; ++k) CHECK(bound[k] == (k <= 1000 ? 1 : 0));
  // White noise: both bounds are far above c_k ≈ (N − 2k)/3 at small k, so rows are counted
  // until bound (a) falls to the best count (about k ≈ N/3), but a row is abandoned once its
  // count plus what the rest of the row can hold stays ≤ the best count of earlier rows.
  torch::manual_seed(19);
  const int64_t n = 20000;
  auto noise = ampd(torch::randn({n}, torch::kFloat64));
  CHECK(noise.scales_counted > n / 6);
  CHECK(noise.scales_counted < n / 2 - 1);
  int64_t whole_rows = 0;  // the most K counted rows could cost without abandoning any
  for (int64_t k = 1; k <= noise.scales_counted; ++k) whole_rows += n - 2 * k;
  CHECK(noise.comparisons < whole_rows * 9 / 10);
  CHECK(noise.comparisons > whole_rows / 2);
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
  auto m = motion::core::read_csv(std::string(MOTION_TEST_FIXTURES_DIR) + "/eval/walk_channels.csv").data;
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
  // The truncated scalogram computed naively (rows 1..S), for S below and above the full
  // search's λ: the same λ and the same peaks.
  const int64_t lambda = naive_ampd(full).scale;
  REQUIRE(lambda > 3);
  for (int64_t S : {int64_t{3}, lambda - 1, lambda, lambda + 5, int64_t{400}}) {
    INFO("max_scale " << S << ", full lambda " << lambda);
    const auto expected = naive_ampd(full, S);
    REQUIRE(!expected.peaks.empty());
    auto r = ampd(x, AmpdOptions{true, S});
    CHECK(r.max_scale == std::min<int64_t>(S, 249));
    CHECK(r.scale == expected.scale);
    CHECK(r.peaks == expected.peaks);
  }
}

TEST_CASE("select_peaks keeps peaks inside a mask", "[peaks]") {
  auto mask = torch::zeros({10}, torch::kBool);
  mask.slice(0, 2, 5).fill_(true);
  CHECK(motion::eval::select_peaks({1, 2, 4, 5, 9}, mask) == std::vector<int64_t>{2, 4});
  CHECK_THROWS_AS(motion::eval::select_peaks({10}, mask), motion::ShapeError);
}
