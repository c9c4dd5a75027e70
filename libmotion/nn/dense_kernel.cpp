#include "libmotion/nn/dense_kernel.h"

#include <immintrin.h>

#include <algorithm>
#include <cmath>
#include <cstring>
#include <vector>

#include "libmotion/core/parallel.h"

// SLEEF's vector tanh (libsleef, as declared in sleef.h). The header declares its AVX2 and
// AVX-512 functions only when the whole file is compiled for them; this file targets them per
// function instead and checks the CPU at run time.
extern "C" {
__m512 Sleef_tanhf16_u10(__m512);
__m256 Sleef_tanhf8_u10(__m256);
__m256d Sleef_tanhd4_u10(__m256d);
}

namespace motion::nn::detail {

namespace {

// Chunks handed to the threads: whole 64-byte lines.
constexpr int64_t kTanhChunk = int64_t{1} << 14;
// Rows per block of the row-wise passes (bias rows, tanh backward), chosen so a block has about
// this many elements; the backward's bias-gradient partial sums are added in block order.
constexpr int64_t kRowBlockElements = int64_t{1} << 15;

int64_t rows_per_block(int64_t cols) { return std::max<int64_t>(1, kRowBlockElements / cols); }

int threads_for(int64_t elements, int threads) {
  return static_cast<int>(
      std::clamp<int64_t>(threads, 1, std::max<int64_t>(1, elements / kMinElementsPerThread)));
}

// --- tanh ---------------------------------------------------------------------------------
// LibTorch's CPU tanh (its vml map over the contiguous data) applies the vector function to
// every element, the last n mod 8 (4 for double) through one zero-padded vector; its AVX2
// kernel calls Sleef_tanhf8_u10 / Sleef_tanhd4_u10. Sleef_tanhf16_u10 gave the same bits as
// Sleef_tanhf8_u10 on every float in ±[0, 12] (checked once, 1.25e9 values; beyond, both
// give ±1). The functions are lane by lane, so any split into blocks gives the same values;
// tests/nn/dense_test.cpp compares with torch::tanh.
[[gnu::target("avx512f")]] void tanh_f16(float* y, int64_t n) {
  int64_t i = 0;
  for (; i + 16 <= n; i += 16) _mm512_storeu_ps(y + i, Sleef_tanhf16_u10(_mm512_loadu_ps(y + i)));
  if (i < n) {
    alignas(64) float pad[16] = {};
    std::copy(y + i, y + n, pad);
    _mm512_store_ps(pad, Sleef_tanhf16_u10(_mm512_load_ps(pad)));
    std::copy(pad, pad + (n - i), y + i);
  }
}
[[gnu::target("avx2,fma")]] void tanh_f8(float* y, int64_t n) {
  int64_t i = 0;
  for (; i + 8 <= n; i += 8) _mm256_storeu_ps(y + i, Sleef_tanhf8_u10(_mm256_loadu_ps(y + i)));
  if (i < n) {
    alignas(32) float pad[8] = {};
    std::copy(y + i, y + n, pad);
    _mm256_store_ps(pad, Sleef_tanhf8_u10(_mm256_load_ps(pad)));
    std::copy(pad, pad + (n - i), y + i);
  }
}
[[gnu::target("avx2,fma")]] void tanh_d4(double* y, int64_t n) {
  int64_t i = 0;
  for (; i + 4 <= n; i += 4) _mm256_storeu_pd(y + i, Sleef_tanhd4_u10(_mm256_loadu_pd(y + i)));
  if (i < n) {
    alignas(32) double pad[4] = {};
    std::copy(y + i, y + n, pad);
    _mm256_store_pd(pad, Sleef_tanhd4_u10(_mm256_load_pd(pad)));
    std::copy(pad, pad + (n - i), y + i);
  }
}

bool has_avx2() { return __builtin_cpu_supports("avx2") && __builtin_cpu_supports("fma"); }

void tanh_span(float* y, int64_t n) {
  static const int level = __builtin_cpu_supports("avx512f") ? 2 : has_avx2() ? 1 : 0;
  if (level == 2) tanh_f16(y, n);
  else if (level == 1) tanh_f8(y, n);
  else for (int64_t i = 0; i < n; ++i) y[i] = std::tanh(y[i]);
}

void tanh_span(double* y, int64_t n) {
  static const bool avx2 = has_avx2();
  if (avx2) tanh_d4(y, n);
  else for (int64_t i = 0; i < n; ++i) y[i] = std::tanh(y[i]);
}

template <typename T>
void tanh_run(T* y, int64_t n, int threads) {
  const int64_t chunks = (n + kTanhChunk - 1) / kTanhChunk;
  core::parallel_chunks(chunks, threads_for(n, threads), [y, n](int64_t c) {
    const int64_t begin = c * kTanhChunk;
    tanh_span(y + begin, std::min(n, begin + kTanhChunk) - begin);
  });
}

// --- tanh backward --------------------------------------------------------------------------
template <typename T>
[[gnu::always_inline]] inline void backward_rows(const T* __restrict gy, const T* __restrict y,
                                                 T* __restrict gz, T* __restrict sum, int64_t rows,
                                                 int64_t cols) {
  if (sum) std::fill(sum, sum + cols, T(0));
  for (int64_t r = 0; r < rows; ++r) {
    const T* a = gy + r * cols;
    const T* b = y + r * cols;
    T* out = gz + r * cols;
    for (int64_t j = 0; j < cols; ++j) out[j] = a[j] * (T(1) - b[j] * b[j]);
    if (sum)
      for (int64_t j = 0; j < cols; ++j) sum[j] += out[j];
  }
}

template <typename T>
[[gnu::target("avx2,fma")]] void backward_rows_avx2(const T* gy, const T* y, T* gz, T* sum,
                                                    int64_t rows, int64_t cols) {
  backward_rows(gy, y, gz, sum, rows, cols);
}

template <typename T>
void backward_rows_default(const T* gy, const T* y, T* gz, T* sum, int64_t rows, int64_t cols) {
  backward_rows(gy, y, gz, sum, rows, cols);
}

template <typename T>
void backward_run(const T* gy, const T* y, T* gz, T* gb, int64_t rows, int64_t cols, int threads) {
  if (rows <= 0 || cols <= 0) {
    if (gb) std::fill(gb, gb + std::max<int64_t>(cols, 0), T(0));
    return;
  }
  static const bool avx2 = has_avx2();
  const int64_t block = rows_per_block(cols);
  const int64_t blocks = (rows + block - 1) / block;
  std::vector<T> partial(gb ? static_cast<size_t>(blocks * cols) : 0);
  core::parallel_chunks(blocks, threads_for(rows * cols, threads), [&](int64_t c) {
    const int64_t r0 = c * block, n = std::min(rows, r0 + block) - r0;
    T* sum = gb ? partial.data() + c * cols : nullptr;
    if (avx2)
      backward_rows_avx2(gy + r0 * cols, y + r0 * cols, gz + r0 * cols, sum, n, cols);
    else
      backward_rows_default(gy + r0 * cols, y + r0 * cols, gz + r0 * cols, sum, n, cols);
  });
  if (gb) {
    std::copy(partial.begin(), partial.begin() + cols, gb);
    for (int64_t c = 1; c < blocks; ++c) {
      const T* p = partial.data() + c * cols;
      for (int64_t j = 0; j < cols; ++j) gb[j] += p[j];
    }
  }
}

// --- bias rows --------------------------------------------------------------------------------
template <typename T>
void fill_run(T* out, const T* bias, int64_t rows, int64_t cols, int threads) {
  if (rows <= 0 || cols <= 0) return;
  const int64_t block = rows_per_block(cols);
  const int64_t blocks = (rows + block - 1) / block;
  core::parallel_chunks(blocks, threads_for(rows * cols, threads), [=](int64_t c) {
    const int64_t end = std::min(rows, (c + 1) * block);
    for (int64_t r = c * block; r < end; ++r)
      std::memcpy(out + r * cols, bias, static_cast<size_t>(cols) * sizeof(T));
  });
}

}  // namespace

void fill_rows(float* out, const float* bias, int64_t rows, int64_t cols, int threads) {
  fill_run(out, bias, rows, cols, threads);
}
void fill_rows(double* out, const double* bias, int64_t rows, int64_t cols, int threads) {
  fill_run(out, bias, rows, cols, threads);
}
void tanh_inplace(float* y, int64_t n, int threads) { tanh_run(y, n, threads); }
void tanh_inplace(double* y, int64_t n, int threads) { tanh_run(y, n, threads); }
void tanh_backward(const float* gy, const float* y, float* gz, float* gb, int64_t rows,
                   int64_t cols, int threads) {
  backward_run(gy, y, gz, gb, rows, cols, threads);
}
void tanh_backward(const double* gy, const double* y, double* gz, double* gb, int64_t rows,
                   int64_t cols, int threads) {
  backward_run(gy, y, gz, gb, rows, cols, threads);
}

}  // namespace motion::nn::detail
