#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>

#include "libmotion/audio/io.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/corpus.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/svg.h"
#include "libmotion/export/synthesis.h"
#include "libmotion/motion/bvh.h"
#include "recipes/ch4_head_lstm/ch4.h"

namespace motion::recipes::ch4 {
namespace fs = std::filesystem;

namespace {

// Windows of `frames` frames in a test segment where the target speaks most (non-overlapping,
// candidates every second, ties to the earliest); the whole segment when it is shorter.
std::vector<int64_t> utterance_starts(const data::Sequence& q, int64_t frames, int64_t count,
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

}  // namespace

// The stimuli of the subjective test (thesis ch. 4): per subject the `per_subject` windows of
// `seconds` where the target speaks most in the test segments, as audio (the target's channel)
// with the motion of every condition (ground truth, anchor, systems) in BVH and CSV, a
// manifest and a static page listing them.
json write_stimuli(const Config& c, const std::vector<CorpusRun>& corpora, const std::string& out) {
  const int64_t frames = std::llround(c.stim_seconds * c.fps);
  const std::string dir = out + "/stimuli";
  std::vector<std::string> conditions = {"ground_truth", "anchor"};
  conditions.insert(conditions.end(), c.stim_systems.begin(), c.stim_systems.end());
  json list = json::array();
  for (const auto& run : corpora) {
    const auto scan = data::scan_corpus(data::layout_from_string(run.spec.layout), run.root);
    for (size_t si = 0; si < run.subjects.size(); ++si) {
      const auto& s = run.subjects[si];
      // Candidate windows over the test segments, best-speaking first per segment.
      std::vector<std::pair<const data::Sequence*, int64_t>> chosen;
      for (const auto& q : s.parts.at("test").at("wave"))
        for (auto b : utterance_starts(q, frames, c.per_subject, std::max<int64_t>(1, std::llround(c.fps))))
          chosen.push_back({&q, b});
      if (static_cast<int64_t>(chosen.size()) > c.per_subject) chosen.resize(static_cast<size_t>(c.per_subject));
      for (size_t k = 0; k < chosen.size(); ++k) {
        const auto& q = *chosen[k].first;
        const int64_t b = chosen[k].second, n = std::min(frames, q.y.size(0) - b);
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
        for (const auto& sys : c.stim_systems)
          put(sys, core::read_npy(prediction_path(*run.runner, s.name, sys, q)).slice(0, b, b + n));
        list.push_back({{"id", id}, {"corpus", run.name}, {"subject", s.name}, {"recording", q.id},
                        {"start_s", t0}, {"end_s", t1}, {"frames", n},
                        {"speaking_fraction", q.speaking.slice(0, b, b + n).to(torch::kFloat64).mean().item<double>()},
                        {"audio", id + "/audio.wav"}, {"anchor_source", from}, {"motion", motions}});
      }
    }
  }
  json manifest = {{"fps", c.fps}, {"seconds", c.stim_seconds}, {"conditions", conditions},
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
  return json{{"manifest", dir + "/manifest.json"}, {"page", dir + "/index.html"}, {"stimuli", list.size()}};
}

}  // namespace motion::recipes::ch4
