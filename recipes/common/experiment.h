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

// Trains the network described by `model` (an architecture node, models/*.yaml) with the
// trainer options `train` on `train_set` (items centred on speaking & valid frames) with
// validation on `valid_set`; checkpoints live in `dir` (resumed when present). `init`, when
// given, runs on the freshly built network before training starts (e.g. to copy pre-trained
// layers into it); it is not run when finished weights are loaded.
// Returns the trained network in eval mode.
std::shared_ptr<nn::NetworkImpl> train_network(
    const core::ConfigNode& model, const core::ConfigNode& train,
    const std::vector<Sequence>& train_set, const std::vector<Sequence>& valid_set,
    const std::string& dir, const std::string& label,
    const std::function<void(nn::NetworkImpl&)>& init = {});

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
