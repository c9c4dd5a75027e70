#pragma once
// Training of any nn::NetworkImpl (thesis ch. 3–5): Adam (lr 2e-4; FusedAdam, train/optim.h),
// shuffled mini-batches, epochs, validation every epoch, early stopping on the validation loss,
// layer-wise pre-training (Takaki & Yamagishi 2016: each shallower stage of the network
// trained before the full one), losses over the Batch::mask frames of sequence items
// (nn::NetworkImpl::masked_loss), gradient-norm clipping, seeds and a deterministic mode, a
// progress bar with loss and ETA,
// one JSON line of metrics per epoch, atomic checkpoints every N steps and at each epoch end.
//
// Exact resume: a checkpoint holds the weights, the optimiser state, the position (stage,
// epoch, batch, step), the running epoch sums, early-stopping state, the global torch RNG
// state (every rank's, in a data-parallel run), extra tensors (normaliser statistics) and the
// resolved configuration text. The order of every epoch is a permutation drawn from a
// generator seeded by (seed, stage, epoch), so a run killed at any point (even SIGKILL) and
// resumed from its last checkpoint repeats exactly the steps it lost and, in deterministic
// mode, ends with the same weights as an uninterrupted run.
//
// Randomness: the epoch order has its own generator (above); the global torch generator, which
// dropout and the post-filter's input noise draw from, is seeded at the start of a fresh fit
// with noise_seed(seed, rank): the seed itself in one process and on rank 0, a stream of its own
// on every other rank of a data-parallel run (docs/distributed.md). Initial weights are drawn
// before fit (train_or_reuse, run_training seed them with the seed alone), so they are common.
//
// Run directory layout:
//   checkpoint.pt     the last checkpoint (atomic; torch::serialize archive)
//   best.pt           weights of the best validation epoch (when validating)
//   metrics.jsonl     one JSON object per finished epoch (rewritten on resume)
//   model.pt          final weights (best ones when restore_best and validating)
#include <atomic>
#include <cstdint>
#include <functional>
#include <map>
#include <memory>
#include <string>

#include "libmotion/core/config.h"
#include "libmotion/nn/network.h"
#include "libmotion/train/dataset.h"

namespace motion::train {

struct TrainerOptions {
  int64_t epochs = 100;            // epochs of the full network
  int64_t batch_size = 256;        // thesis ch. 5: 4096
  double learning_rate = 2e-4;     // thesis: Adam, 0.0002
  double weight_decay = 0.0;
  double clip_grad_norm = 0.0;     // max global L2 norm of the gradient; 0 = off
  int64_t pretrain_epochs = 0;     // epochs per layer-wise pre-training stage; 0 = none
  int64_t patience = 0;            // early stopping: epochs without improvement; 0 = off
  double min_delta = 0.0;          // improvement needed to reset the patience
  bool restore_best = true;        // final weights = best validation epoch
  bool shuffle = true;
  bool drop_last = true;           // drop a last partial batch (CCA terms need full batches)
  uint64_t seed = 1;
  bool deterministic = false;      // torch deterministic algorithms (exact resume)
  int64_t checkpoint_every = 0;    // steps between checkpoints; 0 = epoch ends only
  int progress = -1;               // -1 auto (a tty), 0 off, 1 on

  // Keys: the field names above. Unknown keys are ConfigErrors.
  static TrainerOptions from_config(const core::ConfigNode& node);
  void validate() const;  // UsageError naming the field
  std::string to_string() const;
};

struct EpochMetrics {
  std::string stage;  // "pretrain0", ..., "full"
  int64_t epoch = 0;  // 1-based within the stage
  int64_t step = 0;   // optimiser steps so far (all stages)
  double train_loss = 0;
  std::map<std::string, double> train_terms;
  double valid_loss = 0;  // NaN without validation data
  std::map<std::string, double> valid_terms;
  double seconds = 0;
  std::string to_json() const;
};

struct FitResult {
  bool interrupted = false;   // stopped by SIGINT (checkpoint saved) or by the step hook
  bool early_stopped = false;
  int64_t steps = 0;
  double best_valid = 0;      // NaN without validation data
  int64_t best_epoch = 0;
  EpochMetrics last;
};

class DataParallel;

class Trainer {
 public:
  // run_dir must exist (IoError otherwise); the network is trained in place.
  Trainer(std::shared_ptr<nn::NetworkImpl> model, TrainerOptions options, std::string run_dir);

  // Tensors saved in (and restored from) every checkpoint, e.g. normaliser statistics.
  void set_extra(const std::string& name, const torch::Tensor& value) { extra_[name] = value; }
  const std::map<std::string, torch::Tensor>& extra() const { return extra_; }
  // Text saved with the checkpoint (the resolved configuration).
  void set_config_text(std::string text) { config_text_ = std::move(text); }

  // Called after every optimiser step with the global step count; returning false stops at
  // once *without* saving (tests use it to simulate a crash).
  void set_step_hook(std::function<bool(int64_t)> hook) { hook_ = std::move(hook); }
  // Data-parallel training as one rank of a group (train/data_parallel.h): sharded epochs,
  // whole-minibatch losses, gradients summed over the ranks before the optimiser step,
  // validation sharded by batches and summed; rank 0 alone writes the run folder (and sends the
  // best epoch's weights, which only it keeps in best.pt, to the others at the end, so that
  // every rank returns the same weights). A checkpoint records the world size; resuming it with
  // another one is a UsageError.
  void set_data_parallel(std::shared_ptr<DataParallel> dp) { dp_ = std::move(dp); }

  // Trains from the current position (fresh, or as loaded by resume()). Validation data is
  // optional (nullptr: early stopping watches the training loss).
  FitResult fit(const Dataset& train, const Dataset* valid = nullptr);

  // Loads run_dir/checkpoint.pt (or `path`): weights, optimiser, position, RNG, extras.
  // Returns false when there is no checkpoint. IoError for an unreadable one.
  bool resume(const std::string& path = "");
  // The configuration text of a checkpoint file (empty if it has none).
  static std::string checkpoint_config(const std::string& path);

  // Writes run_dir/checkpoint.pt now (atomically). Data-parallel: every rank calls it at the
  // same step (it gathers every rank's generator state; rank 0 writes).
  void save_checkpoint();
  std::string checkpoint_path() const { return run_dir_ + "/checkpoint.pt"; }
  const TrainerOptions& options() const { return options_; }

 private:
  struct Position;
  std::shared_ptr<nn::NetworkImpl> model_;
  TrainerOptions options_;
  std::string run_dir_;
  std::map<std::string, torch::Tensor> extra_;
  std::string config_text_;
  std::function<bool(int64_t)> hook_;
  std::shared_ptr<Position> pos_;
  std::shared_ptr<DataParallel> dp_;
  bool writer() const;  // this process writes the run folder (rank 0, or no group)
};

// The seed of the generator that dropout and input noise draw from on `rank`: `seed` for rank 0
// (and one process), a splitmix64 mix of (seed, rank) for the others.
uint64_t noise_seed(uint64_t seed, int64_t rank);

// SIGINT handling for long runs: while an InterruptGuard lives, SIGINT (and SIGTERM) set a flag
// that Trainer::fit polls after each step; it then saves a checkpoint and returns with
// interrupted = true. The previous handlers are restored on destruction.
class InterruptGuard {
 public:
  InterruptGuard();
  ~InterruptGuard();
  InterruptGuard(const InterruptGuard&) = delete;
  InterruptGuard& operator=(const InterruptGuard&) = delete;
};
bool interrupt_requested();
void clear_interrupt();

}  // namespace motion::train
