// Chapter 5 recipe (thesis ch. 5, Lu et al., ICASSP 2021 "Double-DCCCAE"): upper-body gesture
// from the speech waveform on a Trinity-style corpus (or the embedded synthetic one).
//   stacking   table 5.2, raw rows: local CCA of stacked waveform / MFCC frames with body motion
//   dcccae     single CCCAEs over 1 and 7 stacked waveform frames (table 5.2 DCCCAE rows)
//   ddcccae    the double DCCCAE, without and with the cross-embedding CCA term (table 5.2)
//   regression M_MFCC, M_DCCCAE, M_D-DCCCAE "7to7" (and the cross-embedding variant)
//   evaluation the body post-filter; MSE, local CCA, kinematics per system (table 5.3); FGD
//              (a chunk autoencoder trained here), raw FGD, diversity, beat alignment
//              (docs/metrics.md)
//   synthesis  held-out audio to BVH in the corpus skeleton (rotation-vector systems)
//   report     results.json / results.md / figures, a viewer per synthesised file
// The stages' work is in systems.cpp, stages.cpp, report.cpp and synthesis.cpp.
#include <spdlog/spdlog.h>

#include <cmath>
#include <iostream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/nn/double_dcccae.h"
#include "recipes/ch5_body_ddcccae/ch5.h"
#include "recipes/common/start.h"

namespace mr = motion::recipes;
namespace ch5 = motion::recipes::ch5;
using nlohmann::json;

namespace {

const mr::RecipeInfo kRecipe{
    "ch5_body_ddcccae",
    "Chapter 5: upper-body gesture from the speech waveform (double DCCCAE)",
    "ch5.yaml",
    "runs/ch5",
    "Run only these stages (corpus, stacking, dcccae, ddcccae, regression, evaluation, report, "
    "synthesis); the others must be done already",
    "Trinity corpus root (overrides corpus.root; empty: synthetic)",
    false,
    {"corpus", "split", "data", "analysis", "dcccae", "ddcccae", "regressor", "frame_to_sequence",
     "postfilter", "fgd", "synthesis", "eval", "threads"}};

int run(mr::Recipe& r) {
  const std::string& out = r.out;
  auto c = ch5::Context::from_config(r.config, out);
  auto runner = r.open();

  const json corpus = runner.run("corpus", mr::stage_key({"corpus", c.spec.key()}),
                                 [&] { return json{{"root", mr::prepare_corpus(c.spec, out)}}; });
  const std::string root = corpus["root"];
  c.data_key = mr::stage_key({c.spec.key(), r.config.child("split").dump(), r.config.child("data").dump()});
  auto data = motion::data::prepare_body_corpus(root, c.lc, r.config.child("split"));
  spdlog::info("{} training and {} validation segments; motion {} ({} dims) at {} fps",
               data.parts["train"]["wave"].size(), data.parts["valid"]["wave"].size(), data.representation,
               data.motion_dims(), c.fps);
  ch5::ReportInputs rep{root, {}, {}, {}, {}, {}};

  // Stage stacking: local CCA of 1/3/5/7 stacked waveform or MFCC frames with body motion
  // (linear CCA fitted on training frames; table 5.2's raw rows).
  rep.stacking = runner.run("stacking", mr::stage_key({"stacking", c.data_key, c.an.dump(), c.ev.dump()}), [&] {
    json j;
    // The unstacked features, named like the reference motion they are paired with (the tests
    // recompute table 5.2 from these files and predictions/reference/).
    for (const auto& kind : ch5::kinds())
      for (const auto& p : ch5::parts())
        for (size_t i = 0; i < data.parts[p][kind].size(); ++i)
          motion::core::write_npy(runner.path("features/" + kind + "/" + p + "/" + data.parts[p]["wave"][i].id + ".npy"),
                                  data.parts[p][kind][i].x);
    for (const auto& kind : ch5::kinds())
      for (auto w : c.stack_widths) {
        std::map<std::string, std::vector<torch::Tensor>> feats;
        for (const auto& p : ch5::parts())
          for (const auto& q : data.parts[p][kind]) feats[p].push_back(ch5::stack_frames(q.x, (w - 1) / 2));
        j[kind][std::to_string(w)] = ch5::fitted_feature_cca(feats, data, c);
        spdlog::info("stacking {} x{}: valid local CCA {}", kind, w,
                     j[kind][std::to_string(w)].value("valid", std::nan("")));
      }
    return j;
  });

  // The embeddings table 5.2's DCCCAE rows are computed from, saved like the unstacked features
  // (features/<name>/<part>/), so that the tests recompute those rows too.
  auto saved = [&](const std::string& name, std::map<std::string, std::vector<torch::Tensor>> emb) {
    for (const auto& p : ch5::parts())
      for (size_t i = 0; i < emb.at(p).size(); ++i)
        motion::core::write_npy(runner.path("features/" + name + "/" + p + "/" + data.parts[p]["wave"][i].id + ".npy"),
                                emb.at(p)[i]);
    return emb;
  };

  // Stage dcccae: single CCCAEs over stacked waveform frames (table 5.2 DCCCAE rows).
  rep.dcccae = runner.run("dcccae", mr::stage_key({"dcccae", c.data_key, c.dc.dump(), c.an.dump(), c.ev.dump()}), [&] {
    json j;
    for (auto w : c.dc_widths)
      j[std::to_string(w)] = ch5::fitted_feature_cca(
          saved("dcccae" + std::to_string(w), ch5::embed_all(*ch5::train_dcccae(c, data, w), data)), data, c);
    return j;
  });

  // Stage ddcccae: the double DCCCAE (beta = 0, the thesis's) and the cross-embedding variant.
  rep.ddcccae = runner.run("ddcccae", mr::stage_key({"ddcccae", c.data_key, c.dd.dump(), c.an.dump(), c.ev.dump()}), [&] {
    json j;
    for (const auto& [name, beta] : ch5::dd_variants(c)) {
      auto net = ch5::train_ddcccae(c, data, beta, name);
      j[name] = ch5::fitted_feature_cca(saved(name, ch5::embed_all(*net, data)), data, c);
      j[name]["width"] = 2 * dynamic_cast<motion::nn::DoubleDcccaeImpl&>(*net).options().wave_context() + 1;
    }
    return j;
  });

  // Stage regression: the systems of table 5.3; predictions of every training and validation segment.
  const std::string reg_key =
      mr::stage_key({"regression", c.data_key, c.dc.dump(), c.dd.dump(), c.rg.dump(), c.fs_.dump()});
  runner.run("regression", reg_key, [&] { return ch5::regression(c, data, runner); });

  // Stage evaluation: the body post-filter, then MSE (standardised motion), NMSE, local CCA and
  // kinematics of every system with and without it (table 5.3); FGD, diversity, beat alignment.
  rep.results = runner.run("evaluation", mr::stage_key({"evaluation", reg_key, c.pf.dump(), c.fg.dump(), c.ev.dump()}),
                           [&] { return ch5::evaluation(c, data, root, runner); });

  // Stage synthesis: held-out audio to BVH through the rotation-vector D-DCCCAE system; before the
  // report, which links a viewer per synthesised file.
  const json synth = runner.run("synthesis", mr::stage_key({"synthesis", reg_key, c.pf.dump(), c.sy.dump()}),
                                [&] { return ch5::synthesis(c, data, root, runner); });

  // Stage report: tables 5.2 and 5.3, kinematics, figures, viewers.
  rep.synthesis = synth;
  runner.run("report", mr::stage_key({"report", r.config_key()}),
             [&] { return ch5::write_report(c, data, rep, runner); });

  std::cout << motion::core::read_file(out + "/results.md") << "\n";
  std::cout << "report:  " << out << "/results.md (and results.json, figures/)\n";
  for (const auto& f : synth["files"]) std::cout << "motion:  " << f["bvh"].get<std::string>() << "\n";
  if (synth.contains("export"))
    for (const auto& [name, dir] : synth["export"].items())
      std::cout << "export:  motion export --run " << dir.get<std::string>() << " --out " << name << ".pt\n";
  return 0;
}

}  // namespace

int main(int argc, char** argv) { return mr::run(argc, argv, kRecipe, run); }
