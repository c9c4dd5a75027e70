#pragma once
// MFCC and log mel filterbank features with the conventions of SPTK 3.9's `mfcc` command, so
// that the static part equals `sptk frame -l W -p P | sptk mfcc -l W -s kHz -m 12 -n 20 -E` on
// the same frames (docs/audio.md lists every convention; tests/fixtures/audio holds SPTK's output).
//
// Per frame x (W samples, multiplied by input_scale so that 16-bit audio has SPTK's integer
// range):
//   energy   E = log(max(sum_j x_j^2, energy_floor))        (SPTK: log sum x^2, -1e10 at 0)
//   pre-emphasis within the frame: y_0 = (1 - a) x_0, y_j = x_j - a x_{j-1}   (a = 0.97)
//   Hamming window 0.54 - 0.46 cos(2 pi j / (W - 1))
//   |FFT| of length L (zero-padded; default the smallest power of two > W), bins 1..L/2-1
//   triangular mel filters (mel = 1127.01048 ln(1 + f / 700)), centres i * M / (B + 1),
//   i = 1..B, M = mel(fs / 2), on the magnitude spectrum; log(max(., log_floor))
//   orthonormal DCT-II of the B log energies -> c_0..c_m; lifter c_k *= 1 + (L_c/2) sin(pi k/L_c)
//   static vector: c_1..c_m, then E (SPTK's -E order).
// MFCC-39 (thesis ch. 3) = 12 cepstra + energy, + delta, + delta-delta, at 4 kHz by default
// (a 25 ms window = 100 samples, SPTK `mfcc -l 100 -s 4`). Chapter 5's variant:
// MfccConfig::chapter5() (26 bands, 100 ms window; use fps = 20 for its 50 ms hop).
#include <torch/types.h>

#include <string>
#include <vector>

#include "libmotion/core/config.h"

namespace motion::audio {

// The spectral front end shared by MFCC and FBank.
struct SpectralConfig {
  // Hz the signal is resampled to (0 keeps the input rate). Thesis §3.4: "down-sampled to
  // 4 kHz prior to feature extraction", for every feature; 16000 is the usual ASR front end.
  double sample_rate = 4000;
  double window_ms = 25;       // analysis window; ch. 5 MFCC: 100 ms
  int64_t fft_length = 0;      // 0: smallest power of two > window samples (SPTK's default)
  double pre_emphasis = 0.97;  // SPTK -a
  bool hamming = true;         // SPTK -w 0 (true) / -w 1 (false)
  double log_floor = 1.0;      // SPTK -e: filterbank magnitudes floored here before log
  double input_scale = 32768;  // samples in [-1, 1] are multiplied by this first

  double rate(double input_rate) const { return sample_rate > 0 ? sample_rate : input_rate; }
  int64_t window_samples(double input_rate) const;
  int64_t fft_samples(double input_rate) const;
};

struct MfccConfig {
  SpectralConfig spectral;
  int64_t order = 12;         // cepstra c_1..c_order (SPTK -m)
  int64_t mel_bands = 20;     // SPTK -n (default 20); chapter 5: 26
  double lifter = 22;         // SPTK -c; 0 disables
  bool energy = true;         // append log energy E (SPTK -E)
  double energy_floor = 1.0;  // energy sum floored here before log (SPTK gives -1e10 at 0)
  bool deltas = true;         // append delta and delta-delta of the static vector
  int64_t delta_window = 2;   // regression half-width N of the deltas

  static MfccConfig chapter5();  // 26 bands, 100 ms window
  int64_t static_dims() const { return order + (energy ? 1 : 0); }
  int64_t dims() const { return static_dims() * (deltas ? 3 : 1); }
  std::vector<std::string> columns() const;  // c1..c12, energy, d_c1.., dd_c1..
  // Keys: sample_rate, window_ms, fft_length, pre_emphasis, hamming, log_floor, input_scale,
  // order, mel_bands, lifter, energy, energy_floor, deltas, delta_window.
  static MfccConfig from_config(const core::ConfigNode& node);
  void validate() const;
  std::string to_string() const;
};

struct FbankConfig {
  SpectralConfig spectral;
  int64_t bands = 40;  // number of mel bands

  int64_t dims() const { return bands; }
  std::vector<std::string> columns() const;  // fb1..fbB
  // Keys: the SpectralConfig keys and bands.
  static FbankConfig from_config(const core::ConfigNode& node);
  void validate() const;
  std::string to_string() const;
};

// SPTK's triangular mel filterbank: [bands, fft_length / 2 + 1] float64 weights over rfft bins
// (bins 0 and fft_length/2 have zero weight, as in SPTK).
torch::Tensor sptk_mel_filterbank(int64_t bands, int64_t fft_length, double sample_rate);

// Static MFCCs of ready frames (e.g. the very frames given to SPTK): frames [N, W] in [-1, 1]
// (before input_scale) at `sample_rate`; returns [N, static_dims()] float32.
torch::Tensor mfcc_from_frames(const torch::Tensor& frames, double sample_rate,
                               const MfccConfig& config = {});
// Log mel filterbank of ready frames: [N, W] -> [N, bands] float32 (natural log).
torch::Tensor fbank_from_frames(const torch::Tensor& frames, double sample_rate,
                                const FbankConfig& config = {});

// Regression deltas over time: x [T, D] -> [T, D],
//   d_t = sum_{k=1..N} k (x_{t+k} - x_{t-k}) / (2 sum_{k=1..N} k^2), edges replicated.
torch::Tensor deltas(const torch::Tensor& x, int64_t half_width = 2);

// mono [n] at sample_rate -> [T, dims()] float32, T = frame_count(n, sample_rate, fps), frame t
// centred on t / fps (framing.h).
torch::Tensor mfcc(const torch::Tensor& mono, double sample_rate, double fps,
                   const MfccConfig& config = {});
torch::Tensor log_fbank(const torch::Tensor& mono, double sample_rate, double fps,
                        const FbankConfig& config = {});

}  // namespace motion::audio
