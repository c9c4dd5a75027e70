#pragma once
// Data-parallel training over a dist::ProcessGroup (docs/distributed.md): what the trainer
// (train/trainer.h) does differently when it runs as one of W ranks.
//
// - Sharding: every rank draws the same epoch permutation (seeded by seed, stage, epoch) and
//   takes the items rank, rank + W, rank + 2W, ... of it, floor(n / W) items each (as PyTorch's
//   DistributedSampler with drop_last = true: the last n mod W items of the permutation are left
//   out, no rank pads). Local batch k of every rank together are items kWb .. (k+1)Wb − 1 of
//   the permutation, so W ranks at batch_size b see exactly the batches of one process at batch
//   size W·b (train.batch_size is per rank).
// - Loss: the loss of the whole (all ranks') minibatch, equal on every rank, with the gradient
//   flowing through this rank's rows only; the gradients are then summed over the ranks
//   (bucketed all-reduce), which gives the single-process gradient. A network whose loss is a
//   mean over items or masked frames (nn::couples_batch() false) is weighted by
//   this rank's share of them; the CCCAE and the double DCCCAE gather the two CCA views and sum
//   the reconstruction themselves (nn::BatchShards).
// - Stop requests (SIGINT/SIGTERM on any rank) are exchanged with the loss, so every rank stops
//   after the same step.
#include <cstdint>
#include <map>
#include <memory>
#include <string>
#include <vector>

#include "libmotion/dist/process_group.h"
#include "libmotion/nn/batch_shards.h"
#include "libmotion/train/dataset.h"

namespace motion::train {

class DataParallel : public nn::BatchShards {
 public:
  explicit DataParallel(std::shared_ptr<dist::ProcessGroup> group);
  int64_t world_size() const override;
  int64_t rank() const;
  dist::ProcessGroup& group() { return *group_; }

  // Items per rank of an epoch of n items: floor(n / W).
  int64_t shard_size(int64_t n) const;
  // This rank's items of an epoch permutation: order[rank + W·j], j < shard_size(n).
  torch::Tensor shard(const torch::Tensor& order) const;

  // The minibatch loss (see above) of this rank's batch `b`; `stop` is this rank's stop request.
  // After it, weight() is the whole minibatch's weight (items, or loss frames) and
  // stop_requested() whether any rank asked to stop.
  nn::LossTerms loss(nn::NetworkImpl& model, const Batch& b, bool stop);
  double weight() const { return weight_; }
  bool stop_requested() const { return stop_; }

  // Sums the gradients of `params` over the ranks (in place; undefined gradients are left so:
  // the ranks run the same graph, so the same ones are undefined everywhere).
  void reduce_gradients(const std::vector<torch::Tensor>& params);
  // Sums a validation pass's running sums over the ranks (the same keys on every rank).
  void reduce_sums(double& sum, double& rows, std::map<std::string, double>& terms);
  // Every rank's value, in rank order.
  std::vector<int64_t> gather(int64_t value);

  torch::Tensor gather_rows(const torch::Tensor& local) const override;
  torch::Tensor sum(const torch::Tensor& local) const override;

  // Seconds spent in the gradient all-reduce so far, and the bytes it summed.
  double reduce_seconds() const { return reduce_seconds_; }
  double reduce_bytes() const { return reduce_bytes_; }

 private:
  std::shared_ptr<dist::ProcessGroup> group_;
  double weight_ = 0;
  bool stop_ = false;
  double reduce_seconds_ = 0;
  double reduce_bytes_ = 0;
};

// The batch loss of one process: the masked loss of sequence items, else the plain loss.
nn::LossTerms batch_loss(nn::NetworkImpl& m, const Batch& b);
// What a batch's loss is an average over: its items, or its loss frames (sequence items).
double batch_weight(const Batch& b);

}  // namespace motion::train
