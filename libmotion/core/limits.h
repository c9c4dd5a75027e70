#pragma once
// Upper bounds on what an input file may declare, checked before anything is allocated for it
// (docs/limits.md). A header claiming 10^9 BVH frames, 10^12 audio samples or a YAML alias
// bomb gets one error naming the file and the limit, instead of exhausting memory.
//
// Each limit can be raised for a run through its environment variable (read once, at the
// first use), or by a program through set_input_limits() before it reads any file.
#include <cstdint>
#include <string>

namespace motion::core {

struct InputLimits {
  int64_t bvh_frames = 10'000'000;      // MOTION_MAX_BVH_FRAMES: 23 h at 120 fps
  int64_t bvh_joints = 10'000;          // MOTION_MAX_BVH_JOINTS: mocap skeletons have < 200
  int64_t bvh_depth = 256;              // MOTION_MAX_BVH_DEPTH: nesting of JOINT blocks
  int64_t audio_samples = 2'000'000'000;  // MOTION_MAX_AUDIO_SAMPLES: frames x channels (8 GB as float)
  int64_t yaml_nodes = 100'000;         // MOTION_MAX_YAML_NODES: nodes with aliases expanded
  int64_t line_bytes = 16 << 20;        // MOTION_MAX_LINE_BYTES: one CSV line
  int64_t network_parameters = 200'000'000;  // MOTION_MAX_NETWORK_PARAMETERS: per module (800 MB as float)
};

// The limits in force: the defaults above, overridden by the environment variables named
// there (UsageError if one is not a positive integer).
const InputLimits& input_limits();
// Replaces the limits in force (not thread-safe: call before reading files).
void set_input_limits(const InputLimits& limits);

// "<what> <got> exceeds the limit of <limit> (set <env> to allow more)": the text of every
// limit error, so that each one names the limit and how to raise it.
std::string limit_message(const std::string& what, int64_t got, int64_t limit, const char* env);

}  // namespace motion::core
