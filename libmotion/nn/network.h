#pragma once
// The common face of every trainable network of libmotion, so that one trainer
// (libmotion/train/trainer.h) and one factory (libmotion/nn/factory.h) serve the CCCAE, the
// double DCCCAE, the regressors and the post-filter alike.
//
// A network consumes batches cut from aligned frame streams X [T, dx] (features) and
// Y [T, dy] (motion). `layout()` says how: the input of item t is the stack of frames
// X[t−input_before .. t+input_after] flattened to [(input_before+input_after+1)·dx], the target
// the stack Y[t−target_before .. t+target_after] flattened likewise; with sequence_length L > 0
// items are runs of L consecutive frames ([B, L, ...], for recurrent networks).
// `target_is_input` networks (the post-filter) take their input windows from Y.
#include <torch/nn/module.h>
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

namespace motion::nn {

struct DataLayout {
  int64_t input_before = 0;     // frames of context before t in the input stack
  int64_t input_after = 0;      // frames of context after t
  int64_t target_before = 0;    // frames before t in the target stack
  int64_t target_after = 0;     // frames after t
  int64_t sequence_length = 0;  // 0: independent items; L > 0: runs of L frames
  bool target_is_input = false; // input windows come from Y (autoencoders of motion)
  int64_t input_frames() const { return input_before + input_after + 1; }
  int64_t target_frames() const { return target_before + target_after + 1; }
};

// A loss and its named parts (logged per epoch), all 0-dim tensors.
struct LossTerms {
  torch::Tensor total;
  std::vector<std::pair<std::string, torch::Tensor>> terms;
};

class NetworkImpl : public torch::nn::Module {
 public:
  ~NetworkImpl() override = default;
  // Configuration name of the network type ("cccae", "regressor", ...).
  virtual std::string kind() const = 0;
  virtual DataLayout layout() const = 0;
  // Loss of one batch (input and target shaped as layout() describes).
  virtual LossTerms loss(const torch::Tensor& input, const torch::Tensor& target) = 0;
  // Loss of a batch of runs of frames where only positions with mask[b, l] true count (ch. 3:
  // training uses the frames where the target speaks; a recurrent state still runs through
  // every frame). input [B, L, ...], target [B, L, ...], mask [B, L] bool. Networks without
  // sequence items throw ShapeError (default).
  virtual LossTerms masked_loss(const torch::Tensor& input, const torch::Tensor& target,
                                const torch::Tensor& mask);
  // The network's output for an input batch (no loss terms); shapes per network.
  virtual torch::Tensor predict(const torch::Tensor& input) = 0;
  // Layer-wise pre-training (Takaki & Yamagishi 2016): number of shallower stages trained
  // before the full network (0 = not supported), and the stage to use: 0..stages−1 select a
  // shallower network sharing the full one's layers, −1 the full network.
  virtual int64_t pretrain_stages() const { return 0; }
  virtual void set_pretrain_stage(int64_t stage) {}
  // Parameters trained in the current stage (default: all).
  virtual std::vector<torch::Tensor> stage_parameters() { return parameters(); }
  // Per-dimension variance of the target (flattened target layout) used by the losses that
  // are normalised by the ground-truth variance; the trainer sets it from the training set.
  // Networks without such a loss ignore it.
  virtual void set_target_variance(const torch::Tensor& variance) {}
};

// MSE normalised by the ground-truth variance (thesis ch. 4; NMSE in docs/metrics.md):
// mean over dims d of mean over items of (pred−target)²/var_d. pred, target [..., D];
// variance [D] (undefined = ones). Variances below 1e-12 count as 1e-12.
torch::Tensor normalized_mse(const torch::Tensor& pred, const torch::Tensor& target,
                             const torch::Tensor& variance);
// The same over the positions where mask is true: pred, target [B, L, D], mask [B, L] bool;
// Σ_{b,l: mask} mean_d (pred−target)²/var_d divided by the number of masked positions
// (0, still attached to the graph, when there is none).
torch::Tensor normalized_mse(const torch::Tensor& pred, const torch::Tensor& target,
                             const torch::Tensor& variance, const torch::Tensor& mask);

}  // namespace motion::nn
