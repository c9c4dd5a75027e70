// libFuzzer harness: IEMOCAP head-motion text files (docs/fuzzing.md; what one input must satisfy:
// tests/common/fuzz_targets.h).
#include "common/fuzz_targets.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::iemocap(data, size, motion::fuzz::scratch_dir());
  return 0;
}
