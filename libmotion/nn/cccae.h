#pragma once
// CCCAE: canonical-correlation-constrained autoencoder (thesis ch. 3, eq. 3.1;
// Lu & Shimodaira, Interspeech 2020):
//   Obj = Σ_t ‖X_t − p(f(X_t))‖² − α·CCA(f(X), Y)        (reconstruction kSum, the default)
//   Obj = mean_t ‖X_t − p(f(X_t))‖²/dx − α·CCA(f(X), Y)  (kMean)
// X_t the input frame (ch. 3: one 100-sample 4 kHz waveform vector), f the encoder, p the
// decoder, Y the target view of the same frames (3-D head rotation); the sum runs over the
// batch. α = 0 is the plain AE ("Wav_AE"), α = 1 the CCCAE ("Wav_CCCAE"). Eq. 3.1 sums the
// squared error; the per-element mean (an option) weighs the CCA term B·dx times more at the
// same α (≈ 25 600 at batch 256 and 100 dims), which moves Table 3.1's width trade-off.
// Sizes (ours): 100 → 512 → 256 → 30, decoder mirrored; hidden activation configurable
// (default tanh), bottleneck linear, reconstruction linear.
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "libmotion/nn/cca_loss.h"
#include "libmotion/nn/layers.h"
#include "libmotion/nn/network.h"

namespace motion::nn {

// How the reconstruction error is reduced over the batch and the dims (thesis eq. 3.1: a sum).
enum class Reconstruction { kSum, kMean };
std::string to_string(Reconstruction r);                    // "sum", "mean"
Reconstruction reconstruction_from_string(const std::string& s);  // UsageError naming both
// ‖recon − input‖² reduced as `r`: a sum over every element, or their mean.
torch::Tensor reconstruction_error(const torch::Tensor& recon, const torch::Tensor& input,
                                   Reconstruction r);

struct CccaeOptions {
  CccaeOptions(int64_t input_dim = 100) : input_dim_(input_dim) {}  // NOLINT
  TORCH_ARG(int64_t, input_dim);                                   // dx
  TORCH_ARG(std::vector<int64_t>, hidden) = std::vector<int64_t>{512, 256};  // encoder side
  TORCH_ARG(int64_t, bottleneck) = 30;                             // thesis: 30 of 15/30/60
  TORCH_ARG(Activation, activation) = Activation::kTanh;
  TORCH_ARG(Activation, bottleneck_activation) = Activation::kLinear;
  TORCH_ARG(double, alpha) = 1.0;  // weight of the CCA term; 0 = plain AE
  TORCH_ARG(Reconstruction, reconstruction) = Reconstruction::kSum;  // eq. 3.1
  TORCH_ARG(CcaLossOptions, cca) = CcaLossOptions{};
  TORCH_ARG(double, dropout) = 0.0;
  // Input frames stacked around t (the double DCCCAE's wave AE uses ±3); dx is per stack.
  TORCH_ARG(int64_t, context) = 0;
  // Target (CCA view) frames stacked around t.
  TORCH_ARG(int64_t, target_context) = 0;
};

// input [B, dx] → bottleneck [B, bottleneck] → reconstruction [B, dx].
class CccaeImpl : public NetworkImpl {
 public:
  explicit CccaeImpl(const CccaeOptions& options);
  torch::Tensor encode(const torch::Tensor& x);  // [B, dx] -> [B, bottleneck]
  torch::Tensor decode(const torch::Tensor& z);  // [B, bottleneck] -> [B, dx]
  torch::Tensor forward(const torch::Tensor& x) { return decode(encode(x)); }

  std::string kind() const override { return "cccae"; }
  DataLayout layout() const override;
  // input X [B, dx], target Y [B, dy] (the CCA view; B > max(bottleneck, dy) when α > 0).
  // Terms: "recon", "cca" (the sum of correlations, positive; only when α > 0).
  LossTerms loss(const torch::Tensor& input, const torch::Tensor& target) override;
  // Loss against an explicit view, used by the double DCCCAE.
  LossTerms loss_with_view(const torch::Tensor& input, const torch::Tensor& view);
  torch::Tensor predict(const torch::Tensor& input) override { return encode(input); }

  // Stacked-autoencoder pre-training: stage s (0-based) trains encoder layers 0..s and the
  // mirrored decoder layers, a shallower AE with bottleneck hidden[s]; no CCA term.
  int64_t pretrain_stages() const override;
  void set_pretrain_stage(int64_t stage) override { stage_ = stage; }

  Mlp& encoder() { return encoder_; }
  Mlp& decoder() { return decoder_; }
  const CccaeOptions& options() const { return options_; }

 private:
  CccaeOptions options_;
  Mlp encoder_{nullptr};
  Mlp decoder_{nullptr};
  int64_t stage_ = -1;
};
TORCH_MODULE(Cccae);

}  // namespace motion::nn
