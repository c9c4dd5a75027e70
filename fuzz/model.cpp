// libFuzzer harness: an exported model file's meta.json, through exporting::Model::load and a
// Streamer (docs/fuzzing.md; what one input must satisfy: tests/common/fuzz_targets_export.h).
#include "common/fuzz_targets_export.h"
#include "scratch.h"

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size) {
  motion::fuzz::model_meta(data, size, motion::fuzz::scratch_dir());
  return 0;
}
