#pragma once
// Saving and loading a network's weights (parameters and buffers) in LibTorch's archive format:
// what a training leaves as RUN/model.pt and best.pt (train/trainer.h) and what export reads
// back (export/from_run.h).
#include <string>

namespace torch::nn {
class Module;
}

namespace motion::nn {

// Model weights alone (parameters and buffers), atomically (core::AtomicOutput).
void save_weights(torch::nn::Module& model, const std::string& path);
// Loads weights saved by save_weights into `model`. IoError naming `path` when the file is
// missing or unreadable, lacks one of the model's tensors, or holds a tensor whose shape differs
// from the model's (the message names the tensor and both shapes); the model is then left
// unchanged.
void load_weights(torch::nn::Module& model, const std::string& path);

}  // namespace motion::nn
