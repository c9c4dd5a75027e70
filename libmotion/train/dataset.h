#pragma once
// What the trainer consumes: a random-access set of (input, target[, mask]) items fetched by
// index batches. Two implementations: tensors already cut into items (TensorDataset), and the
// items of a corpus cut as a network's nn::DataLayout asks (LayoutDataset), which is a thin
// adapter over the corpus datasets of data/dataset.h (data::WindowDataset for frame items,
// data::SequenceDataset for runs of frames): no windowing code of its own.
#include <torch/types.h>

#include <cstdint>
#include <memory>
#include <vector>

#include "libmotion/data/dataset.h"
#include "libmotion/nn/network.h"

namespace motion::train {

struct Batch {
  torch::Tensor input;
  torch::Tensor target;
  // Sequence items: [B, L] bool, the positions the loss uses (nn::NetworkImpl::masked_loss);
  // undefined for frame items (every item counts).
  torch::Tensor mask;
};

class Dataset {
 public:
  virtual ~Dataset() = default;
  virtual int64_t size() const = 0;
  // Items at `indices` (int64 [B], each in [0, size())), stacked along a new first dim.
  virtual Batch get(const torch::Tensor& indices) const = 0;
};

// inputs [N, ...] and targets [N, ...] with the same N (ShapeError otherwise).
class TensorDataset : public Dataset {
 public:
  TensorDataset(torch::Tensor inputs, torch::Tensor targets);
  int64_t size() const override { return inputs_.size(0); }
  Batch get(const torch::Tensor& indices) const override;
  const torch::Tensor& inputs() const { return inputs_; }
  const torch::Tensor& targets() const { return targets_; }

 private:
  torch::Tensor inputs_, targets_;
};

// How a corpus is cut into training items, beyond what the network's layout fixes.
struct LayoutOptions {
  data::EdgeRule edge = data::EdgeRule::kClamp;  // windows at segment edges (data/windows.h)
  int64_t hop = 1;             // frame items: anchor every hop frames (post-filter: e.g. 25)
  bool speaking_only = true;   // thesis §3.4: train on frames where the target speaks
  int64_t speaking_reach = 20; // ... with t ± 20 speaking too (Fig. 3.2); 0: the frame alone
  bool valid_only = true;      // frame items: no gap frame in the target window
  // Sequence items (layout.sequence_length = L > 0): consecutive chunks of L frames per
  // segment; a last chunk shorter than min_length is dropped; chunks without any speaking
  // (valid) frame are left out. Every frame of a chunk runs through the network, the loss uses
  // the speaking & valid ones (Batch::mask).
  int64_t min_length = 1;
};

// Items of `segments` of `recordings`: frame items are data::WindowDataset windows (input =
// the feature window input_before..input_after around the anchor, from the motion when
// layout.target_is_input; target = the motion window target_before..target_after), flattened
// to [B, in] and [B, out]; sequence items are data::SequenceDataset chunks with the feature
// window per frame: input [B, L, in], target [B, L, D], mask [B, L] (L = the longest chunk of
// the batch; padding is masked out).
class LayoutDataset : public Dataset {
 public:
  LayoutDataset(data::Recordings recordings, const std::vector<data::Segment>& segments,
                const nn::DataLayout& layout, const LayoutOptions& options = {});
  int64_t size() const override;
  Batch get(const torch::Tensor& indices) const override;
  bool sequences() const { return sequences_ != nullptr; }
  int64_t input_dim() const;   // per item (per frame of a sequence item)
  int64_t target_dim() const;  // likewise
  // Per-dimension variance of the flattened target over all items (over the loss frames of
  // sequence items): the ground-truth variance of the normalised losses. [target_dim] float32.
  torch::Tensor target_variance() const;

 private:
  nn::DataLayout layout_;
  // get_batch of the torch datasets is not const; they hold shared recordings only.
  std::unique_ptr<data::WindowDataset> windows_;
  std::unique_ptr<data::SequenceDataset> sequences_;
};

}  // namespace motion::train
