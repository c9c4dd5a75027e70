#pragma once
// The element-wise passes of the dense layers (nn/layers.h dense()), kept free of LibTorch: the
// translation unit is compiled without the precompiled header and with -fno-math-errno, and
// calls SLEEF's vector tanh directly: the same function LibTorch's CPU tanh kernel calls, so
// tanh_inplace gives torch::tanh's results bit for bit (on a contiguous tensor, one intra-op
// thread). Each pass runs on up to `threads` threads (core/parallel.h); every result is the
// same for any thread count.
#include <cstdint>

namespace motion::nn::detail {

// Below this many elements per thread a pass uses fewer threads (handing work to a helper
// costs 30–40 µs, core/parallel.h).
inline constexpr int64_t kMinElementsPerThread = int64_t{1} << 16;

// out[r, :] = bias for every row r of the row-major [rows, cols] array out.
void fill_rows(float* out, const float* bias, int64_t rows, int64_t cols, int threads);
void fill_rows(double* out, const double* bias, int64_t rows, int64_t cols, int threads);

// y[i] ← tanh(y[i]) for i < n, by SLEEF's 1-ulp vector tanh as LibTorch's kernel (std::tanh
// on a CPU without AVX2 and FMA).
void tanh_inplace(float* y, int64_t n, int threads);
void tanh_inplace(double* y, int64_t n, int threads);

// The gradient of tanh for row-major [rows, cols] arrays: gz = gy ⊙ (1 − y²), y the forward
// output. If gb is not null, also gb[j] = Σ_r gz[r, j] (the bias gradient): summed in fixed
// blocks of rows, the blocks' sums then added in order.
void tanh_backward(const float* gy, const float* y, float* gz, float* gb, int64_t rows,
                   int64_t cols, int threads);
void tanh_backward(const double* gy, const double* y, double* gz, double* gb, int64_t rows,
                   int64_t cols, int threads);

}  // namespace motion::nn::detail
