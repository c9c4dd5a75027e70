#pragma once
// An encoder of motion chunks: L consecutive frames of D values each, flattened frame-major to
// L·D values, mapped to a code of C values. It is the learned feature space of the Fréchet
// Gesture Distance (eval/fgd.h; docs/metrics.md), which judges motion through any such encoder:
// nn::PostFilterAeImpl::chunk_encoder gives a chunk autoencoder's bottleneck,
// train::load_chunk_encoder that of a finished `motion train` run (models/fgd_ae.yaml).
#include <torch/types.h>

#include <cstdint>
#include <functional>
#include <string>

namespace motion::core {

struct ChunkEncoder {
  int64_t window = 0;  // L, frames per chunk
  int64_t dims = 0;    // D, values per frame
  int64_t codes = 0;   // C, values per code
  // [N, L·D] float64 chunks → [N, C] codes (float64), without gradient.
  std::function<torch::Tensor(const torch::Tensor&)> encode;
  std::string source;  // where it came from (a run folder), named in errors; may be empty
};

}  // namespace motion::core
