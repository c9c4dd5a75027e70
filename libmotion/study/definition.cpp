#include "libmotion/study/definition.h"

#include <algorithm>
#include <filesystem>
#include <random>
#include <set>

#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/hash.h"

namespace motion::study {
namespace fs = std::filesystem;
namespace {

bool valid_id(const std::string& s) {
  if (s.empty() || s.size() > 120) return false;
  for (char ch : s)
    if (!(std::isalnum(static_cast<unsigned char>(ch)) || ch == '_' || ch == '.' || ch == '-')) return false;
  return s != "." && s != "..";
}

[[noreturn]] void fail(const core::ConfigNode& node, const std::string& key, const std::string& message) {
  throw ConfigError(node.file(), node.line(), node.key_path(key), message);
}

std::string id_at(const core::ConfigNode& node, const std::string& key) {
  const auto v = node.required<std::string>(key);
  if (!valid_id(v)) fail(node, key, "'" + v + "' is not a name of letters, digits, '_', '.', '-'");
  return v;
}

std::vector<std::pair<std::string, std::string>> read_pairs(const core::ConfigNode& node) {
  std::vector<std::pair<std::string, std::string>> out;
  if (!node.has("pairs")) return out;
  const auto list = node.child("pairs");
  if (!list.is_sequence()) fail(node, "pairs", "expected a list of [condition, condition] pairs");
  for (const auto& e : list.elements()) {
    const auto v = e.as<std::vector<std::string>>();
    if (v.size() != 2 || v[0] == v[1])
      throw ConfigError(e.file(), e.line(), e.path(), "a pair is two different conditions");
    out.push_back({v[0], v[1]});
  }
  return out;
}

std::string existing(const core::ConfigNode& node, const std::string& key, const std::string& folder, bool check) {
  const auto rel = node.required<std::string>(key);
  const fs::path p = fs::path(rel).is_absolute() ? fs::path(rel) : fs::path(folder) / rel;
  std::error_code ec;
  if (check && !fs::is_regular_file(p, ec)) fail(node, key, "no such file: " + p.string());
  return fs::weakly_canonical(p).string();
}

}  // namespace

std::string duplicate_name(const std::string& condition) { return condition + "~duplicate"; }

Study load_study(const std::string& path, bool check_files) {
  const auto root = core::ConfigNode::load_file(path);
  root.check_keys({"study", "title", "seed", "fps", "consent", "instructions", "mushra", "ab", "clips"});
  Study s;
  s.file = path;
  s.folder = fs::absolute(path).parent_path().string();
  s.name = id_at(root, "study");
  s.title = s.name;
  root.get("title", s.title);
  int64_t seed = 1;
  root.get("seed", seed);
  s.seed = static_cast<uint64_t>(seed);
  root.get("fps", s.fps);
  if (s.fps < 0) fail(root, "fps", "must be >= 0");
  root.get("consent", s.consent);
  root.get("instructions", s.instructions);
  std::set<std::string> mushra_set;
  if (root.has("mushra")) {
    const auto m = root.child("mushra");
    m.check_keys({"question", "conditions", "duplicate", "max_difference", "max_failures", "pairs"});
    s.mushra.question = m.required<std::string>("question");
    s.mushra.conditions = m.required<std::vector<std::string>>("conditions");
    if (s.mushra.conditions.size() < 2) fail(m, "conditions", "a MUSHRA page needs at least 2 conditions");
    for (const auto& c : s.mushra.conditions) {
      if (!valid_id(c)) fail(m, "conditions", "'" + c + "' is not a name of letters, digits, '_', '.', '-'");
      if (!mushra_set.insert(c).second) fail(m, "conditions", "'" + c + "' is listed twice");
    }
    m.get("duplicate", s.mushra.duplicate);
    if (!s.mushra.duplicate.empty() && !mushra_set.count(s.mushra.duplicate))
      fail(m, "duplicate", "'" + s.mushra.duplicate + "' is not one of the conditions");
    m.get("max_difference", s.mushra.max_difference);
    m.get("max_failures", s.mushra.max_failures);
    if (s.mushra.max_difference < 0 || s.mushra.max_difference > 100) fail(m, "max_difference", "must be in [0, 100]");
    if (s.mushra.max_failures < 0) fail(m, "max_failures", "must be >= 0");
    s.mushra.pairs = read_pairs(m);
    for (const auto& [a, b] : s.mushra.pairs)
      if (!mushra_set.count(a) || !mushra_set.count(b))
        fail(m, "pairs", "[" + a + ", " + b + "] names a condition the MUSHRA test does not show");
  }
  if (root.has("ab")) {
    const auto a = root.child("ab");
    a.check_keys({"question", "no_preference", "pairs"});
    s.ab.question = a.required<std::string>("question");
    a.get("no_preference", s.ab.no_preference);
    s.ab.pairs = read_pairs(a);
    if (s.ab.pairs.empty()) fail(a, "pairs", "an A/B test needs at least one pair");
  }
  if (!s.mushra.enabled() && !s.ab.enabled()) fail(root, "mushra", "the study defines neither a mushra nor an ab test");
  std::set<std::string> needed = mushra_set;
  for (const auto& [a, b] : s.ab.pairs) needed.insert({a, b});
  const auto clips = root.child("clips");
  if (!clips.is_sequence() || clips.elements().empty()) fail(root, "clips", "expected a non-empty list of clips");
  std::set<std::string> ids;
  for (const auto& e : clips.elements()) {
    e.check_keys({"id", "subject", "audio", "reference", "motion"});
    Clip c;
    c.id = id_at(e, "id");
    if (!ids.insert(c.id).second) fail(e, "id", "clip '" + c.id + "' is defined twice");
    e.get("subject", c.subject);
    c.audio = existing(e, "audio", s.folder, check_files);
    if (e.has("reference")) c.reference = existing(e, "reference", s.folder, check_files);
    const auto m = e.child("motion");
    if (!m.is_map()) fail(e, "motion", "expected a map of condition: motion file");
    for (const auto& k : m.keys()) {
      if (!valid_id(k)) fail(m, k, "'" + k + "' is not a name of letters, digits, '_', '.', '-'");
      c.motion[k] = existing(m, k, s.folder, check_files);
    }
    for (const auto& n : needed)
      if (!c.motion.count(n)) fail(e, "motion", "clip '" + c.id + "' has no motion for condition '" + n + "'");
    s.clips.push_back(std::move(c));
  }
  return s;
}

std::vector<PagePlan> plan_pages(const Study& study, const std::string& token) {
  std::mt19937_64 rng(study.seed ^ std::stoull(core::hash_bytes(token).substr(0, 16), nullptr, 16));
  std::vector<PagePlan> pages;
  std::vector<size_t> order(study.clips.size());
  for (size_t i = 0; i < order.size(); ++i) order[i] = i;
  if (study.mushra.enabled()) {
    std::shuffle(order.begin(), order.end(), rng);
    for (size_t i : order) {
      PagePlan p;
      p.kind = PagePlan::Kind::kMushra;
      p.clip = study.clips[i].id;
      p.shown = study.mushra.conditions;
      if (!study.mushra.duplicate.empty()) p.shown.push_back(duplicate_name(study.mushra.duplicate));
      std::shuffle(p.shown.begin(), p.shown.end(), rng);
      pages.push_back(std::move(p));
    }
  }
  std::vector<PagePlan> ab;
  for (const auto& c : study.clips)
    for (const auto& pr : study.ab.pairs) {
      PagePlan p;
      p.kind = PagePlan::Kind::kAb;
      p.clip = c.id;
      p.pair = pr;
      p.shown = {pr.first, pr.second};
      ab.push_back(std::move(p));
    }
  std::shuffle(ab.begin(), ab.end(), rng);
  for (auto& p : ab) {
    if (std::uniform_int_distribution<int>(0, 1)(rng)) std::swap(p.shown[0], p.shown[1]);
    pages.push_back(std::move(p));
  }
  return pages;
}

std::vector<ClipWindow> draw_clips(const std::vector<int64_t>& segment_frames, int64_t count,
                                   int64_t min_frames, int64_t max_frames, uint64_t seed) {
  if (min_frames < 1 || max_frames < min_frames)
    throw ShapeError("draw_clips: need 1 <= min_frames <= max_frames, got " + std::to_string(min_frames) + ", " +
                     std::to_string(max_frames));
  std::vector<size_t> usable;
  for (size_t i = 0; i < segment_frames.size(); ++i)
    if (segment_frames[i] >= min_frames) usable.push_back(i);
  std::mt19937_64 rng(seed);
  std::vector<ClipWindow> out;
  for (int64_t k = 0; k < count; ++k) {
    bool placed = false;
    for (int attempt = 0; attempt < 1000 && !placed && !usable.empty(); ++attempt) {
      const size_t seg = usable[std::uniform_int_distribution<size_t>(0, usable.size() - 1)(rng)];
      const int64_t len = std::min(segment_frames[seg],
                                   std::uniform_int_distribution<int64_t>(min_frames, max_frames)(rng));
      const int64_t start = std::uniform_int_distribution<int64_t>(0, segment_frames[seg] - len)(rng);
      bool overlaps = false;
      for (const auto& w : out)
        overlaps = overlaps || (w.segment == static_cast<int64_t>(seg) && start < w.start + w.length &&
                                w.start < start + len);
      if (overlaps) continue;
      out.push_back({static_cast<int64_t>(seg), start, len});
      placed = true;
    }
    if (!placed)
      throw ShapeError("draw_clips: only " + std::to_string(out.size()) + " of " + std::to_string(count) +
                       " non-overlapping clips of " + std::to_string(min_frames) + "-" + std::to_string(max_frames) +
                       " frames fit in the segments");
  }
  std::sort(out.begin(), out.end(), [](const ClipWindow& a, const ClipWindow& b) {
    return a.segment != b.segment ? a.segment < b.segment : a.start < b.start;
  });
  return out;
}

}  // namespace motion::study
