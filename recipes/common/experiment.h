#pragma once
// Building blocks the chapter recipes share: training a network of libmotion on aligned
// recordings and running it over whole recordings.
#include <torch/types.h>

#include <functional>
#include <map>
#include <memory>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/nn/network.h"
#include "libmotion/train/dataset.h"
#include "libmotion/train/trainer.h"

namespace motion::recipes {

// Per-frame features X [T, dx], motion Y [T, dy], training mask [T] (speaking frames) and the
// mask of valid motion frames [T] of one recording (or of a segment of it starting at frame
// `begin` of the recording).
struct Sequence {
  std::string subject, id;
  torch::Tensor x, y, speaking, valid;
  int64_t begin = 0;
};

// How train_network treats finished weights already in its folder.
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
// trainer options `train` on `train_set` (items centred on speaking & valid frames) with
// validation on `valid_set`; checkpoints live in `dir` (resumed when present and of the same
// training key, see Reuse). `init`, when given, runs on the freshly built network before
// training starts (e.g. to copy pre-trained layers into it); it is not run when finished
// weights are loaded — whatever `init` depends on belongs in `extra_key`.
// Returns the trained network in eval mode.
std::shared_ptr<nn::NetworkImpl> train_network(
    const core::ConfigNode& model, const core::ConfigNode& train,
    const std::vector<Sequence>& train_set, const std::vector<Sequence>& valid_set,
    const std::string& dir, const std::string& label,
    const std::function<void(nn::NetworkImpl&)>& init = {}, Reuse reuse = Reuse::keyed,
    const std::string& extra_key = "");

// The training key train_network records in `dir/key.txt`: XXH3-128 of the architecture and
// trainer nodes, `extra_key`, and the bytes, shapes and masks of every sequence of both sets.
std::string training_key(const core::ConfigNode& model, const core::ConfigNode& train,
                         const std::vector<Sequence>& train_set, const std::vector<Sequence>& valid_set,
                         const std::string& extra_key = "");

// Runs `net` on every frame of `x` [T, dx] (context frames clamp at the ends, as in training),
// in batches: returns [T, out]. A recurrent regressor (layout().sequence_length > 0) runs over
// the frames in order in chunks of `batch` frames, its LSTM state carried from chunk to chunk
// (one pass over the whole sequence from a zero state).
torch::Tensor run_frames(nn::NetworkImpl& net, const torch::Tensor& x, int64_t batch = 1024);

// Concatenates frames of several sequences ([sum T, D]).
torch::Tensor concat_x(const std::vector<Sequence>& seqs);
torch::Tensor concat_y(const std::vector<Sequence>& seqs);

// Mean of a list of numbers (NaN for none).
double mean_of(const std::vector<double>& v);

}  // namespace motion::recipes
