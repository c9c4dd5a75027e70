#pragma once
// Regressors from (embedded) speech features to motion (thesis ch. 3 and 4).
//  M   (FNN, thesis ch. 3): input = a ±25-frame context (51 frames) of a per-frame feature,
//      flattened; output one frame of motion. (ours) in → 4096 → 2048 → 1024 → 512 → 256 →
//      64 → 3, the thesis naming the 4096- and 64-unit layers.
//  MR  (ch. 4): a unidirectional LSTM (hidden 256, ours) replaces the 4096-unit layer.
//  MR2 (ch. 4): LSTMs replace the 4096- (hidden 256) and 64-unit (hidden 64) layers.
// The output layer is feed-forward and linear. Recurrent regressors run over runs of frames
// [B, L, in] and can carry their state across chunks (streaming); feed-forward ones accept
// [B, in] or [B, L, in] alike. Trained with the MSE normalised by the ground-truth variance.
#include <torch/nn/modules/rnn.h>
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <tuple>
#include <vector>

#include "libmotion/nn/layers.h"
#include "libmotion/nn/network.h"

namespace motion::nn {

struct LayerSpec {
  enum class Kind { kLinear, kLstm };
  Kind kind = Kind::kLinear;
  int64_t units = 0;
  static LayerSpec linear(int64_t n) { return {Kind::kLinear, n}; }
  static LayerSpec lstm(int64_t n) { return {Kind::kLstm, n}; }
  std::string to_string() const;  // "4096" or "lstm256"
};

struct RegressorOptions {
  RegressorOptions(int64_t feature_dim = 30) : feature_dim_(feature_dim) {}  // NOLINT
  TORCH_ARG(int64_t, feature_dim);  // per-frame input feature dims
  TORCH_ARG(int64_t, context) = 25;  // ±frames stacked at the input (51 frames)
  TORCH_ARG(int64_t, output_dim) = 3;
  // ±frames of motion predicted at once (0: one frame, ch. 3). Chapter 5's "7to7" systems
  // (Table 5.3) map a t±3 input to the t±3 motion frames: output_context = 3, the output
  // [B, 7·output_dim] frame-major, overlap-added at synthesis (postfilter.h overlap_blocks).
  TORCH_ARG(int64_t, output_context) = 0;
  TORCH_ARG(std::vector<LayerSpec>, hidden) = default_hidden();
  TORCH_ARG(Activation, activation) = Activation::kTanh;  // (ours)
  TORCH_ARG(double, dropout) = 0.0;
  // Frames per training run of a recurrent regressor (ours: 100 = 1 s at 100 fps).
  TORCH_ARG(int64_t, sequence_length) = 100;
 public:
  int64_t input_dim() const { return feature_dim_ * (2 * context_ + 1); }
  int64_t output_values() const { return output_dim_ * (2 * output_context_ + 1); }  // per item
  bool recurrent() const;
  static std::vector<LayerSpec> default_hidden();  // M's 4096 … 64
  // The thesis's three regressors for a feature of `feature_dim` dims.
  static RegressorOptions m(int64_t feature_dim);
  static RegressorOptions mr(int64_t feature_dim);
  static RegressorOptions mr2(int64_t feature_dim);
};

// One (h, c) pair per LSTM layer, each [1, B, units]; empty = zero initial state.
using RecurrentState = std::vector<std::tuple<torch::Tensor, torch::Tensor>>;

class RegressorImpl : public NetworkImpl {
 public:
  explicit RegressorImpl(const RegressorOptions& options);
  // x [B, in] or [B, L, in] → [B, out] or [B, L, out]; recurrent networks need [B, L, in].
  torch::Tensor forward(const torch::Tensor& x);
  // Recurrent step over a chunk: x [B, L, in], state from the previous chunk (or empty).
  // Returns the output [B, L, out] and the state after the chunk's last frame.
  std::pair<torch::Tensor, RecurrentState> forward_with_state(const torch::Tensor& x,
                                                               const RecurrentState& state);

  std::string kind() const override { return "regressor"; }
  DataLayout layout() const override;
  // Normalised MSE of forward(input) against target ([B, out] or [B, L, out]; out =
  // output_values()).
  LossTerms loss(const torch::Tensor& input, const torch::Tensor& target) override;
  // Normalised MSE over the frames where mask [B, L] is true; the LSTM runs over all frames.
  LossTerms masked_loss(const torch::Tensor& input, const torch::Tensor& target,
                        const torch::Tensor& mask) override;
  torch::Tensor predict(const torch::Tensor& input) override { return forward(input); }
  void set_target_variance(const torch::Tensor& variance) override;

  // Discriminative layer-wise pre-training for feed-forward regressors: stage s uses hidden
  // layers 0..s and a stage head from hidden[s] to the output; 0 stages if recurrent.
  int64_t pretrain_stages() const override;
  void set_pretrain_stage(int64_t stage) override { stage_ = stage; }
  std::vector<torch::Tensor> stage_parameters() override;

  const RegressorOptions& options() const { return options_; }

 private:
  RegressorOptions options_;
  std::vector<torch::nn::Linear> linear_;  // per hidden layer (null for LSTM layers)
  std::vector<torch::nn::LSTM> lstm_;      // per hidden layer (null for linear layers)
  torch::nn::Linear output_{nullptr};
  std::vector<torch::nn::Linear> heads_;   // pre-training heads, one per stage
  torch::Tensor target_variance_;          // buffer [out]
  int64_t stage_ = -1;
};
TORCH_MODULE(Regressor);

}  // namespace motion::nn
