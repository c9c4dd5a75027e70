#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <filesystem>
#include <system_error>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/summary.h"
#include "libmotion/nn/run_sequence.h"
#include "libmotion/train/train_or_reuse.h"
#include "recipes/ch4_head_lstm/ch4.h"
#include "recipes/common/models.h"

namespace motion::recipes::ch4 {
namespace fs = std::filesystem;

namespace {

const std::vector<std::string> kColumns = {"rx", "ry", "rz"};

// The chapter-3 features a regressor can take: label -> feature kind of the prepared data.
const std::map<std::string, std::string>& feature_kinds() {
  static const std::map<std::string, std::string> m = {
      {"AE", "wav_ae"}, {"CCCAE", "wav_cccae"}, {"MFCC", "mfcc"}, {"waveform", "wave"}};
  return m;
}

eval::EvalOptions eval_options(const Config& c) {
  eval::EvalOptions eo;
  eo.fps = c.fps;
  eo.local_cca.window = c.cca_window;
  eo.local_cca.hop = c.cca_hop;
  return eo;
}

}  // namespace

Config Config::from_config(const core::ConfigNode& cfg, const std::string& out) {
  Config c;
  c.cache = out + "/cache";  // content-keyed (data/cache.h): safe to share between runs
  cfg.get("cache", c.cache);
  if (c.cache.empty()) c.cache = out + "/cache";
  c.fps = cfg.required<double>("fps");
  c.eval = cfg.child("eval");
  c.eval.check_keys({"cca_window", "cca_hop", "histogram_bins"});
  c.cca_window = c.eval.required<int64_t>("cca_window");
  c.cca_hop = c.eval.required<int64_t>("cca_hop");
  c.bins = c.eval.required<int64_t>("histogram_bins");
  if (c.bins < 1) c.eval.fail("histogram_bins", "must be at least 1");
  c.cccae = cfg.child("cccae");
  c.cccae.check_keys({"model", "width", "train"});
  c.width = c.cccae.required<int64_t>("width");

  // Features (chapter-3 embeddings and MFCC) and regressors.
  c.labels = cfg.required<std::vector<std::string>>("features");
  if (c.labels.empty()) cfg.fail("features", "no features listed");
  for (const auto& l : c.labels)
    if (!feature_kinds().count(l))
      cfg.fail("features", "unknown feature '" + l + "' (expected AE, CCCAE, MFCC or waveform)");
  auto rgs = cfg.child("regressors");
  if (!rgs.is_map() || rgs.keys().empty()) cfg.fail("regressors", "expected a map of regressors (M, MR, MR2)");
  for (const auto& name : rgs.keys()) {
    auto sec = rgs.child(name);
    sec.check_keys({"model", "hidden", "train"});
    c.regressors.push_back({name, sec, sec.required<std::vector<std::string>>("hidden")});
  }
  // Table order: M, MR, MR2 first, then any other regressor in key order.
  std::stable_sort(c.regressors.begin(), c.regressors.end(), [](const Regressor& a, const Regressor& b) {
    auto rank = [](const std::string& n) { return n == "M" ? 0 : n == "MR" ? 1 : n == "MR2" ? 2 : 3; };
    return rank(a.name) < rank(b.name);
  });
  for (const auto& r : c.regressors)
    for (const auto& l : c.labels) c.systems.push_back({r.name + "_" + l, r.name, l, feature_kinds().at(l)});

  auto st = cfg.child("stimuli");
  st.check_keys({"per_subject", "seconds", "seed", "systems"});
  c.per_subject = st.required<int64_t>("per_subject");
  // seconds: one length, or [shortest, longest] to draw each clip's length from.
  if (st.child("seconds").is_sequence()) {
    const auto range = st.required<std::vector<double>>("seconds");
    if (range.size() != 2) st.fail("seconds", "expected one length or [shortest, longest]");
    c.stim_min_seconds = range[0];
    c.stim_max_seconds = range[1];
  } else {
    c.stim_min_seconds = c.stim_max_seconds = st.required<double>("seconds");
  }
  st.get("seed", c.stim_seed);
  if (c.per_subject < 0) st.fail("per_subject", "must be 0 or more");
  if (!(c.stim_min_seconds > 0) || c.stim_max_seconds < c.stim_min_seconds)
    st.fail("seconds", "must be positive, the shortest first");
  st.get("systems", c.stim_systems);
  for (const auto& s : c.stim_systems)
    if (std::none_of(c.systems.begin(), c.systems.end(), [&](const System& x) { return x.name == s; }))
      st.fail("systems", "unknown system '" + s + "'");
  if (c.stim_systems.empty())
    for (const auto& s : c.systems) c.stim_systems.push_back(s.name);
  return c;
}

std::vector<std::string> Config::kinds() const {
  std::vector<std::string> k = {"wave"};
  for (const auto& l : labels)
    if (feature_kinds().at(l) == "mfcc") k.push_back("mfcc");
  return k;
}

std::vector<CorpusRun> read_corpora(const core::ConfigNode& cfg, const std::string& out,
                                    const std::function<StageRunner(const std::string&)>& make_runner) {
  auto cn = cfg.child("corpora");
  if (!cn.is_map() || cn.keys().empty()) cfg.fail("corpora", "expected a map of corpora (uoe, iemocap)");
  std::vector<CorpusRun> corpora;
  for (const auto& name : cn.keys()) {
    auto c = cn.child(name);
    if (name.empty() || !std::all_of(name.begin(), name.end(), [](char ch) {
          return std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '-';
        }))
      cn.fail(name, "corpus names use letters, digits, '_' and '-' (they name folders and tables)");
    c.check_keys({"corpus", "split", "embeddings_from"});
    CorpusRun run;
    run.name = name;
    run.spec = CorpusSpec::from_config(c.child("corpus"));
    run.split = c.child("split");
    c.get("embeddings_from", run.embeddings_from);
    std::error_code ec;
    if (!run.embeddings_from.empty() && !fs::is_regular_file(run.embeddings_from, ec))
      c.fail("embeddings_from", "'" + run.embeddings_from + "' is not a file (a chapter-3 run's embeddings.json)");
    run.runner = std::make_unique<StageRunner>(make_runner(out + "/" + name));
    corpora.push_back(std::move(run));
  }
  return corpora;
}

std::map<std::string, std::string> reused_embeddings(const CorpusRun& c, const std::string& subject,
                                                     const std::vector<std::string>& names) {
  std::map<std::string, std::string> out;
  if (c.embeddings_from.empty()) return out;
  json manifest;
  try {
    manifest = json::parse(core::read_file(c.embeddings_from));
  } catch (const json::exception& e) {
    throw IoError(c.embeddings_from, std::string("not an embeddings manifest: ") + e.what());
  }
  const auto base = fs::path(c.embeddings_from).parent_path();
  for (const auto& n : names) {
    const auto& subjects = manifest.contains("subjects") ? manifest["subjects"] : json::object();
    if (!subjects.contains(subject) || !subjects[subject].contains(n) || !subjects[subject][n].is_string())
      throw IoError(c.embeddings_from, "corpora." + c.name + ".embeddings_from: no " + n + " of subject " + subject);
    const std::string dir = (base / subjects[subject][n].get<std::string>()).string();
    std::error_code ec;  // a name the system refuses (too long, no access) as well
    if (!fs::exists(dir + "/model.pt", ec))
      throw IoError(dir + "/model.pt", "corpora." + c.name + ".embeddings_from: no trained " + n +
                                           " of subject " + subject + " in that run");
    out[n] = dir;
  }
  return out;
}

torch::Tensor truth(const data::PreparedData& s, const data::Sequence& q) {
  return s.motion_norm.invert(q.y, torch::kFloat32);
}

std::string prediction_path(const StageRunner& r, const std::string& subject, const std::string& system,
                            const data::Sequence& q) {
  return r.path("predictions/" + subject + "/" + system + "/" + q.id + "_" + std::to_string(q.begin) + ".npy");
}

std::pair<torch::Tensor, std::string> anchor_motion(const std::vector<data::PreparedData>& subjects,
                                                    size_t i, int64_t n, int64_t skip) {
  std::vector<std::pair<const data::PreparedData*, const data::Sequence*>> sources;
  if (subjects.size() > 1) {
    const auto& o = subjects[(i + 1) % subjects.size()];
    for (const auto& q : o.parts.at("test").at("wave")) sources.push_back({&o, &q});
  }
  const auto& s = subjects[i];
  for (const std::string part : {"train", "valid"})
    if (s.parts.count(part))
      for (const auto& q : s.parts.at(part).at("wave")) sources.push_back({&s, &q});
  std::vector<torch::Tensor> parts;
  int64_t have = 0;
  std::string label;
  for (const auto& [subj, q] : sources) {
    auto m = truth(*subj, *q);
    if (parts.empty()) {
      label = subj->name + "/" + q->id + "@" + std::to_string(q->begin + std::min(skip, m.size(0) - 1));
      m = m.slice(0, std::min(skip, m.size(0) - 1));
    }
    parts.push_back(m);
    have += m.size(0);
    if (have >= n) break;
  }
  if (have < n)
    throw ShapeError("anchor for subject " + s.name + ": " + std::to_string(n) +
                     " frames needed, other utterances hold only " + std::to_string(have));
  return {torch::cat(parts, 0).slice(0, 0, n), label};
}

json regression(const Config& c, const CorpusRun& run, const data::PreparedData& s, const Regressor& r) {
  json j;
  // The reference motion the predictions are scored against, beside them, and the speaking
  // masks TWV counts peaks on (the tests recompute the tables from these files).
  for (const std::string part : {"train", "test"})
    for (const auto& q : s.parts.at(part).at("wave")) {
      core::write_npy(prediction_path(*run.runner, s.name, "reference/" + part, q), truth(s, q));
      core::write_npy(prediction_path(*run.runner, s.name, "speaking/" + part, q), q.speaking.to(torch::kBool));
    }
  for (const auto& sys : c.systems) {
    if (sys.regressor != r.name) continue;
    const auto& train = s.parts.at("train").at(sys.kind);
    auto model = model_node(r.section);
    model.apply_override("feature_dim=" + std::to_string(train.front().x.size(1)));
    model.apply_override("hidden=" + list_text(r.hidden));
    auto net = train::train_or_reuse(model, r.section.child("train"), train, s.parts.at("valid").at(sys.kind),
                                     run.runner->run_dir() + "/models/" + s.name + "/" + sys.name,
                                     run.name + "/" + s.name + "/" + sys.name);
    for (const std::string part : {"train", "test"})
      for (const auto& q : s.parts.at(part).at(sys.kind))
        core::write_npy(prediction_path(*run.runner, s.name, sys.name, q),
                        s.motion_norm.invert(nn::run_sequence(*net, q.x), torch::kFloat32));
    j[sys.name] = {{"feature_dim", train.front().x.size(1)}};
  }
  return j;
}

json evaluation(const Config& c, const CorpusRun& run, size_t si) {
  const auto& s = run.subjects[si];
  const auto eo = eval_options(c);
  json j;
  for (const auto& sys : c.systems)
    for (const std::string part : {"train", "test"}) {
      std::vector<eval::Evaluation> evals;
      for (const auto& q : s.parts.at(part).at("wave"))
        evals.push_back(eval::evaluate(truth(s, q), core::read_npy(prediction_path(*run.runner, s.name, sys.name, q)),
                                       kColumns, q.speaking, eo));
      j["systems"][sys.name][part] = eval::summarise(evals).to_json();
    }
  std::vector<eval::Evaluation> evals;
  for (const auto& q : s.parts.at("test").at("wave")) {
    const auto ref = truth(s, q);
    auto [anchor, from] = anchor_motion(run.subjects, si, ref.size(0));
    evals.push_back(eval::evaluate(ref, anchor, kColumns, q.speaking, eo));
    j["anchor_sources"].push_back(from);
  }
  j["anchor"]["test"] = eval::summarise(evals).to_json();
  return j;
}

}  // namespace motion::recipes::ch4
