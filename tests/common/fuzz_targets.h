#pragma once
// What each libFuzzer harness (fuzz/<name>.cpp, docs/fuzzing.md) does with one input, shared
// with the default tests that replay the harnesses' seeds and regression inputs
// (tests/fuzz/replay_test.cpp, inputs in tests/fixtures/fuzz/<name>/).
//
// A reader may reject an input only with a ::motion::Error (one message naming the file); any
// other exception escapes and is a finding, as are crashes, leaks and sanitizer reports. What
// a reader accepts must survive its writer: written back and read again, it is the same.
#include <torch/torch.h>

#include <cmath>
#include <cstdint>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <stdexcept>
#include <string>

#include "libmotion/audio/io.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/normalizer.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/annotations.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/motion/readers.h"

namespace motion::fuzz {

// An invariant the input broke (the harness aborts on it: a finding).
struct Finding : std::logic_error {
  using std::logic_error::logic_error;
};

inline void write_bytes(const std::string& path, const uint8_t* data, size_t size) {
  std::ofstream o(path, std::ios::binary | std::ios::trunc);
  o.write(reinterpret_cast<const char*>(data), static_cast<std::streamsize>(size));
  if (!o.flush()) throw std::runtime_error("cannot write the fuzz input to " + path);
}

inline bool same(const torch::Tensor& a, const torch::Tensor& b) {
  return a.sizes() == b.sizes() && a.scalar_type() == b.scalar_type() && a.equal(b);
}

// BVH text: parse; what parses is written (values at 17 digits, exact) and must parse to the
// same skeleton and motion. The frame time is written at 9 digits (format_bvh), so it must
// come back within 1e-8 relative.
inline void bvh(const uint8_t* data, size_t size, const std::string& scratch) {
  ::motion::motion::Bvh b;
  try {
    b = ::motion::motion::parse_bvh(std::string(reinterpret_cast<const char*>(data), size), "input.bvh");
  } catch (const ::motion::Error&) {
    return;
  }
  const std::string text = ::motion::motion::format_bvh(b, 17);
  const ::motion::motion::Bvh back = ::motion::motion::parse_bvh(text, "written.bvh");
  if (back.joints.size() != b.joints.size() || !same(back.motion, b.motion) ||
      !(std::abs(back.frame_time - b.frame_time) <= 1e-8 * b.frame_time))
    throw Finding("BVH changed in a write/read round trip");
  for (size_t j = 0; j < b.joints.size(); ++j)
    if (back.joints[j].name != b.joints[j].name || back.joints[j].parent != b.joints[j].parent ||
        back.joints[j].channels != b.joints[j].channels)
      throw Finding("BVH joint " + std::to_string(j) + " changed in a write/read round trip");
}

// CSV table, NaN allowed and not.
inline void csv(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string p = scratch + "/input.csv";
  write_bytes(p, data, size);
  for (bool nan : {false, true}) {
    ::motion::core::CsvReadOptions o;
    o.allow_nan = nan;
    try {
      ::motion::core::read_csv(p, o);
    } catch (const ::motion::Error&) {
    }
  }
}

// .npy array: read; what reads is written and must read back equal (NaN compared as bits).
inline void npy(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string p = scratch + "/input.npy";
  write_bytes(p, data, size);
  torch::Tensor t;
  try {
    t = ::motion::core::read_npy(p);
  } catch (const ::motion::Error&) {
    return;
  }
  const std::string q = scratch + "/written.npy";
  ::motion::core::write_npy(q, t);
  const torch::Tensor back = ::motion::core::read_npy(q);
  const bool equal = back.sizes() == t.sizes() && back.scalar_type() == t.scalar_type() &&
                     (t.numel() == 0 || std::memcmp(back.data_ptr(), t.contiguous().data_ptr(),
                                                    static_cast<size_t>(t.numel()) * t.element_size()) == 0);
  if (!equal) throw Finding(".npy array changed in a write/read round trip");
}

// YAML through ::motion::core::ConfigNode: load, then walk every node the way config readers do.
inline void yaml(const uint8_t* data, size_t size, const std::string&) {
  ::motion::core::ConfigNode root;
  try {
    root = ::motion::core::ConfigNode::load_string(std::string(reinterpret_cast<const char*>(data), size), "input.yaml");
  } catch (const ::motion::Error&) {
    return;
  }
  std::vector<::motion::core::ConfigNode> todo{root};
  for (size_t seen = 0; !todo.empty() && seen < 10000; ++seen) {
    const ::motion::core::ConfigNode n = todo.back();
    todo.pop_back();
    try {
      if (n.is_map()) {
        for (const auto& k : n.keys()) {
          todo.push_back(n.child(k));
          int i = 0;
          double d = 0;
          std::string s;
          std::vector<int> vi;
          bool b = false;
          for (auto f : {0, 1, 2, 3, 4}) {
            try {
              if (f == 0) n.get(k, i);
              if (f == 1) n.get(k, d);
              if (f == 2) n.get(k, s);
              if (f == 3) n.get(k, vi);
              if (f == 4) n.get(k, b);
            } catch (const ::motion::Error&) {
            }
          }
        }
        n.check_keys({"a", "b"});
      } else if (n.is_sequence()) {
        for (const auto& e : n.elements()) todo.push_back(e);
      }
    } catch (const ::motion::Error&) {
    }
  }
  const std::string dumped = root.dump();
  ::motion::core::ConfigNode::load_string(dumped, "dumped.yaml");  // what was dumped must load again
}

// Audio through libsndfile (any container it opens).
inline void audio(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string p = scratch + "/input.wav";
  write_bytes(p, data, size);
  try {
    const auto a = ::motion::audio::read_audio(p);
    if (a.samples.dim() != 2 || a.frames() <= 0 || a.channels() <= 0 || !(a.sample_rate > 0))
      throw Finding("read_audio returned an empty or shapeless recording");
  } catch (const ::motion::Error&) {
  }
}

// IEMOCAP head-motion text (Frame# Time pitch roll yaw tra_x tra_y tra_z).
inline void iemocap(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string p = scratch + "/input.txt";
  write_bytes(p, data, size);
  try {
    ::motion::motion::read_iemocap_head(p);
  } catch (const ::motion::Error&) {
  }
}

// UoE marker and head-rotation CSVs (the same bytes through both readers).
inline void uoe(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string p = scratch + "/input.csv";
  write_bytes(p, data, size);
  try {
    ::motion::motion::read_uoe_markers(p);
  } catch (const ::motion::Error&) {
  }
  try {
    ::motion::motion::read_uoe_head(p);
  } catch (const ::motion::Error&) {
  }
}

// Speech annotations (data/annotations.h): the input as a Trinity transcript (JSON), an IEMOCAP
// transcription (either actor wearing the markers) and a UoE turns CSV. What reads must be a
// list of intervals with finite times, 0 <= start <= end, and a speaker of 0 or 1.
inline void transcripts(const uint8_t* data, size_t size, const std::string& scratch) {
  auto check = [](const std::vector<::motion::data::Interval>& v, const char* what) {
    for (const auto& i : v)
      if (!std::isfinite(i.start) || !std::isfinite(i.end) || !(i.start >= 0) || !(i.end >= i.start) ||
          (i.speaker != 0 && i.speaker != 1))
        throw Finding(std::string(what) + ": an interval the reader should have rejected");
  };
  const std::string json = scratch + "/input.json", txt = scratch + "/input.txt", csv = scratch + "/input_turns.csv";
  write_bytes(json, data, size);
  write_bytes(txt, data, size);
  write_bytes(csv, data, size);
  try {
    check(::motion::data::read_trinity_transcript(json), "Trinity transcript");
  } catch (const ::motion::Error&) {
  }
  for (char wearer : {'F', 'M'}) try {
      check(::motion::data::read_iemocap_transcription(txt, wearer), "IEMOCAP transcription");
    } catch (const ::motion::Error&) {
    }
  try {
    check(::motion::data::read_turns_csv(csv), "turns CSV");
  } catch (const ::motion::Error&) {
  }
}

// A run folder's normaliser JSON (core/normalizer.h): what loads is saved and must load back
// with the same mean and standard deviation.
inline void normalizer(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string p = scratch + "/input.json";
  write_bytes(p, data, size);
  ::motion::core::Normalizer n;
  try {
    n = ::motion::core::Normalizer::load(p);
  } catch (const ::motion::Error&) {
    return;
  }
  const std::string back = scratch + "/written.json";
  n.save(back);
  const auto m = ::motion::core::Normalizer::load(back);
  if (!same(m.mean(), n.mean()) || !same(m.std(), n.std()))
    throw Finding("normaliser changed in a save/load round trip");
}

}  // namespace motion::fuzz
