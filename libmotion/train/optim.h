#pragma once
// Adam with one fused pass per parameter tensor: the same update as torch::optim::Adam
// (Kingma & Ba 2015, PyTorch's form, including weight decay as an L2 term added to the
// gradient), state and serialisation, but each step reads every parameter, gradient and
// moment once and writes them once, with no temporary tensors (torch::optim::Adam makes eight
// passes and allocates two temporaries the size of the parameter per step; on the 4096-wide
// FNN M, 17.4 M parameters, that was a third of the step: docs/performance.md).
//
//   m ← β1·m + (1−β1)·g;  v ← β2·v + (1−β2)·g²
//   p ← p − lr/(1−β1^t) · m / (√v / √(1−β2^t) + ε)
//
// float32 / float64 contiguous CPU tensors take the fused path (cpu/adam_kernel.h: one
// vectorised loop over all of them, split by core::parallel_for over LibTorch's intra-op
// threads); anything else (and amsgrad) falls back to torch::optim::Adam's update, one tensor
// at a time. The result does not depend on the thread count. zero_grad_to_none() drops the
// gradients (set to none) instead of zeroing them, so backward writes fresh gradients rather
// than adding to zeros.
#include <torch/optim/adam.h>

namespace motion::train {

class FusedAdam : public torch::optim::Adam {
 public:
  using torch::optim::Adam::Adam;
  torch::Tensor step(LossClosure closure = nullptr) override;
  // Gradients set to undefined (the next backward allocates them).
  void zero_grad_to_none();
};

}  // namespace motion::train
