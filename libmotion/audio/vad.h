#pragma once
// Energy-based voice activity per frame, for corpora without turn annotations (the turn
// files of docs/synthetic_corpora.md are the alternative). Frame t (window centred on t / fps,
// framing.h) has level
//   L_t = 10 log10(mean square of the window + 1e-12)   dBFS (samples in [-1, 1])
// and is active when L_t >= threshold_db and, if relative_db > 0, L_t >= max_t L_t - relative_db.
// Then silences shorter than min_silence_ms between active frames are filled, and active runs
// shorter than min_speech_ms are dropped (in that order).
#include <torch/types.h>

#include <string>
#include <vector>

#include "libmotion/core/config.h"

namespace motion::audio {

struct VadConfig {
  double window_ms = 25;        // level window
  double threshold_db = -45;    // absolute threshold, dBFS
  double relative_db = 35;      // at most this far below the loudest frame; 0 disables
  double min_speech_ms = 100;   // shorter active runs are dropped
  double min_silence_ms = 200;  // shorter pauses inside speech are filled

  // Keys: window_ms, threshold_db, relative_db, min_speech_ms, min_silence_ms.
  static VadConfig from_config(const core::ConfigNode& node);
  void validate() const;
  std::string to_string() const;
};

// Per-frame level in dBFS: mono [n] -> [T] float32, T = frame_count(n, sample_rate, fps).
torch::Tensor frame_level_db(const torch::Tensor& mono, double sample_rate, double fps,
                             double window_ms = 25);

// mono [n] -> [T] bool (true = speech).
torch::Tensor voice_activity(const torch::Tensor& mono, double sample_rate, double fps,
                             const VadConfig& config = {});

struct Segment {
  double start = 0;  // seconds, = first active frame / fps
  double end = 0;    // seconds, = (last active frame + 1) / fps
};
// Runs of true in a [T] bool mask as time segments.
std::vector<Segment> activity_segments(const torch::Tensor& mask, double fps);

}  // namespace motion::audio
