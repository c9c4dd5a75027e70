#pragma once
// Windows over frame sequences: context stacking (±N frames around a frame), motion blocks and
// LSTM sequence chunks. Windows are gathered on demand for the frames of a batch; nothing is
// ever stored stacked (a 51-frame context of a 30 000-frame recording is 51 x the features).
//
// Edge rule (docs/corpora.md). A window of frame t spans t - before .. t + after. Windows are
// cut inside a *segment* [begin, end) of one recording (a whole recording, or the part a split
// assigns to train / valid / test), so no window reads frames of another split. Positions
// outside the segment are filled by `EdgeRule`:
//   kClamp (default): the nearest frame inside the segment (the edge frame repeated);
//   kZero:  zeros (after normalisation zero is the mean frame);
//   kDrop:  such windows are not produced at all (anchor frames too close to an edge are
//           skipped by `anchor_frames`); gather_windows rejects them with a ShapeError.
// Chapter 3 uses a ±25 context (51 frames) on features, chapter 5 t±3 on waveform and motion.
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "libmotion/core/config.h"

namespace motion::data {

enum class EdgeRule { kClamp, kZero, kDrop };
std::string to_string(EdgeRule rule);            // "clamp", "zero", "drop"
EdgeRule edge_rule_from_string(const std::string& s);  // UsageError if unknown

// Frames t - before .. t + after around an anchor frame t (size() frames in all).
struct WindowSpec {
  int64_t before = 0;
  int64_t after = 0;
  int64_t size() const { return before + after + 1; }
  // A symmetric context of ±n frames (2n + 1 frames).
  static WindowSpec context(int64_t n) { return {n, n}; }
  // A block of `length` frames starting at the anchor (t .. t + length - 1).
  static WindowSpec block(int64_t length) { return {0, length - 1}; }
  void validate(const std::string& what = "window") const;  // ShapeError if negative
};

// Gathers windows of x ([T, F], any dtype) around `anchors` ([B] int64, absolute frame indices
// inside [begin, end)) -> [B, spec.size(), F]. end < 0 means T. Positions outside the segment
// follow `rule` (kDrop: ShapeError). One index_select; memory O(B * size * F).
torch::Tensor gather_windows(const torch::Tensor& x, const torch::Tensor& anchors,
                             const WindowSpec& spec, EdgeRule rule = EdgeRule::kClamp,
                             int64_t begin = 0, int64_t end = -1);

// Which window positions of gather_windows(...) hold real frames of the segment: [B, size] bool
// (all true under kClamp only for interior anchors; the repeated/zero positions are false).
torch::Tensor window_inside(const torch::Tensor& anchors, const WindowSpec& spec, int64_t begin,
                            int64_t end);

// Anchor frames t of segment [begin, end) taken every `hop` frames starting at begin. With kDrop
// only anchors whose window `spec` lies wholly inside the segment are kept (the first is then
// begin + spec.before). `keep` ([T] bool, optional): only anchors with keep[t] true.
std::vector<int64_t> anchor_frames(int64_t begin, int64_t end, const WindowSpec& spec, int64_t hop,
                                   EdgeRule rule, const torch::Tensor& keep = {});

// The speaking rule of thesis Fig. 3.2 on a [T] bool mask: frame t qualifies when every frame
// t − reach .. t + reach (those inside 0 .. T − 1) speaks. reach = 20 with the ±25 context of
// ch. 3 leaves only the 5 outermost frames on each side free to be listening; reach = 0 is the
// centre frame alone. [T] bool; ShapeError unless 1-D bool, UsageError for reach < 0.
torch::Tensor speaking_contexts(const torch::Tensor& speaking, int64_t reach);

// Start frames of blocks of `length` frames with shift `hop` covering [begin, end) (e.g. the
// post-filter's 50 / 25): begin, begin + hop, ... while start + length <= end; when the last
// full block does not reach `end` and `cover_end` is true, one more block ending exactly at
// `end` is added (so every frame is covered, as overlap-add needs). A segment shorter than one
// block yields no blocks.
std::vector<int64_t> block_starts(int64_t begin, int64_t end, int64_t length, int64_t hop,
                                  bool cover_end = true);

// A contiguous piece of a segment for sequence models.
struct Chunk {
  int64_t begin = 0;
  int64_t end = 0;     // exclusive; end - begin <= the chunk length
  bool first = false;  // the chunk starts its segment: a carried LSTM state must be reset
};

// Splits [begin, end) into consecutive chunks of `length` frames (the last may be shorter; a
// last piece shorter than `min_length` is dropped, min_length <= 1 keeps everything).
std::vector<Chunk> sequence_chunks(int64_t begin, int64_t end, int64_t length,
                                   int64_t min_length = 1);

}  // namespace motion::data
