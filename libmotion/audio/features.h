#pragma once
// One entry point for every audio feature kind the thesis compares (ch. 3 and 5):
//   wave    raw waveform vectors at 4 kHz (wave.h)           [T, window samples]
//   mfcc    MFCC-39 with SPTK's conventions (mfcc.h)          [T, 39]
//   fbank   log mel filterbank (mfcc.h)                       [T, bands]
//   prosody F0 (YIN), voicing probability, log energy (prosody.h) [T, 3]
// Every kind returns T = frame_count(n, sample_rate, fps) rows, row t centred on time t / fps
// (framing.h, docs/audio.md), so features of any kind line up with motion at fps.
#include <torch/types.h>

#include <string>
#include <vector>

#include "libmotion/audio/mfcc.h"
#include "libmotion/audio/prosody.h"
#include "libmotion/audio/wave.h"
#include "libmotion/core/config.h"

namespace motion::audio {

enum class FeatureKind { kWave, kMfcc, kFbank, kProsody };

// "wave", "mfcc", "fbank", "prosody"; parse throws UsageError listing the valid names.
std::string to_string(FeatureKind kind);
FeatureKind parse_feature_kind(const std::string& name);

struct FeatureConfig {
  FeatureKind kind = FeatureKind::kWave;
  double fps = 100;  // frames per second = the motion frame rate (ch. 3: 100, ch. 5: 20)
  WaveConfig wave;
  MfccConfig mfcc;
  FbankConfig fbank;
  ProsodyConfig prosody;

  int64_t dims(double input_rate = 0) const;  // feature dimension D of `kind`
  std::vector<std::string> columns(double input_rate = 0) const;  // D column names
  // Keys: kind, fps, wave, mfcc, fbank, prosody (each a map of that kind's keys).
  static FeatureConfig from_config(const core::ConfigNode& node);
  void validate() const;
  std::string to_string() const;
};

// mono: [n] samples in [-1, 1] at sample_rate Hz -> [T, D] float32.
torch::Tensor compute_features(const FeatureConfig& config, const torch::Tensor& mono,
                               double sample_rate);
// The same with every setting at its default for `kind`.
torch::Tensor compute_features(FeatureKind kind, const torch::Tensor& mono, double sample_rate,
                               double fps);

}  // namespace motion::audio
