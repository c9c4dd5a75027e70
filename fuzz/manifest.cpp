// libFuzzer harness: a run directory's manifest (export.yaml) through exporting::run_pipeline,
// the path of `motion export --run` (docs/fuzzing.md; what one input must satisfy:
// tests/common/fuzz_targets_export.h).
#include "common/fuzz_targets_export.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::run_manifest(data, size, motion::fuzz::scratch_dir());
  return 0;
}
