#pragma once
// The element-wise Adam update of FusedAdam (train/optim.h), kept free of LibTorch so that its
// translation unit can be compiled for vectorisation (-fno-math-errno: the square root becomes
// one SIMD instruction instead of a libm call per element) without the precompiled header.
//
// For every element i of a span, in this order and rounding (the same as torch::optim::Adam):
//   g ← g + wd·p  (only when wd ≠ 0)
//   m ← β1·m + (1−β1)·g;  v ← β2·v + (1−β2)·g²;  p ← p − step_size · m / (√v · inv_sqrt_bc2 + ε)
// with step_size = lr / (1 − β1^t) and inv_sqrt_bc2 = 1 / √(1 − β2^t).
#include <cstdint>
#include <vector>

namespace motion::cpu {

template <typename T>
struct AdamSpan {
  T* p;
  const T* g;
  T* m;
  T* v;
  int64_t n;
  T b1, b2, step_size, inv_sqrt_bc2, eps, wd;
};

// Updates elements [first, last) of the concatenation of all spans. Every element's result
// depends on that element alone, so any split of the range among threads gives the same values.
void adam_update(const std::vector<AdamSpan<float>>& spans, int64_t first, int64_t last);
void adam_update(const std::vector<AdamSpan<double>>& spans, int64_t first, int64_t last);

}  // namespace motion::cpu
