#pragma once
// The pieces of the chapter-4 recipe (thesis ch. 4): configuration, the corpora it runs on, the
// stages' work, the stimuli of the subjective test and the report. main.cpp lists the stages.
#include <nlohmann/json.hpp>
#include <torch/types.h>

#include <functional>
#include <map>
#include <memory>
#include <string>
#include <utility>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/data/prepare.h"
#include "recipes/common/corpus.h"
#include "recipes/common/stages.h"

namespace motion::recipes::ch4 {

using nlohmann::json;

struct Regressor {
  std::string name;  // M, MR, MR2
  core::ConfigNode section;
  std::vector<std::string> hidden;
};

struct System {
  std::string name;     // e.g. MR2_CCCAE
  std::string regressor;
  std::string feature;  // label (AE, CCCAE, MFCC)
  std::string kind;     // feature kind of the prepared data
};

struct CorpusRun {
  std::string name;
  CorpusSpec spec;
  core::ConfigNode split;
  std::string root;
  // corpora.<name>.embeddings_from: the embeddings.json of a chapter-3 run on the same corpus
  // (subject -> embedding name -> model folder, relative to that file), whose AE / CCCAE to reuse.
  std::string embeddings_from;
  std::unique_ptr<StageRunner> runner;
  std::vector<data::PreparedData> subjects;
  std::string data_key;
};

struct Config {
  double fps = 100;
  std::string cache;
  int64_t cca_window = 300, cca_hop = 150, bins = 20;
  core::ConfigNode eval, cccae;
  int64_t width = 30;
  std::vector<std::string> labels;  // features: AE, CCCAE, MFCC, waveform
  std::vector<Regressor> regressors;
  std::vector<System> systems;
  int64_t per_subject = 1;
  double stim_min_seconds = 8, stim_max_seconds = 12;  // clip lengths drawn in this range (thesis §4.5.2)
  int64_t stim_seed = 1;
  std::vector<std::string> stim_systems;
  // Reads everything but the corpora; `out` is the run folder (default cache RUN/cache).
  static Config from_config(const core::ConfigNode& cfg, const std::string& out);
  std::vector<std::string> kinds() const;  // feature kinds to load: wave (+ mfcc)
};

// The corpora of `corpora` (one sub-folder and stage runner each, `make_runner(dir)`).
std::vector<CorpusRun> read_corpora(const core::ConfigNode& cfg, const std::string& out,
                                    const std::function<StageRunner(const std::string&)>& make_runner);

// The embedding folders to reuse for subject `s` from c.embeddings_from (empty without it):
// embedding name -> folder holding model.pt. IoError naming the file or the missing entry.
std::map<std::string, std::string> reused_embeddings(const CorpusRun& c, const std::string& subject,
                                                     const std::vector<std::string>& names);

// Ground-truth motion of a segment in motion units (rad).
torch::Tensor truth(const data::PreparedData& s, const data::Sequence& q);
std::string prediction_path(const StageRunner& r, const std::string& subject, const std::string& system,
                            const data::Sequence& q);

// The mismatched anchor for `n` frames of subject `i` (natural motion of another utterance,
// unsynchronised; thesis ch. 4): the test segments of the next subject of the corpus, else the
// subject's own training and validation segments; concatenated in that order until `n` frames
// are covered, starting `skip` frames into the first source. Returns the motion and a label of
// its first source.
std::pair<torch::Tensor, std::string> anchor_motion(const std::vector<data::PreparedData>& subjects,
                                                    size_t i, int64_t n, int64_t skip = 0);

// Stage regression.<subject>.<regressor>: the regressor on each feature; predictions of the
// training and test segments in motion units.
json regression(const Config& c, const CorpusRun& run, const data::PreparedData& s, const Regressor& r);

// Stage evaluation.<subject>: every system on the training and test segments, and the anchor.
json evaluation(const Config& c, const CorpusRun& run, size_t subject);

// Stage stimuli: held-out utterances with the motion of every condition (stimuli.cpp).
json write_stimuli(const Config& c, const std::vector<CorpusRun>& corpora, const std::string& out);

// Stage report: the chapter-4 tables and figs. 4.3 / 4.4 (report.cpp).
json write_report(const Config& c, const std::vector<CorpusRun>& corpora,
                  const std::map<std::string, std::map<std::string, json>>& embedding,
                  const std::map<std::string, std::map<std::string, json>>& evaluation,
                  const json& stimuli, const std::string& out);

}  // namespace motion::recipes::ch4
