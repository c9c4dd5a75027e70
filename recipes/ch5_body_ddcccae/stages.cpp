#include <torch/torch.h>

#include <filesystem>
#include <system_error>

#include "libmotion/audio/io.h"
#include "libmotion/audio/onsets.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/splits.h"
#include "libmotion/eval/fgd.h"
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
  c.fg = cfg.child("fgd");
  c.fg.check_keys({"model", "set", "hop", "beat_sigma", "train"});
  c.fgd_hop = c.fg.required<int64_t>("hop");
  if (c.fgd_hop < 1) c.fg.fail("hop", "must be >= 1 frame");
  c.beat_sigma = c.fg.required<double>("beat_sigma");
  if (!(c.beat_sigma > 0)) c.fg.fail("beat_sigma", "must be > 0 s");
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
  for (const auto& a : c.extra_audio) {
    std::error_code ec;  // a name the system refuses (too long, no access) as well
    if (!fs::exists(a, ec)) c.sy.fail("audio", "audio file '" + a + "' does not exist");
  }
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
  eo.beat.sigma = beat_sigma;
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

namespace {

// FGD and diversity of the chunks of every sequence of a part pooled (docs/metrics.md), in the
// learned space and raw; null (with a note) when the part gives fewer than 2 chunks.
void add_fgd(json& j, const std::vector<torch::Tensor>& ref, const std::vector<torch::Tensor>& pred,
             const eval::FgdExtractor& fx, int64_t hop) {
  for (const bool raw : {false, true}) {
    std::vector<torch::Tensor> fr, fp;
    for (size_t i = 0; i < ref.size(); ++i) {
      fr.push_back(raw ? eval::motion_chunks(ref[i], fx.chunk_length(), hop) : fx.features(ref[i], hop));
      fp.push_back(raw ? eval::motion_chunks(pred[i], fx.chunk_length(), hop) : fx.features(pred[i], hop));
    }
    const auto a = torch::cat(fr, 0), b = torch::cat(fp, 0);
    const std::string key = raw ? "fgd_raw" : "fgd";
    if (a.size(0) < 2) {
      j[key] = nullptr;
      j[key + "_note"] = std::to_string(a.size(0)) + " chunk(s) of " + std::to_string(fx.chunk_length()) + " frames";
      continue;
    }
    const auto r = eval::compare_features(a, b);
    j[key] = r.fgd;
    j[key + "_chunks"] = r.ref_chunks;
    j[raw ? "diversity_raw" : "diversity"] = r.diversity_pred;
    j[raw ? "diversity_raw_ref" : "diversity_ref"] = r.diversity_ref;
  }
}

// The audio file of each segment's take: data::prepare_body_corpus names a segment
// <take id>_<part><first frame>.
std::map<std::string, std::vector<std::string>> segment_audio(const BodyData& data, const std::string& root) {
  data::ScanOptions so;
  so.skip_incomplete = true;
  std::map<std::string, std::string> audio_of;  // take id -> audio file
  for (const auto& f : data::scan_corpus(data::Layout::kTrinity, root, so).recordings) audio_of[f.id] = f.audio;
  std::map<std::string, std::vector<std::string>> out;
  for (const auto& p : parts())
    for (const auto& q : data.parts.at(p).at("wave")) {
      const std::string suffix = "_" + p + std::to_string(q.begin);
      const bool named = q.id.size() > suffix.size() && q.id.compare(q.id.size() - suffix.size(), suffix.size(), suffix) == 0;
      const auto f = named ? audio_of.find(q.id.substr(0, q.id.size() - suffix.size())) : audio_of.end();
      if (f == audio_of.end()) throw IoError(root, "segment " + q.id + ": no take of the corpus has its name");
      out[p].push_back(f->second);
    }
  return out;
}

}  // namespace

json evaluation(const Context& c, BodyData& data, const std::string& corpus_root, const StageRunner& runner) {
  const auto eo = c.eval_options(data.representation);
  auto pf_net = train_postfilter(c, data);
  nn::AutoencoderFilter filter(std::dynamic_pointer_cast<nn::PostFilterAeImpl>(pf_net));
  // FGD's feature extractor: a chunk autoencoder of the standardised modelled motion.
  const eval::FgdExtractor fx(std::dynamic_pointer_cast<nn::PostFilterAeImpl>(train_fgd_extractor(c, data))->chunk_encoder(), {});
  // Onsets of each take's speech (once per file), then those inside each segment, from its start.
  const auto audio = segment_audio(data, corpus_root);
  std::map<std::string, std::vector<double>> take_onsets;
  auto onsets_of = [&](const std::string& p, size_t i) {
    const auto& file = audio.at(p).at(i);
    if (!take_onsets.count(file)) {
      const auto a = audio::read_audio(file);
      take_onsets[file] = audio::spectral_flux_onsets(audio::mix_down(a), a.sample_rate).times;
    }
    const auto& q = data.parts.at(p).at("wave").at(i);
    const double t0 = static_cast<double>(q.begin) / c.fps, t1 = t0 + static_cast<double>(q.y.size(0)) / c.fps;
    std::vector<double> v;
    for (double t : take_onsets[file])
      if (t >= t0 && t < t1) v.push_back(t - t0);
    return v;
  };
  json j;
  for (const auto& sys : systems())
    for (const auto& p : parts()) {
      std::map<std::string, std::vector<eval::Evaluation>> evals;
      std::map<std::string, std::vector<double>> mse;
      std::map<std::string, std::vector<torch::Tensor>> fgd_pred;
      std::vector<torch::Tensor> fgd_ref;
      for (size_t i = 0; i < data.parts.at(p)["wave"].size(); ++i) {
        const auto& q = data.parts.at(p)["wave"][i];
        auto eos = eo;
        eos.onsets = onsets_of(p, i);
        fgd_ref.push_back(q.y);
        const auto pred = core::read_npy(prediction_path(runner, sys, p, q));
        torch::Tensor filtered;
        {
          torch::NoGradGuard ng;
          filtered = filter.apply(pred);
        }
        const auto& ref = data.full_motion[p][i];
        for (const auto& [fname, z] : std::vector<std::pair<std::string, torch::Tensor>>{{"none", pred}, {"postfilter", filtered}}) {
          mse[fname].push_back((z.to(torch::kFloat64) - q.y.to(torch::kFloat64)).pow(2).mean().item<double>());
          evals[fname].push_back(eval::evaluate(ref, data.to_full(z), data.all_channels, {}, eos));
          fgd_pred[fname].push_back(z);
        }
      }
      for (const auto& [fname, v] : evals) {
        j[sys][fname][p] = eval::summarise(v, mse[fname]).to_json();
        add_fgd(j[sys][fname][p], fgd_ref, fgd_pred[fname], fx, c.fgd_hop);
      }
    }
  return j;
}

}  // namespace motion::recipes::ch5
