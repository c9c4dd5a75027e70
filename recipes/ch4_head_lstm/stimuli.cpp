#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <sstream>

#include "libmotion/audio/io.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/corpus.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/svg.h"
#include "libmotion/export/synthesis.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/study/definition.h"
#include "recipes/ch4_head_lstm/ch4.h"

namespace motion::recipes::ch4 {
namespace fs = std::filesystem;

namespace {

// Natural motion of another utterance of the same subject for the MUSHRA page's reference row
// (thesis §4.5.2): `n` frames of the subject's training recordings, from the k-th offset on.
torch::Tensor reference_motion(const data::PreparedData& s, int64_t n, int64_t k) {
  std::vector<torch::Tensor> parts;
  int64_t have = 0;
  for (const std::string part : {"train", "valid"}) {
    if (!s.parts.count(part)) continue;
    for (const auto& q : s.parts.at(part).at("wave")) {
      parts.push_back(truth(s, q));
      have += parts.back().size(0);
    }
  }
  if (have < n)
    throw ShapeError("reference for subject " + s.name + ": " + std::to_string(n) +
                     " frames needed, the training recordings hold " + std::to_string(have));
  auto all = torch::cat(parts, 0);
  const int64_t start = (k * n) % (have - n + 1);
  return all.slice(0, start, start + n);
}

void write_head_bvh(const std::string& path, const torch::Tensor& rotvec, double fps) {
  motion::Clip clip;
  clip.data = rotvec.to(torch::kFloat64);
  clip.fps = fps;
  clip.channels = {"Head_rx", "Head_ry", "Head_rz"};
  clip.representation = motion::Representation::kRotvec;
  motion::write_bvh(
      path, motion::bvh_from_rotvec_clip(exporting::head_neck_skeleton(), clip));
}

void write_head_csv(const std::string& path, const torch::Tensor& rotvec, double fps) {
  auto time = torch::arange(rotvec.size(0), torch::kFloat64).unsqueeze(1) / fps;
  core::write_csv(path, torch::cat({time, rotvec.to(torch::kFloat64)}, 1),
                          {"time", "rx", "ry", "rz"});
}

std::string html_escape(const std::string& s) { return eval::svg_escape(s); }

// The study of thesis §4.5.2 over the stimuli (docs/study.md): MUSHRA of every condition with the
// ground truth hidden twice as the attention check, paired tests between the features within each
// regressor and between FNN and LSTM within each feature, and the A/B test of FNN against LSTM
// per feature. Checked by study::load_study before it is kept; `motion study serve` runs it.
void write_study(const Config& c, const std::vector<std::string>& conditions, const json& list,
                 const std::string& path) {
  auto has = [&](const std::string& n) { return std::find(conditions.begin(), conditions.end(), n) != conditions.end(); };
  std::vector<std::pair<std::string, std::string>> within, across;
  for (const auto& a : c.stim_systems)
    for (const auto& b : c.stim_systems) {
      const auto ua = a.find('_'), ub = b.find('_');
      if (a >= b || ua == std::string::npos || ub == std::string::npos) continue;
      if (a.substr(0, ua) == b.substr(0, ub)) within.push_back({a, b});        // same regressor
      else if (a.substr(ua) == b.substr(ub)) across.push_back({a, b});         // same feature
    }
  auto pairs = [](const std::vector<std::pair<std::string, std::string>>& v) {
    std::string out = "[";
    for (size_t i = 0; i < v.size(); ++i) out += (i ? ", [" : "[") + v[i].first + ", " + v[i].second + "]";
    return out + "]";
  };
  std::ostringstream y;
  y << "# The subjective study of thesis §4.5.2 over these stimuli (docs/study.md).\n"
    << "# Serve it with: motion study serve --study " << fs::path(path).filename().string() << "\n"
    << "study: ch4_head\ntitle: \"Head motion and speech\"\nseed: " << c.stim_seed << "\nfps: " << c.fps << "\n"
    << "consent: \"You will watch short animations of a head with speech and rate them. Taking part is voluntary; "
       "you can stop at any time. No personal data is collected.\"\n"
    << "instructions: \"Play each sample with its sound. The reference at the top shows natural head motion of "
       "another utterance.\"\n"
    << "mushra:\n  question: \"How appropriate are the head motions for the speech?\"\n  conditions: [";
  for (size_t i = 0; i < conditions.size(); ++i) y << (i ? ", " : "") << conditions[i];
  y << "]\n";
  if (has("ground_truth")) y << "  duplicate: ground_truth\n  max_difference: 30\n  max_failures: 1\n";
  auto all = within;
  all.insert(all.end(), across.begin(), across.end());
  if (!all.empty()) y << "  pairs: " << pairs(all) << "\n";
  if (!across.empty())
    y << "ab:\n  question: \"Which head motion looks more natural?\"\n  no_preference: true\n  pairs: " << pairs(across)
      << "\n";
  y << "clips:\n";
  for (const auto& e : list) {
    y << "  - id: " << e["id"].get<std::string>() << "\n    subject: " << e["subject"].get<std::string>()
      << "\n    audio: " << e["audio"].get<std::string>() << "\n    reference: " << e["reference"].get<std::string>()
      << "\n    motion:\n";
    for (const auto& cond : conditions) y << "      " << cond << ": " << e["motion"][cond]["csv"].get<std::string>() << "\n";
  }
  core::write_file_atomic(path + ".tmp.yaml", [&](std::ostream& o) { o << y.str(); });
  try {
    study::load_study(path + ".tmp.yaml");
  } catch (...) {
    fs::remove(path + ".tmp.yaml");
    throw;
  }
  fs::rename(path + ".tmp.yaml", path);
}

}  // namespace

// The stimuli of the subjective test (thesis ch. 4): per subject the `per_subject` windows of
// `seconds` where the target speaks most in the test segments, as audio (the target's channel)
// with the motion of every condition (ground truth, anchor, systems) in BVH and CSV, a
// manifest and a static page listing them.
json write_stimuli(const Config& c, const std::vector<CorpusRun>& corpora, const std::string& out) {
  const int64_t min_frames = std::llround(c.stim_min_seconds * c.fps), max_frames = std::llround(c.stim_max_seconds * c.fps);
  const std::string dir = out + "/stimuli";
  std::vector<std::string> conditions = {"ground_truth", "anchor"};
  conditions.insert(conditions.end(), c.stim_systems.begin(), c.stim_systems.end());
  json list = json::array();
  for (const auto& run : corpora) {
    const auto scan = data::scan_corpus(data::layout_from_string(run.spec.layout), run.root);
    for (size_t si = 0; si < run.subjects.size(); ++si) {
      const auto& s = run.subjects[si];
      // Seeded random clips of the test recordings (thesis §4.5.2), lengths in [min, max] seconds.
      const auto& tests = s.parts.at("test").at("wave");
      std::vector<int64_t> lengths;
      for (const auto& q : tests) lengths.push_back(q.y.size(0));
      const auto windows = study::draw_clips(lengths, c.per_subject, min_frames, max_frames,
                                             static_cast<uint64_t>(c.stim_seed) * 1000003u + si);
      std::vector<std::pair<const data::Sequence*, int64_t>> chosen;
      std::vector<int64_t> lens;
      for (const auto& w : windows) {
        chosen.push_back({&tests[static_cast<size_t>(w.segment)], w.start});
        lens.push_back(w.length);
      }
      for (size_t k = 0; k < chosen.size(); ++k) {
        const auto& q = *chosen[k].first;
        const int64_t b = chosen[k].second, n = lens[k];
        const std::string id = run.name + "_" + s.name + "_" + std::to_string(k + 1);
        const std::string sdir = dir + "/" + id;
        fs::create_directories(sdir);
        // Audio: the target speaker's channel (data::target_channel, as the corpus loader takes it), cut to the
        // window; motion row 0 is at audio time 0.
        const data::RecordingFiles* files = nullptr;
        for (const auto& f : scan.recordings)
          if (f.subject == s.name && f.id == q.id) files = &f;
        if (!files) throw IoError(run.root, "no recording " + q.id + " of subject " + s.name);
        auto a = audio::read_audio(files->audio);
        auto mono = audio::select_channel(
            a, data::target_channel(*files, a, data::layout_from_string(run.spec.layout), data::LoadConfig{}));
        const double t0 = static_cast<double>(q.begin + b) / c.fps, t1 = t0 + static_cast<double>(n) / c.fps;
        const int64_t s0 = std::llround(t0 * a.sample_rate);
        const int64_t s1 = std::min<int64_t>(mono.size(0), std::llround(t1 * a.sample_rate));
        audio::Audio seg{mono.slice(0, s0, s1).unsqueeze(0).contiguous(), a.sample_rate};
        audio::write_audio(sdir + "/audio.wav", seg);
        json motions;
        auto put = [&](const std::string& cond, const torch::Tensor& m) {
          write_head_bvh(sdir + "/" + cond + ".bvh", m, c.fps);
          write_head_csv(sdir + "/" + cond + ".csv", m, c.fps);
          motions[cond] = {{"bvh", id + "/" + cond + ".bvh"}, {"csv", id + "/" + cond + ".csv"}};
        };
        put("ground_truth", truth(s, q).slice(0, b, b + n));
        auto [anchor, from] = anchor_motion(run.subjects, si, n, static_cast<int64_t>(k) * n);
        put("anchor", anchor);
        const auto reference = reference_motion(s, n, static_cast<int64_t>(k));
        write_head_csv(sdir + "/reference.csv", reference, c.fps);
        for (const auto& sys : c.stim_systems)
          put(sys, core::read_npy(prediction_path(*run.runner, s.name, sys, q)).slice(0, b, b + n));
        list.push_back({{"id", id}, {"corpus", run.name}, {"subject", s.name}, {"recording", q.id},
                        {"start_s", t0}, {"end_s", t1}, {"frames", n},
                        {"speaking_fraction", q.speaking.slice(0, b, b + n).to(torch::kFloat64).mean().item<double>()},
                        {"audio", id + "/audio.wav"}, {"anchor_source", from}, {"reference", id + "/reference.csv"},
                        {"motion", motions}});
      }
    }
  }
  json manifest = {{"fps", c.fps}, {"seconds", {c.stim_min_seconds, c.stim_max_seconds}}, {"seed", c.stim_seed},
                   {"conditions", conditions},
                   {"representation", "rotation vector (rad): rx, ry, rz of the head; BVH joint Head"},
                   {"stimuli", list}};
  // A static page listing the stimuli (audio players and the motion files of each condition).
  std::string html = "<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\"><title>Chapter 4 stimuli</title></head>\n<body>\n"
                     "<h1>Chapter 4: stimuli of the subjective test</h1>\n<p>Conditions: ";
  for (size_t i = 0; i < conditions.size(); ++i) html += (i ? ", " : "") + html_escape(conditions[i]);
  html += ". Motion files: BVH (joint Head) and CSV (time, rx, ry, rz in radians) at " +
          eval::format_value(c.fps, 0) + " fps.</p>\n<table border=\"1\">\n<tr><th>Stimulus</th><th>Audio</th>";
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
  core::write_file_atomic(dir + "/index.html", [&](std::ostream& o) { o << html; });
  core::write_file_atomic(dir + "/manifest.json", [&](std::ostream& o) { o << manifest.dump(2) << "\n"; });
  write_study(c, conditions, list, dir + "/study.yaml");
  return json{{"manifest", dir + "/manifest.json"}, {"page", dir + "/index.html"}, {"study", dir + "/study.yaml"},
              {"stimuli", list.size()}};
}

}  // namespace motion::recipes::ch4
