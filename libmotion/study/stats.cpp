#include "libmotion/study/stats.h"

#include <algorithm>
#include <boost/math/distributions/binomial.hpp>
#include <boost/math/distributions/normal.hpp>
#include <boost/math/distributions/students_t.hpp>
#include <cmath>
#include <limits>
#include <numeric>

#include "libmotion/core/error.h"

namespace motion::study {
namespace {

constexpr double kNaN = std::numeric_limits<double>::quiet_NaN();

double quantile_sorted(const std::vector<double>& s, double q) {
  const double pos = q * static_cast<double>(s.size() - 1);
  const size_t lo = static_cast<size_t>(std::floor(pos));
  const size_t hi = std::min(lo + 1, s.size() - 1);
  return s[lo] + (pos - static_cast<double>(lo)) * (s[hi] - s[lo]);
}

std::vector<double> differences(const std::vector<double>& a, const std::vector<double>& b,
                                const char* what) {
  if (a.size() != b.size())
    throw ShapeError(std::string(what) + ": the paired samples differ in size (" +
                     std::to_string(a.size()) + " and " + std::to_string(b.size()) + ")");
  std::vector<double> d(a.size());
  for (size_t i = 0; i < a.size(); ++i) d[i] = a[i] - b[i];
  return d;
}

}  // namespace

Describe describe(const std::vector<double>& x) {
  if (x.empty()) throw ShapeError("describe: empty sample");
  Describe r;
  r.n = static_cast<int64_t>(x.size());
  std::vector<double> s = x;
  std::sort(s.begin(), s.end());
  r.mean = std::accumulate(s.begin(), s.end(), 0.0) / static_cast<double>(r.n);
  r.median = quantile_sorted(s, 0.5);
  r.q1 = quantile_sorted(s, 0.25);
  r.q3 = quantile_sorted(s, 0.75);
  r.min = s.front();
  r.max = s.back();
  if (r.n < 2) {
    r.sd = r.ci_low = r.ci_high = kNaN;
    return r;
  }
  double ss = 0;
  for (double v : s) ss += (v - r.mean) * (v - r.mean);
  r.sd = std::sqrt(ss / static_cast<double>(r.n - 1));
  const boost::math::students_t t(static_cast<double>(r.n - 1));
  const double half = boost::math::quantile(t, 0.975) * r.sd / std::sqrt(static_cast<double>(r.n));
  r.ci_low = r.mean - half;
  r.ci_high = r.mean + half;
  return r;
}

TestResult paired_t_test(const std::vector<double>& a, const std::vector<double>& b) {
  const auto d = differences(a, b, "paired t-test");
  if (d.size() < 2) throw ShapeError("paired t-test: needs at least 2 pairs, got " + std::to_string(d.size()));
  const double n = static_cast<double>(d.size());
  const double mean = std::accumulate(d.begin(), d.end(), 0.0) / n;
  double ss = 0;
  for (double v : d) ss += (v - mean) * (v - mean);
  const double se = std::sqrt(ss / (n - 1)) / std::sqrt(n);
  TestResult r;
  r.n = static_cast<int64_t>(d.size());
  r.method = "paired t";
  if (se == 0) {
    r.statistic = r.p = kNaN;
    return r;
  }
  r.statistic = mean / se;
  const boost::math::students_t t(n - 1);
  r.p = 2 * boost::math::cdf(boost::math::complement(t, std::fabs(r.statistic)));
  return r;
}

TestResult wilcoxon_signed_rank(const std::vector<double>& a, const std::vector<double>& b) {
  const auto all = differences(a, b, "Wilcoxon test");
  std::vector<double> d;
  for (double v : all)
    if (v != 0) d.push_back(v);
  const size_t n = d.size();
  if (n == 0) throw ShapeError("Wilcoxon test: every difference is zero");
  // Ranks of |d|, ties averaged; tie group sizes for the variance correction.
  std::vector<size_t> order(n);
  std::iota(order.begin(), order.end(), 0);
  std::sort(order.begin(), order.end(),
            [&](size_t i, size_t j) { return std::fabs(d[i]) < std::fabs(d[j]); });
  std::vector<double> rank(n);
  double tie_sum = 0;  // Σ (t³ - t) over tie groups
  bool ties = false;
  for (size_t i = 0; i < n;) {
    size_t j = i;
    while (j + 1 < n && std::fabs(d[order[j + 1]]) == std::fabs(d[order[i]])) ++j;
    const double avg = (static_cast<double>(i + 1) + static_cast<double>(j + 1)) / 2;
    for (size_t k = i; k <= j; ++k) rank[order[k]] = avg;
    const double t = static_cast<double>(j - i + 1);
    if (t > 1) ties = true;
    tie_sum += t * t * t - t;
    i = j + 1;
  }
  double r_plus = 0, r_minus = 0;
  for (size_t i = 0; i < n; ++i) (d[i] > 0 ? r_plus : r_minus) += rank[i];
  TestResult r;
  r.n = static_cast<int64_t>(n);
  r.statistic = std::min(r_plus, r_minus);
  const bool had_zero = n != all.size();
  if (n <= 50 && !ties && !had_zero) {
    // Exact distribution of R+ under H0: each rank enters with probability 1/2.
    const int64_t top = static_cast<int64_t>(n * (n + 1) / 2);
    std::vector<double> pmf(static_cast<size_t>(top) + 1, 0.0);
    pmf[0] = 1;
    int64_t reach = 0;
    for (int64_t k = 1; k <= static_cast<int64_t>(n); ++k) {
      reach += k;
      for (int64_t s = reach; s >= 0; --s)  // downwards: pmf[s - k] is still the previous step's
        pmf[static_cast<size_t>(s)] = 0.5 * pmf[static_cast<size_t>(s)] +
                                      (s >= k ? 0.5 * pmf[static_cast<size_t>(s - k)] : 0.0);
    }
    const int64_t rp = static_cast<int64_t>(r_plus);
    if (rp == top / 2) {  // the centre (scipy's rule, also for an odd top)
      r.p = 1;
    } else {
      double less = 0, greater = 0;
      for (int64_t s = 0; s <= rp; ++s) less += pmf[static_cast<size_t>(s)];
      for (int64_t s = rp; s <= top; ++s) greater += pmf[static_cast<size_t>(s)];
      r.p = std::min(1.0, 2 * std::min(less, greater));
    }
    r.method = "wilcoxon exact";
    return r;
  }
  const double nn = static_cast<double>(n);
  const double mean = nn * (nn + 1) / 4;
  const double var = (nn * (nn + 1) * (2 * nn + 1) - 0.5 * tie_sum) / 24;
  r.method = "wilcoxon normal";
  if (var <= 0) {
    r.p = kNaN;
    return r;
  }
  const double z = (r.statistic - mean) / std::sqrt(var);
  r.p = 2 * boost::math::cdf(boost::math::complement(boost::math::normal(), std::fabs(z)));
  return r;
}

TestResult binomial_test(int64_t k, int64_t n, double p) {
  if (n < 1 || k < 0 || k > n)
    throw ShapeError("binomial test: need 0 <= k <= n and n >= 1, got k = " + std::to_string(k) +
                     ", n = " + std::to_string(n));
  if (!(p >= 0 && p <= 1)) throw ShapeError("binomial test: p must be in [0, 1], got " + std::to_string(p));
  const boost::math::binomial dist(static_cast<double>(n), p);
  TestResult r;
  r.statistic = static_cast<double>(k);
  r.n = n;
  r.method = "binomial exact";
  if (static_cast<double>(k) == p * static_cast<double>(n)) {
    r.p = 1;
    return r;
  }
  const double limit = boost::math::pdf(dist, static_cast<double>(k)) * (1 + 1e-7);
  double sum = 0;
  for (int64_t j = 0; j <= n; ++j) {
    const double pj = boost::math::pdf(dist, static_cast<double>(j));
    if (pj <= limit) sum += pj;
  }
  r.p = std::min(1.0, sum);
  return r;
}

std::vector<double> holm(const std::vector<double>& p) {
  std::vector<size_t> idx;
  for (size_t i = 0; i < p.size(); ++i)
    if (!std::isnan(p[i])) idx.push_back(i);
  std::stable_sort(idx.begin(), idx.end(), [&](size_t i, size_t j) { return p[i] < p[j]; });
  std::vector<double> out(p.size(), kNaN);
  const double m = static_cast<double>(idx.size());
  double running = 0;
  for (size_t r = 0; r < idx.size(); ++r) {
    running = std::max(running, std::min(1.0, p[idx[r]] * (m - static_cast<double>(r))));
    out[idx[r]] = running;
  }
  return out;
}

}  // namespace motion::study
