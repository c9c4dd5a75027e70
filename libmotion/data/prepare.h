#pragma once
// Data preparation for training and evaluation, one pipeline for head and body corpora:
// the corpus loaded once per feature kind (every kind holds the same frames), split into
// segments, motion columns that are constant over the training frames set aside, normalisers
// fitted on the training segments and applied to every part (features and motion standardised
// with the training statistics, as in thesis ch. 3–5). What a trainer then
// cuts into windows is the network's business (train/dataset.h, nn::DataLayout).
//
//   auto subjects = data::prepare_head_corpus(Layout::kUoe, root, split_node, opts);  // one per subject
//   auto body = data::prepare_body_corpus(root, load_config, split_node, opts);       // pooled
//   body.parts["train"]["wave"][i].x   // [T, F] standardised features of segment i
#include <torch/types.h>

#include <map>
#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/core/normalizer.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/head_reference.h"
#include "libmotion/data/splits.h"

namespace motion::data {

// One segment of a recording with one feature kind: features X [T, F], motion Y [T, D], the
// training mask [T] (the target speaks) and the mask of valid motion frames [T]. `begin` is the
// segment's first frame in its recording.
struct Sequence {
  std::string subject, id;
  torch::Tensor x, y, speaking, valid;
  int64_t begin = 0;
  double fps = 0;  // frames per second of x and y; 0: not known (arrays carry no time base)
};

// part ("train", "valid", "test") -> feature kind ("wave", "mfcc", ...) -> segments. Every kind
// holds the same segments in the same order.
using PartSequences = std::map<std::string, std::map<std::string, std::vector<Sequence>>>;

// "train", "valid", "test".
const std::vector<std::string>& split_parts();

// Prepared data of one subject (head corpora) or of a whole corpus (body corpora).
struct PreparedData {
  std::string name;  // the subject, or the corpus for pooled data
  PartSequences parts;  // standardised features and motion (kept columns)
  std::map<std::string, core::Normalizer> feature_norm;  // per kind, fitted on "train"
  core::Normalizer motion_norm;  // kept columns, fitted on the valid frames of "train"
  // Every motion column of the corpus and the ones modelled (`channels`): with
  // PrepareOptions::drop_constant_motion, columns constant over the valid training frames
  // (e.g. a joint the actor never rotates) are left out (their normalised error would divide
  // by a zero variance) and keep their training mean.
  std::vector<std::string> all_channels, channels;
  torch::Tensor kept;      // [D] int64 indices into all_channels
  torch::Tensor all_mean;  // [D_all] float64 training means
  // part -> motion of every segment with every column, in motion units ([T, D_all]).
  std::map<std::string, std::vector<torch::Tensor>> full_motion;
  std::vector<std::string> test_ids;  // recording ids of the "test" segments, in order

  // Standardised predictions of the kept columns [T, D] -> every column in motion units
  // [T, D_all] float32 (the others at their training mean).
  torch::Tensor to_full(const torch::Tensor& z) const;
  int64_t dims(const std::string& kind) const;  // feature dimension of `kind`
  int64_t motion_dims() const { return static_cast<int64_t>(channels.size()); }
};

struct PrepareOptions {
  std::vector<std::string> kinds = {"wave"};  // audio feature kinds (audio/features.h names)
  std::vector<std::string> parts = {"train", "valid", "test"};  // parts taken from the split
  bool drop_constant_motion = false;
  // Segment ids: the recording id (false), or id + "_" + part + first frame (true: unique
  // when a recording is cut into several segments).
  bool part_in_id = false;
  // Head corpora: the orientation head rotations are measured from (data/head_reference.h,
  // docs/fidelity.md item 0), applied to every kind's recordings before the normalisers are
  // fitted, so training targets, predictions and metrics all use it.
  HeadReference head_reference = HeadReference::kRecordingMean;
  // Standardisation (thesis ch. 3: training-set statistics): false leaves the features (the
  // motion) as loaded, with no normaliser in PreparedData. Kinds without feature columns are
  // never standardised.
  bool normalize_features = true;
  bool normalize_motion = true;
};

// Loads `layout` at `root` once per kind of `kinds` with `load` (its feature kind replaced;
// each pass cached in load.cache_dir). Returns kind -> corpus.
std::map<std::string, Corpus> load_feature_kinds(Layout layout, const std::string& root,
                                                 LoadConfig load,
                                                 const std::vector<std::string>& kinds,
                                                 const ScanOptions& scan = {});

// Fits the normalisers on data.parts["train"] and applies them to every part: feature kinds
// separately, motion on the valid frames of `ref_kind`'s segments; with
// options.drop_constant_motion first sets aside the columns constant there
// (core::Normalizer::kMinStd). ShapeError when every motion column is constant. Uses only
// drop_constant_motion, normalize_features and normalize_motion of `options`.
void standardise(PreparedData& data, const std::string& ref_kind, const PrepareOptions& options);

// Recordings already loaded (one feature kind, options.kinds[0], which names it in `parts`),
// e.g. after a trainer replaced their features: the segments of options.parts of `split`
// pooled into one PreparedData called `name`, then standardised (no head reference applied:
// the motion is taken as it is). UsageError when the split leaves no training segment.
PreparedData prepare_recordings(const std::vector<Recording>& recordings, const Split& split,
                                const PrepareOptions& options, const std::string& name);

// Head corpora (thesis ch. 3 and 4): per subject, features of `options.kinds` at `fps` motion
// frames per second. The split's segments of each subject form its parts; normalisers are the
// subject's. ConfigError naming `split` for a subject without training or test segments.
std::vector<PreparedData> prepare_head_corpus(Layout layout, const std::string& root,
                                              const core::ConfigNode& split, double fps,
                                              const std::string& cache_dir,
                                              const PrepareOptions& options = {});

// Body corpora (thesis ch. 5, Trinity layout): every take pooled, parts "train" and "valid"
// of the split (the test takes' audio is in `held_out_audio`, with the audio of takes without
// motion); constant motion columns dropped. `load` gives the frame rate, representation and
// the rest of the loading (its cache_dir is used). ConfigError naming `split` when it leaves no
// training or validation frames; IoError when no take has both audio and motion.
struct BodyCorpus : PreparedData {
  std::string representation;
  std::vector<std::string> held_out_audio;
  std::string skeleton_bvh;  // the motion file of the first training take
  int64_t joints() const { return static_cast<int64_t>(all_channels.size()) / 3; }
};
BodyCorpus prepare_body_corpus(const std::string& root, const LoadConfig& load,
                               const core::ConfigNode& split,
                               const std::vector<std::string>& kinds = {"wave", "mfcc"});

// Frames of several sequences stacked: [sum T, F] (x) and [sum T, D] (y).
torch::Tensor concat_x(const std::vector<Sequence>& seqs);
torch::Tensor concat_y(const std::vector<Sequence>& seqs);

}  // namespace motion::data
