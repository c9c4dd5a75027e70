#pragma once
// Missing motion data (lost markers): a motion frame is missing when any of its values is NaN
// (the rigid-body fit returns NaN rotations for frames with too few markers). Gaps of at most
// `max_gap_frames` consecutive missing frames between two present frames are interpolated —
// rotation vectors as rotations (quaternion slerp between the rotations either side of the gap),
// other columns linearly. Longer gaps, and gaps touching the start or end of the recording
// (nothing to interpolate from on one side), are masked: their frames are set to zero and marked
// invalid, so training and evaluation skip them. Counts are reported (docs/corpora.md).
#include <torch/types.h>

#include <cstdint>
#include <string>

#include "libmotion/core/config.h"

namespace motion::data {

struct GapConfig {
  int64_t max_gap_frames = 10;  // (ours) 0.1 s at 100 fps; 0 masks every missing frame

  static GapConfig from_config(const core::ConfigNode& node);  // keys: max_gap_frames
  void validate() const;                                        // ConfigError if negative
  std::string to_string() const;
};

struct GapStats {
  int64_t frames = 0;          // frames looked at
  int64_t missing_frames = 0;  // frames with a NaN before filling
  int64_t gaps = 0;            // runs of consecutive missing frames
  int64_t filled_gaps = 0, filled_frames = 0;
  int64_t masked_gaps = 0, masked_frames = 0;
  // Frames of the recording before its first motion sample (a motion file starting more than
  // one of its frames after the audio, e.g. by IEMOCAP's Time column): zero and invalid.
  int64_t before_start_frames = 0;
  double missing_ratio() const { return frames ? double(missing_frames) / double(frames) : 0.0; }
  double masked_ratio() const { return frames ? double(masked_frames) / double(frames) : 0.0; }
  GapStats& operator+=(const GapStats& o);
};

// How the columns are interpolated inside a gap.
enum class GapInterpolation {
  kLinear,  // per column (positions, or anything not a rotation)
  kRotvec,  // every 3 consecutive columns are one rotation vector (rad): slerp
};

struct GapResult {
  torch::Tensor data;   // [T, D], same dtype as the input, no NaN left
  torch::Tensor valid;  // [T] bool, false on masked frames
  GapStats stats;
};

// data: [T, D] floating point (kRotvec needs D % 3 == 0). ShapeError on bad shapes.
GapResult fill_gaps(const torch::Tensor& data, GapInterpolation interpolation,
                    const GapConfig& config = {});

}  // namespace motion::data
