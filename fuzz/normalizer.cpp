// libFuzzer harness: a run folder's normaliser JSON (docs/fuzzing.md; what one input must satisfy:
// tests/common/fuzz_targets.h).
#include "common/fuzz_targets.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::normalizer(data, size, motion::fuzz::scratch_dir());
  return 0;
}
