#include <torch/torch.h>

#include <filesystem>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/splits.h"
#include "libmotion/eval/summary.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/run_sequence.h"
#include "libmotion/train/train_or_reuse.h"
#include "recipes/ch5_body_ddcccae/ch5.h"

namespace motion::recipes::ch5 {
namespace fs = std::filesystem;

Context Context::from_config(const ConfigNode& cfg, const std::string& out) {
  Context c;
  c.out = out;
  c.cfg = cfg;
  c.dc = cfg.child("dcccae");
  c.dc.check_keys({"model", "set", "widths", "train"});
  c.dd = cfg.child("ddcccae");
  c.dd.check_keys({"model", "set", "beta_variant", "train"});
  c.rg = cfg.child("regressor");
  c.rg.check_keys({"model", "set", "mfcc_context", "output_context", "train"});
  c.fs_ = cfg.child("frame_to_sequence");
  c.fs_.check_keys({"model", "set", "train"});
  c.pf = cfg.child("postfilter");
  c.pf.check_keys({"model", "set", "train"});
  c.an = cfg.child("analysis");
  c.an.check_keys({"widths", "fit_frames", "reg", "cca_fit", "chance_repeats"});
  c.ev = cfg.child("eval");
  c.ev.check_keys({"cca_window", "cca_hop"});
  c.sy = cfg.child("synthesis");
  c.sy.check_keys({"representation", "audio"});
  c.cca.local.window = c.ev.required<int64_t>("cca_window");
  c.cca.local.hop = c.ev.required<int64_t>("cca_hop");
  c.cca.fit_frames = c.an.required<int64_t>("fit_frames");
  c.cca.reg = c.an.required<double>("reg");
  std::string cca_fit = eval::to_string(c.cca.fit);
  c.an.get("cca_fit", cca_fit);
  try {
    c.cca.fit = eval::cca_fit_from_string(cca_fit);
    c.cca.validate();
  } catch (const UsageError& e) {
    c.an.fail("cca_fit", e.what());
  }
  c.an.get("chance_repeats", c.chance.repeats);
  if (c.chance.repeats < 0) c.an.fail("chance_repeats", "must be >= 0 (0: no chance columns)");
  c.stack_widths = c.an.required<std::vector<int64_t>>("widths");
  for (auto w : c.stack_widths)
    if (w < 1 || w % 2 == 0) c.an.fail("widths", "stacking widths must be odd and >= 1");
  c.dc_widths = c.dc.required<std::vector<int64_t>>("widths");
  for (auto w : c.dc_widths)
    if (w < 1 || w % 2 == 0) c.dc.fail("widths", "stacking widths must be odd and >= 1");
  if (c.dc_widths.empty()) c.dc.fail("widths", "at least one stacking width");
  c.beta_variant = c.dd.required<double>("beta_variant");
  if (!(c.beta_variant > 0)) c.dd.fail("beta_variant", "must be > 0 (the variant's cross-embedding CCA weight)");
  c.mfcc_context = c.rg.required<int64_t>("mfcc_context");
  c.output_context = c.mfcc_context;
  c.rg.get("output_context", c.output_context);
  if (c.output_context < 0) c.rg.fail("output_context", "must be >= 0 (0: one motion frame)");
  c.synth_rep = c.sy.required<std::string>("representation");
  if (c.synth_rep != "rotvec") c.sy.fail("representation", "BVH output needs joint rotations: expected rotvec");
  c.sy.get("audio", c.extra_audio);
  for (const auto& a : c.extra_audio)
    if (!fs::exists(a)) c.sy.fail("audio", "audio file '" + a + "' does not exist");
  c.lc = data::LoadConfig::from_config(cfg.child("data"));
  c.lc.validate();
  c.lc.cache_dir = out + "/cache";
  c.fps = c.lc.fps_for(data::Layout::kTrinity);
  c.spec = CorpusSpec::from_config(cfg.child("corpus"));
  if (c.spec.layout != "trinity")
    cfg.child("corpus").fail("layout", "the chapter-5 recipe needs a Trinity-style corpus (layout: trinity)");
  data::SplitConfig::from_config(cfg.child("split"));  // errors before any work
  return c;
}

eval::EvalOptions Context::eval_options(const std::string& representation) const {
  eval::EvalOptions eo;
  eo.fps = fps;
  eo.local_cca.window = cca.local.window;
  eo.local_cca.hop = cca.local.hop;
  eo.joint_dims = 3;
  eo.positions = representation == "position";
  return eo;
}

std::vector<std::pair<std::string, double>> dd_variants(const Context& c) {
  return {{"D-DCCCAE", 0.0}, {"D-DCCCAE+emb", c.beta_variant}};
}

const std::vector<std::string>& systems() {
  static const std::vector<std::string> s = {"M_MFCC", "M_DCCCAE", "M_D-DCCCAE", "M_D-DCCCAE+emb"};
  return s;
}

std::string prediction_path(const StageRunner& runner, const std::string& system, const std::string& part,
                            const data::Sequence& q) {
  return runner.path("predictions/" + system + "/" + part + "/" + q.id + ".npy");
}

json regression(const Context& c, BodyData& data, const StageRunner& runner) {
  json j;
  // The standardised reference motion of table 5.3's MSE, beside the predictions (the tests
  // recompute the table from these files).
  for (const auto& p : parts())
    for (const auto& q : data.parts.at(p)["wave"]) core::write_npy(prediction_path(runner, "reference", p, q), q.y);
  // M_MFCC and M_DCCCAE: the FNN regressor from a context of features to the t ± output_context
  // motion frames (Table 5.3's "7to7": 3), overlap-added into one stream.
  const int64_t oc = c.output_context, dim = data.motion_dims();
  auto fnn = [&](const std::string& sys, std::map<std::string, std::vector<data::Sequence>> seqs, int64_t ctx) {
    auto m = model_node(c.rg, {{"feature_dim", std::to_string(seqs["train"].front().x.size(1))},
                               {"context", std::to_string(ctx)},
                               {"output_dim", std::to_string(dim)},
                               {"output_context", std::to_string(oc)}});
    auto net = train::train_or_reuse(m, c.rg.child("train"), seqs["train"], seqs["valid"],
                                 model_dir(c, data, sys, c.rg.dump() + c.dc.dump()), data.representation + "/" + sys);
    for (const auto& p : parts())
      for (const auto& q : seqs[p])
        core::write_npy(prediction_path(runner, sys, p, q),
                        nn::overlap_blocks(nn::run_sequence(*net, q.x), 2 * oc + 1, dim, oc));
    j[sys] = {{"input_dim", seqs["train"].front().x.size(1)}, {"context", ctx}, {"output_context", oc}};
  };
  {
    std::map<std::string, std::vector<data::Sequence>> mfcc;
    for (const auto& p : parts()) mfcc[p] = data.parts.at(p)["mfcc"];
    fnn("M_MFCC", mfcc, c.mfcc_context);
  }
  {
    auto net = train_dcccae(c, data, c.dc_widths.back());
    core::Normalizer norm;
    fnn("M_DCCCAE", with_features(data, embed_all(*net, data), norm), 0);
    j["M_DCCCAE"]["dcccae_width"] = c.dc_widths.back();
  }
  for (const auto& [name, beta] : dd_variants(c)) {
    auto s = train_dd_system(c, data, beta, name);
    for (const auto& p : parts())
      for (const auto& q : data.parts.at(p)["wave"])
        core::write_npy(prediction_path(runner, "M_" + name, p, q), dd_predict(s, q.x, data.motion_dims()));
    j["M_" + name] = {{"block_frames", s.frames}, {"beta_embedding", beta}};
  }
  return j;
}

json evaluation(const Context& c, BodyData& data, const StageRunner& runner) {
  const auto eo = c.eval_options(data.representation);
  auto pf_net = train_postfilter(c, data);
  nn::AutoencoderFilter filter(std::dynamic_pointer_cast<nn::PostFilterAeImpl>(pf_net));
  json j;
  for (const auto& sys : systems())
    for (const auto& p : parts()) {
      std::map<std::string, std::vector<eval::Evaluation>> evals;
      std::map<std::string, std::vector<double>> mse;
      for (size_t i = 0; i < data.parts.at(p)["wave"].size(); ++i) {
        const auto& q = data.parts.at(p)["wave"][i];
        const auto pred = core::read_npy(prediction_path(runner, sys, p, q));
        torch::Tensor filtered;
        {
          torch::NoGradGuard ng;
          filtered = filter.apply(pred);
        }
        const auto& ref = data.full_motion[p][i];
        for (const auto& [fname, z] : std::vector<std::pair<std::string, torch::Tensor>>{{"none", pred}, {"postfilter", filtered}}) {
          mse[fname].push_back((z.to(torch::kFloat64) - q.y.to(torch::kFloat64)).pow(2).mean().item<double>());
          evals[fname].push_back(eval::evaluate(ref, data.to_full(z), data.all_channels, {}, eo));
        }
      }
      for (const auto& [fname, v] : evals) j[sys][fname][p] = eval::summarise(v, mse[fname]).to_json();
    }
  return j;
}

}  // namespace motion::recipes::ch5
