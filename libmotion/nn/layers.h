#pragma once
// Building blocks shared by the networks of libmotion: activations by name and a multilayer
// perceptron whose layers stay individually reachable (for layer-wise pre-training and for
// copying a trained decoder into another network).
#include <torch/nn/module.h>
#include <torch/nn/modules/container/modulelist.h>
#include <torch/nn/modules/linear.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace motion::nn {

// Element-wise nonlinearities by configuration name.
enum class Activation { kLinear, kRelu, kTanh, kSigmoid, kElu, kLeakyRelu };

// "linear" (identity), "relu", "tanh", "sigmoid", "elu", "leaky_relu" (slope 0.01).
// UsageError naming the accepted names for anything else.
Activation parse_activation(const std::string& name);
std::string activation_name(Activation a);
torch::Tensor apply_activation(Activation a, const torch::Tensor& x);

struct MlpOptions {
  MlpOptions(std::vector<int64_t> sizes) : sizes_(std::move(sizes)) {}  // NOLINT
  // Layer widths including input and output: {in, h1, ..., out}; at least two entries.
  TORCH_ARG(std::vector<int64_t>, sizes);
  // Applied after every hidden layer.
  TORCH_ARG(Activation, activation) = Activation::kTanh;
  // Applied after the last layer (kLinear = none).
  TORCH_ARG(Activation, output_activation) = Activation::kLinear;
  // Dropout probability after each hidden activation (training mode only).
  TORCH_ARG(double, dropout) = 0.0;
};

// Feed-forward stack of Linear layers: x [..., sizes[0]] -> [..., sizes.back()].
class MlpImpl : public torch::nn::Module {
 public:
  explicit MlpImpl(const MlpOptions& options);
  torch::Tensor forward(const torch::Tensor& x);
  // Runs layers [begin, end) only; the activation after layer i is the hidden activation,
  // unless i is the last layer of the whole stack (then the output activation).
  torch::Tensor forward_range(const torch::Tensor& x, int64_t begin, int64_t end);
  int64_t num_layers() const { return static_cast<int64_t>(layers_.size()); }
  torch::nn::Linear& layer(int64_t i) { return layers_.at(static_cast<size_t>(i)); }
  const MlpOptions& options() const { return options_; }

 private:
  MlpOptions options_;
  std::vector<torch::nn::Linear> layers_;
};
TORCH_MODULE(Mlp);

// Number of scalar parameters of a module (all registered parameters, recursively).
int64_t parameter_count(const torch::nn::Module& module);

// Copies the parameters of `from` into `to` (same structure, names and shapes; ShapeError
// naming the first mismatch otherwise). Used to seed a network with a trained sub-network.
void copy_parameters(const torch::nn::Module& from, torch::nn::Module& to);

}  // namespace motion::nn
