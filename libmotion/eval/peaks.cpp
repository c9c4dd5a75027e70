#include "libmotion/eval/peaks.h"

#include <torch/torch.h>

#include <algorithm>
#include <atomic>

#include "libmotion/core/error.h"

namespace motion::eval {
namespace {

// Number of maxima at scale k: i in [k, n-1-k] with x_i > x_{i-k} and x_i > x_{i+k}.
int64_t count_maxima(const double* x, int64_t n, int64_t k) {
  const double* c = x + k;
  const double* lo = x;
  const double* hi = x + 2 * k;
  const int64_t m = n - 2 * k;
  int64_t count = 0;
  for (int64_t i = 0; i < m; ++i) count += static_cast<int64_t>((c[i] > lo[i]) & (c[i] > hi[i]));
  return count;
}

// Upper bound on the maxima at scale k: within each residue class mod k (length n_r) the maxima
// are interior local maxima of that subsequence, never adjacent, so at most ⌊(n_r − 1)/2⌋.
int64_t maxima_bound(int64_t n, int64_t k) {
  const int64_t q = n / k, rem = n % k;
  return rem * (q / 2) + (k - rem) * ((q - 1) / 2);
}

}  // namespace

torch::Tensor detrend_linear(const torch::Tensor& x) {
  if (x.dim() != 1) throw ShapeError("detrend_linear: expected a 1-D signal, got " + std::to_string(x.dim()) + "-D");
  auto y = x.to(torch::kFloat64).contiguous().clone();
  const int64_t n = y.size(0);
  if (n < 2) return n == 1 ? torch::zeros_like(y) : y;
  const double* p = y.data_ptr<double>();
  // Least squares on centred abscissa t_i = i − (n−1)/2: slope = Σ t y / Σ t², intercept = mean.
  const double tc = 0.5 * static_cast<double>(n - 1);
  double mean = 0;
  for (int64_t i = 0; i < n; ++i) mean += p[i];
  mean /= static_cast<double>(n);
  double sty = 0, stt = 0;
  for (int64_t i = 0; i < n; ++i) {
    const double t = static_cast<double>(i) - tc;
    sty += t * (p[i] - mean);
    stt += t * t;
  }
  const double slope = sty / stt;
  double* q = y.data_ptr<double>();
  for (int64_t i = 0; i < n; ++i) q[i] = q[i] - mean - slope * (static_cast<double>(i) - tc);
  return y;
}

AmpdResult ampd(const torch::Tensor& signal, const AmpdOptions& options) {
  if (signal.dim() != 1)
    throw ShapeError("ampd: expected a 1-D signal, got shape " + std::string(c10::str(signal.sizes())));
  if (options.max_scale < 0) throw UsageError("ampd: max_scale must be >= 0");
  if (!signal.is_floating_point() && signal.scalar_type() != torch::kInt64 &&
      signal.scalar_type() != torch::kInt32)
    throw ShapeError("ampd: expected a numeric signal");
  AmpdResult result;
  const int64_t n = signal.size(0);
  torch::Tensor x = options.detrend ? detrend_linear(signal) : signal.to(torch::kFloat64).contiguous();
  if (x.isnan().any().item<bool>()) throw ShapeError("ampd: the signal contains NaN");
  int64_t L = (n + 1) / 2 - 1;  // ⌈N/2⌉ − 1
  if (options.max_scale > 0) L = std::min(L, options.max_scale);
  result.max_scale = std::max<int64_t>(L, 0);
  if (L < 1) return result;
  const double* p = x.data_ptr<double>();

  // A valley-shaped signal (non-increasing, then non-decreasing: constant, monotone, convex,
  // e.g. the detrended angle of a still head) has x_i <= max(x_{i-k}, x_{i+k}) for every i and
  // k, hence no maximum at any scale: O(N) instead of a search over every scale.
  {
    int64_t i = 0;
    while (i + 1 < n && p[i + 1] <= p[i]) ++i;
    while (i + 1 < n && p[i + 1] >= p[i]) ++i;
    if (i + 1 >= n) return result;
  }

  // Suffix maxima of the bound: once the best count reaches it, no later scale can win.
  std::vector<int64_t> suffix(static_cast<size_t>(L + 2), 0);
  for (int64_t k = L; k >= 1; --k) suffix[k] = std::max(suffix[k + 1], maxima_bound(n, k));

  std::vector<int64_t> counts(static_cast<size_t>(L + 1), -1);
  int64_t best = 0, best_k = 0;
  const int64_t block = 64;
  for (int64_t k0 = 1; k0 <= L; k0 += block) {
    if (suffix[k0] <= best) break;
    const int64_t k1 = std::min(L + 1, k0 + block);
    const int64_t floor_count = best;
    at::parallel_for(k0, k1, 1, [&](int64_t b, int64_t e) {
      for (int64_t k = b; k < e; ++k)
        if (maxima_bound(n, k) > floor_count) counts[k] = count_maxima(p, n, k);
    });
    for (int64_t k = k0; k < k1; ++k)
      if (counts[k] > best) best = counts[k], best_k = k;
  }
  if (best_k == 0) return result;  // no maximum at any scale
  result.scale = best_k;

  // Peaks: maxima at every scale 1..λ. Candidates shrink scale by scale.
  std::vector<int64_t> cand;
  for (int64_t i = 1; i + 1 < n; ++i)
    if (p[i] > p[i - 1] && p[i] > p[i + 1]) cand.push_back(i);
  for (int64_t k = 2; k <= best_k && !cand.empty(); ++k) {
    size_t w = 0;
    for (int64_t i : cand)
      if (i >= k && i + k < n && p[i] > p[i - k] && p[i] > p[i + k]) cand[w++] = i;
    cand.resize(w);
  }
  result.peaks = std::move(cand);
  return result;
}

std::vector<int64_t> find_peaks(const torch::Tensor& x, const AmpdOptions& options) {
  return ampd(x, options).peaks;
}

std::vector<int64_t> select_peaks(const std::vector<int64_t>& peaks, const torch::Tensor& mask) {
  if (mask.dim() != 1) throw ShapeError("select_peaks: mask must be 1-D");
  auto m = mask.to(torch::kBool).contiguous();
  const bool* q = m.data_ptr<bool>();
  std::vector<int64_t> out;
  for (int64_t i : peaks) {
    if (i < 0 || i >= m.size(0))
      throw ShapeError("select_peaks: peak " + std::to_string(i) + " outside a mask of " +
                       std::to_string(m.size(0)) + " frames");
    if (q[i]) out.push_back(i);
  }
  return out;
}

}  // namespace motion::eval
