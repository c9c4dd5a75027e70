#pragma once
// The statistics of the subjective studies (thesis §4.5.2, Figs. 4.6 and 4.9): descriptive
// statistics with a t-based 95 % interval, paired t-tests and Wilcoxon signed-rank tests between
// the conditions a study names, Holm's correction over those pairs, and the binomial test of an
// A/B preference against 50 %. All tests are two-sided. Definitions follow scipy.stats 1.10
// (ttest_rel, wilcoxon with zero_method "wilcox" and no continuity correction, binomtest), which
// tests/cli/study_test.sh checks to 1e-9; distributions come from Boost.Math. No LibTorch.
#include <cstdint>
#include <string>
#include <vector>

namespace motion::study {

struct Describe {
  int64_t n = 0;
  double mean = 0, median = 0, sd = 0;  // sd with n - 1
  double ci_low = 0, ci_high = 0;       // mean ± t_{0.975, n-1} · sd / √n (NaN when n < 2)
  double q1 = 0, q3 = 0, min = 0, max = 0;  // quartiles by linear interpolation (numpy's default)
};
// ShapeError for an empty sample.
Describe describe(const std::vector<double>& x);

struct TestResult {
  double statistic = 0;  // t; Wilcoxon's T = min(R+, R-); binomial: successes
  double p = 1;
  int64_t n = 0;         // pairs (Wilcoxon: non-zero differences; binomial: trials)
  std::string method;    // "paired t", "wilcoxon exact", "wilcoxon normal", "binomial exact"
};

// Paired t-test of a - b (df = n - 1). ShapeError if the sizes differ or n < 2; p is NaN when
// every difference is equal (zero variance), as scipy gives.
TestResult paired_t_test(const std::vector<double>& a, const std::vector<double>& b);

// Wilcoxon signed-rank test of a - b: zero differences dropped, ranks of |d| with ties averaged.
// The exact null distribution of R+ when there are at most 50 differences, none zero and no ties
// (scipy's method "exact"); otherwise the normal approximation with the tie correction of the
// variance, n(n+1)(2n+1)/24 - Σ(t³ - t)/48 (scipy's "approx"). ShapeError if sizes differ or no
// difference is non-zero.
TestResult wilcoxon_signed_rank(const std::vector<double>& a, const std::vector<double>& b);

// Exact two-sided binomial test of k successes in n trials with success probability p: the sum of
// the probabilities of the outcomes no more likely than k (with scipy's relative slack 1e-7).
TestResult binomial_test(int64_t k, int64_t n, double p = 0.5);

// Holm's step-down adjustment: sort ascending, p_(i) · (m - i), running maximum, capped at 1;
// returned in the input's order. NaN stays NaN and does not count towards m.
std::vector<double> holm(const std::vector<double>& p);

}  // namespace motion::study
