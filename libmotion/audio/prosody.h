#pragma once
// Prosodic features (thesis ch. 3's "F0 + energy" baseline): per frame F0 by YIN
// (de Cheveigné & Kawahara 2002), a voicing probability and the log energy, each smoothed by a
// 10-frame moving average as in the thesis.
//
// YIN, per frame t (window of W samples starting at c_t - floor(W/2), framing.h):
//   d(tau)  = sum_{j<W} (x_j - x_{j+tau})^2          via FFT cross-correlation and energies
//   d'(tau) = d(tau) tau / sum_{k=1..tau} d(k)        (cumulative mean normalised difference)
//   tau*    = first lag in [fs/f0_max, fs/f0_min] with d' < threshold, followed down to its
//             local minimum, refined by parabolic interpolation; F0 = fs / tau*.
// Unvoiced handling: a frame is unvoiced when no lag dips below the threshold, or when its RMS
// level is below silence_db dBFS. Unvoiced frames get f0 = 0 and voicing = 0 when silent,
// else 1 - min d' clamped to [0, 1]; voiced frames get voicing = 1 - d'(tau*).
// Smoothing (smooth_frames = S > 1): a centred moving average over frames [t - S/2, t + S - S/2)
// (shortened at the edges); for f0 the average runs over the voiced frames of that window only,
// and a frame that is itself unvoiced keeps f0 = 0.
// Output columns: f0 (Hz, 0 where unvoiced), voicing (0..1), log_energy (natural log of the
// window's mean square, samples in [-1, 1], floored at 1e-10).
#include <torch/types.h>

#include <string>
#include <vector>

#include "libmotion/core/config.h"

namespace motion::audio {

struct ProsodyConfig {
  double sample_rate = 4000;   // Hz the signal is resampled to (thesis §3.4: 4 kHz); 0 keeps the input rate
  double window_ms = 30;       // YIN integration window W (>= one period of f0_min)
  double f0_min = 60;          // Hz, lowest F0 searched
  double f0_max = 500;         // Hz, highest F0 searched
  double threshold = 0.3;      // YIN absolute threshold on d' (0.3: ~91 % voicing agreement with RAPT on speech)
  double silence_db = -50;     // frames with RMS below this (dBFS) are unvoiced
  int64_t smooth_frames = 10;  // moving-average length in frames; 0 or 1 disables

  int64_t dims() const { return 3; }
  std::vector<std::string> columns() const { return {"f0", "voicing", "log_energy"}; }
  // Keys: sample_rate, window_ms, f0_min, f0_max, threshold, silence_db, smooth_frames.
  static ProsodyConfig from_config(const core::ConfigNode& node);
  void validate() const;
  std::string to_string() const;
};

// Unsmoothed YIN: mono [n] at sample_rate -> [T, 3] float32 (f0, voicing, log_energy),
// T = frame_count(n, sample_rate, fps).
torch::Tensor yin(const torch::Tensor& mono, double sample_rate, double fps,
                  const ProsodyConfig& config = {});

// yin() followed by the moving-average smoothing described above.
torch::Tensor prosody(const torch::Tensor& mono, double sample_rate, double fps,
                      const ProsodyConfig& config = {});

// The smoothing alone, on [T, 3] (f0, voicing, log_energy).
torch::Tensor smooth_prosody(const torch::Tensor& features, int64_t frames);

}  // namespace motion::audio
