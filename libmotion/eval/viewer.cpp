#include "libmotion/eval/viewer.h"

#include <nlohmann/json.hpp>
#include <torch/types.h>

#include <algorithm>
#include <cmath>
#include <cstdint>
#include <cstdio>
#include <filesystem>
#include <map>

#include "libmotion/audio/io.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/svg.h"  // svg_escape: the same escapes serve HTML text
#include "libmotion/motion/readers.h"

namespace motion::eval {

namespace viewer_assets {
// Generated at build time by cmake/EmbedText.cmake (libmotion/CMakeLists.txt).
extern const char* const three_min_js;
extern const char* const orbit_controls_js;
extern const char* const viewer_html;
extern const char* const viewer_css;
extern const char* const viewer_js;
}  // namespace viewer_assets

namespace {

namespace fs = std::filesystem;

std::string lower_extension(const std::string& path) {
  std::string ext = fs::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return std::tolower(c); });
  return ext;
}

std::string base64(const std::string& bytes) {
  static const char* k = "ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz0123456789+/";
  std::string out;
  out.reserve((bytes.size() + 2) / 3 * 4);
  size_t i = 0;
  for (; i + 2 < bytes.size(); i += 3) {
    const uint32_t v = (uint8_t(bytes[i]) << 16) | (uint8_t(bytes[i + 1]) << 8) | uint8_t(bytes[i + 2]);
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += k[(v >> 6) & 63];
    out += k[v & 63];
  }
  if (i < bytes.size()) {
    const bool two = i + 1 < bytes.size();
    const uint32_t v = (uint8_t(bytes[i]) << 16) | (two ? uint8_t(bytes[i + 1]) << 8 : 0);
    out += k[v >> 18];
    out += k[(v >> 12) & 63];
    out += two ? k[(v >> 6) & 63] : '=';
    out += '=';
  }
  return out;
}

// A frame rate or time for messages: "25", "119.88".
std::string number_text(double v) {
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6g", v);
  return buf;
}

void put_le(std::string& s, uint32_t v, int bytes) {
  for (int b = 0; b < bytes; ++b) s += static_cast<char>((v >> (8 * b)) & 0xff);
}

// Mono 16-bit PCM WAV (RIFF, the canonical 44-byte header) of samples in [-1, 1].
std::string wav_pcm16(const torch::Tensor& mono, double sample_rate) {
  auto x = mono.to(torch::kFloat32).contiguous();
  const int64_t n = x.numel();
  const float* p = x.data_ptr<float>();
  const auto rate = static_cast<uint32_t>(std::lround(sample_rate));
  std::string s;
  s.reserve(44 + 2 * n);
  s += "RIFF";
  put_le(s, static_cast<uint32_t>(36 + 2 * n), 4);
  s += "WAVEfmt ";
  put_le(s, 16, 4);
  put_le(s, 1, 2);  // PCM
  put_le(s, 1, 2);  // mono
  put_le(s, rate, 4);
  put_le(s, rate * 2, 4);
  put_le(s, 2, 2);
  put_le(s, 16, 2);
  s += "data";
  put_le(s, static_cast<uint32_t>(2 * n), 4);
  // Scaled by 2^15 as decoders read 16-bit PCM back (libsndfile's and the browsers' x / 32768),
  // so a sample decodes to itself within half a step; +1 clips to the largest code.
  for (int64_t i = 0; i < n; ++i) {
    const long q = std::clamp(std::lround(static_cast<double>(p[i]) * 32768.0), -32768L, 32767L);
    put_le(s, static_cast<uint32_t>(static_cast<uint16_t>(static_cast<int16_t>(q))), 2);
  }
  return s;
}

// [T, D] as JSON rows of numbers with 7 significant digits (the page computes in float32), NaN
// (lost tracking) as null. Written directly: a JSON value per number would be slow for long BVH.
std::string rows_json(const torch::Tensor& data) {
  auto d = data.to(torch::kFloat64).contiguous();
  const int64_t T = d.size(0), D = d.size(1);
  const double* p = d.data_ptr<double>();
  std::string out = "[";
  char buf[32];
  for (int64_t t = 0; t < T; ++t) {
    out += t ? ",[" : "[";
    for (int64_t c = 0; c < D; ++c) {
      if (c) out += ',';
      const double v = p[t * D + c];
      if (std::isfinite(v)) {
        std::snprintf(buf, sizeof buf, "%.7g", v);
        out += buf;
      } else {
        out += "null";
      }
    }
    out += ']';
  }
  return out + "]";
}

// Replaces each @KEY@ of `text` by values.at(KEY) in one pass (the values are not searched);
// an '@' not starting a known key is kept.
std::string fill(const std::string& text, const std::map<std::string, std::string>& values) {
  std::string out;
  size_t pos = 0;
  while (pos < text.size()) {
    const size_t at = text.find('@', pos);
    if (at == std::string::npos) break;
    const size_t end = text.find('@', at + 1);
    if (end == std::string::npos) break;
    const auto it = values.find(text.substr(at + 1, end - at - 1));
    if (it == values.end()) {
      out.append(text, pos, at + 1 - pos);
      pos = at + 1;
      continue;
    }
    out.append(text, pos, at - pos);
    out += it->second;
    pos = end + 1;
  }
  out.append(text, pos, std::string::npos);
  return out;
}

std::string replace_all(std::string s, const std::string& from, const std::string& to) {
  for (size_t pos = 0; (pos = s.find(from, pos)) != std::string::npos; pos += to.size()) s.replace(pos, from.size(), to);
  return s;
}

// Text placed inside <script>: "</" would end the element early.
std::string script_safe(const std::string& s) { return replace_all(s, "</", "<\\/"); }

}  // namespace

double ViewerTrack::fps() const { return kind == Kind::kHead ? head.fps : (body.frame_time > 0 ? body.fps() : 0.0); }

int64_t ViewerTrack::frames() const { return kind == Kind::kHead ? head.frames() : body.frames(); }

ViewerTrack head_track(const std::string& name, const torch::Tensor& rotvec, double fps) {
  if (!rotvec.defined() || rotvec.dim() != 2 || rotvec.size(1) != 3)
    throw ShapeError("viewer: head track '" + name + "' must be [T, 3] rotation vectors");
  ViewerTrack t;
  t.name = name;
  t.kind = ViewerTrack::Kind::kHead;
  t.head.data = rotvec.detach().to(torch::kFloat64).contiguous();
  t.head.fps = fps;
  t.head.channels = {"rx", "ry", "rz"};
  t.head.representation = motion::Representation::kRotvec;
  return t;
}

ViewerTrack body_track(const std::string& name, motion::Bvh bvh) {
  ViewerTrack t;
  t.name = name;
  t.kind = ViewerTrack::Kind::kBody;
  t.body = std::move(bvh);
  return t;
}

std::vector<data::Interval> mask_turns(const torch::Tensor& mask, double fps, int speaker) {
  if (!(fps > 0)) throw ShapeError("mask_turns: fps must be > 0");
  if (!mask.defined() || mask.numel() == 0) return {};
  if (mask.dim() != 1) throw ShapeError("mask_turns: the mask must be 1-D, got " + c10::str(mask.sizes()));
  auto m = mask.to(torch::kBool).contiguous();
  const bool* p = m.data_ptr<bool>();
  const int64_t T = m.numel();
  std::vector<data::Interval> out;
  for (int64_t t = 0; t < T;) {
    if (!p[t]) {
      ++t;
      continue;
    }
    int64_t e = t;
    while (e < T && p[e]) ++e;
    out.push_back({t / fps, e / fps, speaker});
    t = e;
  }
  return out;
}

ViewerTrack load_viewer_track(const std::string& path, const std::string& name, double fps) {
  if (fps < 0 || !std::isfinite(fps)) throw UsageError(path + ": the frame rate must be > 0, got " + number_text(fps));
  const std::string ext = lower_extension(path);
  if (ext != ".bvh" && ext != ".csv" && ext != ".npy")
    throw UsageError(path + ": unknown motion file type '" + ext + "' (expected .bvh, .csv or .npy)");
  if (!fs::is_regular_file(path)) throw IoError(path, fs::exists(path) ? "not a regular file" : "no such file");
  ViewerTrack track;
  track.name = name;
  if (ext == ".bvh") {
    track.kind = ViewerTrack::Kind::kBody;
    track.body = motion::read_bvh(path);
    if (fps > 0 && std::abs(fps - track.body.fps()) > 1e-6 * fps)
      throw UsageError(path + ": its frame rate is " + number_text(track.body.fps()) + " fps, not the " +
                       number_text(fps) + " fps given");
  } else if (ext == ".csv") {
    // Only the head layout time,rx,ry,rz is known; read_uoe_head names a missing column.
    try {
      track.head = motion::read_uoe_head(path);
    } catch (const ParseError& e) {
      const std::string what = e.what();
      if (what.find("no column named") == std::string::npos) throw;
      throw ParseError(e.file(), e.line(), "unknown column layout (a head CSV has the columns time,rx,ry,rz; body "
                                           "motion is read from BVH): " + what.substr(what.find("no column")));
    }
    if (fps > 0 && std::abs(fps - track.head.fps) > 1e-6 * fps)
      throw UsageError(path + ": its time column gives " + number_text(track.head.fps) + " fps, not the " +
                       number_text(fps) + " fps given");
  } else {  // .npy
    if (fps <= 0) throw UsageError(path + ": a .npy file carries no frame rate; give one (--fps)");
    auto data = core::read_npy(path);
    if (data.dim() != 2 || data.size(1) != 3)
      throw ParseError(path, 0, "unknown layout: expected [T, 3] rotation vectors (rx, ry, rz), got shape " +
                                    c10::str(data.sizes()));
    track = head_track(name, data, fps);
  }
  if (track.frames() < 1) throw ParseError(path, 0, "no motion frames");
  return track;
}

void validate(const ViewerPage& page) {
  if (page.tracks.empty()) throw UsageError("viewer: no motion to show");
  const ViewerTrack& first = page.tracks.front();
  for (const auto& t : page.tracks) {
    if (t.kind != first.kind)
      throw UsageError("viewer: track '" + t.name + "' is " + (t.kind == ViewerTrack::Kind::kHead ? "head" : "body") +
                       " motion and track '" + first.name + "' is not; show head and body motion in separate pages");
    if (t.frames() < 1) throw ShapeError("viewer: track '" + t.name + "' has no frames");
    if (!(t.fps() > 0)) throw ShapeError("viewer: track '" + t.name + "' has no frame rate");
    if (std::abs(t.fps() - first.fps()) > 1e-6 * first.fps())
      throw UsageError("viewer: mismatched frame rates: '" + first.name + "' is at " + number_text(first.fps()) +
                       " fps, '" + t.name + "' at " + number_text(t.fps()) + " fps (resample one of them first)");
    if (t.kind == ViewerTrack::Kind::kHead) {
      if (t.head.data.dim() != 2 || t.head.data.size(1) != 3)
        throw ShapeError("viewer: head track '" + t.name + "' must be [T, 3] rotation vectors");
      if (torch::isinf(t.head.data).any().item<bool>())
        throw ShapeError("viewer: head track '" + t.name + "' has infinite values");
    } else {
      t.body.validate();
    }
  }
  for (const auto& s : page.speaking)
    if (!(s.end >= s.start) || !std::isfinite(s.start) || !std::isfinite(s.end))
      throw ShapeError("viewer: a speaking turn ends before it starts (" + number_text(s.start) + ", " +
                       number_text(s.end) + ")");
}

std::string viewer_data_json(const ViewerPage& page) {
  validate(page);
  nlohmann::json j;
  j["title"] = page.title;
  j["fps"] = page.tracks.front().fps();
  j["layout"] = page.overlay ? "overlay" : "side";
  j["speaking"] = nlohmann::json::array();
  for (const auto& s : page.speaking) j["speaking"].push_back({s.start, s.end, s.speaker});
  j["genea_joints"] = motion::genea_upper_body_joints();
  // Each track is dumped without its frames, which are appended as text (rows_json).
  std::string tracks = "[";
  for (const auto& t : page.tracks) {
    nlohmann::json tj;
    tj["name"] = t.name;
    if (t.kind == ViewerTrack::Kind::kHead) {
      tj["kind"] = "head";
    } else {
      tj["kind"] = "body";
      nlohmann::json joints = nlohmann::json::array();
      for (const auto& bj : t.body.joints) {
        nlohmann::json channels = nlohmann::json::array();
        for (auto c : bj.channels) channels.push_back(motion::to_string(c));
        joints.push_back({{"name", bj.name},
                          {"parent", bj.parent},
                          {"offset", {bj.offset[0], bj.offset[1], bj.offset[2]}},
                          {"channels", channels},
                          {"end", bj.has_end_site ? nlohmann::json(bj.end_site) : nlohmann::json(nullptr)}});
      }
      tj["joints"] = joints;
    }
    std::string text = tj.dump();
    text.pop_back();  // the closing brace
    tracks += (tracks.size() > 1 ? "," : "") + text + ",\"frames\":" +
              rows_json(t.kind == ViewerTrack::Kind::kHead ? t.head.data : t.body.motion) + "}";
  }
  tracks += "]";
  std::string text = j.dump();
  text.pop_back();
  return text + ",\"tracks\":" + tracks + "}";
}

std::string viewer_html(const ViewerPage& page) {
  const std::string data = viewer_data_json(page);
  std::string audio_uri;
  if (!page.audio.empty()) {
    const audio::Audio a = audio::read_audio(page.audio);
    if (page.audio_channel >= a.channels())
      throw UsageError(page.audio + ": no channel " + std::to_string(page.audio_channel) + " (it has " +
                       std::to_string(a.channels()) + ")");
    auto samples = audio::select_channel(a, page.audio_channel);
    if (page.audio_begin != 0 || page.audio_end != 0) {
      const int64_t n = samples.size(0);
      const int64_t b = std::clamp<int64_t>(std::llround(page.audio_begin * a.sample_rate), 0, n);
      const int64_t e = page.audio_end > 0 ? std::clamp<int64_t>(std::llround(page.audio_end * a.sample_rate), b, n) : n;
      if (!(page.audio_begin >= 0) || (page.audio_end > 0 && page.audio_end <= page.audio_begin) || e == b)
        throw UsageError(page.audio + ": the part " + number_text(page.audio_begin) + " - " + number_text(page.audio_end) +
                         " s is empty or outside the audio (" + number_text(a.duration()) + " s)");
      samples = samples.slice(0, b, e);
    }
    audio_uri = "data:audio/wav;base64," + base64(wav_pcm16(samples, a.sample_rate));
  }
  return fill(viewer_assets::viewer_html,
              {{"TITLE", svg_escape(page.title.empty() ? "libmotion viewer" : page.title)},
               {"CSS", viewer_assets::viewer_css},
               {"AUDIO", audio_uri.empty() ? std::string() : " src=\"" + audio_uri + "\""},
               {"THREE_JS", script_safe(viewer_assets::three_min_js)},
               {"ORBIT_CONTROLS_JS", script_safe(viewer_assets::orbit_controls_js)},
               {"VIEWER_JS", script_safe(viewer_assets::viewer_js)},
               {"DATA", script_safe(data)}});
}

void write_viewer(const std::string& path, const ViewerPage& page) {
  const std::string html = viewer_html(page);
  core::write_file_atomic(path, [&](std::ostream& os) { os << html; }, true);
}

}  // namespace motion::eval
