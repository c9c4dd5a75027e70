#include "libmotion/core/limits.h"

#include <charconv>
#include <cstdlib>
#include <cstring>
#include <mutex>

#include "libmotion/core/error.h"

namespace motion::core {
namespace {

void read_env(const char* name, int64_t& value) {
  const char* s = std::getenv(name);
  if (!s || !*s) return;
  int64_t v = 0;
  const char* end = s + std::strlen(s);
  auto res = std::from_chars(s, end, v);
  if (res.ec != std::errc() || res.ptr != end || v <= 0)
    throw UsageError(std::string(name) + ": expected a positive integer, got '" + s + "'");
  value = v;
}

InputLimits& limits_in_force() {
  static InputLimits limits;
  return limits;
}

std::once_flag env_once;

void apply_environment() {
  InputLimits& l = limits_in_force();
  read_env("MOTION_MAX_BVH_FRAMES", l.bvh_frames);
  read_env("MOTION_MAX_BVH_JOINTS", l.bvh_joints);
  read_env("MOTION_MAX_BVH_DEPTH", l.bvh_depth);
  read_env("MOTION_MAX_AUDIO_SAMPLES", l.audio_samples);
  read_env("MOTION_MAX_YAML_NODES", l.yaml_nodes);
  read_env("MOTION_MAX_LINE_BYTES", l.line_bytes);
  read_env("MOTION_MAX_NETWORK_PARAMETERS", l.network_parameters);
}

}  // namespace

const InputLimits& input_limits() {
  std::call_once(env_once, apply_environment);
  return limits_in_force();
}

void set_input_limits(const InputLimits& limits) {
  std::call_once(env_once, [] {});  // the environment no longer applies
  limits_in_force() = limits;
}

std::string limit_message(const std::string& what, int64_t got, int64_t limit, const char* env) {
  return what + " " + std::to_string(got) + " exceeds the limit of " + std::to_string(limit) +
         " (set " + env + " to allow more)";
}

}  // namespace motion::core
