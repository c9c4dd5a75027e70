#pragma once
// Per-subject data and the waveform embeddings shared by the head-motion recipes (chapters 3
// and 4 of the thesis): a corpus split per subject with several feature kinds of the same
// frames, standardised with the subject's training statistics; the AE / CCCAE embeddings of
// the waveform trained per subject; and the metrics those recipes report per system.
#include <torch/types.h>

#include <map>
#include <nlohmann/json.hpp>
#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/core/normalizer.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/nn/network.h"
#include "recipes/common/corpus.h"
#include "recipes/common/experiment.h"
#include "recipes/common/stages.h"

namespace motion::recipes {

// "train", "valid", "test".
const std::vector<std::string>& split_parts();

struct Subject {
  std::string name;
  // part -> feature kind -> sequences (split segments; features standardised with this
  // subject's training statistics, motion likewise). Every kind holds the same segments in the
  // same order.
  std::map<std::string, std::map<std::string, std::vector<Sequence>>> parts;
  std::map<std::string, core::Normalizer> feature_norm;
  core::Normalizer motion_norm;
  std::vector<std::string> test_audio;  // recording ids of the test segments
};

// Loads the corpus once per feature kind of `kinds` (audio front-end kinds: wave, mfcc, fbank,
// prosody; the corpus loader computes one feature configuration per pass, each cached in
// `cache_dir`), splits it with `split` (data/splits.h keys) and standardises per subject.
// The motion normaliser is fitted on the valid frames of the training segments. ConfigError
// naming `split` for a subject without training or test segments; ShapeError when two feature
// kinds disagree on a recording's frames.
std::vector<Subject> load_subjects(const CorpusSpec& spec, const std::string& root,
                                   const core::ConfigNode& split, double fps,
                                   const std::string& cache_dir,
                                   const std::vector<std::string>& kinds);

// The model architecture named by `section.model`: a file in models/ (or an absolute path).
core::ConfigNode model_node(const core::ConfigNode& section);
// The folder holding models/ and recipes/: PREFIX/share/libmotion for an installed recipe
// (PREFIX/bin/<recipe>, `cmake --install`), else the source tree the recipe was built from.
std::string data_root();
std::string models_dir();  // data_root()/models

// "[a,b,c]" for a config override of a list.
std::string list_text(const std::vector<std::string>& items);
std::string list_text(const std::vector<int64_t>& items);

// A waveform embedding: a CCCAE with bottleneck `width` and CCA weight `alpha` (0 = plain AE).
struct EmbeddingSpec {
  std::string name;  // e.g. "cccae30", "ae30": its model and embedding folders
  int64_t width = 30;
  double alpha = 1.0;
};

// Trains each embedding on the subject's "wave" sequences (architecture `cccae.model`, trainer
// options `cccae.train`; runs in MODELS/<subject>/<name>, MODELS = `models_root` or RUN/models,
// resumed when present, and a finished model.pt there is used as it is), writes the
// embedded features of every segment to RUN/embeddings/<subject>/<name>/<id>.npy and returns
// the table {name: {part: {"nmse": reconstruction NMSE, "cca": local CCA of the bottleneck
// with head motion}}} (table 3.1).
nlohmann::json train_embeddings(const Subject& s, const std::vector<EmbeddingSpec>& specs,
                                const core::ConfigNode& cccae, const StageRunner& runner,
                                int64_t cca_window, int64_t cca_hop,
                                const std::string& models_root = "");

// Adds feature kind `kind` to s: the embedding `name` written by train_embeddings, read back
// for every segment of the "wave" kind and standardised on the training segments.
void attach_embedding(Subject& s, const std::string& name, const std::string& kind,
                      const StageRunner& runner);

// Replaces the features of every segment of kind `from` by net(features) (run_frames).
std::map<std::string, std::vector<Sequence>> embed(const Subject& s, nn::NetworkImpl& net,
                                                   const std::string& from);

// Local CCA of features with motion averaged over the sequences at least `window` long.
double feature_cca(const std::vector<Sequence>& seqs, int64_t window, int64_t hop);

// Reconstruction NMSE of an autoencoder (CCCAE) over sequences.
double recon_nmse(nn::NetworkImpl& ae, const std::vector<Sequence>& seqs);

// Metrics of a system over several recordings: NMSE and local CCA averaged over recordings,
// TWV from the pooled peak counts, mean jerk of reference and prediction, Hellinger distance
// of the speed histograms: {"nmse", "local_cca", "recordings", "twv": {p_miss, p_fa, twv,
// n_true, n_correct, n_spurious}, "jerk_ref", "jerk_pred", "hellinger_speed"}.
nlohmann::json aggregate(const std::vector<eval::Evaluation>& evals);

}  // namespace motion::recipes
