#include "libmotion/train/adam_kernel.h"

#include <algorithm>
#include <cmath>

#include "libmotion/core/parallel.h"

namespace motion::train::detail {

namespace {

constexpr int64_t kChunkElements = int64_t{1} << 16;

// One span's elements [begin, end); ZeroG and Decay are template flags so that each of the
// four loops vectorises without a select per element.
template <bool ZeroG, bool Decay, typename T>
void update_loop(const AdamSpan<T>& s, int64_t begin, int64_t end) {
  T* __restrict p = s.p;
  T* __restrict g = s.g;
  T* __restrict m = s.m;
  T* __restrict v = s.v;
  const T b1 = s.b1, b2 = s.b2, c1 = T(1) - s.b1, c2 = T(1) - s.b2;
  const T step = s.step_size, inv = s.inv_sqrt_bc2, eps = s.eps, wd = s.wd;
  for (int64_t i = begin; i < end; ++i) {
    const T gi = Decay ? g[i] + wd * p[i] : g[i];
    if constexpr (ZeroG) g[i] = T(0);
    const T mi = b1 * m[i] + c1 * gi;
    const T vi = b2 * v[i] + c2 * gi * gi;
    m[i] = mi;
    v[i] = vi;
    p[i] -= step * mi / (std::sqrt(vi) * inv + eps);
  }
}

template <typename T>
void update(const AdamSpan<T>& s, int64_t begin, int64_t end) {
  const bool decay = s.wd != T(0);
  if (s.zero_g)
    decay ? update_loop<true, true>(s, begin, end) : update_loop<true, false>(s, begin, end);
  else
    decay ? update_loop<false, true>(s, begin, end) : update_loop<false, false>(s, begin, end);
}

// Elements [first, last) of the concatenation of all spans.
template <typename T>
void update_range(const std::vector<AdamSpan<T>>& spans, int64_t first, int64_t last) {
  int64_t offset = 0;
  for (const auto& s : spans) {
    const int64_t b = std::max<int64_t>(first - offset, 0), e = std::min<int64_t>(last - offset, s.n);
    if (b < e) update(s, b, e);
    offset += s.n;
    if (offset >= last) break;
  }
}

template <typename T>
void run(const std::vector<AdamSpan<T>>& spans, int threads) {
  int64_t total = 0;
  for (const auto& s : spans) total += s.n;
  const int64_t most = std::max<int64_t>(1, total / kMinElementsPerThread);
  const int n = static_cast<int>(std::clamp<int64_t>(threads, 1, most));
  if (n == 1) {
    update_range(spans, 0, total);
    return;
  }
  // Chunks are whole 64-byte lines, so no two threads write the same cache line.
  const int64_t chunks = (total + kChunkElements - 1) / kChunkElements;
  core::parallel_chunks(chunks, n, [&spans, total](int64_t c) {
    update_range(spans, c * kChunkElements, std::min(total, (c + 1) * kChunkElements));
  });
}

}  // namespace

void adam_update(const std::vector<AdamSpan<float>>& spans, int threads) { run(spans, threads); }
void adam_update(const std::vector<AdamSpan<double>>& spans, int threads) { run(spans, threads); }

}  // namespace motion::train::detail
