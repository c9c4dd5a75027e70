#pragma once
// Chance level of local CCA (thesis Table 3.4: 0.10–0.14): the local CCA between the
// ground truth and motion that is not synchronised with it.
//   * chance_level: against a motion stream of another subject or take; both are cut to the
//     shorter length (the streams are unrelated, so their lengths need not agree).
//   * shuffled_chance_level: against the reference itself cut into blocks of `block` frames
//     whose order is permuted (seeded; a permutation is redrawn until no block stays in
//     place), averaged over `repeats` permutations.
#include <torch/types.h>

#include <cstdint>
#include <vector>

#include "libmotion/eval/cca.h"

namespace motion::eval {

struct ChanceLevelResult {
  double mean = 0;              // mean local CCA over the unsynchronised streams
  std::vector<double> scores;   // one per stream / permutation
};

// ref [T, D], others each [T_i, D_i] (T_i ≥ options.window after cutting).
ChanceLevelResult chance_level(const torch::Tensor& ref, const std::vector<torch::Tensor>& others,
                               const LocalCcaOptions& options = {});

struct ShuffleOptions {
  int64_t block = 300;    // frames per block (ours: one local-CCA window)
  int64_t repeats = 5;
  uint64_t seed = 1;
};

// ShapeError unless ref has at least 2 full blocks and ≥ options.window frames.
ChanceLevelResult shuffled_chance_level(const torch::Tensor& ref, const ShuffleOptions& shuffle = {},
                                        const LocalCcaOptions& options = {});

// The reference with its full blocks permuted by `order` (a permutation of 0..nblocks−1);
// trailing frames that do not fill a block are dropped. [nblocks·block, D].
torch::Tensor permute_blocks(const torch::Tensor& ref, int64_t block, const std::vector<int64_t>& order);

}  // namespace motion::eval
