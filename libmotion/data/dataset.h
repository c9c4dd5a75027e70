#pragma once
// torch::data datasets over aligned recordings (data/recording.h) and the segments of a split
// (data/splits.h). Windows and chunks are cut on the fly in get_batch; the recordings are held
// once, shared (std::shared_ptr), so copies of a dataset (the DataLoader makes them) are cheap
// and memory stays at one copy of the corpus whatever the window size.
//
//   auto recs = std::make_shared<const std::vector<Recording>>(load_corpus(...));
//   WindowDataset train(recs, split.train, {/*feature_window=*/WindowSpec::context(25)});
//   auto loader = torch::data::make_data_loader(train, SeededRandomSampler(train.size().value(), 7),
//                                               torch::data::DataLoaderOptions(512));
//   for (WindowBatch& b : *loader) { /* b.features [512, 51*F], b.motion [512, D] */ }
//
// The sampler's permutation depends only on (seed, epoch), so batches are identical run to run.
#include <torch/data.h>
#include <torch/types.h>

#include <cstdint>
#include <limits>
#include <memory>
#include <vector>

#include "libmotion/data/recording.h"
#include "libmotion/data/splits.h"
#include "libmotion/data/windows.h"

namespace motion::data {

using Recordings = std::shared_ptr<const std::vector<Recording>>;

// --- windows around frames (FNN regressors, autoencoders, motion blocks) -------------------

struct WindowDatasetOptions {
  WindowSpec feature_window = WindowSpec::context(25);  // ch. 3: ±25 -> 51 frames; ch. 5: ±3
  WindowSpec motion_window{0, 0};  // one frame (ch. 3); ±3 (ch. 5 stacks); block(30); block(50)
  EdgeRule edge = EdgeRule::kClamp;  // at segment edges, for both windows (windows.h)
  int64_t hop = 1;                   // anchor every hop frames (post-filter blocks: 25)
  bool speaking_only = false;  // training (thesis §3.4): only anchors where the target speaks
  // With speaking_only, the anchor and every frame within ±speaking_reach must speak (thesis
  // Fig. 3.2: t ± 20 of the ±25 context; windows.h speaking_contexts); 0: the anchor alone.
  int64_t speaking_reach = 20;
  bool valid_only = true;      // only anchors whose motion window has no masked (gap) frame
  bool with_features = true;   // false: motion only (post-filter training)
  // true: the feature windows are cut from the motion stream instead of the features
  // (autoencoders of motion, e.g. the post-filter's input = its target); with_features then
  // gives them, and feature_dim() is D.
  bool features_from_motion = false;
  bool flatten = true;         // windows as [B, size * dim] (else [B, size, dim])
};

struct WindowBatch {
  torch::Tensor features;       // [B, Wf * F] float32 (or [B, Wf, F]); undefined without features
  torch::Tensor motion;         // [B, Wm * D] float32 (or [B, Wm, D]); row-major over frames
  torch::Tensor motion_inside;  // [B, Wm] bool: the position holds a real frame of the segment
  torch::Tensor recording;      // [B] int64: index into the recordings
  torch::Tensor frame;          // [B] int64: the anchor frame t
};

class WindowDataset
    : public torch::data::datasets::BatchDataset<WindowDataset, WindowBatch> {
 public:
  WindowDataset(Recordings recordings, const std::vector<Segment>& segments,
                WindowDatasetOptions options = {});

  // Windows of the anchors at `indices` (each < size()), in that order.
  WindowBatch get_batch(torch::ArrayRef<size_t> indices) override;
  torch::optional<size_t> size() const override { return anchors_.size(); }

  // Anchor i: (recording, frame).
  std::pair<size_t, int64_t> anchor(size_t i) const;
  const WindowDatasetOptions& options() const { return options_; }
  const Recordings& recordings() const { return recordings_; }
  int64_t feature_dim() const;  // F
  int64_t motion_dim() const;   // D

 private:
  struct Anchor {
    uint32_t segment;
    int64_t frame;
  };
  Recordings recordings_;
  std::vector<Segment> segments_;
  WindowDatasetOptions options_;
  std::vector<Anchor> anchors_;
};

// --- sequence chunks (LSTM regressors) -----------------------------------------------------

// State handling (docs/corpora.md): each segment is cut into consecutive chunks of
// `chunk_length` frames. With a SeededRandomSampler chunks are independent sequences (zero
// initial state). With a CarriedStateSampler row b of consecutive batches holds consecutive
// chunks of the same segment, so the LSTM state of row b can be carried from one batch to the
// next and reset where `first` is true: the whole segment is then seen as one sequence.
// Every frame of a chunk is in the sequence (the recurrent state runs through listening
// frames too); loss_mask says which frames the loss may use (thesis ch. 3: speaking frames only).
struct SequenceDatasetOptions {
  int64_t chunk_length = 200;  // (ours) 2 s at 100 fps
  int64_t min_length = 1;      // drop a last chunk shorter than this
  bool speaking_only = false;  // loss_mask excludes frames where the target does not speak
  int64_t speaking_reach = 20;  // ... or where a frame within ±reach does not (Fig. 3.2)
  bool with_features = true;
  // Per-frame feature context (MR / MR2 take a ±25 stack at every step): frame t's features
  // are the window `feature_window` around t inside the segment, filled by `edge` (kClamp or
  // kZero; kDrop is rejected), flattened to Wf·F values.
  WindowSpec feature_window{0, 0};
  EdgeRule edge = EdgeRule::kClamp;
  bool drop_unused = false;  // leave out chunks whose loss_mask is all false (nothing to learn)
};

struct SequenceBatch {
  torch::Tensor features;   // [B, L, Wf * F] float32, zero beyond each row's length
  torch::Tensor motion;     // [B, L, D] float32, zero beyond each row's length
  torch::Tensor mask;       // [B, L] bool: position < length (real frame, not padding)
  torch::Tensor loss_mask;  // [B, L] bool: mask & valid & (speaking context, if speaking_only)
  torch::Tensor lengths;    // [B] int64 (0 for an empty row of a CarriedStateSampler)
  torch::Tensor first;      // [B] bool: the chunk starts its segment (reset carried state)
  torch::Tensor recording;  // [B] int64 (-1 for an empty row)
  torch::Tensor begin;      // [B] int64: first frame of the chunk in its recording
};

// Index meaning "no chunk" (an exhausted stream of CarriedStateSampler): an empty row.
constexpr size_t kNoChunk = std::numeric_limits<size_t>::max();

class SequenceDataset
    : public torch::data::datasets::BatchDataset<SequenceDataset, SequenceBatch> {
 public:
  SequenceDataset(Recordings recordings, const std::vector<Segment>& segments,
                  SequenceDatasetOptions options = {});
  // Chunks at `indices` (kNoChunk: empty row), padded to the longest: L = max length.
  SequenceBatch get_batch(torch::ArrayRef<size_t> indices) override;
  torch::optional<size_t> size() const override { return chunks_.size(); }

  struct ChunkRef {
    size_t segment;  // index into segments()
    Chunk chunk;
  };
  const std::vector<ChunkRef>& chunks() const { return chunks_; }
  const std::vector<Segment>& segments() const { return segments_; }
  const SequenceDatasetOptions& options() const { return options_; }
  const Recordings& recordings() const { return recordings_; }
  int64_t feature_dim() const;  // per frame: Wf * F
  int64_t motion_dim() const;   // D

 private:
  torch::Tensor loss_mask(const Segment& s, int64_t begin, int64_t n) const;  // [n] bool
  Recordings recordings_;
  std::vector<torch::Tensor> speaking_;  // per recording: speaking_contexts(speaking, reach)
  std::vector<Segment> segments_;
  SequenceDatasetOptions options_;
  std::vector<ChunkRef> chunks_;
};

// --- samplers ------------------------------------------------------------------------------

// A random permutation per epoch that depends only on (seed, epoch) (torch::randperm with its
// own CPU generator, not the global one). reset() — called by the DataLoader at the start of
// every pass — advances to the next epoch, except the first time after construction or
// set_epoch, so `for epoch: for batch: ...` sees epochs 0, 1, 2, ... The last batch may be
// short. save / load keep (seed, epoch, position) for resuming.
class SeededRandomSampler : public torch::data::samplers::Sampler<> {
 public:
  SeededRandomSampler(size_t size, uint64_t seed);
  void reset(torch::optional<size_t> new_size = torch::nullopt) override;
  torch::optional<std::vector<size_t>> next(size_t batch_size) override;
  void save(torch::serialize::OutputArchive& archive) const override;
  void load(torch::serialize::InputArchive& archive) override;
  void set_epoch(int64_t epoch);
  int64_t epoch() const { return epoch_; }

 private:
  void permute();
  size_t size_;
  uint64_t seed_;
  int64_t epoch_ = 0;
  bool fresh_ = true;
  size_t pos_ = 0;
  std::vector<int64_t> perm_;
};

// Carried-state batching for SequenceDataset: the segments (in an order shuffled by (seed,
// epoch)) are dealt to `streams` rows, each to the row with the fewest frames so far; batch k
// holds the k-th chunk of every row (kNoChunk once a row is exhausted). next(batch_size) needs
// batch_size == streams (ValueError-like ShapeError otherwise). Epochs advance as above.
class CarriedStateSampler : public torch::data::samplers::Sampler<> {
 public:
  CarriedStateSampler(const SequenceDataset& dataset, size_t streams, uint64_t seed);
  void reset(torch::optional<size_t> new_size = torch::nullopt) override;
  torch::optional<std::vector<size_t>> next(size_t batch_size) override;
  void save(torch::serialize::OutputArchive& archive) const override;
  void load(torch::serialize::InputArchive& archive) override;
  void set_epoch(int64_t epoch);
  size_t steps() const;  // batches per epoch (the longest row)

 private:
  void deal();
  std::vector<std::vector<size_t>> segment_chunks_;  // chunk indices per segment, in order
  std::vector<int64_t> segment_frames_;
  size_t streams_;
  uint64_t seed_;
  int64_t epoch_ = 0;
  bool fresh_ = true;
  size_t step_ = 0;
  std::vector<std::vector<size_t>> rows_;  // chunk indices per row
};

}  // namespace motion::data
