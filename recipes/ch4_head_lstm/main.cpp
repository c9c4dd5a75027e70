// Chapter 4 recipe (thesis ch. 4): head motion from speech with LSTM regressors. The
// feed-forward M of chapter 3 against MR (an LSTM in place of the 4096-unit layer) and MR2
// (LSTMs in place of the 4096- and 64-unit layers), each on the chapter-3 features Wav_AE,
// Wav_CCCAE and MFCC, on a UoE-style and an IEMOCAP-style corpus (or any corpora named in the
// configuration). Writes the chapter-4 tables (NMSE, local CCA, TWV per system and corpus), the
// data and SVGs of figs. 4.3 (per-subject NMSE / local CCA bars) and 4.4 (speed and
// acceleration distributions against the ground truth), and the stimuli of the subjective test
// (audio of held-out utterances with the motion of every condition, a manifest and a page).
#include <CLI/CLI.hpp>
#include <torch/torch.h>

#include <algorithm>
#include <cctype>
#include <cmath>
#include <filesystem>
#include <iostream>
#include <map>
#include <memory>
#include <set>

#include "libmotion/audio/io.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/exit_status.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/logging.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/core/threads.h"
#include "libmotion/data/corpus.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/kinematics.h"
#include "libmotion/eval/report.h"
#include "libmotion/export/synth.h"
#include "libmotion/motion/bvh.h"
#include "recipes/common/cli.h"
#include "recipes/common/corpus.h"
#include "recipes/common/experiment.h"
#include "recipes/common/stages.h"
#include "recipes/common/subjects.h"

namespace fs = std::filesystem;
using motion::core::ConfigNode;
using nlohmann::json;
namespace mr = motion::recipes;
namespace ev = motion::eval;

namespace {

const std::vector<std::string> kColumns = {"rx", "ry", "rz"};

std::string default_config() {
  return mr::data_root() + "/recipes/ch4_head_lstm/ch4.yaml";
}

// The chapter-3 features a regressor can take: label -> feature kind of mr::Subject.
const std::map<std::string, std::string>& feature_kinds() {
  static const std::map<std::string, std::string> m = {
      {"AE", "wav_ae"}, {"CCCAE", "wav_cccae"}, {"MFCC", "mfcc"}, {"waveform", "wave"}};
  return m;
}

struct Regressor {
  std::string name;  // M, MR, MR2
  ConfigNode section;
  std::vector<std::string> hidden;
};

struct System {
  std::string name;     // e.g. MR2_CCCAE
  std::string regressor;
  std::string feature;  // label (AE, CCCAE, MFCC)
  std::string kind;     // feature kind of mr::Subject
};

struct CorpusRun {
  std::string name;
  mr::CorpusSpec spec;
  ConfigNode split;
  std::string root;
  std::string embeddings_from;  // a chapter-3 run on the same corpus whose AE / CCCAE to reuse
  std::unique_ptr<mr::StageRunner> runner;
  std::vector<mr::Subject> subjects;
  std::string data_key;
};

// File stem of a segment's per-segment outputs.
std::string segment_stem(const mr::Sequence& q) { return q.id + "_" + std::to_string(q.begin); }

std::string prediction_path(const mr::StageRunner& r, const std::string& subject,
                            const std::string& system, const mr::Sequence& q) {
  return r.path("predictions/" + subject + "/" + system + "/" + segment_stem(q) + ".npy");
}

// Ground-truth motion of subject `i`'s segments in motion units (rad).
torch::Tensor truth(const mr::Subject& s, const mr::Sequence& q) { return s.motion_norm.invert(q.y, torch::kFloat32); }

// The mismatched anchor for `n` frames of subject `i` (thesis ch. 4: natural motion of another
// utterance, unsynchronised): the test segments of the next subject of the corpus, else the
// subject's own training and validation segments; concatenated in that order until `n` frames
// are covered, starting `skip` frames into the first source. Returns the motion and a label of
// its first source.
std::pair<torch::Tensor, std::string> anchor_motion(const std::vector<mr::Subject>& subjects,
                                                    size_t i, int64_t n, int64_t skip = 0) {
  std::vector<std::pair<const mr::Subject*, const mr::Sequence*>> sources;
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
    throw motion::ShapeError("anchor for subject " + s.name + ": " + std::to_string(n) +
                             " frames needed, other utterances hold only " + std::to_string(have));
  return {torch::cat(parts, 0).slice(0, 0, n), label};
}

ev::EvalOptions eval_options(double fps, int64_t cw, int64_t ch) {
  ev::EvalOptions eo;
  eo.fps = fps;
  eo.local_cca.window = cw;
  eo.local_cca.hop = ch;
  return eo;
}

// Speed (order 1) or acceleration (order 2) magnitudes of rotation-vector motion [T, 3].
torch::Tensor magnitude(const torch::Tensor& m, int64_t order, double fps) {
  return ev::finite_difference(m, order, fps).norm(2, 1);
}

// Windows of `frames` frames in a test segment where the target speaks most (non-overlapping,
// candidates every second, ties to the earliest); the whole segment when it is shorter.
std::vector<int64_t> utterance_starts(const mr::Sequence& q, int64_t frames, int64_t count,
                                      int64_t step) {
  const int64_t t = q.y.size(0);
  if (t <= frames) return {0};
  auto sp = q.speaking.to(torch::kFloat64).cumsum(0);
  std::vector<std::pair<double, int64_t>> cand;
  for (int64_t b = 0; b + frames <= t; b += step) {
    const double hi = sp[b + frames - 1].item<double>(), lo = b > 0 ? sp[b - 1].item<double>() : 0.0;
    cand.push_back({-(hi - lo), b});
  }
  std::stable_sort(cand.begin(), cand.end());
  std::vector<int64_t> out;
  for (const auto& [score, b] : cand) {
    if (static_cast<int64_t>(out.size()) >= count) break;
    bool overlaps = false;
    for (auto o : out) overlaps = overlaps || std::abs(o - b) < frames;
    if (!overlaps) out.push_back(b);
  }
  std::sort(out.begin(), out.end());
  return out;
}

void write_head_bvh(const std::string& path, const torch::Tensor& rotvec, double fps) {
  motion::motion::Clip clip;
  clip.data = rotvec.to(torch::kFloat64);
  clip.fps = fps;
  clip.channels = {"Head_rx", "Head_ry", "Head_rz"};
  clip.representation = motion::motion::Representation::kRotvec;
  motion::motion::write_bvh(
      path, motion::motion::bvh_from_rotvec_clip(motion::exporting::head_neck_skeleton(), clip));
}

void write_head_csv(const std::string& path, const torch::Tensor& rotvec, double fps) {
  auto time = torch::arange(rotvec.size(0), torch::kFloat64).unsqueeze(1) / fps;
  motion::core::write_csv(path, torch::cat({time, rotvec.to(torch::kFloat64)}, 1),
                          {"time", "rx", "ry", "rz"});
}

std::string html_escape(const std::string& s) { return ev::svg_escape(s); }

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Chapter 4: head motion from speech with LSTM regressors (M / MR / MR2)"};
  mr::RecipeCommandLine cl;
  cl.config_path = default_config();
  cl.out = "runs/ch4";
  std::vector<std::string> roots;
  cl.add_to(app, "ch4.yaml",
            "Run only these stages or stage groups (corpus, embedding, regression, "
            "evaluation, report, stimuli; or a full name such as regression.A.MR); the "
            "others must be done already");
  app.add_option("--root", roots,
                 "NAME=PATH: corpus root of corpora.NAME (overrides corpora.NAME.corpus.root; "
                 "repeatable; without it that corpus is synthetic)");
  if (auto status = cl.parse(app, argc, argv)) return *status;
  const std::string& config_path = cl.config_path;
  const std::string& out = cl.out;
  const std::vector<std::string>& stages = cl.stages;
  const bool force = cl.force;
  try {
    auto cfg = cl.load_config();
    for (const auto& r : roots) {
      const auto eq = r.find('=');
      if (eq == std::string::npos || eq == 0)
        throw motion::UsageError("--root '" + r + "': expected NAME=PATH (e.g. uoe=/data/uoe)");
      if (!cfg.child("corpora").has(r.substr(0, eq)))
        throw motion::UsageError("--root '" + r + "': no corpus '" + r.substr(0, eq) + "' in corpora of " + config_path);
      cfg.apply_override("corpora." + r.substr(0, eq) + ".corpus.root=" + r.substr(eq + 1));
    }
    cfg.check_keys({"corpora", "fps", "features", "cccae", "regressors", "eval", "stimuli", "cache", "threads"});
    std::string cache = out + "/cache";  // content-keyed (data/cache.h): safe to share between runs
    cfg.get("cache", cache);
    if (cache.empty()) cache = out + "/cache";
    auto threads = motion::core::ThreadConfig::from_config(cfg.child("threads"));
    threads.apply();
    const double fps = cfg.required<double>("fps");
    auto evn = cfg.child("eval");
    evn.check_keys({"cca_window", "cca_hop", "histogram_bins"});
    const int64_t cw = evn.required<int64_t>("cca_window"), ch = evn.required<int64_t>("cca_hop");
    const int64_t bins = evn.required<int64_t>("histogram_bins");
    if (bins < 1) evn.fail("histogram_bins", "must be at least 1");
    auto cc = cfg.child("cccae");
    cc.check_keys({"model", "width", "train"});
    const int64_t width = cc.required<int64_t>("width");

    // Features (chapter-3 embeddings and MFCC) and regressors.
    const auto labels = cfg.required<std::vector<std::string>>("features");
    if (labels.empty()) cfg.fail("features", "no features listed");
    for (const auto& l : labels)
      if (!feature_kinds().count(l))
        cfg.fail("features", "unknown feature '" + l + "' (expected AE, CCCAE, MFCC or waveform)");
    std::vector<Regressor> regressors;
    auto rgs = cfg.child("regressors");
    if (!rgs.is_map() || rgs.keys().empty()) cfg.fail("regressors", "expected a map of regressors (M, MR, MR2)");
    for (const auto& name : rgs.keys()) {
      auto sec = rgs.child(name);
      sec.check_keys({"model", "hidden", "train"});
      regressors.push_back({name, sec, sec.required<std::vector<std::string>>("hidden")});
    }
    // Table order: M, MR, MR2 first, then any other regressor in key order.
    std::stable_sort(regressors.begin(), regressors.end(), [](const Regressor& a, const Regressor& b) {
      auto rank = [](const std::string& n) { return n == "M" ? 0 : n == "MR" ? 1 : n == "MR2" ? 2 : 3; };
      return rank(a.name) < rank(b.name);
    });
    std::vector<System> systems;
    for (const auto& r : regressors)
      for (const auto& l : labels) systems.push_back({r.name + "_" + l, r.name, l, feature_kinds().at(l)});

    auto st = cfg.child("stimuli");
    st.check_keys({"per_subject", "seconds", "systems"});
    const int64_t per_subject = st.required<int64_t>("per_subject");
    const double stim_seconds = st.required<double>("seconds");
    if (per_subject < 0) st.fail("per_subject", "must be 0 or more");
    if (!(stim_seconds > 0)) st.fail("seconds", "must be positive");
    std::vector<std::string> stim_systems;
    st.get("systems", stim_systems);
    for (const auto& s : stim_systems)
      if (std::none_of(systems.begin(), systems.end(), [&](const System& x) { return x.name == s; }))
        st.fail("systems", "unknown system '" + s + "'");
    if (stim_systems.empty())
      for (const auto& s : systems) stim_systems.push_back(s.name);

    auto cn = cfg.child("corpora");
    if (!cn.is_map() || cn.keys().empty()) cfg.fail("corpora", "expected a map of corpora (uoe, iemocap)");
    std::vector<CorpusRun> corpora;
    fs::create_directories(out);
    std::set<std::string> only(stages.begin(), stages.end());
    for (const auto& name : cn.keys()) {
      auto c = cn.child(name);
      if (name.empty() || !std::all_of(name.begin(), name.end(), [](char ch_) {
            return std::isalnum(static_cast<unsigned char>(ch_)) || ch_ == '_' || ch_ == '-';
          }))
        cn.fail(name, "corpus names use letters, digits, '_' and '-' (they name folders and tables)");
      c.check_keys({"corpus", "split", "embeddings_from"});
      CorpusRun run;
      run.name = name;
      run.spec = mr::CorpusSpec::from_config(c.child("corpus"));
      run.split = c.child("split");
      c.get("embeddings_from", run.embeddings_from);
      if (!run.embeddings_from.empty() && !fs::is_directory(run.embeddings_from))
        c.fail("embeddings_from", "'" + run.embeddings_from + "' is not a folder (a chapter-3 run)");
      run.runner = std::make_unique<mr::StageRunner>(out + "/" + name, only, force);
      corpora.push_back(std::move(run));
    }
    motion::core::write_file_atomic(out + "/config.yaml",
                                    [&](std::ostream& o) { o << cfg.dump() << "\n"; });
    mr::StageRunner top(out, only, force);
    const std::string cfg_key = motion::core::hash_bytes(cfg.dump());

    std::vector<std::string> kinds = {"wave"};
    for (const auto& l : labels)
      if (feature_kinds().at(l) == "mfcc") kinds.push_back("mfcc");

    // Per corpus: data, embeddings, regressors, evaluation.
    std::map<std::string, std::map<std::string, json>> embedding, evaluation;
    for (auto& c : corpora) {
      auto& runner = *c.runner;
      json corpus = runner.run("corpus", mr::stage_key({"corpus", c.spec.key()}), [&] {
        return json{{"root", mr::prepare_corpus(c.spec, runner.run_dir())}};
      });
      c.root = corpus["root"];
      c.data_key = mr::stage_key({c.spec.key(), c.split.dump(), std::to_string(fps), mr::list_text(kinds)});
      c.subjects = mr::load_subjects(c.spec, c.root, c.split, fps, cache, kinds);
      spdlog::info("{}: {} subjects", c.name, c.subjects.size());

      for (auto& s : c.subjects) {
        // Stage embedding: the chapter-3 AE (alpha = 0) and CCCAE (alpha = 1) of the waveform,
        // trained here or taken from a chapter-3 run (its trained weights; the embedded features
        // are recomputed on this split).
        const std::vector<std::string> emb_names = {"ae" + std::to_string(width), "cccae" + std::to_string(width)};
        std::vector<std::string> emb_parts = {"embedding", c.data_key, cc.dump(), s.name};
        for (const auto& n : emb_names) {
          if (c.embeddings_from.empty()) break;
          const std::string src = c.embeddings_from + "/models/" + s.name + "/" + n + "/model.pt";
          if (!fs::exists(src))
            throw motion::IoError(src, "corpora." + c.name + ".embeddings_from: no trained " + n +
                                           " of subject " + s.name + " in that run");
          emb_parts.push_back(motion::core::hash_file(src));
        }
        const std::string emb_key = mr::stage_key(emb_parts);
        embedding[c.name][s.name] = runner.run("embedding." + s.name, emb_key, [&] {
          return mr::train_embeddings(s, {{"ae" + std::to_string(width), width, 0.0},
                                          {"cccae" + std::to_string(width), width, 1.0}},
                                      cc, runner, cw, ch,
                                      c.embeddings_from.empty() ? "" : c.embeddings_from + "/models");
        });
        mr::attach_embedding(s, "ae" + std::to_string(width), "wav_ae", runner);
        mr::attach_embedding(s, "cccae" + std::to_string(width), "wav_cccae", runner);

        // Stage regression: one stage per regressor, trained on each feature; predictions of
        // the training and test segments in motion units.
        std::vector<std::string> reg_keys;
        for (const auto& r : regressors) {
          const std::string key = mr::stage_key({"regression", emb_key, r.section.dump(), mr::list_text(labels)});
          reg_keys.push_back(key);
          runner.run("regression." + s.name + "." + r.name, key, [&] {
            json j;
            // The reference motion the predictions are scored against, beside them (the
            // tests recompute the tables from these files).
            for (const std::string part : {"train", "test"})
              for (const auto& q : s.parts.at(part).at("wave"))
                motion::core::write_npy(prediction_path(runner, s.name, "reference/" + part, q), truth(s, q));
            for (const auto& sys : systems) {
              if (sys.regressor != r.name) continue;
              const auto& train = s.parts.at("train").at(sys.kind);
              auto model = mr::model_node(r.section);
              model.apply_override("feature_dim=" + std::to_string(train.front().x.size(1)));
              model.apply_override("hidden=" + mr::list_text(r.hidden));
              auto net = mr::train_network(model, r.section.child("train"), train,
                                           s.parts.at("valid").at(sys.kind),
                                           runner.run_dir() + "/models/" + s.name + "/" + sys.name,
                                           c.name + "/" + s.name + "/" + sys.name);
              for (const std::string part : {"train", "test"})
                for (const auto& q : s.parts.at(part).at(sys.kind))
                  motion::core::write_npy(prediction_path(runner, s.name, sys.name, q),
                                          s.motion_norm.invert(mr::run_frames(*net, q.x), torch::kFloat32));
              j[sys.name] = {{"feature_dim", train.front().x.size(1)}};
            }
            return j;
          });
        }

        // Stage evaluation: every system on the training and test segments, and the anchor.
        const size_t si = static_cast<size_t>(&s - c.subjects.data());
        evaluation[c.name][s.name] = runner.run(
            "evaluation." + s.name, mr::stage_key({"evaluation", mr::list_text(reg_keys), evn.dump()}), [&] {
              const auto eo = eval_options(fps, cw, ch);
              json j;
              for (const auto& sys : systems)
                for (const std::string part : {"train", "test"}) {
                  std::vector<ev::Evaluation> evals;
                  for (const auto& q : s.parts.at(part).at("wave"))
                    evals.push_back(ev::evaluate(truth(s, q),
                                                 motion::core::read_npy(prediction_path(runner, s.name, sys.name, q)),
                                                 kColumns, q.speaking, eo));
                  j["systems"][sys.name][part] = mr::aggregate(evals);
                }
              std::vector<ev::Evaluation> evals;
              for (const auto& q : s.parts.at("test").at("wave")) {
                const auto ref = truth(s, q);
                auto [anchor, from] = anchor_motion(c.subjects, si, ref.size(0));
                evals.push_back(ev::evaluate(ref, anchor, kColumns, q.speaking, eo));
                j["anchor_sources"].push_back(from);
              }
              j["anchor"]["test"] = mr::aggregate(evals);
              return j;
            });
      }
    }

    // Stage stimuli: held-out utterances with the motion of every condition.
    json stimuli = top.run("stimuli", mr::stage_key({"stimuli", cfg_key}), [&] {
      const int64_t frames = std::llround(stim_seconds * fps);
      const std::string dir = out + "/stimuli";
      std::vector<std::string> conditions = {"ground_truth", "anchor"};
      conditions.insert(conditions.end(), stim_systems.begin(), stim_systems.end());
      json list = json::array();
      for (auto& c : corpora) {
        const auto scan = motion::data::scan_corpus(motion::data::layout_from_string(c.spec.layout), c.root);
        for (size_t si = 0; si < c.subjects.size(); ++si) {
          const auto& s = c.subjects[si];
          // Candidate windows over the test segments, best-speaking first per segment.
          std::vector<std::pair<const mr::Sequence*, int64_t>> chosen;
          for (const auto& q : s.parts.at("test").at("wave"))
            for (auto b : utterance_starts(q, frames, per_subject, std::max<int64_t>(1, std::llround(fps))))
              chosen.push_back({&q, b});
          if (static_cast<int64_t>(chosen.size()) > per_subject) chosen.resize(static_cast<size_t>(per_subject));
          for (size_t k = 0; k < chosen.size(); ++k) {
            const auto& q = *chosen[k].first;
            const int64_t b = chosen[k].second, n = std::min(frames, q.y.size(0) - b);
            const std::string id = c.name + "_" + s.name + "_" + std::to_string(k + 1);
            const std::string sdir = dir + "/" + id;
            fs::create_directories(sdir);
            // Audio: the target speaker's channel (as the corpus loader picks it), cut to the
            // window; motion row 0 is at audio time 0.
            const motion::data::RecordingFiles* files = nullptr;
            for (const auto& f : scan.recordings)
              if (f.subject == s.name && f.id == q.id) files = &f;
            if (!files) throw motion::IoError(c.root, "no recording " + q.id + " of subject " + s.name);
            auto a = motion::audio::read_audio(files->audio);
            int64_t channel = motion::data::LoadConfig{}.channel_for(motion::data::layout_from_string(c.spec.layout));
            if (c.spec.layout == "iemocap") channel = a.channels() >= 2 ? (files->wearer == 'F' ? 0 : 1) : -1;
            auto mono = motion::audio::select_channel(a, std::min<int64_t>(channel, a.channels() - 1));
            const double t0 = static_cast<double>(q.begin + b) / fps, t1 = t0 + static_cast<double>(n) / fps;
            const int64_t s0 = std::llround(t0 * a.sample_rate);
            const int64_t s1 = std::min<int64_t>(mono.size(0), std::llround(t1 * a.sample_rate));
            motion::audio::Audio seg{mono.slice(0, s0, s1).unsqueeze(0).contiguous(), a.sample_rate};
            motion::audio::write_audio(sdir + "/audio.wav", seg);
            json motions;
            auto put = [&](const std::string& cond, const torch::Tensor& m) {
              write_head_bvh(sdir + "/" + cond + ".bvh", m, fps);
              write_head_csv(sdir + "/" + cond + ".csv", m, fps);
              motions[cond] = {{"bvh", id + "/" + cond + ".bvh"}, {"csv", id + "/" + cond + ".csv"}};
            };
            put("ground_truth", truth(s, q).slice(0, b, b + n));
            auto [anchor, from] = anchor_motion(c.subjects, si, n, static_cast<int64_t>(k) * n);
            put("anchor", anchor);
            for (const auto& sys : stim_systems)
              put(sys, motion::core::read_npy(prediction_path(*c.runner, s.name, sys, q)).slice(0, b, b + n));
            list.push_back({{"id", id}, {"corpus", c.name}, {"subject", s.name}, {"recording", q.id},
                            {"start_s", t0}, {"end_s", t1}, {"frames", n},
                            {"speaking_fraction", q.speaking.slice(0, b, b + n).to(torch::kFloat64).mean().item<double>()},
                            {"audio", id + "/audio.wav"}, {"anchor_source", from}, {"motion", motions}});
          }
        }
      }
      json manifest = {{"fps", fps}, {"seconds", stim_seconds}, {"conditions", conditions},
                       {"representation", "rotation vector (rad): rx, ry, rz of the head; BVH joint Head"},
                       {"stimuli", list}};
      // A static page listing the stimuli (audio players and the motion files of each condition).
      std::string html = "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Chapter 4 stimuli</title></head>\n<body>\n"
                         "<h1>Chapter 4: stimuli of the subjective test</h1>\n<p>Conditions: ";
      for (size_t i = 0; i < conditions.size(); ++i) html += (i ? ", " : "") + html_escape(conditions[i]);
      html += ". Motion files: BVH (joint Head) and CSV (time, rx, ry, rz in radians) at " +
              ev::format_value(fps, 0) + " fps.</p>\n<table border=\"1\">\n<tr><th>Stimulus</th><th>Audio</th>";
      for (const auto& cnd : conditions) html += "<th>" + html_escape(cnd) + "</th>";
      html += "</tr>\n";
      for (const auto& e : list) {
        const std::string id = e["id"];
        html += "<tr><td>" + html_escape(id) + "</td><td><audio controls src=\"" + html_escape(e["audio"].get<std::string>()) + "\"></audio></td>";
        for (const auto& cnd : conditions)
          html += "<td><a href=\"" + html_escape(e["motion"][cnd]["bvh"].get<std::string>()) + "\">bvh</a> <a href=\"" +
                  html_escape(e["motion"][cnd]["csv"].get<std::string>()) + "\">csv</a></td>";
        html += "</tr>\n";
      }
      html += "</table>\n</body></html>\n";
      motion::core::write_file_atomic(dir + "/index.html", [&](std::ostream& o) { o << html; });
      motion::core::write_file_atomic(dir + "/manifest.json", [&](std::ostream& o) { o << manifest.dump(2) << "\n"; });
      return json{{"manifest", dir + "/manifest.json"}, {"page", dir + "/index.html"}, {"stimuli", list.size()}};
    });

    // Stage report: the chapter-4 tables and figs. 4.3 / 4.4.
    top.run("report", mr::stage_key({"report", cfg_key}), [&] {
      ev::Report rep("Chapter 4: head motion with LSTM regressors");
      auto opt = [](const json& j) -> std::optional<double> {
        if (j.is_number() && !std::isnan(j.get<double>())) return j.get<double>();
        return std::nullopt;
      };
      std::string corpora_text;
      for (const auto& c : corpora) {
        std::string names;
        for (const auto& s : c.subjects) names += (names.empty() ? "" : ", ") + s.name;
        corpora_text += "\n- " + c.name + ": `" + c.root + "` (" + c.spec.layout + "), subjects " + names;
      }
      rep.add_text("Regressors trained on speaking frames with the MSE normalised by the ground-truth variance, "
                   "evaluated on all frames of the held-out segments; the anchor is natural motion of another "
                   "utterance (unsynchronised). Corpora:" + corpora_text);
      json fig43 = json::object(), fig44 = json::object();
      ev::MarkdownTable summary;
      summary.caption = "Chapter 4 summary: test NMSE / local CCA / TWV per system and corpus (mean over subjects)";
      summary.header = {"System"};
      for (const auto& c : corpora)
        for (const std::string m : {"NMSE", "Local CCA", "TWV"}) summary.header.push_back(c.name + " " + m);
      std::map<std::string, std::vector<std::string>> summary_rows;
      std::vector<std::string> row_names;
      for (const auto& sys : systems) row_names.push_back(sys.name);
      row_names.push_back("Anchor");
      for (const auto& c : corpora) {
        ev::MarkdownTable t;
        t.caption = "Chapter 4 (" + c.name + "): NMSE, local CCA (train / test) and peak detection (test) per subject and system";
        t.header = {"Subject", "System", "NMSE train", "NMSE test", "Local CCA train", "Local CCA test", "P_miss", "P_FA", "TWV"};
        std::map<std::string, std::vector<double>> mean_nmse, mean_cca, mean_twv;
        for (const auto& s : c.subjects) {
          const auto& e = evaluation[c.name][s.name];
          for (const auto& rn : row_names) {
            const json& tr = rn == "Anchor" ? json() : e["systems"][rn]["train"];
            const json& te = rn == "Anchor" ? e["anchor"]["test"] : e["systems"][rn]["test"];
            t.rows.push_back({s.name, rn, ev::format_value(opt(tr.is_null() ? json() : tr["nmse"])),
                              ev::format_value(opt(te["nmse"])),
                              ev::format_value(opt(tr.is_null() ? json() : tr["local_cca"])),
                              ev::format_value(opt(te["local_cca"])), ev::format_value(opt(te["twv"]["p_miss"])),
                              ev::format_value(opt(te["twv"]["p_fa"]), 4), ev::format_value(opt(te["twv"]["twv"]))});
            mean_nmse[rn].push_back(te["nmse"].get<double>());
            mean_cca[rn].push_back(te["local_cca"].is_number() ? te["local_cca"].get<double>() : std::nan(""));
            mean_twv[rn].push_back(te["twv"]["twv"].get<double>());
          }
        }
        rep.add_table("table_4_" + c.name, t);
        for (const auto& rn : row_names) {
          auto& row = summary_rows[rn];
          row.push_back(ev::format_value(opt(mr::mean_of(mean_nmse[rn]))));
          row.push_back(ev::format_value(opt(mr::mean_of(mean_cca[rn]))));
          row.push_back(ev::format_value(opt(mr::mean_of(mean_twv[rn]))));
        }
        // Fig. 4.3 data: per-subject test NMSE and local CCA of every system.
        for (const auto& s : c.subjects)
          for (const auto& sys : systems) {
            const auto& te = evaluation[c.name][s.name]["systems"][sys.name]["test"];
            fig43[c.name][s.name][sys.name] = {{"nmse", te["nmse"]}, {"local_cca", te["local_cca"]}};
          }
        // Fig. 4.4 data: speed and acceleration distributions of the head rotation on the test
        // segments (pooled over subjects), ground truth against every system, shared bin edges.
        for (const auto& [qname, order] : std::vector<std::pair<std::string, int64_t>>{{"speed", 1}, {"acceleration", 2}}) {
          std::map<std::string, std::vector<torch::Tensor>> vals;
          for (const auto& s : c.subjects)
            for (const auto& q : s.parts.at("test").at("wave")) {
              vals["ground_truth"].push_back(magnitude(truth(s, q), order, fps));
              for (const auto& sys : systems)
                vals[sys.name].push_back(magnitude(motion::core::read_npy(prediction_path(*c.runner, s.name, sys.name, q)), order, fps));
            }
          double hi = 0;
          for (const auto& [k, v] : vals) hi = std::max(hi, torch::cat(v).max().item<double>());
          if (!(hi > 0)) hi = 1;
          for (const auto& [k, v] : vals) {
            auto h = ev::histogram(torch::cat(v), 0, hi, bins);
            fig44[c.name][qname]["edges"] = h.edges;
            fig44[c.name][qname]["p"][k] = h.p;
            fig44[c.name][qname]["mean"][k] = torch::cat(v).mean().item<double>();
          }
        }
      }
      for (const auto& rn : row_names) {
        std::vector<std::string> row = {rn};
        row.insert(row.end(), summary_rows[rn].begin(), summary_rows[rn].end());
        summary.rows.push_back(row);
      }
      rep.add_table("table_4_summary", summary);

      // Fig. 4.3: one panel per metric, subjects of every corpus on x, one bar per system.
      {
        std::vector<std::string> cats;
        for (const auto& c : corpora)
          for (const auto& s : c.subjects) cats.push_back(c.name + "/" + s.name);
        ev::Figure f;
        for (const auto& [metric, label] : std::vector<std::pair<std::string, std::string>>{{"nmse", "NMSE"}, {"local_cca", "local CCA"}}) {
          std::vector<std::pair<std::string, std::vector<double>>> series;
          for (const auto& sys : systems) {
            std::vector<double> v;
            for (const auto& c : corpora)
              for (const auto& s : c.subjects) {
                const auto& x = fig43[c.name][s.name][sys.name][metric];
                v.push_back(x.is_number() ? x.get<double>() : std::nan(""));
              }
            series.push_back({sys.name, v});
          }
          f.add(ev::Plot("Test " + label + " per subject", "subject", label).bars(cats, series), 320);
        }
        rep.add_figure("fig_4_3", f, "Fig. 4.3: per-subject test NMSE and local CCA of every system");
      }
      // Fig. 4.4: per corpus and quantity, the ground truth against each regressor, one panel per feature.
      {
        ev::Figure f;
        const auto& pal = ev::palette();
        for (const auto& c : corpora)
          for (const std::string qname : {"speed", "acceleration"}) {
            const auto& d = fig44[c.name][qname];
            const auto edges = d["edges"].get<std::vector<double>>();
            for (const auto& l : labels) {
              ev::Plot p(c.name + ": head " + qname + " distribution, " + l + " features",
                         qname == "speed" ? "rad/s" : "rad/s^2", "fraction of frames");
              p.histogram(edges, d["p"]["ground_truth"].get<std::vector<double>>(), pal[0], "ground truth");
              size_t k = 1;
              for (const auto& sys : systems)
                if (sys.feature == l)
                  p.histogram(edges, d["p"][sys.name].get<std::vector<double>>(), pal[k++ % pal.size()], sys.name);
              f.add(p, 240);
            }
          }
        rep.add_figure("fig_4_4", f, "Fig. 4.4: distributions of head speed and acceleration, ground truth against M / MR / MR2 (test segments)");
      }
      rep.add_text("Stimuli of the subjective test: `" + stimuli["manifest"].get<std::string>() + "` (" +
                   std::to_string(stimuli["stimuli"].get<int64_t>()) + " utterances; page `" +
                   stimuli["page"].get<std::string>() + "`).");
      json emb_out = json::object(), ev_out = json::object();
      for (const auto& [k, v] : embedding) emb_out[k] = v;
      for (const auto& [k, v] : evaluation) ev_out[k] = v;
      rep.results() = {{"embedding", emb_out}, {"evaluation", ev_out},
                       {"figures", {{"fig_4_3", fig43}, {"fig_4_4", fig44}}}, {"stimuli", stimuli}};
      rep.write(out);
      return json{{"markdown", out + "/results.md"}, {"json", out + "/results.json"}};
    });

    std::cout << motion::core::read_file(out + "/results.md") << "\n";
    std::cout << "report:   " << out << "/results.md (and results.json, figures/)\n";
    std::cout << "stimuli:  " << stimuli["manifest"].get<std::string>() << "\n";
    return 0;
  } catch (...) {
    return motion::core::report_current_exception();
  }
}
