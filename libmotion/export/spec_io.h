#pragma once
// Reading a pipeline from a YAML description with its tensors in NumPy files (docs/export.md,
// "Pipeline files"), so that any trained weights (from libmotion or elsewhere) can be packaged:
//
//   sample_rate: 4000
//   fps: 100
//   channels: [rx, ry, rz]                       # optional: the export names them c0, c1, ...
//   representation: rotvec
//   info: {...}                                   # optional, copied into meta.json
//   stages:
//     - {kind: framing, window: 100}              # hop = sample_rate / fps
//     - {kind: normalize, mean: in_mean.npy, std: in_std.npy, name: input}
//     - kind: network
//       name: encoder
//       layers:
//         - {type: dense, weight: w0.npy, bias: b0.npy, activation: tanh}
//         - {type: lstm, w_ih: a.npy, w_hh: b.npy, b_ih: c.npy, b_hh: d.npy}
//     - {kind: context, left: 25, right: 25, pad: edge}      # pad: edge | zero
//     - {kind: window_filter, window: 50, hop: 25, weights: sine2, layers: [...]}
//                                                 # weights: uniform | sine2 | file.npy
//     - {kind: denormalize, mean: out_mean.npy, std: out_std.npy}
//
// NPY paths are relative to the YAML file's folder. Unknown keys, missing files and wrong
// shapes are errors naming the file and key.
#include <string>

#include <torch/types.h>

#include "libmotion/export/pipeline.h"

namespace motion::exporting {

PipelineSpec read_pipeline_file(const std::string& yaml_path);

// sin^2(pi (n + 1/2) / N), n = 0..N-1: the overlap-add weights of libmotion's post-filter
// (libmotion/nn/postfilter.h), positive and summing to a constant at hop N / 2.
torch::Tensor sine2_weights(int64_t window);

}  // namespace motion::exporting
