#include <torch/torch.h>

#include <cmath>
#include <memory>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/chance.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/summary.h"
#include "libmotion/motion/smoothing.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/run_sequence.h"
#include "libmotion/train/train_or_reuse.h"
#include "recipes/ch3_head_waveform/ch3.h"
#include "recipes/common/models.h"
#include "recipes/head/embeddings.h"

namespace motion::recipes::ch3 {

Config Config::from_config(const core::ConfigNode& cfg) {
  Config c;
  c.fps = cfg.required<double>("fps");
  c.split = cfg.child("split");
  c.eval = cfg.child("eval");
  c.eval.check_keys({"cca_window", "cca_hop", "tsne"});
  c.cca_window = c.eval.required<int64_t>("cca_window");
  c.cca_hop = c.eval.required<int64_t>("cca_hop");
  auto ts = c.eval.child("tsne");
  ts.check_keys({"points_per_subject", "perplexity", "iterations", "seed"});
  c.tsne_points = ts.required<int64_t>("points_per_subject");
  if (c.tsne_points < 2) ts.fail("points_per_subject", "must be at least 2");
  c.tsne.perplexity = ts.required<double>("perplexity");
  c.tsne.iterations = ts.required<int64_t>("iterations");
  c.tsne.seed = ts.required<uint64_t>("seed");
  try {
    c.tsne.validate();
  } catch (const UsageError& e) {
    ts.fail("", e.what());
  }
  c.cccae = cfg.child("cccae");
  c.cccae.check_keys({"model", "widths", "width", "train"});
  c.regressor = cfg.child("regressor");
  c.regressor.check_keys({"model", "hidden", "train"});
  c.postfilter = cfg.child("postfilter");
  c.postfilter.check_keys({"model", "train", "moving_average", "gaussian_sigma", "savgol_window"});
  // The classical filters the post-filter stage compares with (ch. 3), refused here rather
  // than after the training stages.
  const auto check_filter = [&](const char* key, const auto& make) {
    try {
      make();
    } catch (const UsageError& e) {
      c.postfilter.fail(key, e.what());
    }
  };
  check_filter("moving_average", [&] { motion::moving_average_filter(c.postfilter.required<int64_t>("moving_average")); });
  check_filter("gaussian_sigma", [&] { motion::gaussian_filter(c.postfilter.required<double>("gaussian_sigma")); });
  check_filter("savgol_window", [&] { motion::savitzky_golay_filter(c.postfilter.required<int64_t>("savgol_window"), 3); });
  c.widths = c.cccae.required<std::vector<int64_t>>("widths");
  c.width = c.cccae.required<int64_t>("width");
  c.regressor_hidden = c.regressor.required<std::vector<int64_t>>("hidden");
  c.regressor.child("train").get("restore_best", c.regressor_best_epoch);
  c.protocol = cfg.child("protocol");
  c.protocol.check_keys({"head_reference", "twv_false_alarms", "subject_scaling"});
  std::string v;
  try {
    if (c.protocol.get("head_reference", v)) c.head_reference = data::head_reference_from_string(v);
  } catch (const UsageError& e) {
    c.protocol.fail("head_reference", e.what());
  }
  try {
    if (c.protocol.get("twv_false_alarms", v)) c.twv_false_alarms = eval::false_alarms_from_string(v);
  } catch (const UsageError& e) {
    c.protocol.fail("twv_false_alarms", e.what());
  }
  try {
    if (c.protocol.get("subject_scaling", v)) c.subject_scaling = eval::subject_scaling_from_string(v);
  } catch (const UsageError& e) {
    c.protocol.fail("subject_scaling", e.what());
  }
  const auto bench = cfg.child("benchmarks");
  if (bench.defined()) {
    if (!bench.is_map()) cfg.fail("benchmarks", "expected a map of corpora (NAME: {corpus: ..., split: ...})");
    for (const auto& name : bench.keys()) {
      const auto one = bench.child(name);
      if (!one.is_map()) bench.fail(name, "expected a map with keys corpus and split");
      one.check_keys({"corpus", "split"});
      if (name.empty() || eval::safe_name(name) != name)
        bench.fail(name, "a benchmark name may hold letters, digits, '_', '-' and '.' only");
      if (!one.child("corpus").defined()) one.fail("corpus", "missing (the corpus to analyse)");
      if (!one.child("split").defined()) one.fail("split", "missing (how its recordings split)");
      c.benchmarks.push_back({name, CorpusSpec::from_config(one.child("corpus")), one.child("split")});
    }
  }
  return c;
}

const std::vector<std::string>& feature_kinds() {
  static const std::vector<std::string> k = {"wave", "mfcc", "fbank", "prosody"};
  return k;
}

const std::vector<std::pair<std::string, std::string>>& systems() {
  static const std::vector<std::pair<std::string, std::string>> s = {
      {"M_waveform", "wave"}, {"M_MFCC", "mfcc"}, {"M_AE", "wav_ae"}, {"M_CCCAE", "wav_cccae"}};
  return s;
}

json analysis(const Config& c, const std::vector<data::PreparedData>& subjects, const StageRunner& runner,
              const std::string& dir, const std::vector<data::PreparedData>& partners) {
  json j;
  for (const auto& s : subjects)
    for (const auto& kind : feature_kinds()) {
      const auto& test = s.parts.at("test").at(kind);
      for (const auto& q : test) {
        // What the score is computed on, for tests/cli/recipe_numbers.py.
        const std::string stem = dir + "/" + s.name + "/";
        core::write_npy(runner.path(stem + kind + "/test_" + q.id + ".npy"), q.x.to(torch::kFloat32));
        if (kind == "wave") core::write_npy(runner.path(stem + "motion/test_" + q.id + ".npy"), q.y.to(torch::kFloat32));
      }
      j["feature_cca"][s.name][kind] = feature_cca(test, c.cca_window, c.cca_hop);
    }
  // Chance: ground truth of subject s against the motion of another subject (unsynchronised).
  eval::LocalCcaOptions o;
  o.window = c.cca_window;
  o.hop = c.cca_hop;
  o.reg = 1e-6;
  for (size_t i = 0; i < subjects.size(); ++i) {
    const data::PreparedData* other = subjects.size() > 1 ? &subjects[(i + 1) % subjects.size()]
                                      : partners.empty()  ? nullptr
                                                          : &partners.front();
    const auto& a = subjects[i].parts.at("test").at("wave").front().y;
    j["chance"][subjects[i].name] =
        other != nullptr
            ? eval::chance_level(a.to(torch::kFloat64), {other->parts.at("test").at("wave").back().y.to(torch::kFloat64)}, o)
                  .mean
            : std::nan("");
    if (other != nullptr) j["chance_partner"][subjects[i].name] = other->name;
  }
  return j;
}

json benchmark(const Config& c, const Benchmark& b, const std::vector<data::PreparedData>& partners,
               const StageRunner& runner) {
  const std::string dir = "benchmarks/" + b.name;
  const std::string root = prepare_corpus(b.corpus, runner.path(dir));
  data::PrepareOptions po;
  po.kinds = feature_kinds();
  po.head_reference = c.head_reference;
  const auto subjects = data::prepare_head_corpus(data::layout_from_string(b.corpus.layout), root, b.split, c.fps,
                                                  runner.path(dir + "/cache"), po);
  json names = json::array();
  for (const auto& s : subjects) names.push_back(s.name);
  return {{"root", root}, {"layout", b.corpus.layout}, {"subjects", names},
          {"analysis", analysis(c, subjects, runner, dir + "/analysis", partners)}};
}

json regression(const Config& c, const data::PreparedData& s, const StageRunner& runner) {
  json j;
  // The reference motion the predictions are scored against, in motion units beside them
  // (predictions/<subject>/reference/<part>/), and the speaking masks TWV counts peaks on
  // (predictions/<subject>/speaking/<part>/), so that the tests recompute the tables.
  for (const auto& part : data::split_parts())
    for (const auto& q : s.parts.at(part).at("wave")) {
      core::write_npy(runner.path("predictions/" + s.name + "/reference/" + part + "/" + q.id + ".npy"),
                      s.motion_norm.invert(q.y, torch::kFloat32));
      core::write_npy(runner.path("predictions/" + s.name + "/speaking/" + part + "/" + q.id + ".npy"),
                      q.speaking.to(torch::kBool));
    }
  for (const auto& [sys, kind] : systems()) {
    auto model = model_node(c.regressor);
    model.apply_override("feature_dim=" + std::to_string(s.parts.at("train").at(kind).front().x.size(1)));
    model.apply_override("hidden=" + list_text(c.regressor_hidden));
    auto net = train::train_or_reuse(model, c.regressor.child("train"), s.parts.at("train").at(kind),
                                     s.parts.at("valid").at(kind),
                                     runner.run_dir() + "/models/" + s.name + "/" + sys, s.name + "/" + sys);
    for (const auto& part : {"train", "test"})
      for (const auto& q : s.parts.at(part).at(kind))
        core::write_npy(runner.path("predictions/" + s.name + "/" + sys + "/" + q.id + ".npy"),
                        s.motion_norm.invert(nn::run_sequence(*net, q.x), torch::kFloat32));
    j[sys] = "done";
  }
  return j;
}

json postfilter(const Config& c, const data::PreparedData& s, const StageRunner& runner) {
  const auto& pf = c.postfilter;
  auto net = train::train_or_reuse(model_node(pf), pf.child("train"), s.parts.at("train").at("wave"),
                                   s.parts.at("valid").at("wave"),
                                   runner.run_dir() + "/models/" + s.name + "/postfilter", s.name + "/postfilter");
  std::vector<std::pair<std::string, std::shared_ptr<motion::MotionFilter>>> filters;
  filters.push_back({"none", nullptr});
  filters.push_back({"postfilter", std::make_shared<nn::AutoencoderFilter>(
                                       std::dynamic_pointer_cast<nn::PostFilterAeImpl>(net))});
  filters.push_back({"moving_average", motion::moving_average_filter(pf.required<int64_t>("moving_average"))});
  filters.push_back({"gaussian", motion::gaussian_filter(pf.required<double>("gaussian_sigma"))});
  filters.push_back({"savitzky_golay", motion::savitzky_golay_filter(pf.required<int64_t>("savgol_window"), 3)});
  eval::EvalOptions eo;
  eo.fps = c.fps;
  eo.local_cca.window = c.cca_window;
  eo.local_cca.hop = c.cca_hop;
  eo.twv.false_alarms = c.twv_false_alarms;
  json j;
  for (const auto& [sys, kind] : systems())
    for (const std::string part : {"train", "test"}) {
      std::map<std::string, std::vector<eval::Evaluation>> per_filter;
      for (const auto& q : s.parts.at(part).at("wave")) {
        const auto ref = s.motion_norm.invert(q.y, torch::kFloat32);
        const auto pred = core::read_npy(runner.path("predictions/" + s.name + "/" + sys + "/" + q.id + ".npy"));
        for (const auto& [fname, filter] : filters) {
          torch::Tensor out_pred = pred;
          if (filter) {
            torch::NoGradGuard ng;
            // Filters work on standardised motion, like the post-filter's training data.
            out_pred = s.motion_norm.invert(filter->apply(s.motion_norm.apply(pred, torch::kFloat32)), torch::kFloat32);
          }
          if (fname == "postfilter" && part == "test")
            core::write_npy(runner.path("predictions/" + s.name + "/" + sys + "/postfiltered/" + q.id + ".npy"), out_pred);
          per_filter[fname].push_back(eval::evaluate(ref, out_pred, {"rx", "ry", "rz"}, q.speaking, eo));
        }
      }
      for (const auto& [fname, v] : per_filter) j[sys][fname][part] = eval::summarise(v).to_json();
    }
  return j;
}

}  // namespace motion::recipes::ch3
