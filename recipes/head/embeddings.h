#pragma once
// The waveform embeddings of the head-motion recipes (thesis ch. 3 and 4): the AE and CCCAE of
// 4 kHz waveform frames trained per subject, the embedded features of every segment, and the
// local CCA of a feature with head motion (thesis eq. 3.7).
#include <torch/types.h>

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/data/prepare.h"
#include "libmotion/nn/network.h"
#include "recipes/common/stages.h"

namespace motion::recipes {

// A waveform embedding: a CCCAE with bottleneck `width` and CCA weight `alpha` (0 = plain AE).
struct EmbeddingSpec {
  std::string name;  // e.g. "cccae30", "ae30": its model and embedding folders
  int64_t width = 30;
  double alpha = 1.0;
};

// Trains each embedding on the subject's "wave" sequences (architecture `cccae.model`, trainer
// options `cccae.train`; runs in RUN/models/<subject>/<name>, train::train_or_reuse), writes
// the embedded features of every segment to RUN/embeddings/<subject>/<name>/<id>.npy and
// returns {"table": {name: {part: {"nmse": reconstruction NMSE, "cca": local CCA of the
// bottleneck with head motion, "cca_chance": its chance level}}}} (table 3.1).
// `reuse`, when given, maps an embedding name to the folder of another run's finished model.pt,
// loaded instead of training (train::Reuse::load_only).
nlohmann::json train_embeddings(const data::PreparedData& s, const std::vector<EmbeddingSpec>& specs,
                                const core::ConfigNode& cccae, const StageRunner& runner,
                                int64_t cca_window, int64_t cca_hop,
                                const std::map<std::string, std::string>& reuse = {});

// Adds feature kind `kind` to s: the embedding `name` written by train_embeddings, read back
// for every segment of the "wave" kind and standardised on the training segments.
void attach_embedding(data::PreparedData& s, const std::string& name, const std::string& kind,
                      const StageRunner& runner);

// Local CCA of features with motion (reg 1e-6) averaged over the sequences at least `window`
// frames long (NaN for none).
double feature_cca(const std::vector<data::Sequence>& seqs, int64_t window, int64_t hop);
// Its chance level: the same on time-shuffled pairs of the same sizes (eval/set_cca.h), the
// mean over `repeats` shuffles (NaN when no sequence can be scored).
double feature_cca_chance(const std::vector<data::Sequence>& seqs, int64_t window, int64_t hop,
                          int64_t repeats = 2);

}  // namespace motion::recipes
