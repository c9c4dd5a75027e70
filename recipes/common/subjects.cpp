#include "recipes/common/subjects.h"

#include <torch/torch.h>

#include <cmath>
#include <filesystem>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/splits.h"
#include "libmotion/eval/cca.h"
#include "libmotion/eval/metrics.h"
#include "libmotion/nn/cccae.h"

namespace motion::recipes {

namespace fs = std::filesystem;

const std::vector<std::string>& split_parts() {
  static const std::vector<std::string> parts = {"train", "valid", "test"};
  return parts;
}

std::vector<Subject> load_subjects(const CorpusSpec& spec, const std::string& root,
                                   const core::ConfigNode& split, double fps,
                                   const std::string& cache_dir,
                                   const std::vector<std::string>& kinds) {
  if (kinds.empty()) throw UsageError("load_subjects: no feature kinds");
  // data::load_corpus computes one feature configuration per pass (its cache keys one
  // configuration per file), so the corpus is read once per kind; reruns hit the cache.
  std::map<std::string, std::vector<data::Recording>> by_kind;
  for (const auto& kind : kinds) {
    audio::FeatureConfig fc;
    fc.kind = audio::parse_feature_kind(kind);
    fc.fps = fps;
    by_kind[kind] = load_recordings(spec, root, fc, cache_dir);
  }
  const std::string& ref_kind = kinds.front();
  const auto& ref = by_kind[ref_kind];
  std::vector<data::RecordingKey> keys;
  for (const auto& r : ref) keys.push_back({r.subject, r.id, r.frames(), r.fps});
  auto splits = data::make_split(keys, data::SplitConfig::from_config(split));

  std::map<std::string, Subject> subjects;
  for (const auto& part : split_parts()) {
    for (const auto& seg : splits.part(data::split_part_from_string(part))) {
      const auto& base = ref.at(seg.recording);
      Subject& s = subjects[base.subject];
      s.name = base.subject;
      for (const auto& kind : kinds) {
        const auto& r = by_kind[kind].at(seg.recording);
        if (r.id != base.id || r.frames() != base.frames())
          throw ShapeError("recording " + base.id + ": feature kinds " + ref_kind + " and " + kind +
                           " disagree on frames (" + std::to_string(base.frames()) + " vs " +
                           std::to_string(r.frames()) + ")");
        Sequence q;
        q.subject = r.subject;
        q.id = r.id;
        q.begin = seg.begin;
        q.x = r.features.slice(0, seg.begin, seg.end);
        q.y = r.motion.slice(0, seg.begin, seg.end);
        q.speaking = r.speaking.slice(0, seg.begin, seg.end);
        q.valid = r.valid.slice(0, seg.begin, seg.end);
        s.parts[part][kind].push_back(q);
      }
      if (part == "test") s.test_audio.push_back(base.id);
    }
  }
  std::vector<Subject> out;
  for (auto& [name, s] : subjects) {
    if (s.parts["train"][ref_kind].empty() || s.parts["test"][ref_kind].empty())
      throw ConfigError(split.file(), split.line(), split.path().empty() ? "split" : split.path(),
                        "subject " + name + " has no training or no test recordings");
    for (const auto& kind : kinds) {
      std::vector<torch::Tensor> xs;
      for (const auto& q : s.parts["train"][kind]) xs.push_back(q.x);
      s.feature_norm[kind] = core::Normalizer::fit(xs);
    }
    std::vector<torch::Tensor> ys, vs;
    for (const auto& q : s.parts["train"][ref_kind]) {
      ys.push_back(q.y);
      vs.push_back(q.valid);
    }
    s.motion_norm = core::Normalizer::fit(ys, vs);
    for (auto& [part, by] : s.parts)
      for (auto& [kind, seqs] : by)
        for (auto& q : seqs) {
          q.x = s.feature_norm[kind].apply(q.x, torch::kFloat32);
          q.y = s.motion_norm.apply(q.y, torch::kFloat32);
        }
    out.push_back(std::move(s));
  }
  return out;
}

std::string data_root() {
  static const std::string root = [] {
    std::error_code ec;
    const fs::path exe = fs::read_symlink("/proc/self/exe", ec);
    if (!ec) {
      const fs::path installed = exe.parent_path().parent_path() / "share" / "libmotion";
      if (fs::is_directory(installed / "models", ec)) return installed.string();
    }
    return (fs::path(MOTION_RECIPE_SOURCE_DIR).parent_path()).string();
  }();
  return root;
}

std::string models_dir() { return data_root() + "/models"; }

core::ConfigNode model_node(const core::ConfigNode& section) {
  std::string file = section.required<std::string>("model");
  if (!fs::path(file).is_absolute()) file = models_dir() + "/" + file;
  return core::ConfigNode::load_file(file);
}

std::string list_text(const std::vector<std::string>& items) {
  std::string s = "[";
  for (size_t i = 0; i < items.size(); ++i) s += (i ? "," : "") + items[i];
  return s + "]";
}

std::string list_text(const std::vector<int64_t>& items) {
  std::vector<std::string> v;
  for (auto i : items) v.push_back(std::to_string(i));
  return list_text(v);
}

nlohmann::json train_embeddings(const Subject& s, const std::vector<EmbeddingSpec>& specs,
                                const core::ConfigNode& cccae, const StageRunner& runner,
                                int64_t cca_window, int64_t cca_hop,
                                const std::string& models_root) {
  const std::string root = models_root.empty() ? runner.run_dir() + "/models" : models_root;
  nlohmann::json j;
  const auto& wave = s.parts.at("train").at("wave");
  for (const auto& e : specs) {
    auto model = model_node(cccae);
    model.apply_override("bottleneck=" + std::to_string(e.width));
    model.apply_override("alpha=" + std::to_string(e.alpha));
    model.apply_override("input_dim=" + std::to_string(wave.front().x.size(1)));
    auto net = train_network(model, cccae.child("train"), wave, s.parts.at("valid").at("wave"),
                             root + "/" + s.name + "/" + e.name, s.name + "/" + e.name, {},
                             models_root.empty() ? Reuse::keyed : Reuse::load_only);
    auto emb = embed(s, *net, "wave");
    for (const auto& part : split_parts()) {
      j["table"][e.name][part] = {{"nmse", recon_nmse(*net, s.parts.at(part).at("wave"))},
                                  {"cca", feature_cca(emb[part], cca_window, cca_hop)}};
      for (const auto& q : emb[part])
        core::write_npy(runner.path("embeddings/" + s.name + "/" + e.name + "/" + q.id + ".npy"), q.x);
    }
  }
  return j;
}

void attach_embedding(Subject& s, const std::string& name, const std::string& kind,
                      const StageRunner& runner) {
  for (const auto& part : split_parts()) {
    s.parts[part][kind] = s.parts[part]["wave"];
    for (auto& q : s.parts[part][kind])
      q.x = core::read_npy(runner.path("embeddings/" + s.name + "/" + name + "/" + q.id + ".npy"));
  }
  std::vector<torch::Tensor> xs;
  for (const auto& q : s.parts["train"][kind]) xs.push_back(q.x);
  s.feature_norm[kind] = core::Normalizer::fit(xs);
  for (const auto& part : split_parts())
    for (auto& q : s.parts[part][kind]) q.x = s.feature_norm[kind].apply(q.x, torch::kFloat32);
}

std::map<std::string, std::vector<Sequence>> embed(const Subject& s, nn::NetworkImpl& net,
                                                   const std::string& from) {
  std::map<std::string, std::vector<Sequence>> out;
  for (const auto& part : split_parts()) {
    auto p = s.parts.find(part);
    if (p == s.parts.end() || !p->second.count(from)) continue;
    for (const auto& q : p->second.at(from)) {
      Sequence e = q;
      e.x = run_frames(net, q.x);
      out[part].push_back(e);
    }
  }
  return out;
}

double feature_cca(const std::vector<Sequence>& seqs, int64_t window, int64_t hop) {
  std::vector<double> v;
  eval::LocalCcaOptions o;
  o.window = window;
  o.hop = hop;
  o.reg = 1e-6;
  for (const auto& q : seqs) {
    if (q.x.size(0) < window) continue;
    v.push_back(eval::local_cca(q.x.to(torch::kFloat64), q.y.to(torch::kFloat64), o).score);
  }
  return mean_of(v);
}

double recon_nmse(nn::NetworkImpl& ae, const std::vector<Sequence>& seqs) {
  auto* cccae = dynamic_cast<nn::CccaeImpl*>(&ae);
  if (!cccae) throw ShapeError("recon_nmse: network of kind '" + ae.kind() + "' is not a CCCAE");
  torch::NoGradGuard ng;
  std::vector<double> v;
  for (const auto& q : seqs) v.push_back(eval::nmse(q.x, cccae->forward(q.x)).nmse);
  return mean_of(v);
}

nlohmann::json aggregate(const std::vector<eval::Evaluation>& evals) {
  std::vector<double> nmse, cca, jerk_ref, jerk_pred, hell;
  std::vector<eval::TwvResult> twvs;
  for (const auto& e : evals) {
    nmse.push_back(e.nmse.nmse);
    if (e.local_cca) cca.push_back(e.local_cca->score);
    twvs.push_back(e.twv);
    jerk_ref.push_back(e.kinematics.ref.jerk.mean);
    jerk_pred.push_back(e.kinematics.pred.jerk.mean);
    hell.push_back(e.kinematics.hellinger_speed);
  }
  const auto tw = eval::pool_twv(twvs);
  return {{"nmse", mean_of(nmse)},
          {"local_cca", mean_of(cca)},
          {"recordings", evals.size()},
          {"twv", {{"p_miss", tw.p_miss}, {"p_fa", tw.p_fa}, {"twv", tw.twv}, {"n_true", tw.n_true},
                   {"n_correct", tw.n_correct}, {"n_spurious", tw.n_spurious}}},
          {"jerk_ref", mean_of(jerk_ref)},
          {"jerk_pred", mean_of(jerk_pred)},
          {"hellinger_speed", mean_of(hell)}};
}

}  // namespace motion::recipes
