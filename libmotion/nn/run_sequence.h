#pragma once
// Running a trained network over a whole recording: one output row per input frame, the
// input window of each frame cut as in training (nn::DataLayout's input_before / input_after,
// clamped at the ends). A recurrent regressor (layout().sequence_length > 0, thesis ch. 4)
// runs over the frames in order in chunks, its LSTM state carried from chunk to chunk — one
// pass over the whole sequence from a zero state, whatever the chunk size.
#include <torch/types.h>

#include <cstdint>

#include "libmotion/nn/network.h"

namespace motion::nn {

// x [T, F] (features, or motion for networks whose target is their input) -> [T, out] float32,
// without gradients. Frame networks run in batches of `batch` frames. ShapeError for a sequence
// network that is not a recurrent regressor.
torch::Tensor run_sequence(NetworkImpl& net, const torch::Tensor& x, int64_t batch = 1024);

}  // namespace motion::nn
