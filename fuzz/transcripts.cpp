// libFuzzer harness: speech annotations: Trinity transcript JSON, IEMOCAP transcriptions, UoE turns CSV (docs/fuzzing.md; what one input must satisfy:
// tests/common/fuzz_targets.h).
#include "common/fuzz_targets.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::transcripts(data, size, motion::fuzz::scratch_dir());
  return 0;
}
