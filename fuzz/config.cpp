// libFuzzer harness: YAML documents through every configuration struct's reader, the recipes'
// included (docs/fuzzing.md; what one input must satisfy: tests/common/fuzz_targets_config.h).
#include "common/fuzz_targets_config.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::config(data, size, motion::fuzz::scratch_dir());
  return 0;
}
