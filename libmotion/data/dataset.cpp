#include "libmotion/data/dataset.h"

#include <ATen/CPUGeneratorImpl.h>
#include <torch/torch.h>

#include <algorithm>
#include <numeric>

#include "libmotion/core/error.h"

namespace motion::data {

namespace {

uint64_t splitmix64(uint64_t x) {
  x += 0x9E3779B97F4A7C15ull;
  x = (x ^ (x >> 30)) * 0xBF58476D1CE4E5B9ull;
  x = (x ^ (x >> 27)) * 0x94D049BB133111EBull;
  return x ^ (x >> 31);
}

// A permutation of 0..n-1 depending only on (seed, epoch).
std::vector<int64_t> seeded_permutation(size_t n, uint64_t seed, int64_t epoch) {
  auto gen = at::detail::createCPUGenerator(splitmix64(seed ^ splitmix64(static_cast<uint64_t>(epoch))));
  auto p = torch::randperm(static_cast<int64_t>(n), gen, torch::TensorOptions().dtype(torch::kInt64));
  return std::vector<int64_t>(p.data_ptr<int64_t>(), p.data_ptr<int64_t>() + n);
}

void check_segments(const Recordings& recs, const std::vector<Segment>& segments) {
  if (!recs) throw ShapeError("dataset: no recordings");
  for (const auto& r : *recs) r.validate();
  for (const auto& s : segments) {
    if (s.recording >= recs->size())
      throw ShapeError("dataset: segment names recording " + std::to_string(s.recording) +
                       " of " + std::to_string(recs->size()));
    const auto& r = (*recs)[s.recording];
    if (s.begin < 0 || s.end > r.frames() || s.begin > s.end)
      throw ShapeError("dataset: segment [" + std::to_string(s.begin) + ", " +
                       std::to_string(s.end) + ") is outside recording " + r.id + " (" +
                       std::to_string(r.frames()) + " frames)");
  }
}

torch::Tensor maybe_flatten(const torch::Tensor& w, bool flatten) {
  return flatten ? w.reshape({w.size(0), -1}) : w;
}

}  // namespace

// ---------------------------------------------------------------------------------------------

WindowDataset::WindowDataset(Recordings recordings, const std::vector<Segment>& segments,
                             WindowDatasetOptions options)
    : recordings_(std::move(recordings)), segments_(segments), options_(options) {
  check_segments(recordings_, segments_);
  options_.feature_window.validate("feature_window");
  options_.motion_window.validate("motion_window");
  if (options_.hop < 1) throw ShapeError("WindowDataset: hop must be >= 1");
  if (segments_.size() > std::numeric_limits<uint32_t>::max())
    throw ShapeError("WindowDataset: too many segments");
  const WindowSpec& mw = options_.motion_window;
  // Under kDrop, both windows must fit: anchors use the wider reach on each side.
  const WindowSpec reach{std::max(mw.before, options_.with_features ? options_.feature_window.before : 0),
                         std::max(mw.after, options_.with_features ? options_.feature_window.after : 0)};
  for (size_t si = 0; si < segments_.size(); ++si) {
    const Segment& s = segments_[si];
    if (s.frames() <= 0) continue;
    const Recording& r = (*recordings_)[s.recording];
    torch::Tensor keep = torch::ones({r.frames()}, torch::kBool);
    if (options_.speaking_only)
      keep = keep.logical_and(speaking_contexts(r.speaking, options_.speaking_reach));
    if (options_.valid_only) {
      // Anchor t is kept when no masked frame lies in its motion window ∩ the segment:
      // count invalid frames with a prefix sum over the segment.
      auto inv = r.valid.slice(0, s.begin, s.end).logical_not().to(torch::kInt64);
      auto cs = torch::cat({torch::zeros({1}, torch::kInt64), inv.cumsum(0)});  // [n + 1]
      const int64_t n = s.frames();
      auto t = torch::arange(n, torch::kInt64);
      auto lo = (t - mw.before).clamp(0, n), hi = (t + mw.after + 1).clamp(0, n);
      auto ok = (cs.index_select(0, hi) - cs.index_select(0, lo)).eq(0);
      keep.slice(0, s.begin, s.end).logical_and_(ok);
    }
    for (int64_t t : anchor_frames(s.begin, s.end, reach, options_.hop, options_.edge, keep))
      anchors_.push_back({static_cast<uint32_t>(si), t});
  }
}

std::pair<size_t, int64_t> WindowDataset::anchor(size_t i) const {
  if (i >= anchors_.size()) throw ShapeError("WindowDataset: index out of range");
  return {segments_[anchors_[i].segment].recording, anchors_[i].frame};
}

int64_t WindowDataset::feature_dim() const {
  if (recordings_->empty()) return 0;
  const auto& r = recordings_->front();
  return options_.features_from_motion ? r.motion.size(1) : r.features.size(1);
}
int64_t WindowDataset::motion_dim() const {
  return recordings_->empty() ? 0 : recordings_->front().motion.size(1);
}

WindowBatch WindowDataset::get_batch(torch::ArrayRef<size_t> indices) {
  const int64_t B = static_cast<int64_t>(indices.size());
  const WindowSpec& fw = options_.feature_window;
  const WindowSpec& mw = options_.motion_window;
  // Group the requested anchors by segment, gather each group with one index_select.
  std::vector<int64_t> order(static_cast<size_t>(B));
  std::iota(order.begin(), order.end(), 0);
  for (size_t i : indices)
    if (i >= anchors_.size())
      throw ShapeError("WindowDataset: index " + std::to_string(i) + " out of range (" +
                       std::to_string(anchors_.size()) + " anchors)");
  std::stable_sort(order.begin(), order.end(), [&](int64_t a, int64_t b) {
    return anchors_[indices[a]].segment < anchors_[indices[b]].segment;
  });
  WindowBatch out;
  const int64_t F = feature_dim(), D = motion_dim();
  if (options_.with_features) out.features = torch::empty({B, fw.size(), F}, torch::kFloat32);
  out.motion = torch::empty({B, mw.size(), D}, torch::kFloat32);
  out.motion_inside = torch::empty({B, mw.size()}, torch::kBool);
  out.recording = torch::empty({B}, torch::kInt64);
  out.frame = torch::empty({B}, torch::kInt64);
  auto rec_a = out.recording.accessor<int64_t, 1>();
  auto frame_a = out.frame.accessor<int64_t, 1>();
  size_t g = 0;
  while (g < order.size()) {
    const uint32_t seg = anchors_[indices[order[g]]].segment;
    size_t e = g;
    std::vector<int64_t> rows, frames;
    while (e < order.size() && anchors_[indices[order[e]]].segment == seg) {
      rows.push_back(order[e]);
      frames.push_back(anchors_[indices[order[e]]].frame);
      ++e;
    }
    const Segment& s = segments_[seg];
    const Recording& r = (*recordings_)[s.recording];
    auto rows_t = torch::tensor(rows, torch::kInt64);
    auto fr = torch::tensor(frames, torch::kInt64);
    if (options_.with_features)
      out.features.index_copy_(
          0, rows_t,
          gather_windows(options_.features_from_motion ? r.motion : r.features, fr, fw,
                         options_.edge, s.begin, s.end)
              .to(torch::kFloat32));
    out.motion.index_copy_(
        0, rows_t, gather_windows(r.motion, fr, mw, options_.edge, s.begin, s.end).to(torch::kFloat32));
    out.motion_inside.index_copy_(0, rows_t, window_inside(fr, mw, s.begin, s.end));
    for (size_t k = 0; k < rows.size(); ++k) {
      rec_a[rows[k]] = static_cast<int64_t>(s.recording);
      frame_a[rows[k]] = frames[k];
    }
    g = e;
  }
  if (options_.with_features) out.features = maybe_flatten(out.features, options_.flatten);
  out.motion = maybe_flatten(out.motion, options_.flatten);
  return out;
}

// ---------------------------------------------------------------------------------------------

SequenceDataset::SequenceDataset(Recordings recordings, const std::vector<Segment>& segments,
                                 SequenceDatasetOptions options)
    : recordings_(std::move(recordings)), segments_(segments), options_(options) {
  check_segments(recordings_, segments_);
  if (options_.chunk_length < 1) throw ShapeError("SequenceDataset: chunk_length must be >= 1");
  options_.feature_window.validate("feature_window");
  if (options_.edge == EdgeRule::kDrop)
    throw ShapeError("SequenceDataset: edge rule drop is not available for sequences (clamp or zero)");
  if (options_.speaking_only)
    for (const auto& r : *recordings_)
      speaking_.push_back(speaking_contexts(r.speaking, options_.speaking_reach));
  for (size_t si = 0; si < segments_.size(); ++si) {
    const Segment& s = segments_[si];
    for (const Chunk& c : sequence_chunks(s.begin, s.end, options_.chunk_length, options_.min_length)) {
      if (options_.drop_unused && !loss_mask(s, c.begin, c.end - c.begin).any().item<bool>())
        continue;
      chunks_.push_back({si, c});
    }
  }
}

torch::Tensor SequenceDataset::loss_mask(const Segment& s, int64_t begin, int64_t n) const {
  const Recording& r = (*recordings_)[s.recording];
  auto lm = r.valid.narrow(0, begin, n);
  if (options_.speaking_only) lm = lm.logical_and(speaking_[s.recording].narrow(0, begin, n));
  return lm;
}

int64_t SequenceDataset::feature_dim() const {
  return recordings_->empty() ? 0 : options_.feature_window.size() * recordings_->front().features.size(1);
}
int64_t SequenceDataset::motion_dim() const {
  return recordings_->empty() ? 0 : recordings_->front().motion.size(1);
}

SequenceBatch SequenceDataset::get_batch(torch::ArrayRef<size_t> indices) {
  const int64_t B = static_cast<int64_t>(indices.size());
  int64_t L = 0;
  for (size_t i : indices) {
    if (i == kNoChunk) continue;
    if (i >= chunks_.size())
      throw ShapeError("SequenceDataset: index " + std::to_string(i) + " out of range (" +
                       std::to_string(chunks_.size()) + " chunks)");
    L = std::max(L, chunks_[i].chunk.end - chunks_[i].chunk.begin);
  }
  const int64_t F = feature_dim();
  const int64_t D = motion_dim();
  const WindowSpec& fw = options_.feature_window;
  const bool context = fw.size() > 1;
  SequenceBatch b;
  if (options_.with_features) b.features = torch::zeros({B, L, F}, torch::kFloat32);
  b.motion = torch::zeros({B, L, D}, torch::kFloat32);
  b.mask = torch::zeros({B, L}, torch::kBool);
  b.loss_mask = torch::zeros({B, L}, torch::kBool);
  b.lengths = torch::zeros({B}, torch::kInt64);
  b.first = torch::ones({B}, torch::kBool);
  b.recording = torch::full({B}, -1, torch::kInt64);
  b.begin = torch::zeros({B}, torch::kInt64);
  for (int64_t k = 0; k < B; ++k) {
    const size_t i = indices[static_cast<size_t>(k)];
    if (i == kNoChunk) continue;
    const ChunkRef& c = chunks_[i];
    const Segment& s = segments_[c.segment];
    const Recording& r = (*recordings_)[s.recording];
    const int64_t n = c.chunk.end - c.chunk.begin;
    if (options_.with_features) {
      if (context) {
        auto frames = torch::arange(c.chunk.begin, c.chunk.end, torch::kInt64);
        b.features[k].narrow(0, 0, n).copy_(
            gather_windows(r.features, frames, fw, options_.edge, s.begin, s.end).reshape({n, F}));
      } else {
        b.features[k].narrow(0, 0, n).copy_(r.features.narrow(0, c.chunk.begin, n));
      }
    }
    b.motion[k].narrow(0, 0, n).copy_(r.motion.narrow(0, c.chunk.begin, n));
    b.mask[k].narrow(0, 0, n).fill_(true);
    b.loss_mask[k].narrow(0, 0, n).copy_(loss_mask(s, c.chunk.begin, n));
    b.lengths[k] = n;
    b.first[k] = c.chunk.first;
    b.recording[k] = static_cast<int64_t>(s.recording);
    b.begin[k] = c.chunk.begin;
  }
  return b;
}

// ---------------------------------------------------------------------------------------------

SeededRandomSampler::SeededRandomSampler(size_t size, uint64_t seed) : size_(size), seed_(seed) {
  permute();
}

void SeededRandomSampler::permute() {
  perm_ = seeded_permutation(size_, seed_, epoch_);
  pos_ = 0;
}

void SeededRandomSampler::reset(torch::optional<size_t> new_size) {
  if (new_size) size_ = *new_size;
  if (!fresh_) ++epoch_;
  fresh_ = false;
  permute();
}

void SeededRandomSampler::set_epoch(int64_t epoch) {
  epoch_ = epoch;
  fresh_ = true;
  permute();
}

torch::optional<std::vector<size_t>> SeededRandomSampler::next(size_t batch_size) {
  if (pos_ >= perm_.size() || batch_size == 0) return torch::nullopt;
  const size_t n = std::min(batch_size, perm_.size() - pos_);
  std::vector<size_t> out(perm_.begin() + static_cast<std::ptrdiff_t>(pos_),
                          perm_.begin() + static_cast<std::ptrdiff_t>(pos_ + n));
  pos_ += n;
  return out;
}

void SeededRandomSampler::save(torch::serialize::OutputArchive& a) const {
  a.write("size", torch::tensor(static_cast<int64_t>(size_)));
  a.write("seed", torch::tensor(static_cast<int64_t>(seed_)));
  a.write("epoch", torch::tensor(epoch_));
  a.write("pos", torch::tensor(static_cast<int64_t>(pos_)));
  a.write("fresh", torch::tensor(static_cast<int64_t>(fresh_)));
}

void SeededRandomSampler::load(torch::serialize::InputArchive& a) {
  torch::Tensor t;
  a.read("size", t);
  size_ = static_cast<size_t>(t.item<int64_t>());
  a.read("seed", t);
  seed_ = static_cast<uint64_t>(t.item<int64_t>());
  a.read("epoch", t);
  epoch_ = t.item<int64_t>();
  permute();
  a.read("pos", t);
  pos_ = static_cast<size_t>(t.item<int64_t>());
  a.read("fresh", t);
  fresh_ = t.item<int64_t>() != 0;
}

// ---------------------------------------------------------------------------------------------

CarriedStateSampler::CarriedStateSampler(const SequenceDataset& dataset, size_t streams,
                                         uint64_t seed)
    : streams_(streams), seed_(seed) {
  if (streams_ < 1) throw ShapeError("CarriedStateSampler: needs at least one stream");
  segment_chunks_.resize(dataset.segments().size());
  segment_frames_.assign(dataset.segments().size(), 0);
  const auto& chunks = dataset.chunks();
  for (size_t i = 0; i < chunks.size(); ++i) {
    segment_chunks_[chunks[i].segment].push_back(i);
    segment_frames_[chunks[i].segment] += chunks[i].chunk.end - chunks[i].chunk.begin;
  }
  deal();
}

void CarriedStateSampler::deal() {
  rows_.assign(streams_, {});
  std::vector<int64_t> load(streams_, 0);
  for (int64_t s : seeded_permutation(segment_chunks_.size(), seed_, epoch_)) {
    const auto& ch = segment_chunks_[static_cast<size_t>(s)];
    if (ch.empty()) continue;
    const size_t row = static_cast<size_t>(std::min_element(load.begin(), load.end()) - load.begin());
    rows_[row].insert(rows_[row].end(), ch.begin(), ch.end());
    load[row] += segment_frames_[static_cast<size_t>(s)];
  }
  step_ = 0;
}

size_t CarriedStateSampler::steps() const {
  size_t n = 0;
  for (const auto& r : rows_) n = std::max(n, r.size());
  return n;
}

void CarriedStateSampler::reset(torch::optional<size_t>) {
  if (!fresh_) ++epoch_;
  fresh_ = false;
  deal();
}

void CarriedStateSampler::set_epoch(int64_t epoch) {
  epoch_ = epoch;
  fresh_ = true;
  deal();
}

torch::optional<std::vector<size_t>> CarriedStateSampler::next(size_t batch_size) {
  if (batch_size != streams_)
    throw ShapeError("CarriedStateSampler: batch size " + std::to_string(batch_size) +
                     " differs from its " + std::to_string(streams_) + " streams");
  if (step_ >= steps()) return torch::nullopt;
  std::vector<size_t> out(streams_, kNoChunk);
  for (size_t b = 0; b < streams_; ++b)
    if (step_ < rows_[b].size()) out[b] = rows_[b][step_];
  ++step_;
  return out;
}

void CarriedStateSampler::save(torch::serialize::OutputArchive& a) const {
  a.write("seed", torch::tensor(static_cast<int64_t>(seed_)));
  a.write("epoch", torch::tensor(epoch_));
  a.write("step", torch::tensor(static_cast<int64_t>(step_)));
  a.write("fresh", torch::tensor(static_cast<int64_t>(fresh_)));
}

void CarriedStateSampler::load(torch::serialize::InputArchive& a) {
  torch::Tensor t;
  a.read("seed", t);
  seed_ = static_cast<uint64_t>(t.item<int64_t>());
  a.read("epoch", t);
  epoch_ = t.item<int64_t>();
  deal();
  a.read("step", t);
  step_ = static_cast<size_t>(t.item<int64_t>());
  a.read("fresh", t);
  fresh_ = t.item<int64_t>() != 0;
}

}  // namespace motion::data
