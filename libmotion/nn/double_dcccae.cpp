#include "libmotion/nn/double_dcccae.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/nn/batch_shards.h"
#include "libmotion/nn/parameter_budget.h"

namespace motion::nn {

std::string to_string(WaveView v) { return v == WaveView::kStack ? "stack" : "block"; }

WaveView wave_view_from_string(const std::string& s) {
  if (s == "stack") return WaveView::kStack;
  if (s == "block") return WaveView::kBlock;
  throw UsageError("double_dcccae: wave_view '" + s + "': expected stack (eq. 5.6) or block");
}

DoubleDcccaeImpl::DoubleDcccaeImpl(const DoubleDcccaeOptions& o) : options_(o) {
  if (o.alpha_wave() < 0 || o.alpha_motion() < 0 || o.beta_embedding() < 0)
    throw UsageError("double_dcccae: CCA weights must be >= 0");
  if (o.wave_context() < 0 || o.motion_frames() < 1)
    throw UsageError("double_dcccae: wave_context >= 0 and motion_frames >= 1 required");
  // The views' sizes (double_dcccae.h) are products of options: checked before they are used.
  const int64_t frames = window_frames(o.wave_context(), "double_dcccae: wave_context");
  checked_size(o.wave_frame_dim(), frames, "double_dcccae: wave_frame_dim x wave frames");
  checked_size(o.motion_dim(), frames, "double_dcccae: motion_dim x wave frames");
  checked_size(o.motion_dim(), o.motion_frames(), "double_dcccae: motion_dim x motion_frames");
  if (o.wave_view() == WaveView::kStack &&
      (o.block_before() < o.wave_context() || o.block_after() < o.wave_context()))
    throw UsageError("double_dcccae: a block of " + std::to_string(o.motion_frames()) +
                     " frames does not hold the t±" + std::to_string(o.wave_context()) +
                     " frames of the wave view (wave_view: block, or a longer block)");
  wave_ = register_module("wave", Cccae(CccaeOptions(o.wave_input_dim())
                                             .hidden(o.wave_hidden())
                                             .bottleneck(o.wave_embedding())
                                             .activation(o.activation())
                                             .alpha(0)
                                             .cca(o.cca())));
  motion_ = register_module("motion", Cccae(CccaeOptions(o.motion_input_dim())
                                                 .hidden(o.motion_hidden())
                                                 .bottleneck(o.motion_embedding())
                                                 .activation(o.activation())
                                                 .alpha(0)
                                                 .cca(o.cca())));
}

DataLayout DoubleDcccaeImpl::layout() const {
  DataLayout l;
  l.input_before = l.input_after = options_.wave_context();
  l.target_before = options_.block_before();
  l.target_after = options_.block_after();
  return l;
}

torch::Tensor DoubleDcccaeImpl::wave_view(const torch::Tensor& block) const {
  const auto& o = options_;
  if (o.wave_view() == WaveView::kBlock) return block;
  // Frames t − c .. t + c of the frame-major block t − before .. t + after.
  const int64_t c = o.wave_context();
  return block.narrow(1, (o.block_before() - c) * o.motion_dim(), (2 * c + 1) * o.motion_dim());
}

LossTerms DoubleDcccaeImpl::loss(const torch::Tensor& input, const torch::Tensor& target) {
  const auto& o = options_;
  if (input.dim() != 2 || input.size(1) != o.wave_input_dim() || target.dim() != 2 ||
      target.size(1) != o.motion_input_dim() || target.size(0) != input.size(0))
    throw ShapeError("double_dcccae: expected input [B, " + std::to_string(o.wave_input_dim()) +
                     "] and target [B, " + std::to_string(o.motion_input_dim()) + "], got " +
                     c10::str(input.sizes()) + " and " + c10::str(target.sizes()));
  auto zw = wave_->encode(input);
  auto zm = motion_->encode(target);
  // Under data parallelism, every term over the whole minibatch (nn/batch_shards.h).
  const bool sum = o.reconstruction() == Reconstruction::kSum;
  auto rw = sharded_reconstruction_error(wave_->decode(zw), input, sum);
  auto rm = sharded_reconstruction_error(motion_->decode(zm), target, sum);
  LossTerms out;
  out.total = rw + rm;
  out.terms.emplace_back("recon_wave", rw.detach());
  out.terms.emplace_back("recon_motion", rm.detach());
  auto add = [&](const char* name, double w, const torch::Tensor& a, const torch::Tensor& b) {
    if (w <= 0) return;
    auto c = cca_loss(gather_rows(a), gather_rows(b), o.cca());
    out.total = out.total + w * c;
    out.terms.emplace_back(name, -c.detach());
  };
  add("cca_wave", o.alpha_wave(), zw, wave_view(target));
  add("cca_motion", o.alpha_motion(), zm, input);
  add("cca_embedding", o.beta_embedding(), zw, zm);
  return out;
}

}  // namespace motion::nn
