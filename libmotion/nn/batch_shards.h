#pragma once
// Data-parallel training (docs/distributed.md): a minibatch split across W processes (ranks),
// each holding a slice of its rows. Losses that need the whole minibatch — the CCA term and the
// summed reconstruction of the CCCAE (thesis eq. 3.1) and of the double DCCCAE (eq. 5.6) — ask
// the current BatchShards for the other ranks' rows. The trainer (train/data_parallel.h) sets
// it around each training loss; without one (the default) every loss is the one-process loss.
#include <torch/types.h>

#include <cstdint>

#include "libmotion/nn/network.h"

namespace motion::nn {

class BatchShards {
 public:
  virtual ~BatchShards() = default;
  virtual int64_t world_size() const = 0;
  // Every rank's `local` [b_r, ...] stacked along dim 0 in rank order, where the local rows are
  // `local` itself (the gradient flows into them) and the others are constants.
  virtual torch::Tensor gather_rows(const torch::Tensor& local) const = 0;
  // The sum over the ranks of a 0-dim `local`, with the gradient of `local` alone:
  // local + (Σ_r local_r − local), the bracket a constant.
  virtual torch::Tensor sum(const torch::Tensor& local) const = 0;
};

// The shards of this thread's current training loss (nullptr: one process).
const BatchShards* current_batch_shards();
// Sets the current shards while it lives (nesting restores the previous ones).
class BatchShardsScope {
 public:
  explicit BatchShardsScope(const BatchShards* shards);
  ~BatchShardsScope();
  BatchShardsScope(const BatchShardsScope&) = delete;
  BatchShardsScope& operator=(const BatchShardsScope&) = delete;

 private:
  const BatchShards* previous_;
};

// True for the networks whose loss needs the whole minibatch and that use the current shards
// (the CCCAE and the double DCCCAE). The others' losses are means over items or masked frames:
// the trainer weights each rank's share instead.
bool couples_batch(const NetworkImpl& network);

// `local` gathered over the current shards, or `local` itself without them.
torch::Tensor gather_rows(const torch::Tensor& local);
// ‖recon − input‖² of the whole minibatch (cccae.h's reconstruction_error: the sum, or the mean
// over every element of all ranks) with the gradient flowing into this rank's rows.
torch::Tensor sharded_reconstruction_error(const torch::Tensor& recon, const torch::Tensor& input,
                                           bool sum);

}  // namespace motion::nn
