// The study statistics against closed forms worked by hand (tests/cli/study_test.sh checks them
// against scipy.stats on a whole study).
#include <catch2/catch.hpp>

#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/study/stats.h"

namespace st = motion::study;

TEST_CASE("describe: mean, median, quartiles and the t interval", "[study]") {
  const auto d = st::describe({4, 1, 3, 2});
  CHECK(d.n == 4);
  CHECK(d.mean == Approx(2.5));
  CHECK(d.median == Approx(2.5));
  CHECK(d.q1 == Approx(1.75));  // linear interpolation: 1 + 0.75 * (2 - 1)
  CHECK(d.q3 == Approx(3.25));
  CHECK(d.sd == Approx(std::sqrt(5.0 / 3.0)));
  // t_{0.975, 3} = 3.182446305284263
  const double half = 3.182446305284263 * std::sqrt(5.0 / 3.0) / 2;
  CHECK(d.ci_low == Approx(2.5 - half).epsilon(1e-12));
  CHECK(d.ci_high == Approx(2.5 + half).epsilon(1e-12));
  CHECK_THROWS_AS(st::describe({}), motion::ShapeError);
}

TEST_CASE("paired t-test: df = 2 has a closed-form tail", "[study]") {
  // d = a - b = 1, 2, 3: mean 2, sd 1, t = 2 * sqrt(3); with 2 df, P(|T| > t) = 1 - t / sqrt(2 + t^2).
  const auto r = st::paired_t_test({3, 5, 7}, {2, 3, 4});
  const double t = 2 * std::sqrt(3.0);
  CHECK(r.statistic == Approx(t).epsilon(1e-13));
  CHECK(r.p == Approx(1 - t / std::sqrt(2 + t * t)).epsilon(1e-12));
  CHECK(r.n == 3);
  CHECK(std::isnan(st::paired_t_test({1, 2, 3}, {0, 1, 2}).p));  // constant difference
  CHECK_THROWS_AS(st::paired_t_test({1, 2}, {1}), motion::ShapeError);
}

TEST_CASE("Wilcoxon: exact distribution without ties or zeros", "[study]") {
  // d = 1..5 all positive: R+ = 15, T = 0; P(R+ = 15) = 2^-5, two-sided p = 2 / 32.
  auto r = st::wilcoxon_signed_rank({1, 2, 3, 4, 5}, {0, 0, 0, 0, 0});
  CHECK(r.method == "wilcoxon exact");
  CHECK(r.statistic == 0);
  CHECK(r.p == Approx(2.0 / 32).epsilon(1e-14));
  // d = 1, -2, 3, 4: R+ = 8, R- = 2, T = 2; of the 16 sign patterns, R+ <= 2 for {}, {1}, {2}: 3 / 16.
  r = st::wilcoxon_signed_rank({1, -2, 3, 4}, {0, 0, 0, 0});
  CHECK(r.statistic == 2);
  CHECK(r.p == Approx(2 * 3.0 / 16).epsilon(1e-14));
}

TEST_CASE("Wilcoxon: normal approximation with the tie correction when ties or zeros occur", "[study]") {
  // d = 1, 1, 2, -3 (and one zero, dropped): ranks 1.5, 1.5, 3, 4; R+ = 6, R- = 4, T = 4;
  // mean n(n+1)/4 = 5, variance (n(n+1)(2n+1) - (2^3 - 2) / 2) / 24 = (180 - 3) / 24.
  const auto r = st::wilcoxon_signed_rank({1, 1, 2, -3, 5}, {0, 0, 0, 0, 5});
  CHECK(r.method == "wilcoxon normal");
  CHECK(r.n == 4);
  CHECK(r.statistic == 4);
  const double z = (4.0 - 5.0) / std::sqrt(177.0 / 24.0);
  CHECK(r.p == Approx(std::erfc(std::fabs(z) / std::sqrt(2.0))).epsilon(1e-12));
  CHECK_THROWS_AS(st::wilcoxon_signed_rank({1, 2}, {1, 2}), motion::ShapeError);
}

TEST_CASE("binomial test: sums the outcomes no more likely than the observed", "[study]") {
  CHECK(st::binomial_test(0, 10).p == Approx(2.0 / 1024).epsilon(1e-13));
  // k = 2 of 10: P(2) = 45/1024; outcomes at most as likely: 0, 1, 2, 8, 9, 10.
  CHECK(st::binomial_test(2, 10).p == Approx(112.0 / 1024).epsilon(1e-13));
  CHECK(st::binomial_test(8, 10).p == Approx(112.0 / 1024).epsilon(1e-13));
  CHECK(st::binomial_test(5, 10).p == 1);
  // An asymmetric p: k = 0 of 3 at p = 0.8: P(0) = 0.008; P(1) = 0.096, P(2) = 0.384, P(3) = 0.512.
  CHECK(st::binomial_test(0, 3, 0.8).p == Approx(0.008).epsilon(1e-12));
  CHECK(st::binomial_test(1, 3, 0.8).p == Approx(0.104).epsilon(1e-12));
  CHECK_THROWS_AS(st::binomial_test(4, 3), motion::ShapeError);
}

TEST_CASE("Holm: step-down, running maximum, input order", "[study]") {
  const auto h = st::holm({0.01, 0.04, 0.03});
  // sorted 0.01 * 3 = 0.03, 0.03 * 2 = 0.06, 0.04 * 1 = 0.04 -> max(0.06, 0.04) = 0.06
  CHECK(h[0] == Approx(0.03));
  CHECK(h[1] == Approx(0.06));
  CHECK(h[2] == Approx(0.06));
  const auto c = st::holm({0.5, 0.6});
  CHECK(c[0] == 1);  // capped
  const auto n = st::holm({0.02, std::nan("")});
  CHECK(n[0] == Approx(0.02));  // the NaN does not count towards m
  CHECK(std::isnan(n[1]));
}
