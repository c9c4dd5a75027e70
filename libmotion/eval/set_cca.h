#pragma once
// Local CCA of a set of sequences (a train / valid / test part) under a named fitting protocol,
// and its chance level (docs/fidelity.md items 2 and "chance columns").
//
// Where the projections A, B come from (CcaFit):
//   kPerSequence   each sequence fits its own (eq. 3.7 as written: "fitted on the whole
//                  sequence"); needs more frames than dims in every sequence;
//   kEvaluatedSet  one fit on the pooled frames of the set being evaluated (default: Table
//                  5.2's valid ≥ train in every row points to a fit on each evaluated set,
//                  and chapter 5's stacked views have more dims than a 25 s piece has frames);
//   kTrainingSet   one fit on the pooled training frames, applied to every set (the
//                  held-out reading).
// Pooled fits use at most `fit_frames` frames, evenly spaced. The score is the mean over
// sequences with at least one full window of local_cca's score (cca.h).
//
// Chance level: the same measure, same sizes, with each sequence's second view permuted in
// time (a seeded random permutation of its frames, the training pairs too under
// kTrainingSet), averaged over `repeats` permutations. It shows how far above chance a CCA
// score lies: with thousands of dims and a few thousand frames, canonical correlations of
// independent data are far above 0.
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "libmotion/eval/cca.h"

namespace motion::eval {

enum class CcaFit { kPerSequence, kEvaluatedSet, kTrainingSet };
std::string to_string(CcaFit fit);  // "per_sequence", "evaluated_set", "training_set"
CcaFit cca_fit_from_string(const std::string& s);  // UsageError listing the three

using ViewPairs = std::vector<std::pair<torch::Tensor, torch::Tensor>>;  // (X [T, dx], Y [T, dy])

struct SetCcaOptions {
  CcaFit fit = CcaFit::kEvaluatedSet;
  int64_t fit_frames = 20000;  // (ours) frames a pooled fit uses at most
  double reg = 1e-3;           // (ours) covariance regulariser of the fit
  LocalCcaOptions local;       // window, hop (k and reg of the fit come from here and `reg`)
  void validate() const;
};

struct SetCcaResult {
  double score = 0;        // NaN when no sequence could be scored (see note)
  int64_t sequences = 0;   // sequences scored
  std::string note;        // why the score is missing, if it is
};

// `training` is used by kTrainingSet only.
SetCcaResult set_local_cca(const ViewPairs& evaluated, const ViewPairs& training,
                           const SetCcaOptions& options = {});

struct CcaChanceOptions {
  int64_t repeats = 3;
  uint64_t seed = 1;
};

struct CcaChanceResult {
  double mean = 0;              // NaN when no repeat could be scored
  std::vector<double> scores;   // one per permutation
};

CcaChanceResult set_local_cca_chance(const ViewPairs& evaluated, const ViewPairs& training,
                                     const SetCcaOptions& options = {},
                                     const CcaChanceOptions& chance = {});

// The pairs with each Y's frames permuted in time by a generator seeded with `seed`.
ViewPairs time_shuffled(const ViewPairs& pairs, uint64_t seed);

}  // namespace motion::eval
