// libFuzzer harness: a `motion serve` connection's messages through serve::Session, and the
// client's frame parser (docs/fuzzing.md; what one input must satisfy:
// tests/common/fuzz_targets_export.h).
#include "common/fuzz_targets_export.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::serve_session(data, size, motion::fuzz::scratch_dir());
  return 0;
}
