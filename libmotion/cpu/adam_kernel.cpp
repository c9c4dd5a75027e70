#include "libmotion/cpu/adam_kernel.h"

#include <algorithm>
#include <cmath>

namespace motion::cpu {

namespace {

// One span's elements [begin, end); Decay is a template flag so that each loop vectorises
// without a select per element.
template <bool Decay, typename T>
void update_loop(const AdamSpan<T>& s, int64_t begin, int64_t end) {
  T* __restrict p = s.p;
  const T* __restrict g = s.g;
  T* __restrict m = s.m;
  T* __restrict v = s.v;
  const T b1 = s.b1, b2 = s.b2, c1 = T(1) - s.b1, c2 = T(1) - s.b2;
  const T step = s.step_size, inv = s.inv_sqrt_bc2, eps = s.eps, wd = s.wd;
  for (int64_t i = begin; i < end; ++i) {
    const T gi = Decay ? g[i] + wd * p[i] : g[i];
    const T mi = b1 * m[i] + c1 * gi;
    const T vi = b2 * v[i] + c2 * gi * gi;
    m[i] = mi;
    v[i] = vi;
    p[i] -= step * mi / (std::sqrt(vi) * inv + eps);
  }
}

template <typename T>
void update_range(const std::vector<AdamSpan<T>>& spans, int64_t first, int64_t last) {
  int64_t offset = 0;
  for (const auto& s : spans) {
    const int64_t b = std::max<int64_t>(first - offset, 0), e = std::min<int64_t>(last - offset, s.n);
    if (b < e) s.wd != T(0) ? update_loop<true>(s, b, e) : update_loop<false>(s, b, e);
    offset += s.n;
    if (offset >= last) break;
  }
}

}  // namespace

void adam_update(const std::vector<AdamSpan<float>>& spans, int64_t first, int64_t last) {
  update_range(spans, first, last);
}
void adam_update(const std::vector<AdamSpan<double>>& spans, int64_t first, int64_t last) {
  update_range(spans, first, last);
}

}  // namespace motion::cpu
