#pragma once
// Raw waveform vectors (thesis ch. 3 and 5): the signal resampled to 4 kHz and cut
// into one window per motion frame by the frame-count rule of framing.h.
//   chapter 3: 25 ms at 4 kHz = 100 samples per frame, 100 fps  -> [T, 100]
//   chapter 5: 125 ms at 4 kHz = 500 samples per frame, 20 fps  -> [T, 500]
#include <torch/types.h>

#include <string>

#include "libmotion/core/config.h"

namespace motion::audio {

struct WaveConfig {
  double sample_rate = 4000;  // Hz the signal is resampled to (libsoxr HQ); 0 keeps the input rate
  double window_ms = 25;      // window length; ch. 3: 25 ms (100 samples), ch. 5: 125 ms (500)

  // Window length in samples at `input_rate` (used when sample_rate == 0).
  int64_t window_samples(double input_rate = 0) const;
  static WaveConfig from_config(const core::ConfigNode& node);  // keys: sample_rate, window_ms
  void validate() const;                                         // ConfigError on bad values
  std::string to_string() const;
};

// mono: [n] samples in [-1, 1] at sample_rate Hz. Returns [T, W] float32 with
// T = frame_count(n, sample_rate, fps) and W = config.window_samples(sample_rate); row t holds
// the resampled samples of the window centred on t / fps (zeros beyond the signal).
torch::Tensor wave_features(const torch::Tensor& mono, double sample_rate, double fps,
                            const WaveConfig& config = {});

}  // namespace motion::audio
