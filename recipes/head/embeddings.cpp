#include "recipes/head/embeddings.h"

#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/cca.h"
#include "libmotion/eval/metrics.h"
#include "libmotion/eval/set_cca.h"
#include "libmotion/eval/summary.h"
#include "libmotion/nn/cccae.h"
#include "libmotion/nn/run_sequence.h"
#include "libmotion/train/train_or_reuse.h"
#include "recipes/common/models.h"

namespace motion::recipes {

namespace {

// Reconstruction NMSE of an autoencoder (CCCAE) over sequences.
double recon_nmse(nn::NetworkImpl& ae, const std::vector<data::Sequence>& seqs) {
  auto* cccae = dynamic_cast<nn::CccaeImpl*>(&ae);
  if (!cccae) throw ShapeError("recon_nmse: network of kind '" + ae.kind() + "' is not a CCCAE");
  torch::NoGradGuard ng;
  std::vector<double> v;
  for (const auto& q : seqs) v.push_back(eval::nmse(q.x, cccae->forward(q.x)).nmse);
  return eval::mean_of(v);
}

}  // namespace

double feature_cca(const std::vector<data::Sequence>& seqs, int64_t window, int64_t hop) {
  std::vector<double> v;
  eval::LocalCcaOptions o;
  o.window = window;
  o.hop = hop;
  o.reg = 1e-6;
  for (const auto& q : seqs) {
    if (q.x.size(0) < window) continue;
    v.push_back(eval::local_cca(q.x.to(torch::kFloat64), q.y.to(torch::kFloat64), o).score);
  }
  return eval::mean_of(v);
}

double feature_cca_chance(const std::vector<data::Sequence>& seqs, int64_t window, int64_t hop,
                          int64_t repeats) {
  eval::SetCcaOptions o;
  o.fit = eval::CcaFit::kPerSequence;  // as feature_cca: each sequence fits its own projections
  o.local.window = window;
  o.local.hop = hop;
  o.reg = 1e-6;
  eval::ViewPairs pairs;
  for (const auto& q : seqs) pairs.push_back({q.x, q.y});
  return eval::set_local_cca_chance(pairs, {}, o, {repeats, 1}).mean;
}

nlohmann::json train_embeddings(const data::PreparedData& s, const std::vector<EmbeddingSpec>& specs,
                                const core::ConfigNode& cccae, const StageRunner& runner,
                                int64_t cca_window, int64_t cca_hop,
                                const std::map<std::string, std::string>& reuse) {
  nlohmann::json j;
  const auto& wave = s.parts.at("train").at("wave");
  for (const auto& e : specs) {
    auto model = model_node(cccae);
    model.apply_override("bottleneck=" + std::to_string(e.width));
    model.apply_override("alpha=" + std::to_string(e.alpha));
    model.apply_override("input_dim=" + std::to_string(wave.front().x.size(1)));
    const auto from = reuse.find(e.name);
    const std::string dir = from != reuse.end() ? from->second : runner.run_dir() + "/models/" + s.name + "/" + e.name;
    auto net = train::train_or_reuse(model, cccae.child("train"), wave, s.parts.at("valid").at("wave"), dir,
                                     s.name + "/" + e.name, {},
                                     from != reuse.end() ? train::Reuse::load_only : train::Reuse::keyed);
    for (const auto& part : data::split_parts()) {
      auto p = s.parts.find(part);
      if (p == s.parts.end() || !p->second.count("wave")) continue;
      std::vector<data::Sequence> emb;
      for (const auto& q : p->second.at("wave")) {
        data::Sequence x = q;
        x.x = nn::run_sequence(*net, q.x);
        emb.push_back(x);
      }
      j["table"][e.name][part] = {{"nmse", recon_nmse(*net, p->second.at("wave"))},
                                  {"cca", feature_cca(emb, cca_window, cca_hop)},
                                  {"cca_chance", feature_cca_chance(emb, cca_window, cca_hop)}};
      for (const auto& q : emb)
        core::write_npy(runner.path("embeddings/" + s.name + "/" + e.name + "/" + q.id + ".npy"), q.x);
    }
  }
  return j;
}

void attach_embedding(data::PreparedData& s, const std::string& name, const std::string& kind,
                      const StageRunner& runner) {
  for (const auto& part : data::split_parts()) {
    s.parts[part][kind] = s.parts[part]["wave"];
    for (auto& q : s.parts[part][kind])
      q.x = core::read_npy(runner.path("embeddings/" + s.name + "/" + name + "/" + q.id + ".npy"));
  }
  std::vector<torch::Tensor> xs;
  for (const auto& q : s.parts["train"][kind]) xs.push_back(q.x);
  s.feature_norm[kind] = core::Normalizer::fit(xs);
  for (const auto& part : data::split_parts())
    for (auto& q : s.parts[part][kind]) q.x = s.feature_norm[kind].apply(q.x, torch::kFloat32);
}

}  // namespace motion::recipes
