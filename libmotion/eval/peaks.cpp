#include "libmotion/eval/peaks.h"

#include <torch/torch.h>

#include <algorithm>
#include <limits>
#include <utility>

#include "libmotion/core/error.h"
#include "libmotion/core/parallel.h"

namespace motion::eval {
namespace {

// Number of maxima at scale k among i = k + begin .. k + end − 1: x_i > x_{i-k} and
// x_i > x_{i+k}, i.e. x_i > max(x_{i-k}, x_{i+k}) (one max and one compare per vector). C is the
// accumulator: each addend is 0 or 1 and end − begin ≤ kChunk < 2^16, so it cannot wrap.
constexpr int64_t kChunk = 4096;
template <typename T, typename C>
[[gnu::always_inline]] inline int64_t count_maxima_body(const T* x, int64_t k, int64_t begin, int64_t end) {
  const T* c = x + k + begin;
  const T* lo = x + begin;
  const T* hi = x + 2 * k + begin;
  const int64_t m = end - begin;
  C count = 0;
  for (int64_t i = 0; i < m; ++i) count += static_cast<C>(c[i] > std::max(lo[i], hi[i]));
  return static_cast<int64_t>(count);
}

template <typename T>
using CountFn = int64_t (*)(const T*, int64_t, int64_t, int64_t);

// One instance per instruction set; the body is inlined, so each is vectorised for its target.
int64_t count16_baseline(const int16_t* x, int64_t k, int64_t b, int64_t e) { return count_maxima_body<int16_t, uint16_t>(x, k, b, e); }
int64_t count32_baseline(const int32_t* x, int64_t k, int64_t b, int64_t e) { return count_maxima_body<int32_t, uint32_t>(x, k, b, e); }
int64_t count_float64(const double* x, int64_t k, int64_t b, int64_t e) { return count_maxima_body<double, int64_t>(x, k, b, e); }
#if defined(__x86_64__) && defined(__GNUC__)
#define MOTION_AMPD_X86 1
[[gnu::target("avx2")]] int64_t count16_avx2(const int16_t* x, int64_t k, int64_t b, int64_t e) { return count_maxima_body<int16_t, uint16_t>(x, k, b, e); }
[[gnu::target("avx2")]] int64_t count32_avx2(const int32_t* x, int64_t k, int64_t b, int64_t e) { return count_maxima_body<int32_t, uint32_t>(x, k, b, e); }
[[gnu::target("avx512f,avx512bw")]] int64_t count16_avx512(const int16_t* x, int64_t k, int64_t b, int64_t e) { return count_maxima_body<int16_t, uint16_t>(x, k, b, e); }
[[gnu::target("avx512f,avx512bw")]] int64_t count32_avx512(const int32_t* x, int64_t k, int64_t b, int64_t e) { return count_maxima_body<int32_t, uint32_t>(x, k, b, e); }
#endif

// Upper bound on the maxima at scale k among M consecutive positions i: in each residue class
// mod k they are consecutive members (q or q + 1 of them), never two adjacent ones.
int64_t tail_bound(int64_t M, int64_t k) {
  const int64_t q = M / k, rem = M % k;
  return rem * ((q + 2) / 2) + (k - rem) * ((q + 1) / 2);
}

// c_k counted chunk by chunk; −2 as soon as the maxima still possible in the rest of the row
// cannot lift the count above `floor` (then c_k ≤ floor). `compared` gets the positions tested.
template <typename T>
int64_t count_row(const T* x, int64_t n, int64_t k, int64_t floor, CountFn<T> count, int64_t& compared) {
  const int64_t m = n - 2 * k;
  int64_t c = 0;
  for (int64_t s = 0; s < m; s += kChunk) {
    const int64_t e = std::min(m, s + kChunk);
    c += count(x, k, s, e);
    compared += e - s;
    if (e < m && c + tail_bound(m - e, k) <= floor) return -2;
  }
  return c;
}

AmpdKernel resolve(AmpdKernel kernel) {
  if (kernel != AmpdKernel::kAuto) {
    if (!ampd_kernel_supported(kernel))
      throw UsageError(std::string("ampd: this CPU does not support the ") + ampd_kernel_name(kernel) + " kernel");
    return kernel;
  }
  return ampd_auto_kernel();
}

CountFn<int16_t> kernel16(AmpdKernel k) {
#ifdef MOTION_AMPD_X86
  if (k == AmpdKernel::kAvx512) return count16_avx512;
  if (k == AmpdKernel::kAvx2) return count16_avx2;
#endif
  return count16_baseline;
}

CountFn<int32_t> kernel32(AmpdKernel k) {
#ifdef MOTION_AMPD_X86
  if (k == AmpdKernel::kAvx512) return count32_avx512;
  if (k == AmpdKernel::kAvx2) return count32_avx2;
#endif
  return count32_baseline;
}

// Dense ranks of the samples: equal values share a rank, order is kept, so every comparison
// x_i > x_j (ties included) gives the same answer on the ranks. T must hold n − 1.
template <typename T>
std::vector<T> dense_ranks(const double* p, int64_t n) {
  std::vector<std::pair<double, int32_t>> v(static_cast<size_t>(n));
  for (int64_t i = 0; i < n; ++i) v[static_cast<size_t>(i)] = {p[i], static_cast<int32_t>(i)};
  std::sort(v.begin(), v.end());
  std::vector<T> r(static_cast<size_t>(n));
  T rank = 0;
  for (size_t j = 0; j < v.size(); ++j) {
    if (j > 0 && v[j].first != v[j - 1].first) ++rank;
    r[static_cast<size_t>(v[j].second)] = rank;
  }
  return r;
}

// Bound (a) for a whole row: within each residue class mod k (length n_r) the maxima are
// interior local maxima of that subsequence, never adjacent, so at most ⌊(n_r − 1)/2⌋.
int64_t residue_bound(int64_t n, int64_t k) {
  const int64_t q = n / k, rem = n % k;
  return rem * (q / 2) + (k - rem) * ((q - 1) / 2);
}

// min(bound (a), bound (b)) for k = 0..L (header). A maximum at scale k at i has x_{i-k} < x_i,
// so the nearest smaller sample on the left, pl_i, is at least i − k and the farthest one, fl_i
// (the first sample smaller than x_i), at most i − k: i − pl_i ≤ k ≤ i − fl_i; likewise on the
// right. Each i adds 1 to the k of one interval (a difference array), O(N log N) in all.
template <typename T>
std::vector<int64_t> count_bounds(const T* x, int64_t n, int64_t L) {
  std::vector<int64_t> bound(static_cast<size_t>(std::max<int64_t>(L, 0) + 1), 0);
  if (L < 1) return bound;
  std::vector<int64_t> nearest_left(static_cast<size_t>(n)), nearest_right(static_cast<size_t>(n));
  std::vector<int64_t> stack;
  for (int64_t i = 0; i < n; ++i) {  // nearest j < i with x_j < x_i, or −1
    while (!stack.empty() && x[stack.back()] >= x[i]) stack.pop_back();
    nearest_left[static_cast<size_t>(i)] = stack.empty() ? -1 : stack.back();
    stack.push_back(i);
  }
  stack.clear();
  for (int64_t i = n - 1; i >= 0; --i) {  // nearest j > i with x_j < x_i, or n
    while (!stack.empty() && x[stack.back()] >= x[i]) stack.pop_back();
    nearest_right[static_cast<size_t>(i)] = stack.empty() ? n : stack.back();
    stack.push_back(i);
  }
  // Prefix minima are non-increasing, suffix minima non-decreasing: the farthest smaller sample
  // is found by binary search.
  std::vector<T> prefix_min(x, x + n), suffix_min(x, x + n);
  for (int64_t i = 1; i < n; ++i) prefix_min[i] = std::min(prefix_min[i - 1], x[i]);
  for (int64_t i = n - 2; i >= 0; --i) suffix_min[i] = std::min(suffix_min[i + 1], x[i]);
  std::vector<int64_t> diff(static_cast<size_t>(L + 2), 0);
  for (int64_t i = 1; i + 1 < n; ++i) {
    const int64_t pl = nearest_left[static_cast<size_t>(i)], nr = nearest_right[static_cast<size_t>(i)];
    if (pl < 0 || nr >= n) continue;  // no smaller sample on one side: never a maximum
    const T v = x[i];
    // First j with prefix_min[j] < v, last j with suffix_min[j] < v.
    const int64_t fl = std::partition_point(prefix_min.begin(), prefix_min.begin() + i,
                                            [v](T m) { return m >= v; }) - prefix_min.begin();
    const int64_t fr = std::partition_point(suffix_min.begin() + i + 1, suffix_min.end(),
                                            [v](T m) { return m < v; }) - suffix_min.begin() - 1;
    const int64_t lo = std::max(i - pl, nr - i);
    const int64_t hi = std::min({i - fl, fr - i, L});
    if (lo > hi) continue;
    ++diff[static_cast<size_t>(lo)];
    --diff[static_cast<size_t>(hi + 1)];
  }
  int64_t run = 0;
  for (int64_t k = 1; k <= L; ++k) {
    run += diff[static_cast<size_t>(k)];
    bound[static_cast<size_t>(k)] = std::min(run, residue_bound(n, k));
  }
  return bound;
}

// Counts rows on the float64 samples at first and on their ranks (built once, on the first
// call of use_ranks) after that: a search that ends within a few rows needs no sort.
class RowCounter {
 public:
  RowCounter(const double* p, int64_t n, AmpdKernel kernel) : p_(p), n_(n), kernel_(kernel) {}
  void use_ranks() {
    if (mode_ != Mode::kSamples || kernel_ == AmpdKernel::kFloat64) return;
    if (n_ < 32768) {
      r16_ = dense_ranks<int16_t>(p_, n_);
      mode_ = Mode::kRanks16;
    } else {
      if (n_ > std::numeric_limits<int32_t>::max()) throw ShapeError("ampd: more than 2^31 - 1 samples");
      r32_ = dense_ranks<int32_t>(p_, n_);
      mode_ = Mode::kRanks32;
    }
  }
  int64_t operator()(int64_t k, int64_t floor, int64_t& compared) const {
    switch (mode_) {
      case Mode::kRanks16: return count_row(r16_.data(), n_, k, floor, kernel16(kernel_), compared);
      case Mode::kRanks32: return count_row(r32_.data(), n_, k, floor, kernel32(kernel_), compared);
      default: return count_row(p_, n_, k, floor, count_float64, compared);
    }
  }

 private:
  enum class Mode { kSamples, kRanks16, kRanks32 };
  const double* p_;
  int64_t n_;
  AmpdKernel kernel_;
  Mode mode_ = Mode::kSamples;
  std::vector<int16_t> r16_;
  std::vector<int32_t> r32_;
};

// Steps 2–4 on the float64 samples p.
void search_scales(const double* p, int64_t n, int64_t L, AmpdKernel kernel, AmpdResult& result) {
  const auto bound = count_bounds(p, n, L);
  // Suffix maxima of the bound: once the best count reaches it, no later scale can win.
  std::vector<int64_t> suffix(static_cast<size_t>(L + 2), 0);
  for (int64_t k = L; k >= 1; --k) suffix[k] = std::max(suffix[k + 1], bound[k]);

  RowCounter counter(p, n, kernel);
  std::vector<int64_t> counts(static_cast<size_t>(L + 1), -1), compared(static_cast<size_t>(L + 1), 0);
  int64_t best = 0, best_k = 0;
  // Blocks of 1, 2, 4, … 64 rows: the first rows set the floor for the bound early (a signal
  // with one maximum per scale stops after row 1), later blocks give the threads enough work.
  for (int64_t k0 = 1, block = 1; k0 <= L; k0 += block, block = std::min<int64_t>(2 * block, 64)) {
    if (suffix[k0] <= best) break;
    if (block >= 8) counter.use_ranks();
    const int64_t k1 = std::min(L + 1, k0 + block);
    const int64_t floor_count = best;
    // A row whose bound is ≤ the best count of an earlier scale cannot be the (first) argmax;
    // neither can one abandoned by count_row (c_k ≤ floor_count).
    core::parallel_for(k0, k1, 4, [&](int64_t b, int64_t e) {  // blocks of up to 4 rows: inline
      for (int64_t k = b; k < e; ++k)
        if (bound[k] > floor_count) counts[k] = counter(k, floor_count, compared[k]);
    });
    for (int64_t k = k0; k < k1; ++k) {
      if (counts[k] != -1) ++result.scales_counted;
      result.comparisons += compared[k];
      if (counts[k] > best) best = counts[k], best_k = k;
    }
  }
  if (best_k == 0) return;  // no maximum at any scale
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
}

int64_t scale_limit(int64_t n, int64_t max_scale) {
  int64_t L = (n + 1) / 2 - 1;  // ⌈N/2⌉ − 1
  if (max_scale > 0) L = std::min(L, max_scale);
  return std::max<int64_t>(L, 0);
}

}  // namespace

bool ampd_kernel_supported(AmpdKernel kernel) {
  switch (kernel) {
    case AmpdKernel::kAuto:
    case AmpdKernel::kBaseline:
    case AmpdKernel::kFloat64:
      return true;
#ifdef MOTION_AMPD_X86
    case AmpdKernel::kAvx2:
      return __builtin_cpu_supports("avx2");
    case AmpdKernel::kAvx512:
      return __builtin_cpu_supports("avx512f") && __builtin_cpu_supports("avx512bw");
#endif
    default:
      return false;
  }
}

AmpdKernel ampd_auto_kernel() {
  static const AmpdKernel best = [] {
    if (ampd_kernel_supported(AmpdKernel::kAvx512)) return AmpdKernel::kAvx512;
    if (ampd_kernel_supported(AmpdKernel::kAvx2)) return AmpdKernel::kAvx2;
    return AmpdKernel::kBaseline;
  }();
  return best;
}

const char* ampd_kernel_name(AmpdKernel kernel) {
  switch (kernel) {
    case AmpdKernel::kAuto: return "auto";
    case AmpdKernel::kAvx512: return "avx512";
    case AmpdKernel::kAvx2: return "avx2";
    case AmpdKernel::kBaseline: return "baseline";
    case AmpdKernel::kFloat64: return "float64";
  }
  return "?";
}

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
  const AmpdKernel kernel = resolve(options.kernel);
  const int64_t L = scale_limit(n, options.max_scale);
  result.max_scale = L;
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

  search_scales(p, n, L, kernel, result);
  return result;
}

std::vector<int64_t> ampd_count_bounds(const torch::Tensor& signal, int64_t max_scale) {
  if (signal.dim() != 1)
    throw ShapeError("ampd_count_bounds: expected a 1-D signal, got shape " + std::string(c10::str(signal.sizes())));
  auto x = signal.to(torch::kFloat64).contiguous();
  if (x.isnan().any().item<bool>()) throw ShapeError("ampd_count_bounds: the signal contains NaN");
  const int64_t n = x.size(0);
  return count_bounds(x.data_ptr<double>(), n, scale_limit(n, max_scale));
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
