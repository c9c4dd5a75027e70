#include "libmotion/data/prepare.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <filesystem>

#include "libmotion/core/error.h"
#include "libmotion/data/splits.h"

namespace motion::data {
namespace fs = std::filesystem;

const std::vector<std::string>& split_parts() {
  static const std::vector<std::string> parts = {"train", "valid", "test"};
  return parts;
}

torch::Tensor PreparedData::to_full(const torch::Tensor& z) const {
  auto full = all_mean.unsqueeze(0).repeat({z.size(0), 1});
  full.index_copy_(1, kept, motion_norm.invert(z, torch::kFloat32).to(torch::kFloat64));
  return full.to(torch::kFloat32);
}

int64_t PreparedData::dims(const std::string& kind) const {
  return parts.at("train").at(kind).front().x.size(1);
}

std::map<std::string, Corpus> load_feature_kinds(Layout layout, const std::string& root,
                                                 LoadConfig load,
                                                 const std::vector<std::string>& kinds,
                                                 const ScanOptions& scan) {
  if (kinds.empty()) throw UsageError("load_feature_kinds: no feature kinds");
  // load_corpus computes one feature configuration per pass (its cache keys one configuration
  // per file), so the corpus is read once per kind; reruns hit the cache.
  std::map<std::string, Corpus> by_kind;
  for (const auto& kind : kinds) {
    load.features.kind = audio::parse_feature_kind(kind);
    auto& c = by_kind[kind] = load_corpus(layout, root, load, scan);
    spdlog::info("{} features: {} recordings (cache: {} hits, {} computed)", kind,
                 c.recordings.size(), c.cache_hits, c.cache_misses);
  }
  return by_kind;
}

namespace {

// kind -> its recordings (every kind holds the same recordings in the same order).
using KindRecordings = std::map<std::string, const std::vector<Recording>*>;

KindRecordings recordings_of(const std::map<std::string, Corpus>& by_kind) {
  KindRecordings out;
  for (const auto& [kind, c] : by_kind) out[kind] = &c.recordings;
  return out;
}

// Appends segment `seg` of every kind's recording to d.parts[part].
void add_segment(PreparedData& d, const KindRecordings& by_kind,
                 const std::vector<std::string>& kinds, const std::string& part,
                 const Segment& seg, bool part_in_id) {
  const auto& base = by_kind.at(kinds.front())->at(seg.recording);
  for (const auto& kind : kinds) {
    const auto& r = by_kind.at(kind)->at(seg.recording);
    if (r.id != base.id || r.frames() != base.frames())
      throw ShapeError("recording " + base.id + ": feature kinds " + kinds.front() + " and " + kind +
                       " disagree on frames (" + std::to_string(base.frames()) + " vs " +
                       std::to_string(r.frames()) + ")");
    Sequence q;
    q.subject = r.subject;
    q.id = part_in_id ? r.id + "_" + part + std::to_string(seg.begin) : r.id;
    q.begin = seg.begin;
    q.fps = r.fps;
    q.x = r.features.slice(0, seg.begin, seg.end);
    q.y = r.motion.slice(0, seg.begin, seg.end);
    q.speaking = r.speaking.slice(0, seg.begin, seg.end);
    q.valid = r.valid.slice(0, seg.begin, seg.end);
    d.parts[part][kind].push_back(q);
  }
  if (part == "test") d.test_ids.push_back(base.id);
}

}  // namespace

void standardise(PreparedData& d, const std::string& ref_kind, const PrepareOptions& options) {
  auto& train = d.parts.at("train");
  if (options.normalize_features)
    for (const auto& [kind, seqs] : train) {
      // Kinds without feature columns (motion-only data) have nothing to standardise.
      if (seqs.empty() || !seqs.front().x.defined() || seqs.front().x.size(1) == 0) continue;
      std::vector<torch::Tensor> xs;
      for (const auto& q : seqs) xs.push_back(q.x);
      d.feature_norm[kind] = core::Normalizer::fit(xs);
    }
  const auto& ref = train.at(ref_kind);
  {
    std::vector<torch::Tensor> rows;
    for (const auto& q : ref) rows.push_back(q.y.index({q.valid}).to(torch::kFloat64));
    const auto all = torch::cat(rows, 0);
    d.all_mean = all.mean(0);
    const auto std = all.std(0, /*unbiased=*/false);
    std::vector<int64_t> keep;
    // The normalisers' floor: a column below it is constant. The motion normaliser below is
    // fitted on the same frames of the kept columns, so its floor never applies.
    for (int64_t k = 0; k < std.size(0); ++k)
      if (!options.drop_constant_motion || std[k].item<double>() >= core::Normalizer::kMinStd)
        keep.push_back(k);
      else
        spdlog::info("motion column {} is constant in the training frames: not modelled",
                     k < static_cast<int64_t>(d.all_channels.size()) ? d.all_channels[k] : std::to_string(k));
    if (keep.empty()) throw ShapeError(d.name + ": the training motion is constant");
    d.kept = torch::tensor(keep, torch::kLong);
    d.channels.clear();
    for (auto k : keep)
      d.channels.push_back(k < static_cast<int64_t>(d.all_channels.size()) ? d.all_channels[k] : std::to_string(k));
    const bool dropped = static_cast<int64_t>(keep.size()) != std.size(0);
    for (auto& [part, kinds] : d.parts)
      for (auto& [kind, seqs] : kinds)
        for (auto& q : seqs) {
          if (kind == ref_kind) d.full_motion[part].push_back(q.y);
          if (dropped) q.y = q.y.index_select(1, d.kept);
        }
  }
  if (options.normalize_motion) {
    std::vector<torch::Tensor> ys, vs;
    for (const auto& q : ref) {
      ys.push_back(q.y);
      vs.push_back(q.valid);
    }
    d.motion_norm = core::Normalizer::fit(ys, vs);
  }
  for (auto& [part, kinds] : d.parts)
    for (auto& [kind, seqs] : kinds) {
      const auto norm = d.feature_norm.find(kind);
      for (auto& q : seqs) {
        if (norm != d.feature_norm.end()) q.x = norm->second.apply(q.x, torch::kFloat32);
        if (d.motion_norm.fitted()) q.y = d.motion_norm.apply(q.y, torch::kFloat32);
      }
    }
}

PreparedData prepare_recordings(const std::vector<Recording>& recordings, const Split& split,
                                const PrepareOptions& options, const std::string& name) {
  if (options.kinds.size() != 1)
    throw UsageError("prepare_recordings: one feature kind, got " +
                     std::to_string(options.kinds.size()));
  PreparedData d;
  d.name = name;
  const KindRecordings by_kind = {{options.kinds.front(), &recordings}};
  for (const auto& part : options.parts)
    for (const auto& seg : split.part(split_part_from_string(part))) {
      if (seg.recording >= recordings.size())
        throw UsageError("prepare_recordings: the split names recording " +
                         std::to_string(seg.recording) + " of " +
                         std::to_string(recordings.size()));
      if (d.all_channels.empty()) d.all_channels = recordings[seg.recording].motion_channels;
      add_segment(d, by_kind, options.kinds, part, seg, options.part_in_id);
    }
  if (d.parts["train"][options.kinds.front()].empty())
    throw UsageError("prepare_recordings: the split leaves no training segment");
  standardise(d, options.kinds.front(), options);
  return d;
}

std::vector<PreparedData> prepare_head_corpus(Layout layout, const std::string& root,
                                              const core::ConfigNode& split, double fps,
                                              const std::string& cache_dir,
                                              const PrepareOptions& options) {
  LoadConfig lc;
  lc.fps = fps;
  lc.features.fps = fps;
  lc.cache_dir = cache_dir;
  auto by_kind = load_feature_kinds(layout, root, lc, options.kinds);
  const auto& ref = by_kind.at(options.kinds.front());
  auto splits = make_split(ref.keys(), SplitConfig::from_config(split));
  // One reference per recording, from the first kind's copy of the motion (every kind holds
  // the same), applied to every kind.
  const auto refs = head_references(ref.recordings, options.head_reference, splits.part(SplitPart::kTrain));
  for (auto& [kind, c] : by_kind)
    for (size_t i = 0; i < c.recordings.size(); ++i)
      c.recordings[i].motion = relative_to(c.recordings[i].motion, refs[i]);
  const auto kind_recordings = recordings_of(by_kind);
  std::map<std::string, PreparedData> subjects;
  for (const auto& part : options.parts)
    for (const auto& seg : splits.part(split_part_from_string(part))) {
      const auto& base = ref.recordings.at(seg.recording);
      PreparedData& s = subjects[base.subject];
      s.name = base.subject;
      if (s.all_channels.empty()) s.all_channels = base.motion_channels;
      add_segment(s, kind_recordings, options.kinds, part, seg, options.part_in_id);
    }
  std::vector<PreparedData> out;
  for (auto& [name, s] : subjects) {
    if (s.parts["train"][options.kinds.front()].empty() || s.parts["test"][options.kinds.front()].empty())
      throw ConfigError(split.file(), split.line(), split.path().empty() ? "split" : split.path(),
                        "subject " + name + " has no training or no test recordings");
    standardise(s, options.kinds.front(), options);
    out.push_back(std::move(s));
  }
  return out;
}

BodyCorpus prepare_body_corpus(const std::string& root, const LoadConfig& load,
                               const core::ConfigNode& split_node,
                               const std::vector<std::string>& kinds) {
  BodyCorpus d;
  d.name = root;
  d.representation = load.body_representation;
  ScanOptions so;
  so.skip_incomplete = true;  // GENEA's test takes have audio only: synthesised, not scored
  const auto by_kind = load_feature_kinds(Layout::kTrinity, root, load, kinds, so);
  const auto& ref = by_kind.at(kinds.front());
  if (ref.recordings.empty()) throw IoError(root, "no take with both audio and motion");
  auto split = make_split(ref.keys(), SplitConfig::from_config(split_node));
  for (const std::string part : {"train", "valid"})
    for (const auto& seg : split.part(split_part_from_string(part)))
      add_segment(d, recordings_of(by_kind), kinds, part, seg, /*part_in_id=*/true);
  if (d.parts["train"][kinds.front()].empty() || d.parts["valid"][kinds.front()].empty())
    throw ConfigError(split_node.file(), split_node.line(), split_node.path(),
                      "the split leaves no training or no validation frames");
  d.all_channels = ref.recordings.front().motion_channels;
  d.skeleton_bvh = ref.scan.recordings.at(split.train.front().recording).motion;
  for (const auto& seg : split.test) d.held_out_audio.push_back(ref.scan.recordings.at(seg.recording).audio);
  // Audio-only takes (the scan skipped them for their missing motion file).
  const auto scan = scan_corpus(Layout::kTrinity, root, so);
  for (const auto& [file, reason] : scan.skipped) {
    const auto audio = fs::path(root) / "Audio" / (fs::path(file).stem().string() + ".wav");
    if (fs::exists(audio)) d.held_out_audio.push_back(audio.string());
  }
  PrepareOptions body;
  body.drop_constant_motion = true;
  standardise(d, kinds.front(), body);
  return d;
}

torch::Tensor concat_x(const std::vector<Sequence>& seqs) {
  std::vector<torch::Tensor> v;
  for (const auto& s : seqs) v.push_back(s.x);
  return torch::cat(v, 0);
}

torch::Tensor concat_y(const std::vector<Sequence>& seqs) {
  std::vector<torch::Tensor> v;
  for (const auto& s : seqs) v.push_back(s.y);
  return torch::cat(v, 0);
}

}  // namespace motion::data
