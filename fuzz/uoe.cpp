// libFuzzer harness: UoE marker and head-rotation CSVs (docs/fuzzing.md; what one input must satisfy:
// tests/common/fuzz_targets.h).
#include "common/fuzz_targets.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::uoe(data, size, motion::fuzz::scratch_dir());
  return 0;
}
