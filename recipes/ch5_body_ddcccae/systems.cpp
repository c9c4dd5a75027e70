#include <torch/torch.h>

#include <filesystem>

#include "libmotion/core/error.h"
#include "libmotion/core/hash.h"
#include "libmotion/data/windows.h"
#include "libmotion/nn/double_dcccae.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/run_sequence.h"
#include "libmotion/train/train_or_reuse.h"
#include "recipes/ch5_body_ddcccae/ch5.h"
#include "recipes/common/models.h"

namespace motion::recipes::ch5 {
namespace fs = std::filesystem;

const std::vector<std::string>& parts() {
  static const std::vector<std::string> p = {"train", "valid"};
  return p;
}

const std::vector<std::string>& kinds() {
  static const std::vector<std::string> k = {"wave", "mfcc"};
  return k;
}

std::optional<double> opt(const json& j) {
  if (j.is_number() && !std::isnan(j.get<double>())) return j.get<double>();
  return std::nullopt;
}

// The model named by `section.model` (recipes::model_node) with the section's `set` entries and then
// `fixed` (sizes that follow from the data) applied on top.
ConfigNode model_node(const ConfigNode& section,
                      const std::vector<std::pair<std::string, std::string>>& fixed) {
  auto m = recipes::model_node(section);
  const auto set = section.child("set");
  if (set.defined()) {
    if (!set.is_map()) section.fail("set", "expected a map of model keys");
    for (const auto& k : set.keys()) m.apply_override(k + "=" + set.child(k).dump());
  }
  for (const auto& [k, v] : fixed) m.apply_override(k + "=" + v);
  return m;
}

// x [T, D] -> [T, (2c+1)·D]: frames t−c .. t+c, frame-major, clamped at the ends (the stacking
// of the networks' input layouts).
torch::Tensor stack_frames(const torch::Tensor& x, int64_t c) {
  if (c == 0) return x;
  const auto anchors = torch::arange(x.size(0), torch::kLong);
  return data::gather_windows(x, anchors, data::WindowSpec::context(c))
      .reshape({x.size(0), -1});
}

json fitted_feature_cca(const std::map<std::string, std::vector<torch::Tensor>>& feats, const BodyData& d,
                        const Context& c) {
  std::map<std::string, eval::ViewPairs> parts;
  for (const auto& p : ch5::parts()) {
    const auto& seqs = d.parts.at(p).at("wave");
    for (size_t i = 0; i < seqs.size(); ++i) parts[p].push_back({feats.at(p)[i], seqs[i].y});
  }
  json j;
  for (const auto& [part, pairs] : parts) {
    const auto r = eval::set_local_cca(pairs, parts["train"], c.cca);
    j[part] = r.score;
    if (!r.note.empty()) j["note"] = r.note;
    if (c.chance.repeats > 0)
      j[part + "_chance"] = eval::set_local_cca_chance(pairs, parts["train"], c.cca, c.chance).mean;
  }
  return j;
}

// Everything that depends on one configuration section, hashed into the model folder names so
// that a changed configuration never reuses stale weights.
std::string short_hash(const std::string& s) { return core::hash_bytes(s).substr(0, 10); }

std::string model_dir(const Context& c, const BodyData& d, const std::string& name,
                      const std::string& section_dump) {
  return c.out + "/models/" + d.representation + "/" + name + "-" +
         short_hash(c.data_key + "\n" + section_dump);
}

// Single CCCAE over 2c+1 stacked waveform frames (DCCCAE, table 5.2), CCA towards motion at t.
std::shared_ptr<nn::NetworkImpl> train_dcccae(const Context& c, BodyData& d, int64_t width) {
  const int64_t ctx = (width - 1) / 2;
  // input_dim is the size of the whole stack (models/cccae.yaml).
  auto m = model_node(c.dc, {{"input_dim", std::to_string(d.dims("wave") * width)},
                             {"context", std::to_string(ctx)},
                             {"target_context", "0"},
                             {"alpha", "1.0"}});
  const std::string name = "dcccae" + std::to_string(width);
  return train::train_or_reuse(m, c.dc.child("train"), d.parts["train"]["wave"], d.parts["valid"]["wave"],
                           model_dir(c, d, name, c.dc.dump()), d.representation + "/" + name);
}

ConfigNode ddcccae_model(const Context& c, const BodyData& d, double beta) {
  return model_node(c.dd, {{"wave_frame_dim", std::to_string(d.dims("wave"))},
                           {"motion_dim", std::to_string(d.motion_dims())},
                           {"beta_embedding", std::to_string(beta)}});
}

int64_t dd_block_frames(const Context& c, const BodyData& d) {
  return ddcccae_model(c, d, 0.0).required<int64_t>("motion_frames");
}

std::string ddcccae_dir(const Context& c, const BodyData& d, double beta, const std::string& name) {
  return model_dir(c, d, name, c.dd.dump() + std::to_string(beta));
}

std::shared_ptr<nn::NetworkImpl> train_ddcccae(const Context& c, BodyData& d, double beta,
                                                       const std::string& name) {
  return train::train_or_reuse(ddcccae_model(c, d, beta), c.dd.child("train"), d.parts["train"]["wave"],
                           d.parts["valid"]["wave"], ddcccae_dir(c, d, beta, name),
                           d.representation + "/" + name);
}

// Embeddings of every sequence of both parts by an encoder network (run over wave features).
std::map<std::string, std::vector<torch::Tensor>> embed_all(nn::NetworkImpl& net, const BodyData& d) {
  std::map<std::string, std::vector<torch::Tensor>> out;
  for (const auto& p : parts())
    for (const auto& q : d.parts.at(p).at("wave")) out[p].push_back(nn::run_sequence(net, q.x));
  return out;
}

// Sequences whose features are the given (standardised) embeddings.
std::map<std::string, std::vector<data::Sequence>> with_features(
    const BodyData& d, const std::map<std::string, std::vector<torch::Tensor>>& emb,
    core::Normalizer& norm) {
  std::vector<torch::Tensor> xs = emb.at("train");
  norm = core::Normalizer::fit(xs);
  std::map<std::string, std::vector<data::Sequence>> out;
  for (const auto& p : parts()) {
    const auto& seqs = d.parts.at(p).at("wave");
    for (size_t i = 0; i < seqs.size(); ++i) {
      data::Sequence q = seqs[i];
      q.x = norm.apply(emb.at(p)[i], torch::kFloat32);
      out[p].push_back(q);
    }
  }
  return out;
}


DdSystem train_dd_system(const Context& c, BodyData& d, double beta, const std::string& name) {
  DdSystem s;
  s.encoder = train_ddcccae(c, d, beta, name);
  s.encoder_dir = ddcccae_dir(c, d, beta, name);
  s.encoder_model = ddcccae_model(c, d, beta);
  auto& dd = dynamic_cast<nn::DoubleDcccaeImpl&>(*s.encoder);
  const auto& o = dd.options();
  auto seqs = with_features(d, embed_all(*s.encoder, d), s.embedding_norm);
  auto m = model_node(c.fs_, {{"wave_embedding", std::to_string(o.wave_embedding())},
                              {"motion_embedding", std::to_string(o.motion_embedding())},
                              {"decoder_hidden", list_text(o.motion_hidden())},
                              {"motion_dim", std::to_string(o.motion_dim())},
                              {"motion_frames", std::to_string(o.motion_frames())}});
  const std::string rname = "M_" + name;
  s.regressor_dir = model_dir(c, d, rname, c.dd.dump() + std::to_string(beta) + c.fs_.dump());
  s.regressor_model = m;
  s.regressor = train::train_or_reuse(
      m, c.fs_.child("train"), seqs["train"], seqs["valid"], s.regressor_dir, d.representation + "/" + rname,
      [&](nn::NetworkImpl& net) {
        dynamic_cast<nn::FrameToSequenceImpl&>(net).load_decoder(dd);
      });
  s.frames = o.motion_frames();
  s.before = s.regressor->layout().target_before;
  return s;
}

// Standardised wave features [T, W] -> standardised motion [T, D] through a D-DCCCAE system.
torch::Tensor dd_predict(DdSystem& s, const torch::Tensor& wave, int64_t dim) {
  auto emb = s.embedding_norm.apply(nn::run_sequence(*s.encoder, wave), torch::kFloat32);
  return nn::overlap_blocks(nn::run_sequence(*s.regressor, emb), s.frames, dim, s.before);
}

ConfigNode postfilter_model(const Context& c, const BodyData& d) {
  return model_node(c.pf, {{"dim", std::to_string(d.motion_dims())}});
}
std::string postfilter_dir(const Context& c, const BodyData& d) { return model_dir(c, d, "postfilter", c.pf.dump()); }

std::shared_ptr<nn::NetworkImpl> train_postfilter(const Context& c, BodyData& d) {
  return train::train_or_reuse(postfilter_model(c, d), c.pf.child("train"), d.parts["train"]["wave"],
                           d.parts["valid"]["wave"], postfilter_dir(c, d), d.representation + "/postfilter");
}

ConfigNode fgd_model(const Context& c, const BodyData& d) {
  return model_node(c.fg, {{"dim", std::to_string(d.motion_dims())}});
}
int64_t fgd_chunk_length(const Context& c) { return model_node(c.fg).required<int64_t>("window"); }

std::shared_ptr<nn::NetworkImpl> train_fgd_extractor(const Context& c, BodyData& d) {
  return train::train_or_reuse(fgd_model(c, d), c.fg.child("train"), d.parts["train"]["wave"],
                               d.parts["valid"]["wave"], model_dir(c, d, "fgd_ae", c.fg.dump()),
                               d.representation + "/fgd_ae");
}

}  // namespace motion::recipes::ch5
