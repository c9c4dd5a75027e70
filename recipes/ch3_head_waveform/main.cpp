// Chapter 3 recipe (thesis ch. 3, Lu & Shimodaira, Interspeech 2020): head motion from the
// speech waveform with an FNN, against MFCC, FBank and F0+energy features, the plain AE and the
// CCCAE, with the learned post-filter and classical filters. Writes tables 3.1–3.5 and the data
// of fig. 3.5 for any UoE-style or IEMOCAP-style corpus (or the embedded synthetic one), with
// further corpora analysed beside it (`benchmarks`: Table 3.4's IEMOCAP column, §3.6.2), exports the M_CCCAE
// pipeline to TorchScript and synthesises held-out audio with it. The stages' work is in
// stages.cpp, report.cpp and export.cpp.
#include <spdlog/spdlog.h>

#include <iostream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/tensor_io.h"
#include "recipes/ch3_head_waveform/ch3.h"
#include "recipes/common/start.h"
#include "recipes/head/embeddings.h"

namespace mr = motion::recipes;
using nlohmann::json;

namespace {

const mr::RecipeInfo kRecipe{
    "ch3_head_waveform",
    "Chapter 3: head motion from the speech waveform (CCCAE + FNN + post-filter)",
    "ch3.yaml",
    "runs/ch3",
    "Run only these stages (corpus, analysis, benchmark, embedding, regression, postfilter, report, export); "
    "the others must be done already",
    "Corpus root (overrides corpus.root; empty: synthetic corpus)",
    false,
    {"corpus", "split", "fps", "protocol", "benchmarks", "cccae", "regressor", "postfilter", "eval", "threads"}};

int run(mr::Recipe& r) {
  const auto c = mr::ch3::Config::from_config(r.config);
  const auto spec = mr::CorpusSpec::from_config(r.config.child("corpus"));
  auto runner = r.open();
  const std::string& out = r.out;

  // Stage corpus: the data itself; then features, split and normalisers per subject.
  const json corpus = runner.run("corpus", mr::stage_key({"corpus", spec.key()}),
                                 [&] { return json{{"root", mr::prepare_corpus(spec, out)}}; });
  const std::string root = corpus["root"];
  const std::string data_key = mr::stage_key(
      {spec.key(), c.split.dump(), std::to_string(c.fps), motion::data::to_string(c.head_reference)});
  motion::data::PrepareOptions po;
  po.kinds = mr::ch3::feature_kinds();
  po.head_reference = c.head_reference;
  auto subjects = motion::data::prepare_head_corpus(motion::data::layout_from_string(spec.layout), root,
                                                    c.split, c.fps, out + "/cache", po);
  spdlog::info("{} subjects", subjects.size());

  // Stage analysis: local CCA of each feature with head motion (fig. 3.5), chance level (table 3.4).
  mr::ch3::ReportInputs rep{root, spec.layout, {}, {}, {}, {}};
  rep.analysis = runner.run("analysis", mr::stage_key({"analysis", "test-set", data_key, c.eval.dump()}),
                            [&] { return mr::ch3::analysis(c, subjects, runner, "analysis"); });
  // Stage benchmark.<name>: the same analysis of the corpora under `benchmarks` (§3.6.2:
  // IEMOCAP), Table 3.4's further columns; a one-subject corpus's chance partner is the first
  // subject here.
  for (const auto& b : c.benchmarks)
    rep.benchmarks[b.name] = runner.run(
        "benchmark." + b.name,
        mr::stage_key({"benchmark", "test-set", b.corpus.key(), b.corpus.layout, b.split.dump(), std::to_string(c.fps),
                       motion::data::to_string(c.head_reference), c.eval.dump(), data_key}),
        [&] { return mr::ch3::benchmark(c, b, subjects, runner); });

  // Stage embedding: CCCAE at each width (alpha = 1) and the AE (alpha = 0) per subject
  // (table 3.1); the width-`width` AE and CCCAE features feed the regressors.
  const std::string ae = "ae" + std::to_string(c.width), cccae = "cccae" + std::to_string(c.width);
  json manifest;
  for (auto& s : subjects) {
    rep.embedding[s.name] = runner.run("embedding." + s.name,
                                       mr::stage_key({"embedding", data_key, c.cccae.dump(), s.name}), [&] {
      std::vector<mr::EmbeddingSpec> specs;
      for (auto w : c.widths) specs.push_back({"cccae" + std::to_string(w), w, 1.0});
      specs.push_back({ae, c.width, 0.0});
      return mr::train_embeddings(s, specs, c.cccae, runner, c.cca_window, c.cca_hop);
    });
    mr::attach_embedding(s, ae, "wav_ae", runner);
    mr::attach_embedding(s, cccae, "wav_cccae", runner);
    for (const auto& name : {ae, cccae}) manifest["subjects"][s.name][name] = "models/" + s.name + "/" + name;
  }
  // What chapter 4 reads to reuse these embeddings (its corpora.<name>.embeddings_from): the
  // model folder of each subject's AE and CCCAE, relative to this file.
  manifest["width"] = c.width;
  motion::core::write_file_atomic(out + "/embeddings.json", [&](std::ostream& o) { o << manifest.dump(2) << "\n"; });

  // Stage regression: M on each feature (table 3.3 before post-filtering).
  for (auto& s : subjects)
    runner.run("regression." + s.name,
               mr::stage_key({"regression", data_key, c.cccae.dump(), c.regressor.dump(), s.name}),
               [&] { return mr::ch3::regression(c, s, runner); });

  // Stage postfilter: the learned and the classical filters; every metric (tables 3.3, 3.5).
  for (auto& s : subjects)
    rep.results[s.name] = runner.run(
        "postfilter." + s.name,
        mr::stage_key({"postfilter", data_key, c.cccae.dump(), c.regressor.dump(), c.postfilter.dump(),
                       c.eval.dump(), motion::eval::to_string(c.twv_false_alarms), s.name}),
        [&] { return mr::ch3::postfilter(c, s, runner); });

  // Stage report: tables in the thesis's layouts and figures.
  runner.run("report", mr::stage_key({"report", r.config_key()}),
             [&] { return mr::ch3::write_report(c, subjects, rep, runner); });

  // Stage export: the M_CCCAE pipeline of the first subject, and held-out audio synthesised by it.
  const json exported = runner.run("export", mr::stage_key({"export", r.config_key()}), [&] {
    return mr::ch3::export_system(c, subjects.front(), spec, root, out);
  });

  std::cout << motion::core::read_file(out + "/results.md") << "\n";
  std::cout << "report:  " << out << "/results.md (and results.json, figures/)\n";
  std::cout << "model:   " << exported["model"].get<std::string>() << "\n";
  std::cout << "motion:  " << exported["synth"]["motion"].get<std::string>() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return mr::run(argc, argv, kRecipe, run); }
