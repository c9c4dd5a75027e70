#pragma once
// glibc malloc settings for LibTorch's tensors (docs/performance.md, "The rule for hand-written
// performance code"; libmotion/cpu/README.md).
//
// A training step allocates and frees the same large tensors every time (activations and
// gradients of 1-25 MB for the thesis networks). glibc serves requests above its mmap
// threshold (128 kB at start, raised by frees up to 32 MB) with fresh mmap()ed pages and trims
// the heap top above 128 kB, so every step page-faults its tensors in again and the kernel
// zeroes them: the FNN M step spent about a third of its time outside its matrix products that
// way. tune_malloc() keeps those blocks in the heap instead, with three mallopt() settings:
//   M_MMAP_THRESHOLD  32 MB (glibc's maximum): blocks up to 32 MB come from the heap;
//   M_TRIM_THRESHOLD  1 GB: the heap top is given back only when 1 GB of it is free;
//   M_TOP_PAD         256 MB: the heap grows in large steps (address space; pages not yet
//                     touched are not resident).
// The price: memory freed stays with the process (its resident size stays near its peak).
// Process-wide; call it once, early in main(), before the first large tensor.
#include <string>

namespace motion::cpu {

struct MallocTuning {
  bool applied = false;
  // What was set ("mmap_threshold=33554432 trim_threshold=1073741824 top_pad=268435456"), or
  // why nothing was: "MOTION_MALLOC=system", "GLIBC_TUNABLES sets malloc", "not glibc",
  // "sanitizer allocator" (an ASan / TSan build), "mallopt refused ...".
  std::string description;
};

// Applies the settings unless the environment says otherwise: MOTION_MALLOC=system turns them
// off (glibc's defaults, e.g. for an A/B), and a GLIBC_TUNABLES that names any glibc.malloc.*
// tunable is left in charge. MOTION_MALLOC with another value than "system" or "tuned" is a
// ConfigError naming the variable. The outcome is remembered: later calls return it unchanged.
MallocTuning tune_malloc();

// The outcome of the first tune_malloc() call; {false, "not called"} before it.
MallocTuning malloc_tuning();

}  // namespace motion::cpu
