#pragma once
// Train-or-reuse: one network trained on prepared sequences (data/prepare.h) in its own
// folder, keyed by what it was trained from, so that a rerun loads finished weights, resumes an
// interrupted training, and retrains only when a setting or the data changed.
//
//   auto net = train::train_or_reuse(model_yaml, trainer_yaml, subject.parts["train"]["wave"],
//                                    subject.parts["valid"]["wave"], "runs/x/models/A/cccae30", "A/cccae30");
//   auto y = nn::run_sequence(*net, x);  // nn/run_sequence.h
//
// Folder layout (train/trainer.h): model.pt (final weights), checkpoint.pt, best.pt,
// metrics.jsonl, and key.txt holding the training key.
#include <functional>
#include <memory>
#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/data/prepare.h"
#include "libmotion/nn/network.h"
#include "libmotion/train/dataset.h"

namespace motion::dist {
class ProcessGroup;
}

namespace motion::train {

// Data-parallel recipes (docs/distributed.md): while a group of more than one rank is set (the
// recipes' start-up sets it from --world-size/--rank/--master or torchrun's environment), every
// train_or_reuse call is one data-parallel training of all the ranks, which must make the same
// calls in the same order. Rank 0 alone reads and writes `dir` and decides (reuse the finished
// weights, resume the checkpoint or train afresh); it sends the weights or the checkpoint to the
// other ranks, whose `dir` is never read, so that no file system needs to be shared (rank R > 0
// leaves only a copy of the final model.pt there, for the stages that read a model folder back:
// give it a folder of its own, as the recipes do). The ranks
// first compare their training keys: a rank whose data or settings differ is refused on every
// rank, by name. Every rank returns the same weights. nullptr: one process (the default).
void set_process_group(std::shared_ptr<dist::ProcessGroup> group);
std::shared_ptr<dist::ProcessGroup> process_group();

// How train_or_reuse treats finished weights already in its folder.
enum class Reuse {
  // The folder belongs to this training: `dir/key.txt` records the training key (a hash of the
  // architecture, the trainer options, `extra_key` and the training and validation data). With
  // the same key the finished weights are loaded (or an interrupted run resumed); with another
  // key (a changed setting or changed data) the folder's weights, checkpoints and metrics are
  // removed and the network is trained afresh.
  keyed,
  // The folder is another run's (e.g. chapter 4 reusing chapter 3's embeddings): its finished
  // `model.pt` is loaded whatever it was trained on, and never modified. IoError when absent.
  load_only,
};

// Trains the network described by `model` (an architecture node, models/*.yaml) with the
// trainer options `train` (TrainerOptions keys) on `train_set` (items centred on speaking &
// valid frames) with validation on `valid_set` (may be empty); checkpoints live in `dir`
// (resumed when present and of the same training key, see Reuse). `init`, when given, runs on
// the freshly built network before training starts (e.g. to copy pre-trained layers into it);
// it is not run when finished weights are loaded — whatever `init` depends on belongs in
// `extra_key`. `label` prefixes the log lines. Initial weights come from the trainer's seed
// alone. Returns the trained network in eval mode. Error when interrupted (rerun to resume).
std::shared_ptr<nn::NetworkImpl> train_or_reuse(
    const core::ConfigNode& model, const core::ConfigNode& train,
    const std::vector<data::Sequence>& train_set, const std::vector<data::Sequence>& valid_set,
    const std::string& dir, const std::string& label,
    const std::function<void(nn::NetworkImpl&)>& init = {}, Reuse reuse = Reuse::keyed,
    const std::string& extra_key = "");

// The training key train_or_reuse records in `dir/key.txt`: XXH3-128 of the architecture and
// trainer nodes, `extra_key`, and the bytes, shapes and masks of every sequence of both sets.
std::string training_key(const core::ConfigNode& model, const core::ConfigNode& train,
                         const std::vector<data::Sequence>& train_set,
                         const std::vector<data::Sequence>& valid_set,
                         const std::string& extra_key = "");

// The items of `seqs` as the network's layout cuts them (whole sequences as segments; windows
// and the speaking rule see only the sequence's own frames). ShapeError when there is no item.
LayoutDataset sequence_dataset(const std::vector<data::Sequence>& seqs, const nn::DataLayout& layout,
                               const LayoutOptions& options = {});

}  // namespace motion::train
