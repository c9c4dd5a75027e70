#pragma once
// Peak detection by AMPD (automatic multiscale-based peak detection, Scholkmann, Boss & Wolf,
// Algorithms 5(4), 2012), as docs/metrics.md states them, the peaks behind the thesis's TWV metric.
//
// For a signal x of N samples (0-based indices):
//   1. x is linearly detrended (least-squares line removed, as scipy.signal.detrend).
//   2. Scales k = 1..L, L = ⌈N/2⌉ − 1. Sample i is a "maximum at scale k" when
//      k ≤ i ≤ N−1−k and x_i > x_{i−k} and x_i > x_{i+k} (strict). The scalogram entry is
//      m_{k,i} = 0 at a maximum and 1 elsewhere (the deterministic form of the paper's
//      random r + α, α = 1, outside the valid range), so γ_k = Σ_i m_{k,i} = N − c_k with
//      c_k the number of maxima at scale k.
//   3. λ = argmin_k γ_k (the smallest such k on ties).
//   4. The peaks are the i that are maxima at every scale k = 1..λ (the paper's zero column
//      standard deviation over the first λ rows).
// A signal with N < 3 or without any maximum (e.g. constant) has no peaks (λ = 0).
//
// Cost: the scalogram is never stored (O(N) memory). The search compares the samples' dense
// ranks (equal values share a rank, so every comparison, ties included, is unchanged) as int16
// when N < 32768, else int32, with the widest vector unit of the CPU (AVX-512BW, AVX2 or the
// x86-64 baseline SSE2, chosen at run time; the first 7 rows compare the float64 samples, so a
// search that ends there sorts nothing). Rows whose upper bound on c_k cannot beat the best
// count so far are skipped exactly, and a row being counted is abandoned (in chunks of 4096
// positions) once its count plus the most maxima the rest of the row can hold cannot. Two bounds, both computed for every k in O(N log N) before
// the search: (a) no two maxima at scale k are k apart, so c_k ≤ Σ_r ⌊(n_r − 1)/2⌋ over the k
// residue classes of lengths n_r; (b) a maximum at scale k at i needs a smaller sample within
// distance k on each side, i.e. k ≥ max(i − pl_i, nl_i − i) for the nearest smaller samples
// pl_i < i < nl_i, and k ≤ min(i − fl_i, fr_i − i) for the farthest ones fl_i, fr_i, so c_k ≤
// #{i : that interval holds k}. The search stops once the suffix maximum of the bound is ≤ the
// best count. The final peak test walks only the candidates through scales 1..λ, O(N·λ). The
// scale search is still Θ(N·L) comparisons for some signals (≈ N²/4; docs/metrics.md);
// `max_scale` bounds L for O(N·max_scale) when the caller knows the longest period of interest
// (default 0 = the paper's L).
#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace motion::eval {

// The loop that counts c_k. Every kernel gives identical results; the choice only changes speed.
enum class AmpdKernel {
  kAuto,      // ranks with the widest supported one of kAvx512, kAvx2, kBaseline
  kAvx512,    // ranks, AVX-512BW (512-bit vectors)
  kAvx2,      // ranks, AVX2 (256-bit)
  kBaseline,  // ranks, the x86-64 baseline (SSE2, 128-bit; the only one off x86)
  kFloat64,   // the float64 samples themselves, x86-64 baseline (2 per 128-bit compare)
};

// True when this CPU runs `kernel` (kAuto, kBaseline and kFloat64 always).
bool ampd_kernel_supported(AmpdKernel kernel);
// The kernel kAuto resolves to on this CPU.
AmpdKernel ampd_auto_kernel();
// "auto", "avx512", "avx2", "baseline", "float64".
const char* ampd_kernel_name(AmpdKernel kernel);

struct AmpdOptions {
  bool detrend = true;    // remove the least-squares line first (paper, step 1)
  int64_t max_scale = 0;  // 0 = L = ⌈N/2⌉ − 1; otherwise min(max_scale, L)
  AmpdKernel kernel = AmpdKernel::kAuto;  // UsageError if this CPU lacks it
};

struct AmpdResult {
  std::vector<int64_t> peaks;  // ascending sample indices
  int64_t scale = 0;           // λ (0 when there are no maxima)
  int64_t max_scale = 0;       // the L actually searched
  int64_t scales_counted = 0;  // rows k whose counting began (the others were bounded out)
  int64_t comparisons = 0;     // positions i tested over all rows (the search's cost)
};

// AMPD of a 1-D signal (any floating dtype, computed in float64). ShapeError unless 1-D.
AmpdResult ampd(const torch::Tensor& x, const AmpdOptions& options = {});
// Convenience: ampd(x).peaks.
std::vector<int64_t> find_peaks(const torch::Tensor& x, const AmpdOptions& options = {});

// The upper bounds on c_k used by the search, for k = 0..L of `x` as given (no detrending;
// entry 0 is 0): min of bounds (a) and (b) above. Exposed for tests: c_k ≤ bound_k for all k.
std::vector<int64_t> ampd_count_bounds(const torch::Tensor& x, int64_t max_scale = 0);

// x minus its least-squares line a + b·i over i = 0..N−1, float64 [N].
torch::Tensor detrend_linear(const torch::Tensor& x);

// Keeps the indices p with mask[p] true (mask: 1-D bool/0-1 tensor; ShapeError if an index is
// out of range).
std::vector<int64_t> select_peaks(const std::vector<int64_t>& peaks, const torch::Tensor& mask);

}  // namespace motion::eval
