// libFuzzer harness: pipeline files (`motion export --pipeline`) through
// exporting::read_pipeline_file over a folder of small NPY tensors (docs/fuzzing.md; what one
// input must satisfy: tests/common/fuzz_targets_export.h).
#include "common/fuzz_targets_export.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::pipeline_file(data, size, motion::fuzz::scratch_dir());
  return 0;
}
