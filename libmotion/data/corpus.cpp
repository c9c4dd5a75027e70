#include "libmotion/data/corpus.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <map>
#include <set>
#include <sstream>

#include "libmotion/audio/framing.h"
#include "libmotion/audio/io.h"
#include "libmotion/core/error.h"
#include "libmotion/data/annotations.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/motion/clip.h"
#include "libmotion/motion/kabsch.h"
#include "libmotion/motion/readers.h"
#include "libmotion/motion/rotations.h"

namespace motion::data {
namespace fs = std::filesystem;

std::string to_string(Layout layout) {
  switch (layout) {
    case Layout::kUoe: return "uoe";
    case Layout::kIemocap: return "iemocap";
    case Layout::kTrinity: return "trinity";
  }
  return "?";
}

Layout layout_from_string(const std::string& s) {
  if (s == "uoe") return Layout::kUoe;
  if (s == "iemocap") return Layout::kIemocap;
  if (s == "trinity") return Layout::kTrinity;
  throw UsageError("unknown corpus layout '" + s + "' (expected uoe, iemocap or trinity)");
}

// --- scanning -------------------------------------------------------------------------------

namespace {

bool has_suffix(const std::string& s, const std::string& suf) {
  return s.size() >= suf.size() && s.compare(s.size() - suf.size(), suf.size(), suf) == 0;
}

std::vector<fs::path> sorted_entries(const fs::path& dir, bool dirs) {
  std::vector<fs::path> out;
  std::error_code ec;
  for (const auto& e : fs::directory_iterator(dir, ec)) {
    if (dirs ? e.is_directory() : e.is_regular_file()) out.push_back(e.path());
  }
  if (ec) throw IoError(dir.string(), "cannot list folder: " + ec.message());
  std::sort(out.begin(), out.end());
  return out;
}

void require_dir(const fs::path& p) {
  std::error_code ec;
  if (!fs::is_directory(p, ec)) throw IoError(p.string(), "not a folder (expected by the corpus layout)");
}

// Adds `rec` when every file exists; otherwise throws or records the skip.
void add_if_complete(CorpusScan& scan, RecordingFiles rec, const ScanOptions& options,
                     bool annotation_required) {
  std::vector<std::string> need{rec.audio, rec.motion};
  if (annotation_required) need.push_back(rec.annotation);
  for (const auto& f : need) {
    std::error_code ec;
    if (f.empty() || !fs::is_regular_file(f, ec)) {
      const std::string reason = "missing file of recording " + rec.subject + "/" + rec.id;
      if (!options.skip_incomplete) throw IoError(f, reason);
      scan.skipped.emplace_back(f, reason);
      return;
    }
  }
  scan.recordings.push_back(std::move(rec));
}

void scan_uoe(CorpusScan& scan, const fs::path& root, const ScanOptions& options) {
  for (const auto& sdir : sorted_entries(root, true)) {
    const std::string subject = sdir.filename().string();
    if (subject.empty() || subject[0] == '.') continue;
    std::set<std::string> ids;
    std::set<std::string> motion_ids;
    for (const auto& f : sorted_entries(sdir, false)) {
      const std::string name = f.filename().string();
      if (has_suffix(name, ".wav")) ids.insert(name.substr(0, name.size() - 4));
      for (const char* suf : {"_markers.csv", "_head.csv", "_turns.csv"})
        if (has_suffix(name, suf)) motion_ids.insert(name.substr(0, name.size() - std::strlen(suf)));
    }
    // Motion or turns without audio: incomplete, never silently ignored.
    for (const auto& id : motion_ids)
      if (!ids.count(id)) {
        const std::string f = (sdir / (id + ".wav")).string();
        if (!options.skip_incomplete) throw IoError(f, "missing audio of recording " + subject + "/" + id);
        scan.skipped.emplace_back(f, "missing audio of recording " + subject + "/" + id);
      }
    for (const auto& id : ids) {
      RecordingFiles r;
      r.subject = subject;
      r.id = id;
      r.audio = (sdir / (id + ".wav")).string();
      const fs::path markers = sdir / (id + "_markers.csv"), head = sdir / (id + "_head.csv");
      std::error_code ec;
      if (fs::is_regular_file(markers, ec)) {
        r.motion = markers.string();
        r.motion_source = MotionSource::kUoeMarkers;
      } else {
        r.motion = head.string();
        r.motion_source = MotionSource::kUoeHead;
      }
      r.annotation = (sdir / (id + "_turns.csv")).string();
      r.annotation_source = AnnotationSource::kUoeTurns;
      add_if_complete(scan, std::move(r), options, true);
    }
  }
}

void scan_iemocap(CorpusScan& scan, const fs::path& root, const ScanOptions& options) {
  bool any_session = false;
  for (const auto& sdir : sorted_entries(root, true)) {
    const std::string session = sdir.filename().string();
    if (session.rfind("Session", 0) != 0) continue;
    any_session = true;
    const fs::path dialog = sdir / "dialog";
    require_dir(dialog / "wav");
    for (const auto& f : sorted_entries(dialog / "wav", false)) {
      const std::string name = f.filename().string();
      if (!has_suffix(name, ".wav") || name[0] == '.') continue;
      const std::string id = name.substr(0, name.size() - 4);
      RecordingFiles r;
      r.id = id;
      r.wearer = iemocap_wearer(id);
      // "Ses01F_impro01" -> "Ses01F"
      r.subject = id.substr(0, id.find('_'));
      r.audio = f.string();
      r.motion = (dialog / "MOCAP_head" / (id + ".txt")).string();
      r.motion_source = MotionSource::kIemocapHead;
      r.annotation = (dialog / "transcriptions" / (id + ".txt")).string();
      r.annotation_source = AnnotationSource::kIemocap;
      add_if_complete(scan, std::move(r), options, true);
    }
  }
  if (!any_session) throw IoError(root.string(), "no Session* folder (IEMOCAP layout)");
}

void scan_trinity(CorpusScan& scan, const fs::path& root, const ScanOptions& options) {
  require_dir(root / "Audio");
  require_dir(root / "Motion");
  for (const auto& f : sorted_entries(root / "Audio", false)) {
    const std::string name = f.filename().string();
    if (!has_suffix(name, ".wav") || name[0] == '.') continue;
    const std::string id = name.substr(0, name.size() - 4);
    RecordingFiles r;
    r.subject = "trinity";
    r.id = id;
    r.audio = f.string();
    r.motion = (root / "Motion" / (id + ".bvh")).string();
    r.motion_source = MotionSource::kBvh;
    const fs::path tr = root / "Transcripts" / (id + ".json");
    std::error_code ec;
    if (fs::is_regular_file(tr, ec)) {
      r.annotation = tr.string();
      r.annotation_source = AnnotationSource::kTrinity;
    }
    add_if_complete(scan, std::move(r), options, false);
  }
  for (const auto& f : sorted_entries(root / "Motion", false)) {
    const std::string name = f.filename().string();
    if (!has_suffix(name, ".bvh")) continue;
    const fs::path wav = root / "Audio" / (name.substr(0, name.size() - 4) + ".wav");
    std::error_code ec;
    if (!fs::is_regular_file(wav, ec)) {
      if (!options.skip_incomplete) throw IoError(wav.string(), "missing audio of take " + name);
      scan.skipped.emplace_back(wav.string(), "missing audio of take " + name);
    }
  }
}

}  // namespace

CorpusScan scan_corpus(Layout layout, const std::string& root, const ScanOptions& options) {
  CorpusScan scan;
  scan.layout = layout;
  scan.root = root;
  std::error_code ec;
  if (!fs::is_directory(root, ec)) throw IoError(root, "corpus root is not a folder");
  switch (layout) {
    case Layout::kUoe: scan_uoe(scan, root, options); break;
    case Layout::kIemocap: scan_iemocap(scan, root, options); break;
    case Layout::kTrinity: scan_trinity(scan, root, options); break;
  }
  if (scan.recordings.empty())
    throw IoError(root, "no recordings found (empty corpus for the " + to_string(layout) + " layout)");
  std::sort(scan.recordings.begin(), scan.recordings.end(),
            [](const RecordingFiles& a, const RecordingFiles& b) {
              return std::tie(a.subject, a.id) < std::tie(b.subject, b.id);
            });
  // UoE-style recordings are named per subject (A/rec01, B/rec01): ids are unique per subject.
  std::set<std::pair<std::string, std::string>> ids;
  for (const auto& r : scan.recordings) {
    if (!ids.insert({r.subject, r.id}).second)
      throw IoError(r.audio, "recording id '" + r.id + "' appears twice for subject " + r.subject);
    if (scan.subjects.empty() || scan.subjects.back() != r.subject) scan.subjects.push_back(r.subject);
  }
  return scan;
}

// --- configuration --------------------------------------------------------------------------

double LoadConfig::fps_for(Layout layout) const {
  if (fps > 0) return fps;
  return layout == Layout::kTrinity ? 20.0 : 100.0;
}

int64_t LoadConfig::channel_for(Layout layout) const {
  if (audio_channel != -2) return audio_channel;
  return layout == Layout::kUoe ? 0 : -1;
}

LoadConfig LoadConfig::from_config(const core::ConfigNode& node) {
  LoadConfig c;
  if (!node.defined()) return c;
  node.check_keys({"fps", "features", "compute_features", "audio_channel", "max_length_mismatch_s",
                   "gaps", "body_representation", "joints", "hip_centric", "speaking", "vad",
                   "word_merge_s", "cache_dir"});
  node.get("fps", c.fps);
  if (node.has("features")) c.features = audio::FeatureConfig::from_config(node.child("features"));
  node.get("compute_features", c.compute_features);
  node.get("audio_channel", c.audio_channel);
  node.get("max_length_mismatch_s", c.max_length_mismatch_s);
  if (node.has("gaps")) c.gaps = GapConfig::from_config(node.child("gaps"));
  node.get("body_representation", c.body_representation);
  node.get("joints", c.joints);
  node.get("hip_centric", c.hip_centric);
  node.get("speaking", c.speaking);
  if (node.has("vad")) c.vad = audio::VadConfig::from_config(node.child("vad"));
  node.get("word_merge_s", c.word_merge_s);
  node.get("cache_dir", c.cache_dir);
  if (c.fps < 0) node.fail("fps", "must be >= 0 (0: the layout's rate)");
  if (c.audio_channel < -2) node.fail("audio_channel", "must be >= -1 (-1 mix-down)");
  if (!(c.max_length_mismatch_s >= 0)) node.fail("max_length_mismatch_s", "must be >= 0");
  if (c.body_representation != "position" && c.body_representation != "rotvec")
    node.fail("body_representation", "expected position or rotvec");
  if (c.speaking != "annotation" && c.speaking != "vad" && c.speaking != "all")
    node.fail("speaking", "expected annotation, vad or all");
  if (c.word_merge_s < 0) node.fail("word_merge_s", "must be >= 0");
  return c;
}

void LoadConfig::validate() const {
  if (fps < 0) throw ConfigError("", 0, "fps", "must be >= 0");
  if (audio_channel < -2) throw ConfigError("", 0, "audio_channel", "must be >= -1");
  if (!(max_length_mismatch_s >= 0)) throw ConfigError("", 0, "max_length_mismatch_s", "must be >= 0");
  if (body_representation != "position" && body_representation != "rotvec")
    throw ConfigError("", 0, "body_representation", "expected position or rotvec");
  if (speaking != "annotation" && speaking != "vad" && speaking != "all")
    throw ConfigError("", 0, "speaking", "expected annotation, vad or all");
  gaps.validate();
  if (compute_features) features.validate();
  vad.validate();
}

std::string LoadConfig::to_string() const {
  std::ostringstream o;
  o << "load{fps=" << fps << " features=" << (compute_features ? features.to_string() : "none")
    << " channel=" << audio_channel << " max_mismatch_s=" << max_length_mismatch_s << " "
    << gaps.to_string() << " body=" << body_representation << " joints=" << joints.size()
    << " hip_centric=" << hip_centric << " speaking=" << speaking << " word_merge_s=" << word_merge_s
    << " cache=" << (cache_dir.empty() ? "none" : cache_dir) << "}";
  return o.str();
}

// --- loading --------------------------------------------------------------------------------

namespace {

struct MotionData {
  torch::Tensor data;   // [T, D] float64 at `fps`
  torch::Tensor valid;  // [T] bool
  std::vector<std::string> channels;
  GapStats gaps;
};

// Nearest-neighbour-safe resampling of a validity mask: output frame t is valid when both
// input frames it interpolates between are.
torch::Tensor resample_valid(const torch::Tensor& valid, double from, double to, int64_t frames) {
  const int64_t n = valid.size(0);
  auto out = torch::empty({frames}, torch::kBool);
  auto v = valid.accessor<bool, 1>();
  auto o = out.accessor<bool, 1>();
  for (int64_t t = 0; t < frames; ++t) {
    const double s = double(t) * from / to;
    const int64_t a = std::min<int64_t>(n - 1, static_cast<int64_t>(std::floor(s + 1e-9)));
    const int64_t b = std::min<int64_t>(n - 1, static_cast<int64_t>(std::ceil(s - 1e-9)));
    o[t] = v[a] && v[b];
  }
  return out;
}

// Resamples [T, D] frames sampled at `from` fps, frame 0 at time `t0` s, to frames t at time
// t / `to` (rotation vectors by slerp, 3 columns each, or linearly per column), and the
// validity mask with them: an output frame is valid when both input frames it interpolates
// between are. Output frames: t / to < t0 + T / from (the floor rule of motion::resample,
// which this equals for t0 = 0); past the last input frame it is held. Frames more than one
// input frame before the first input frame are zero and invalid (counted in `before_start`);
// within one input frame the first frame is held.
void resample_from(const torch::Tensor& x, const torch::Tensor& valid, double from, double t0, double to,
                   GapInterpolation interp, torch::Tensor& out, torch::Tensor& out_valid,
                   int64_t& before_start) {
  const int64_t T = x.size(0), D = x.size(1);
  const int64_t T2 = std::max<int64_t>(
      0, static_cast<int64_t>(std::floor((t0 + double(T) / from) * to + 1e-9)));
  auto u = torch::arange(T2, torch::kFloat64) * (from / to) - t0 * from;  // input position
  auto early = u < -1.0 - 1e-9;
  before_start = early.sum().item<int64_t>();
  u = u.clamp(0.0, static_cast<double>(T - 1));
  auto i0 = (u + 1e-9).floor().to(torch::kInt64).clamp_max(T - 1);
  auto i1 = (i0 + 1).clamp_max(T - 1);
  auto alpha = (u - i0.to(torch::kFloat64)).clamp(0.0, 1.0);
  auto xd = x.to(torch::kFloat64);
  auto a = xd.index_select(0, i0), b = xd.index_select(0, i1);
  if (interp == GapInterpolation::kRotvec) {
    auto qa = motion::rotvec_to_quat(a.reshape({T2, D / 3, 3}));
    auto qb = motion::rotvec_to_quat(b.reshape({T2, D / 3, 3}));
    auto q = motion::quat_slerp(qa, qb, alpha.unsqueeze(1).expand({T2, D / 3}));
    out = motion::quat_to_rotvec(q).reshape({T2, D});
  } else {
    out = a + (b - a) * alpha.unsqueeze(1);
  }
  // An input frame with zero weight does not matter for validity.
  auto vb = valid.index_select(0, i1) | (alpha < 1e-9);
  auto va = valid.index_select(0, i0) | (alpha > 1.0 - 1e-9);
  out_valid = va & vb & early.logical_not();
  out.index_put_({early}, 0.0);
}

MotionData read_motion(const RecordingFiles& f, const LoadConfig& config, double fps) {
  motion::Clip clip;
  double t0 = 0;  // time of the first motion frame relative to the audio (IEMOCAP Time column)
  GapInterpolation interp = GapInterpolation::kRotvec;
  bool bvh = false;
  switch (f.motion_source) {
    case MotionSource::kUoeMarkers: {
      motion::Clip markers = motion::read_uoe_markers(f.motion);
      clip = motion::head_motion(markers, {}, motion::InvalidFrames::kNan).rotation;
      break;
    }
    case MotionSource::kUoeHead: clip = motion::read_uoe_head(f.motion); break;
    case MotionSource::kIemocapHead: {
      // Row k is at its Time column's time (Frame# / 120 in the corpus: the first row at
      // 1/120 s); the rows are equally spaced (the reader checks), so the first time is the offset.
      motion::IemocapHead h = motion::read_iemocap_head(f.motion);
      clip = h.rotation;
      // The offset is fitted over all rows (time[k] - k / fps averaged), so the file's
      // 4-decimal times (0.0083 for 1/120) do not bias it.
      if (h.time.numel() > 0)
        t0 = (h.time.to(torch::kFloat64) - torch::arange(h.time.numel(), torch::kFloat64) / clip.fps)
                 .mean()
                 .item<double>();
      break;
    }
    case MotionSource::kBvh: {
      bvh = true;
      motion::Bvh b = motion::read_bvh(f.motion);
      if (std::abs(b.fps() - fps) > 1e-9) b = motion::resample(b, fps);
      const std::vector<std::string> joints =
          config.joints.empty() ? motion::genea_upper_body_joints() : config.joints;
      if (config.body_representation == "rotvec") {
        clip = motion::rotvec_clip(b, joints);
      } else {
        clip = motion::positions_clip(b, joints);
        interp = GapInterpolation::kLinear;
        if (config.hip_centric) {
          const std::string root = b.joints.front().name;
          motion::Clip r = motion::positions_clip(b, {root});
          clip.data = clip.data - r.data.repeat({1, static_cast<int64_t>(joints.size())});
        }
      }
      break;
    }
  }
  if (clip.frames() == 0) throw ShapeError(f.motion + ": no motion frames");
  // Gaps are handled at the file's own rate, then the clip is resampled (masked frames stay
  // masked, and so do resampled frames next to them).
  GapResult g = fill_gaps(clip.data, interp, config.gaps);
  MotionData m;
  m.gaps = g.stats;
  m.channels = clip.channels;
  if (std::abs(t0) > 1e-9) {
    int64_t before = 0;
    resample_from(g.data, g.valid, clip.fps, t0, fps, interp, m.data, m.valid, before);
    m.gaps.before_start_frames = before;
  } else if (!bvh && std::abs(clip.fps - fps) > 1e-9) {
    motion::Clip filled = clip;
    filled.data = g.data;
    motion::Clip r = motion::resample(filled, fps);
    m.data = r.data;
    m.valid = resample_valid(g.valid, clip.fps, fps, r.frames());
  } else {
    m.data = g.data;
    m.valid = g.valid;
  }
  return m;
}

std::string feature_config_text(const LoadConfig& c, const audio::FeatureConfig& fc, int64_t channel) {
  // Everything that changes the features; bump the version when the feature code changes.
  return "libmotion-features-v1 " + fc.to_string() + " channel=" + std::to_string(channel);
}

}  // namespace

int64_t target_channel(const RecordingFiles& f, const audio::Audio& a, Layout layout,
                       const LoadConfig& config) {
  int64_t channel = config.channel_for(layout);
  // IEMOCAP dialog audio: channel 0 is the F actor's microphone, 1 the M actor's (the layout
  // of `motion datagen`); the target is the marker wearer. Mono files are used as they are.
  if (layout == Layout::kIemocap && config.audio_channel == -2)
    channel = a.channels() >= 2 ? (f.wearer == 'F' ? 0 : 1) : -1;
  if (channel >= a.channels())
    throw ShapeError(f.audio + ": audio channel " + std::to_string(channel) + " requested, file has " +
                     std::to_string(a.channels()));
  return channel;
}

Recording load_recording(const RecordingFiles& f, Layout layout, const LoadConfig& config,
                         FeatureCache* cache) {
  config.validate();
  const double fps = config.fps_for(layout);
  audio::Audio a = audio::read_audio(f.audio);
  const int64_t channel = target_channel(f, a, layout, config);
  torch::Tensor mono = audio::select_channel(a, channel);
  const int64_t Ta = audio::frame_count(a.frames(), a.sample_rate, fps);

  MotionData m = read_motion(f, config, fps);
  const int64_t Tm = m.data.size(0);
  const double mismatch = std::abs(double(Ta - Tm)) / fps;
  if (mismatch > config.max_length_mismatch_s + 1e-9)
    throw ShapeError("recording " + f.subject + "/" + f.id + ": audio " + f.audio + " lasts " +
                     std::to_string(double(Ta) / fps) + " s (" + std::to_string(Ta) +
                     " frames), motion " + f.motion + " " + std::to_string(double(Tm) / fps) + " s (" +
                     std::to_string(Tm) + " frames) at " + std::to_string(fps) +
                     " fps: more than max_length_mismatch_s = " +
                     std::to_string(config.max_length_mismatch_s) + " s apart");
  const int64_t T = std::min(Ta, Tm);

  Recording r;
  r.subject = f.subject;
  r.id = f.id;
  r.fps = fps;
  r.trimmed_s = mismatch;
  r.motion = m.data.slice(0, 0, T).to(torch::kFloat32).contiguous();
  r.valid = m.valid.slice(0, 0, T).contiguous();
  r.motion_channels = m.channels;
  r.gaps = m.gaps;

  if (config.compute_features) {
    audio::FeatureConfig fc = config.features;
    fc.fps = fps;
    auto compute = [&] { return audio::compute_features(fc, mono, a.sample_rate); };
    torch::Tensor feats = cache ? cache->get_or_compute(f.audio, feature_config_text(config, fc, channel), compute)
                                : compute();
    if (feats.dim() != 2 || feats.size(0) != Ta)
      throw ShapeError(f.audio + ": features have " + std::to_string(feats.size(0)) +
                       " frames, the frame-count rule gives " + std::to_string(Ta));
    r.features = feats.slice(0, 0, T).to(torch::kFloat32).contiguous();
  } else {
    r.features = torch::zeros({T, 0}, torch::kFloat32);
  }

  std::string speaking = config.speaking;
  if (speaking == "annotation" && f.annotation_source == AnnotationSource::kNone) speaking = "vad";
  if (speaking == "all") {
    r.speaking = torch::ones({T}, torch::kBool);
  } else if (speaking == "vad") {
    r.speaking = audio::voice_activity(mono, a.sample_rate, fps, config.vad).slice(0, 0, T).contiguous();
  } else {
    std::vector<Interval> iv;
    double merge = 0;
    switch (f.annotation_source) {
      case AnnotationSource::kUoeTurns: iv = read_turns_csv(f.annotation); break;
      case AnnotationSource::kIemocap: iv = read_iemocap_transcription(f.annotation, f.wearer); break;
      case AnnotationSource::kTrinity:
        iv = read_trinity_transcript(f.annotation);
        merge = config.word_merge_s;
        break;
      case AnnotationSource::kNone: break;
    }
    r.speaking = intervals_to_mask(iv, T, fps, 0, merge);
  }
  r.validate();
  return r;
}

std::vector<RecordingKey> Corpus::keys() const {
  std::vector<RecordingKey> k;
  for (const auto& r : recordings) k.push_back({r.subject, r.id, r.frames(), r.fps});
  return k;
}

Corpus load_corpus(Layout layout, const std::string& root, const LoadConfig& config,
                   const ScanOptions& options) {
  Corpus c;
  c.scan = scan_corpus(layout, root, options);
  std::unique_ptr<FeatureCache> cache;
  if (!config.cache_dir.empty() && config.compute_features)
    cache = std::make_unique<FeatureCache>(config.cache_dir);
  config.validate();  // a bad configuration is never a per-recording skip
  std::vector<RecordingFiles> loaded;
  for (const auto& f : c.scan.recordings) {
    try {
      c.recordings.push_back(load_recording(f, layout, config, cache.get()));
    } catch (const Error& e) {
      if (!options.skip_unreadable) throw;
      std::string file = f.audio;
      if (auto* io = dynamic_cast<const IoError*>(&e)) file = io->file();
      if (auto* pe = dynamic_cast<const ParseError*>(&e)) file = pe->file();
      c.scan.skipped.emplace_back(file, "recording " + f.subject + "/" + f.id + " not loaded: " + e.what());
      continue;
    }
    loaded.push_back(f);
    c.gaps += c.recordings.back().gaps;
  }
  if (c.recordings.empty())
    throw IoError(root, "no recording could be loaded (" + std::to_string(c.scan.skipped.size()) +
                            " skipped; the first: " + c.scan.skipped.front().second + ")");
  c.scan.recordings = std::move(loaded);
  c.scan.subjects.clear();
  for (const auto& r : c.scan.recordings)
    if (c.scan.subjects.empty() || c.scan.subjects.back() != r.subject) c.scan.subjects.push_back(r.subject);
  if (cache) {
    c.cache_hits = cache->hits();
    c.cache_misses = cache->misses();
  }
  return c;
}

}  // namespace motion::data
