#pragma once
// One LSTM layer over whole runs of frames, as the chapter-4 regressors MR and MR2 train it
// (thesis ch. 4: a unidirectional LSTM layer in place of a dense one), with its own
// forward and backward pass (libmotion/cpu/README.md: why, and what it gains).
//
// The same function as torch::lstm for one layer, batch first, gates in LibTorch's order
// i, f, g, o:
//   a_t = x_t·w_ihᵀ + b_ih + h_{t−1}·w_hhᵀ + b_hh;  i, f, o = σ(a_t's blocks), g = tanh(a_t's block)
//   c_t = f ⊙ c_{t−1} + i ⊙ g;  h_t = o ⊙ tanh(c_t)
// The input's share of all steps' gates is one matrix product, and so are the weight
// gradients of backward (w_ihᵀ and w_hhᵀ over all steps at once) and the input gradient,
// where LibTorch's autograd of torch::lstm makes one small product and one addition per step
// for w_hh. The per-step products ([B, H]·[H, 4H] forward, [B, 4H]·[4H, H] backward) run with
// the BLAS on one thread (cpu/blas_threads.h): on this 2-core machine its second thread
// made each of them 2.5-4x slower.
#include <torch/types.h>

#include <tuple>

namespace motion::cpu {

// x [B, L, in] (batch first); h0, c0 [B, H], or undefined for zeros; w_ih [4H, in],
// w_hh [4H, H], b_ih, b_hh [4H] (torch::nn::LSTM's parameters of one layer). Returns
// (y [B, L, H], h_L [B, H], c_L [B, H]). CPU float32 or float64, differentiable in every
// input (no second derivatives: a backward under create_graph throws). Values and gradients
// equal torch::lstm's to rounding (tests/cpu/lstm_test.cpp).
std::tuple<torch::Tensor, torch::Tensor, torch::Tensor> lstm_layer(
    const torch::Tensor& x, const torch::Tensor& h0, const torch::Tensor& c0,
    const torch::Tensor& w_ih, const torch::Tensor& w_hh, const torch::Tensor& b_ih,
    const torch::Tensor& b_hh);

}  // namespace motion::cpu
