#pragma once
// The random processes and the smoothing the synthetic corpora's motion generators share
// (head motion, data/synth/model.h; body motion, data/synth/body.h).
#include <cmath>
#include <cstdint>
#include <vector>

#include "libmotion/data/synth/rng.h"

namespace motion::data::synth {

// Zero-phase second-order low-pass: a one-pole filter at `cutoff_hz` run forward, then backward,
// over a signal of `fps` samples per second (in place).
inline void zero_phase_lowpass(std::vector<double>& x, double cutoff_hz, double fps) {
  if (x.empty()) return;
  const double a = 1.0 - std::exp(-2.0 * 3.14159265358979323846 * cutoff_hz / fps);
  double y = x.front();
  for (auto& v : x) v = y += a * (v - y);
  y = x.back();
  for (auto it = x.rbegin(); it != x.rend(); ++it) *it = y += a * (*it - y);
}

// Ornstein-Uhlenbeck process with stationary sd `sd` and time constant `tau_s`, T frames at
// `fps` (an AR(1) with rho = exp(-1 / (fps tau)); the first value drawn from the stationary law).
inline std::vector<double> ornstein_uhlenbeck(Rng& rng, int64_t T, double fps, double sd, double tau_s) {
  std::vector<double> x(static_cast<size_t>(T));
  const double rho = std::exp(-1.0 / (fps * tau_s));
  const double s = sd * std::sqrt(1.0 - rho * rho);
  double v = sd * rng.normal();
  for (int64_t t = 0; t < T; ++t) {
    x[static_cast<size_t>(t)] = v;
    v = rho * v + s * rng.normal();
  }
  return x;
}

}  // namespace motion::data::synth
