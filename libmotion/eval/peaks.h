#pragma once
// Peak detection by AMPD (automatic multiscale-based peak detection, Scholkmann, Boss & Wolf,
// Algorithms 5(4), 2012), exactly as SPEC §6, the peaks behind the thesis's TWV metric.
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
// Cost: the scalogram is never stored. Each row k is one streaming pass counting c_k (O(N)
// memory in all). Rows whose upper bound on c_k cannot beat the best count so far are
// skipped (exact: the bound is min(N − 2k, Σ_r ⌊(n_r − 1)/2⌋) over the k residue classes
// of lengths n_r, since no two maxima at scale k are k apart). The final peak test walks
// only the candidate samples through scales 1..λ, O(N·λ). A valley-shaped signal
// (non-increasing, then non-decreasing) has no maximum at any scale and is answered in O(N).
// The scale search itself is
// Θ(N·L) comparisons in the worst case (≈ N²/4; it is vectorised and split over the
// intra-op threads); `max_scale` bounds L for O(N·max_scale) when the caller knows the
// longest period of interest (default 0 = the paper's L).
#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace motion::eval {

struct AmpdOptions {
  bool detrend = true;    // remove the least-squares line first (paper, step 1)
  int64_t max_scale = 0;  // 0 = L = ⌈N/2⌉ − 1; otherwise min(max_scale, L)
};

struct AmpdResult {
  std::vector<int64_t> peaks;  // ascending sample indices
  int64_t scale = 0;           // λ (0 when there are no maxima)
  int64_t max_scale = 0;       // the L actually searched
};

// AMPD of a 1-D signal (any floating dtype, computed in float64). ShapeError unless 1-D.
AmpdResult ampd(const torch::Tensor& x, const AmpdOptions& options = {});
// Convenience: ampd(x).peaks.
std::vector<int64_t> find_peaks(const torch::Tensor& x, const AmpdOptions& options = {});

// x minus its least-squares line a + b·i over i = 0..N−1, float64 [N].
torch::Tensor detrend_linear(const torch::Tensor& x);

// Keeps the indices p with mask[p] true (mask: 1-D bool/0-1 tensor; ShapeError if an index is
// out of range).
std::vector<int64_t> select_peaks(const std::vector<int64_t>& peaks, const torch::Tensor& mask);

}  // namespace motion::eval
