#include "libmotion/nn/frame_to_sequence.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/nn/parameter_budget.h"

namespace motion::nn {

FrameToSequenceImpl::FrameToSequenceImpl(const FrameToSequenceOptions& o) : options_(o) {
  checked_size(o.motion_frames(), o.motion_dim(), "frame_to_sequence: motion_frames x motion_dim");
  std::vector<int64_t> f{o.wave_embedding()};
  for (auto h : o.hidden()) f.push_back(h);
  f.push_back(o.motion_embedding());
  fnn_ = register_module("regressor", Mlp(MlpOptions(f).activation(o.activation())));
  std::vector<int64_t> d{o.motion_embedding()};
  for (auto it = o.decoder_hidden().rbegin(); it != o.decoder_hidden().rend(); ++it)
    d.push_back(*it);
  d.push_back(o.motion_frames() * o.motion_dim());
  // Same layer names as CccaeImpl's decoder so that load_decoder can copy by name.
  decoder_ = register_module("decoder", Mlp(MlpOptions(d).activation(o.activation())));
  target_variance_ =
      register_buffer("target_variance", torch::ones({o.motion_frames() * o.motion_dim()}));
}

DataLayout FrameToSequenceImpl::layout() const {
  DataLayout l;
  l.target_before = options_.motion_frames() / 2;
  l.target_after = options_.motion_frames() - 1 - l.target_before;
  return l;
}

torch::Tensor FrameToSequenceImpl::motion_embedding(const torch::Tensor& x) {
  if (x.dim() != 2 || x.size(1) != options_.wave_embedding())
    throw ShapeError("frame_to_sequence: input must be [B, " +
                     std::to_string(options_.wave_embedding()) + "], got " + c10::str(x.sizes()));
  return fnn_->forward(x);
}

torch::Tensor FrameToSequenceImpl::forward(const torch::Tensor& x) {
  return decoder_->forward(motion_embedding(x));
}

LossTerms FrameToSequenceImpl::loss(const torch::Tensor& input, const torch::Tensor& target) {
  LossTerms out;
  out.total = normalized_mse(forward(input), target, target_variance_);
  out.terms.emplace_back("nmse", out.total.detach());
  return out;
}

void FrameToSequenceImpl::set_target_variance(const torch::Tensor& variance) {
  if (variance.dim() != 1 || variance.size(0) != target_variance_.size(0))
    throw ShapeError("frame_to_sequence: target variance must be [" +
                     std::to_string(target_variance_.size(0)) + "]");
  torch::NoGradGuard g;
  target_variance_.copy_(variance);
}

std::vector<torch::Tensor> FrameToSequenceImpl::stage_parameters() {
  auto ps = fnn_->parameters();
  if (options_.train_decoder())
    for (auto& p : decoder_->parameters()) ps.push_back(p);
  return ps;
}

void FrameToSequenceImpl::load_decoder(DoubleDcccaeImpl& model) {
  copy_parameters(*model.motion()->decoder(), *decoder_);
}

torch::Tensor overlap_blocks(const torch::Tensor& blocks, int64_t length, int64_t dim,
                             int64_t before) {
  if (length < 1 || dim < 1 || blocks.dim() != 2 || blocks.size(1) != length * dim)
    throw ShapeError("overlap_blocks: expected blocks [T, " + std::to_string(length) + "·" +
                     std::to_string(dim) + "], got " + c10::str(blocks.sizes()));
  if (before < 0 || before >= length)
    throw ShapeError("overlap_blocks: before must be in [0, " + std::to_string(length) + "), got " +
                     std::to_string(before));
  const int64_t t = blocks.size(0);
  const auto b = blocks.reshape({t, length, dim}).to(torch::kFloat64);
  auto sum = torch::zeros({t, dim}, torch::kFloat64);
  auto count = torch::zeros({t, 1}, torch::kFloat64);
  for (int64_t j = 0; j < length; ++j) {
    // Frame j of block s lands on output frame s + shift.
    const int64_t shift = j - before;
    const int64_t lo = std::max<int64_t>(0, -shift), hi = std::min<int64_t>(t, t - shift);
    if (hi <= lo) continue;
    sum.slice(0, lo + shift, hi + shift) += b.slice(0, lo, hi).select(1, j);
    count.slice(0, lo + shift, hi + shift) += 1;
  }
  return (sum / count).to(torch::kFloat32);
}

}  // namespace motion::nn
