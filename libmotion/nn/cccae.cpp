#include "libmotion/nn/cccae.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/nn/batch_shards.h"

namespace motion::nn {

std::string to_string(Reconstruction r) { return r == Reconstruction::kSum ? "sum" : "mean"; }

Reconstruction reconstruction_from_string(const std::string& s) {
  if (s == "sum") return Reconstruction::kSum;
  if (s == "mean") return Reconstruction::kMean;
  throw UsageError("cccae: reconstruction '" + s + "': expected sum (eq. 3.1) or mean");
}

torch::Tensor reconstruction_error(const torch::Tensor& recon, const torch::Tensor& input,
                                   Reconstruction r) {
  auto e = (recon - input).pow(2);
  return r == Reconstruction::kSum ? e.sum() : e.mean();
}

namespace {
// Eq. 3.1's reconstruction term over the whole minibatch (nn/batch_shards.h).
torch::Tensor recon_error(const torch::Tensor& recon, const torch::Tensor& input, Reconstruction r) {
  return sharded_reconstruction_error(recon, input, r == Reconstruction::kSum);
}
}  // namespace

CccaeImpl::CccaeImpl(const CccaeOptions& options) : options_(options) {
  if (options_.input_dim() <= 0 || options_.bottleneck() <= 0)
    throw UsageError("cccae: input_dim and bottleneck must be positive");
  if (options_.alpha() < 0) throw UsageError("cccae: alpha must be >= 0");
  if (options_.context() < 0 || options_.target_context() < 0)
    throw UsageError("cccae: context must be >= 0");
  std::vector<int64_t> enc{options_.input_dim()};
  for (int64_t h : options_.hidden()) enc.push_back(h);
  enc.push_back(options_.bottleneck());
  std::vector<int64_t> dec(enc.rbegin(), enc.rend());
  encoder_ = register_module("encoder", Mlp(MlpOptions(enc)
                                                .activation(options_.activation())
                                                .output_activation(options_.bottleneck_activation())
                                                .dropout(options_.dropout())));
  decoder_ = register_module("decoder", Mlp(MlpOptions(dec)
                                                .activation(options_.activation())
                                                .output_activation(Activation::kLinear)
                                                .dropout(options_.dropout())));
}

DataLayout CccaeImpl::layout() const {
  DataLayout l;
  l.input_before = l.input_after = options_.context();
  l.target_before = l.target_after = options_.target_context();
  return l;
}

torch::Tensor CccaeImpl::encode(const torch::Tensor& x) {
  if (x.dim() != 2 || x.size(1) != options_.input_dim())
    throw ShapeError("cccae: input must be [B, " + std::to_string(options_.input_dim()) +
                     "], got " + c10::str(x.sizes()));
  return encoder_->forward(x);
}

torch::Tensor CccaeImpl::decode(const torch::Tensor& z) {
  if (z.dim() != 2 || z.size(1) != options_.bottleneck())
    throw ShapeError("cccae: code must be [B, " + std::to_string(options_.bottleneck()) +
                     "], got " + c10::str(z.sizes()));
  return decoder_->forward(z);
}

int64_t CccaeImpl::pretrain_stages() const {
  return static_cast<int64_t>(options_.hidden().size());
}

LossTerms CccaeImpl::loss(const torch::Tensor& input, const torch::Tensor& target) {
  return loss_with_view(input, target);
}

LossTerms CccaeImpl::loss_with_view(const torch::Tensor& input, const torch::Tensor& view) {
  LossTerms out;
  if (stage_ >= 0) {
    // Shallower AE: encoder layers 0..stage, decoder's mirror of them.
    const int64_t n = encoder_->num_layers();
    auto h = encoder_->forward_range(input, 0, stage_ + 1);
    auto r = decoder_->forward_range(h, n - 1 - stage_, n);
    out.total = recon_error(r, input, options_.reconstruction());
    out.terms.emplace_back("recon", out.total.detach());
    return out;
  }
  auto z = encode(input);
  auto recon = recon_error(decoder_->forward(z), input, options_.reconstruction());
  out.total = recon;
  out.terms.emplace_back("recon", recon.detach());
  if (options_.alpha() > 0) {
    if (!view.defined() || view.dim() != 2 || view.size(0) != input.size(0))
      throw ShapeError("cccae: the CCA view must be [B, dy] with B = " +
                       std::to_string(input.size(0)));
    // Under data parallelism, the CCA of the whole minibatch (docs/distributed.md).
    auto c = cca_loss(gather_rows(z), gather_rows(view.to(z.dtype())), options_.cca());  // = −Σρ
    out.total = out.total + options_.alpha() * c;
    out.terms.emplace_back("cca", -c.detach());
  }
  return out;
}

}  // namespace motion::nn
