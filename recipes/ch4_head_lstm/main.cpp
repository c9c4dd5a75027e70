// Chapter 4 recipe (thesis ch. 4): head motion from speech with LSTM regressors. The
// feed-forward M of chapter 3 against MR (an LSTM in place of the 4096-unit layer) and MR2
// (LSTMs in place of the 4096- and 64-unit layers), each on the chapter-3 features Wav_AE,
// Wav_CCCAE and MFCC, on a UoE-style and an IEMOCAP-style corpus (or any corpora named in the
// configuration). Writes the chapter-4 tables (NMSE, local CCA, TWV per system and corpus), the
// data and SVGs of figs. 4.3 (per-subject NMSE / local CCA bars) and 4.4 (speed and
// acceleration distributions against the ground truth), and the stimuli of the subjective test
// (audio of held-out utterances with the motion of every condition, a manifest and a page).
// The stages' work is in stages.cpp, stimuli.cpp and report.cpp.
#include <spdlog/spdlog.h>

#include <iostream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/tensor_io.h"
#include "recipes/ch4_head_lstm/ch4.h"
#include "recipes/common/models.h"
#include "recipes/common/start.h"
#include "recipes/head/embeddings.h"

namespace mr = motion::recipes;
namespace ch4 = motion::recipes::ch4;
using nlohmann::json;

namespace {

const mr::RecipeInfo kRecipe{
    "ch4_head_lstm",
    "Chapter 4: head motion from speech with LSTM regressors (M / MR / MR2)",
    "ch4.yaml",
    "runs/ch4",
    "Run only these stages or stage groups (corpus, embedding, regression, evaluation, report, "
    "stimuli; or a full name such as regression.A.MR); the others must be done already",
    "NAME=PATH: corpus root of corpora.NAME (overrides corpora.NAME.corpus.root; repeatable; "
    "without it that corpus is synthetic)",
    true,
    {"corpora", "fps", "features", "cccae", "regressors", "eval", "stimuli", "cache", "threads"}};

int run(mr::Recipe& r) {
  const std::string& out = r.out;
  const auto c = ch4::Config::from_config(r.config, out);
  auto corpora = ch4::read_corpora(r.config, out, [&](const std::string& dir) { return r.runner(dir); });
  auto top = r.open();
  const auto kinds = c.kinds();
  const std::string ae = "ae" + std::to_string(c.width), cccae = "cccae" + std::to_string(c.width);

  // Per corpus: data, embeddings, regressors, evaluation.
  std::map<std::string, std::map<std::string, json>> embedding, evaluation;
  for (auto& run : corpora) {
    auto& runner = *run.runner;
    const json corpus = runner.run("corpus", mr::stage_key({"corpus", run.spec.key()}), [&] {
      return json{{"root", mr::prepare_corpus(run.spec, runner.run_dir())}};
    });
    run.root = corpus["root"];
    run.data_key = mr::stage_key({run.spec.key(), run.split.dump(), std::to_string(c.fps), mr::list_text(kinds)});
    motion::data::PrepareOptions po;
    po.kinds = kinds;
    run.subjects = motion::data::prepare_head_corpus(motion::data::layout_from_string(run.spec.layout), run.root,
                                                     run.split, c.fps, c.cache, po);
    spdlog::info("{}: {} subjects", run.name, run.subjects.size());

    for (size_t si = 0; si < run.subjects.size(); ++si) {
      auto& s = run.subjects[si];
      // Stage embedding: the chapter-3 AE (alpha = 0) and CCCAE (alpha = 1) of the waveform,
      // trained here or taken from a chapter-3 run (its trained weights; the embedded features
      // are recomputed on this split).
      const auto reuse = ch4::reused_embeddings(run, s.name, {ae, cccae});
      std::vector<std::string> emb_parts = {"embedding", run.data_key, c.cccae.dump(), s.name};
      for (const auto& [name, dir] : reuse) emb_parts.push_back(motion::core::hash_file(dir + "/model.pt"));
      const std::string emb_key = mr::stage_key(emb_parts);
      embedding[run.name][s.name] = runner.run("embedding." + s.name, emb_key, [&] {
        return mr::train_embeddings(s, {{ae, c.width, 0.0}, {cccae, c.width, 1.0}}, c.cccae, runner,
                                    c.cca_window, c.cca_hop, reuse);
      });
      mr::attach_embedding(s, ae, "wav_ae", runner);
      mr::attach_embedding(s, cccae, "wav_cccae", runner);

      // Stage regression: one stage per regressor, trained on each feature.
      std::vector<std::string> reg_keys;
      for (const auto& reg : c.regressors) {
        reg_keys.push_back(mr::stage_key({"regression", emb_key, reg.section.dump(), mr::list_text(c.labels)}));
        runner.run("regression." + s.name + "." + reg.name, reg_keys.back(),
                   [&] { return ch4::regression(c, run, s, reg); });
      }

      // Stage evaluation: every system on the training and test segments, and the anchor.
      evaluation[run.name][s.name] =
          runner.run("evaluation." + s.name, mr::stage_key({"evaluation", mr::list_text(reg_keys), c.eval.dump()}),
                     [&] { return ch4::evaluation(c, run, si); });
    }
  }

  // Stage stimuli: held-out utterances with the motion of every condition.
  const json stimuli = top.run("stimuli", mr::stage_key({"stimuli", r.config_key()}),
                               [&] { return ch4::write_stimuli(c, corpora, out); });

  // Stage report: the chapter-4 tables and figs. 4.3 / 4.4.
  top.run("report", mr::stage_key({"report", r.config_key()}),
          [&] { return ch4::write_report(c, corpora, embedding, evaluation, stimuli, out); });

  std::cout << motion::core::read_file(out + "/results.md") << "\n";
  std::cout << "report:   " << out << "/results.md (and results.json, figures/)\n";
  std::cout << "stimuli:  " << stimuli["manifest"].get<std::string>() << "\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return mr::run(argc, argv, kRecipe, run); }
