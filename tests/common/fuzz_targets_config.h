#pragma once
// The config harness (fuzz/config.cpp, docs/fuzzing.md): one YAML document through every
// configuration struct's reader, shared with the default tests that replay its inputs
// (tests/fuzz/replay_test.cpp, inputs in tests/fixtures/fuzz/config/).
//
// The document is read once through core::ConfigNode; then every reader is given the root and
// each of the root's sections (a YAML file may hold one struct alone, or a recipe's whole
// configuration). For each reader:
//   - it refuses only with a ::motion::Error whose message names the file (input.yaml): an
//     error without the file leaves the user guessing which file and which key;
//   - what it accepts, the struct's own validate() accepts too (a reader that lets a value
//     through which fails later fails away from the file and the key);
//   - features it configures are computed from a short tone, a motion filter it builds runs on
//     a short clip, a network it builds has parameters.
// Anything else is a finding, as are crashes, leaks and sanitizer reports.
#include <torch/torch.h>

#include <cstdint>
#include <functional>
#include <string>
#include <vector>

#include "common/fuzz_targets.h"
#include "libmotion/audio/features.h"
#include "libmotion/audio/framing.h"
#include "libmotion/audio/mfcc.h"
#include "libmotion/audio/prosody.h"
#include "libmotion/audio/vad.h"
#include "libmotion/audio/wave.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"
#include "libmotion/core/threads.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/missing.h"
#include "libmotion/data/splits.h"
#include "libmotion/motion/smoothing.h"
#include "libmotion/nn/factory.h"
#include "libmotion/train/trainer.h"
#include "recipes/ch3_head_waveform/ch3.h"
#include "recipes/ch4_head_lstm/ch4.h"
#include "recipes/ch5_body_ddcccae/ch5.h"
#include "recipes/common/corpus.h"

namespace motion::fuzz {

namespace config_detail {

inline constexpr const char* kFile = "input.yaml";

// Runs one reader; a refusal must be a ::motion::Error naming the file.
inline void read_with(const char* reader, const std::function<void()>& read) {
  try {
    read();
  } catch (const ::motion::Error& e) {
    if (std::string(e.what()).find(kFile) == std::string::npos)
      throw Finding(std::string(reader) + " refused the input without naming the file: " + e.what());
  }
}

// What a reader accepted must pass its struct's validate().
template <class Config>
void check_valid(const char* reader, const Config& c) {
  try {
    c.validate();
  } catch (const ::motion::Error& e) {
    throw Finding(std::string(reader) + " accepted what validate() refuses: " + e.what());
  }
}

// The network limit in force for the harness: a definition may name a network of up to
// 200 M parameters per module (core/limits.h), which a fuzzer finds at once and which would
// take 800 MB per module to build. The readers' checks are the same at any limit.
struct SmallNetworks {
  ::motion::core::InputLimits saved = ::motion::core::input_limits();
  SmallNetworks() {
    auto l = saved;
    l.network_parameters = 1'000'000;
    ::motion::core::set_input_limits(l);
  }
  ~SmallNetworks() { ::motion::core::set_input_limits(saved); }
};

// Features as a configuration accepted asks for them, of 0.25 s of a 16 kHz tone: the
// extraction may refuse only with a ::motion::Error (of any wording: it does not read the
// file) and otherwise gives one row per frame of dims() columns (audio/features.h).
inline void features_of(const ::motion::audio::FeatureConfig& c) {
  const double rate = 16000;
  const torch::Tensor tone = torch::sin(torch::arange(4000, torch::kFloat) * (2 * M_PI * 220 / rate));
  torch::Tensor f;
  try {
    f = ::motion::audio::compute_features(c, tone, rate);
  } catch (const ::motion::Error&) {
    return;
  }
  const int64_t rows = ::motion::audio::frame_count(tone.size(0), rate, c.fps);
  if (f.dim() != 2 || f.size(0) != rows || f.size(1) != c.dims(rate))
    throw Finding("audio::compute_features gave " + c10::str(f.sizes()) + " for " + std::to_string(rows) +
                  " frames of " + std::to_string(c.dims(rate)) + " values (" + c.to_string() + ")");
}

inline void every_reader(const ::motion::core::ConfigNode& n, const std::string& scratch) {
  using namespace ::motion;
  read_with("audio::WaveConfig", [&] { check_valid("audio::WaveConfig", audio::WaveConfig::from_config(n)); });
  read_with("audio::MfccConfig", [&] { check_valid("audio::MfccConfig", audio::MfccConfig::from_config(n)); });
  read_with("audio::FbankConfig", [&] { check_valid("audio::FbankConfig", audio::FbankConfig::from_config(n)); });
  read_with("audio::ProsodyConfig",
            [&] { check_valid("audio::ProsodyConfig", audio::ProsodyConfig::from_config(n)); });
  read_with("audio::VadConfig", [&] { check_valid("audio::VadConfig", audio::VadConfig::from_config(n)); });
  read_with("audio::FeatureConfig", [&] {
    const auto c = audio::FeatureConfig::from_config(n);
    check_valid("audio::FeatureConfig", c);
    features_of(c);
  });
  read_with("data::GapConfig", [&] { check_valid("data::GapConfig", data::GapConfig::from_config(n)); });
  read_with("data::LoadConfig", [&] { check_valid("data::LoadConfig", data::LoadConfig::from_config(n)); });
  read_with("data::SplitConfig", [&] { data::SplitConfig::from_config(n); });
  read_with("core::ThreadConfig", [&] { check_valid("core::ThreadConfig", core::ThreadConfig::from_config(n)); });
  read_with("train::TrainerOptions",
            [&] { check_valid("train::TrainerOptions", train::TrainerOptions::from_config(n)); });
  read_with("motion::make_filter", [&] {
    auto f = motion::make_filter(n);
    const torch::Tensor clip = torch::linspace(0, 1, 48).reshape({16, 3});
    const torch::Tensor out = f->apply(clip);
    if (out.sizes() != clip.sizes()) throw Finding("motion::make_filter built a filter that changes a clip's shape");
  });
  read_with("nn::build_network", [&] {
    SmallNetworks small;
    const auto net = nn::build_network(n);
    if (!net || net->parameters().empty()) throw Finding("nn::build_network built a network without parameters");
  });
  read_with("recipes::CorpusSpec", [&] { recipes::CorpusSpec::from_config(n); });
  read_with("recipes::ch3::Config", [&] { recipes::ch3::Config::from_config(n); });
  read_with("recipes::ch4::Config", [&] { recipes::ch4::Config::from_config(n, scratch); });
  read_with("recipes::ch5::Context", [&] { recipes::ch5::Context::from_config(n, scratch); });
}

}  // namespace config_detail

inline void config(const uint8_t* data, size_t size, const std::string& scratch) {
  ::motion::core::ConfigNode root;
  try {
    root = ::motion::core::ConfigNode::load_string(std::string(reinterpret_cast<const char*>(data), size),
                                                   config_detail::kFile);
  } catch (const ::motion::Error&) {
    return;  // the yaml harness covers the document itself
  }
  config_detail::every_reader(root, scratch);
  if (!root.is_map()) return;
  int sections = 0;
  for (const auto& k : root.keys()) {
    if (++sections > 64) break;
    config_detail::every_reader(root.child(k), scratch);
  }
}

}  // namespace motion::fuzz
