#pragma once
// Audio onsets by spectral flux (Dixon 2006, "Onset detection revisited", DAFx; the audio side of
// the beat-alignment score of docs/metrics.md). For a mono signal x at `sample_rate` Hz:
//   frames n = 0, 1, …: samples [n·H, n·H + W) (W = window, H = hop; the signal is zero-padded
//   at the end so that every sample lies in a frame), Hann-windowed, magnitude spectrum
//   |X_n(k)|, k = 0..W/2 (rfft);
//   flux SF(n) = Σ_k max(0, |X_n(k)| − |X_{n−1}(k)|) for n ≥ 1 (SF(0) = 0);
//   SF is normalised to mean 0 and standard deviation 1 over the signal;
//   n is an onset when SF(n) is the maximum of SF over [n − w, n + w] (w = `peak_radius`), is
//   strictly above SF(n−1), and SF(n) ≥ mean(SF[n − m·w, n + w]) + δ (m = `mean_multiplier`,
//   δ = `threshold`) — Dixon's peak-picking conditions 1 and 2;
//   its time is the centre of frame n: (n·H + W/2) / sample_rate seconds.
// Constants marked (ours) in docs/metrics.md.
#include <torch/types.h>

#include <vector>

namespace motion::audio {

struct OnsetOptions {
  double window_ms = 46.4;      // W: 2048 samples at 44.1 kHz (ours)
  double hop_ms = 10;           // H (ours)
  int64_t peak_radius = 3;      // w, frames (Dixon 2006)
  int64_t mean_multiplier = 3;  // m (Dixon 2006)
  double threshold = 0.5;       // δ on the standardised flux (ours)
  void validate() const;        // UsageError naming the field
};

struct Onsets {
  std::vector<double> times;  // seconds, increasing
  torch::Tensor flux;         // [frames] float64, standardised spectral flux
  double frame_rate = 0;      // flux values per second (sample_rate / H)
};

// mono: [n] floating point (ShapeError otherwise or when empty); sample_rate > 0. A silent (or
// constant-spectrum) signal has no onsets.
Onsets spectral_flux_onsets(const torch::Tensor& mono, double sample_rate, const OnsetOptions& options = {});

}  // namespace motion::audio
