#pragma once
// The element-wise Adam update of FusedAdam (train/optim.h), kept free of LibTorch so that its
// translation unit can be compiled for vectorisation (-fno-math-errno: the square root becomes
// one SIMD instruction instead of a libm call per element) without the precompiled header.
//
// For every element i of a span, in this order and rounding (the same as torch::optim::Adam):
//   g ← g + wd·p  (only when wd ≠ 0)
//   m ← β1·m + (1−β1)·g;  v ← β2·v + (1−β2)·g²;  p ← p − step_size · m / (√v · inv_sqrt_bc2 + ε)
//   g ← 0  (only with zero_g)
// with step_size = lr / (1 − β1^t) and inv_sqrt_bc2 = 1 / √(1 − β2^t).
#include <cstdint>
#include <vector>

namespace motion::train::detail {

template <typename T>
struct AdamSpan {
  T* p;
  T* g;  // written only with zero_g
  T* m;
  T* v;
  int64_t n;
  T b1, b2, step_size, inv_sqrt_bc2, eps, wd;
  bool zero_g = false;  // write 0 into each g after reading it (recycled gradients)
};

// Updates every span. threads > 1 runs that many threads (the caller's and threads − 1 helpers
// of core::parallel_chunks' pool; all done on return) over the elements of all spans, taking chunks of 2^16
// elements one at a time; with fewer than kMinElementsPerThread elements per thread fewer
// threads are used. Every element's result is the same for any thread count.
inline constexpr int64_t kMinElementsPerThread = int64_t{1} << 18;
void adam_update(const std::vector<AdamSpan<float>>& spans, int threads);
void adam_update(const std::vector<AdamSpan<double>>& spans, int threads);

}  // namespace motion::train::detail
