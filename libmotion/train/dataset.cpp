#include "libmotion/train/dataset.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"

namespace motion::train {

TensorDataset::TensorDataset(torch::Tensor inputs, torch::Tensor targets)
    : inputs_(std::move(inputs)), targets_(std::move(targets)) {
  if (!inputs_.defined() || !targets_.defined() || inputs_.dim() < 1 || targets_.dim() < 1 ||
      inputs_.size(0) != targets_.size(0))
    throw ShapeError("TensorDataset: inputs and targets need the same first dimension, got " +
                     (inputs_.defined() ? c10::str(inputs_.sizes()) : std::string("none")) +
                     " and " +
                     (targets_.defined() ? c10::str(targets_.sizes()) : std::string("none")));
}

Batch TensorDataset::get(const torch::Tensor& indices) const {
  return {inputs_.index_select(0, indices), targets_.index_select(0, indices), {}};
}

namespace {

std::vector<size_t> index_list(const torch::Tensor& indices, int64_t size) {
  auto idx = indices.to(torch::kLong).contiguous();
  const auto* p = idx.data_ptr<int64_t>();
  std::vector<size_t> out(static_cast<size_t>(idx.numel()));
  for (int64_t i = 0; i < idx.numel(); ++i) {
    if (p[i] < 0 || p[i] >= size)
      throw ShapeError("LayoutDataset: index " + std::to_string(p[i]) + " out of range (" +
                       std::to_string(size) + " items)");
    out[static_cast<size_t>(i)] = static_cast<size_t>(p[i]);
  }
  return out;
}

}  // namespace

LayoutDataset::LayoutDataset(data::Recordings recordings,
                             const std::vector<data::Segment>& segments,
                             const nn::DataLayout& layout, const LayoutOptions& options)
    : layout_(layout) {
  if (layout.sequence_length > 0) {
    if (layout.target_is_input || layout.target_before != 0 || layout.target_after != 0)
      throw ShapeError("LayoutDataset: sequence items take one motion frame per step as target");
    data::SequenceDatasetOptions o;
    o.chunk_length = layout.sequence_length;
    o.min_length = options.min_length;
    o.speaking_only = options.speaking_only;
    o.speaking_reach = options.speaking_reach;
    o.feature_window = {layout.input_before, layout.input_after};
    o.edge = options.edge;
    o.drop_unused = true;
    sequences_ = std::make_unique<data::SequenceDataset>(std::move(recordings), segments, o);
  } else {
    data::WindowDatasetOptions o;
    o.feature_window = {layout.input_before, layout.input_after};
    o.motion_window = {layout.target_before, layout.target_after};
    o.edge = options.edge;
    o.hop = options.hop;
    o.speaking_only = options.speaking_only;
    o.speaking_reach = options.speaking_reach;
    o.valid_only = options.valid_only;
    o.features_from_motion = layout.target_is_input;
    windows_ = std::make_unique<data::WindowDataset>(std::move(recordings), segments, o);
  }
  if (size() == 0)
    throw ShapeError("LayoutDataset: no items (segments shorter than the windows, or no speaking "
                     "valid frame)");
}

int64_t LayoutDataset::size() const {
  return static_cast<int64_t>(windows_ ? windows_->size().value() : sequences_->size().value());
}

Batch LayoutDataset::get(const torch::Tensor& indices) const {
  const auto idx = index_list(indices, size());
  if (windows_) {
    auto b = windows_->get_batch(idx);
    return {b.features, b.motion, {}};
  }
  auto b = sequences_->get_batch(idx);
  return {b.features, b.motion, b.loss_mask};
}

int64_t LayoutDataset::input_dim() const {
  return windows_ ? layout_.input_frames() * windows_->feature_dim() : sequences_->feature_dim();
}

int64_t LayoutDataset::target_dim() const {
  return windows_ ? layout_.target_frames() * windows_->motion_dim() : sequences_->motion_dim();
}

torch::Tensor LayoutDataset::target_variance() const {
  // Over all items (the loss frames of sequence items), in chunks to bound memory.
  const int64_t n = size();
  const int64_t d = target_dim();
  auto sum = torch::zeros({d}, torch::kDouble);
  auto sq = torch::zeros({d}, torch::kDouble);
  double count = 0;
  const int64_t step = sequences_ ? 64 : 4096;
  for (int64_t start = 0; start < n; start += step) {
    auto b = get(torch::arange(start, std::min(n, start + step), torch::kLong));
    auto t = b.target.to(torch::kDouble).reshape({-1, d});
    if (b.mask.defined()) t = t.index({b.mask.reshape(-1)});
    sum += t.sum(0);
    sq += t.pow(2).sum(0);
    count += static_cast<double>(t.size(0));
  }
  if (count < 1) throw ShapeError("LayoutDataset: no target frames");
  auto mean = sum / count;
  auto var = sq / count - mean.pow(2);
  return var.clamp_min(1e-12).to(torch::kFloat);
}

}  // namespace motion::train
