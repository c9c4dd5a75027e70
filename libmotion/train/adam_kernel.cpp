#include "libmotion/train/adam_kernel.h"

#include <pthread.h>
#include <sched.h>

#include <algorithm>
#include <atomic>
#include <cmath>
#include <system_error>
#include <thread>

namespace motion::train::detail {

namespace {

constexpr int64_t kChunkElements = int64_t{1} << 16;

template <typename T>
void update(const AdamSpan<T>& s, int64_t begin, int64_t end) {
  T* __restrict p = s.p;
  const T* __restrict g = s.g;
  T* __restrict m = s.m;
  T* __restrict v = s.v;
  const T b1 = s.b1, b2 = s.b2, c1 = T(1) - s.b1, c2 = T(1) - s.b2;
  const T step = s.step_size, inv = s.inv_sqrt_bc2, eps = s.eps, wd = s.wd;
  // Two loops rather than a select per element, so that both vectorise.
  if (wd == T(0)) {
    for (int64_t i = begin; i < end; ++i) {
      const T gi = g[i];
      const T mi = b1 * m[i] + c1 * gi;
      const T vi = b2 * v[i] + c2 * gi * gi;
      m[i] = mi;
      v[i] = vi;
      p[i] -= step * mi / (std::sqrt(vi) * inv + eps);
    }
  } else {
    for (int64_t i = begin; i < end; ++i) {
      const T gi = g[i] + wd * p[i];
      const T mi = b1 * m[i] + c1 * gi;
      const T vi = b2 * v[i] + c2 * gi * gi;
      m[i] = mi;
      v[i] = vi;
      p[i] -= step * mi / (std::sqrt(vi) * inv + eps);
    }
  }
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

// The CPUs this thread may run on, minus the one it runs on now; false if that leaves none.
bool others_than_current(cpu_set_t& set) {
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) != 0) return false;
  const int here = sched_getcpu();
  if (here < 0) return false;
  CPU_CLR(here, &set);
  return CPU_COUNT(&set) > 0;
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
  // Chunks handed out one at a time, so that a thread sharing its core with another process's
  // (or OpenBLAS's spinning) thread simply takes fewer of them. Chunks are whole 64-byte lines,
  // so no two threads write the same cache line.
  const int64_t chunks = (total + kChunkElements - 1) / kChunkElements;
  std::atomic<int64_t> next{0};
  auto work = [&spans, &next, chunks, total] {
    for (int64_t c = next.fetch_add(1); c < chunks; c = next.fetch_add(1))
      update_range(spans, c * kChunkElements, std::min(total, (c + 1) * kChunkElements));
  };
  std::vector<std::thread> workers;
  workers.reserve(static_cast<size_t>(n - 1));
  // Helpers start on CPUs other than the caller's: left to itself the scheduler may place a new
  // thread beside its creator when the other cores look busy (OpenBLAS's idle threads spin).
  cpu_set_t others;
  const bool pin = others_than_current(others);
  for (int k = 1; k < n; ++k) {
    try {
      workers.emplace_back([&work, &others, pin] {
        if (pin) pthread_setaffinity_np(pthread_self(), sizeof(others), &others);
        work();
      });
    } catch (const std::system_error&) {
      break;  // fewer threads: the chunks are taken by those that run
    }
  }
  work();
  for (auto& w : workers) w.join();
}

}  // namespace

void adam_update(const std::vector<AdamSpan<float>>& spans, int threads) { run(spans, threads); }
void adam_update(const std::vector<AdamSpan<double>>& spans, int threads) { run(spans, threads); }

}  // namespace motion::train::detail
