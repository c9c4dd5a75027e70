#pragma once
// The pieces of the chapter-3 recipe (thesis ch. 3): its configuration, the stages' work and the
// report. main.cpp lists the stages.
#include <nlohmann/json.hpp>

#include <map>
#include <string>
#include <utility>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/data/head_reference.h"
#include "libmotion/data/prepare.h"
#include "libmotion/eval/divergence.h"
#include "libmotion/eval/twv.h"
#include "libmotion/eval/tsne.h"
#include "recipes/common/corpus.h"
#include "recipes/common/stages.h"

namespace motion::recipes::ch3 {

using nlohmann::json;

// A corpus analysed beside the main one (thesis §3.6.2: IEMOCAP): its features' local CCA with
// head motion (fig. 3.5) and its chance level (Table 3.4's column); no system is trained on it.
struct Benchmark {
  std::string name;  // the key under `benchmarks`, e.g. "IEMOCAP": its column label and folder
  CorpusSpec corpus;
  core::ConfigNode split;
};

struct Config {
  double fps = 100;
  int64_t cca_window = 300, cca_hop = 150;
  int64_t tsne_points = 40;
  eval::TsneOptions tsne;
  core::ConfigNode cccae, regressor, postfilter, eval, split;
  std::vector<int64_t> widths;  // CCCAE bottleneck widths of table 3.1
  int64_t width = 30;           // the width whose AE and CCCAE feed the regressors
  std::vector<int64_t> regressor_hidden;
  // The protocol choices the thesis leaves open (section `protocol`, docs/fidelity.md), each
  // stated in the report: the head-pose reference of every rotation (item 0), how TWV counts
  // false alarms (item 6), how Table 3.2 and the t-SNE scale each subject's features (item 7).
  core::ConfigNode protocol;
  data::HeadReference head_reference = data::HeadReference::kRecordingMean;
  eval::FalseAlarms twv_false_alarms = eval::FalseAlarms::kEveryUnmatched;
  eval::SubjectScaling subject_scaling = eval::SubjectScaling::kPooled;
  // Which weights of each regressor are evaluated: the best validation epoch's
  // (regressor.train.restore_best: true, the trainer's default) or the last epoch's (false).
  bool regressor_best_epoch = true;
  std::vector<Benchmark> benchmarks;  // section `benchmarks` (optional): name -> {corpus, split}
  static Config from_config(const core::ConfigNode& cfg);
};

// Feature kinds loaded from the corpus, and the systems (name, feature kind) of tables 3.3-3.5.
const std::vector<std::string>& feature_kinds();
const std::vector<std::pair<std::string, std::string>>& systems();

// Stage analysis: local CCA of each feature with head motion per subject on its test
// recordings (fig. 3.5) and the chance level between subjects (table 3.4): {"feature_cca":
// {subject: {kind: v}}, "chance":
// {subject: v}}. A subject's chance level pairs its first test recording with the last one of
// the next subject of `subjects`, or, when `subjects` holds one subject, of `partners`' first
// (NaN without either). The test segments' standardised features and motion are saved under
// `dir`/<subject>/<kind>/ and `dir`/<subject>/motion/ (test_<id>.npy) for the numpy checks.
json analysis(const Config& c, const std::vector<data::PreparedData>& subjects, const StageRunner& runner,
              const std::string& dir, const std::vector<data::PreparedData>& partners = {});

// Stage benchmark.<name>: the corpus of `b` prepared as the main one is (RUN/benchmarks/<name>/)
// and analysed; {"root", "layout", "subjects", "analysis"}.
json benchmark(const Config& c, const Benchmark& b, const std::vector<data::PreparedData>& partners,
               const StageRunner& runner);

// Stage regression: M on each feature kind of systems(); predictions of every train and test
// segment in motion units under RUN/predictions/<subject>/<system>/<id>.npy.
json regression(const Config& c, const data::PreparedData& s, const StageRunner& runner);

// Stage postfilter: the learned post-filter and the classical filters on every system's
// predictions; the metric summaries {system: {filter: {part: summary}}} (tables 3.3, 3.5).
json postfilter(const Config& c, const data::PreparedData& s, const StageRunner& runner);

// Stage report: the tables and figures (results.md, results.json, figures/).
struct ReportInputs {
  std::string corpus_root, layout;
  json analysis;
  std::map<std::string, json> embedding, results;
  std::map<std::string, json> benchmarks;  // benchmark stage results by name
};
json write_report(const Config& c, const std::vector<data::PreparedData>& subjects,
                  const ReportInputs& in, const StageRunner& runner);

// Stage export: the M_CCCAE pipeline of the first subject as one TorchScript file, and the
// first held-out recording synthesised with it: {"model", "synth": {"motion", ...}, ...}.
json export_system(const Config& c, const data::PreparedData& s, const CorpusSpec& spec,
                   const std::string& corpus_root, const std::string& out);

}  // namespace motion::recipes::ch3
