#include "libmotion/cpu/malloc_tuning.h"

#if defined(__has_feature)
#if __has_feature(address_sanitizer) && !defined(__SANITIZE_ADDRESS__)
#define __SANITIZE_ADDRESS__ 1
#endif
#if __has_feature(thread_sanitizer) && !defined(__SANITIZE_THREAD__)
#define __SANITIZE_THREAD__ 1
#endif
#endif

#include <cstdlib>
#include <cstring>
#include <mutex>

#if defined(__GLIBC__)
#include <malloc.h>
#endif

#include "libmotion/core/error.h"

namespace motion::cpu {

namespace {

std::mutex mutex;
bool called = false;
MallocTuning outcome{false, "not called"};

MallocTuning apply() {
  const char* mode = std::getenv("MOTION_MALLOC");
  if (mode != nullptr && std::strcmp(mode, "system") == 0) return {false, "MOTION_MALLOC=system"};
  if (mode != nullptr && *mode != '\0' && std::strcmp(mode, "tuned") != 0)
    throw ConfigError("<environment>", 0, "MOTION_MALLOC", std::string("expected 'tuned' or 'system', got '") + mode + "'");
  const char* tunables = std::getenv("GLIBC_TUNABLES");
  if (tunables != nullptr && std::strstr(tunables, "glibc.malloc.") != nullptr) return {false, "GLIBC_TUNABLES sets malloc"};
#if defined(__SANITIZE_ADDRESS__) || defined(__SANITIZE_THREAD__)
  // The sanitizers bring their own allocator, whose mallopt() does nothing.
  return {false, "sanitizer allocator"};
#elif defined(__GLIBC__)
  // 1 GB, not -1 (which turns trimming off): a process that once held gigabytes can give the
  // excess back.
  constexpr int kMmapThreshold = 32 << 20, kTrimThreshold = 1 << 30, kTopPad = 256 << 20;
  if (mallopt(M_MMAP_THRESHOLD, kMmapThreshold) != 1) return {false, "mallopt refused M_MMAP_THRESHOLD"};
  if (mallopt(M_TRIM_THRESHOLD, kTrimThreshold) != 1) return {false, "mallopt refused M_TRIM_THRESHOLD"};
  if (mallopt(M_TOP_PAD, kTopPad) != 1) return {false, "mallopt refused M_TOP_PAD"};
  return {true, "mmap_threshold=" + std::to_string(kMmapThreshold) + " trim_threshold=" + std::to_string(kTrimThreshold) +
                    " top_pad=" + std::to_string(kTopPad)};
#else
  return {false, "not glibc"};
#endif
}

}  // namespace

MallocTuning tune_malloc() {
  const std::lock_guard<std::mutex> lock(mutex);
  if (!called) {
    outcome = apply();
    called = true;
  }
  return outcome;
}

MallocTuning malloc_tuning() {
  const std::lock_guard<std::mutex> lock(mutex);
  return outcome;
}

}  // namespace motion::cpu
