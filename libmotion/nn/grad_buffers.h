#pragma once
// Zeroed weight-gradient buffers handed from the optimiser back to the dense layers' next
// backward pass, so that the weight gradient is accumulated onto zeros (BLAS β = 1) instead
// of written into a fresh tensor, which the BLAS first zeroes in a pass of its own (β = 0).
//
// The cycle: nn::dense's backward (nn/layers.h) takes the buffer kept for its weight, if any,
// accumulates gzᵀ·x onto it and returns it as the weight's gradient; it also marks the weight
// as one whose buffer is worth keeping. train::FusedAdam with recycled gradients
// (train/optim.h) reads each marked gradient in its update pass and writes zeros behind it,
// then gives the buffer back here and leaves the parameter without a gradient. Adding onto
// zeros gives the same values, bit for bit, as the product written fresh.
//
// Buffers are kept per leaf weight tensor (by identity, held weakly: a weight that is freed
// frees its buffer at the next call here). Thread-safe.
#include <torch/types.h>

namespace motion::nn::grad_buffers {

// The zeroed buffer kept for `weight` (the same sizes, dtype and device, contiguous), removed
// from the store; undefined if there is none. Marks `weight` (a leaf) as one to keep a buffer for.
torch::Tensor take(const torch::Tensor& weight);

// Whether take() has marked `weight`.
bool wanted(const torch::Tensor& weight);

// Keeps `zeroed` (all zeros, contiguous, the sizes of `weight`) for the next take(weight).
// Ignored unless `weight` is marked.
void give(const torch::Tensor& weight, torch::Tensor zeroed);

// Drops every buffer and mark.
void clear();

// Buffers kept now (for tests).
size_t kept();

}  // namespace motion::nn::grad_buffers
