#pragma once
// The parameters a network module is about to build, counted in checked arithmetic before any
// tensor is allocated: a model definition from someone else's file (a run directory's
// export.yaml, a recipe configuration) cannot ask for 10^12 weights and be met by a crash or
// the OOM killer (docs/limits.md, "network parameters").
#include <cstdint>
#include <string>

namespace motion::nn {

class ParameterBudget {
 public:
  explicit ParameterBudget(std::string module) : module_(std::move(module)) {}
  // torch::nn::Linear(in, out): weight [out, in] and bias [out].
  ParameterBudget& linear(int64_t in, int64_t out);
  // torch::nn::LSTM(in, hidden), one layer: weights [4h, in], [4h, h] and two biases [4h].
  ParameterBudget& lstm(int64_t in, int64_t hidden);
  // UsageError naming the module, the count and MOTION_MAX_NETWORK_PARAMETERS when the count
  // is over core::input_limits().network_parameters.
  void check() const;
  int64_t count() const { return count_; }  // saturates at INT64_MAX

 private:
  void add(int64_t n);
  std::string module_;
  int64_t count_ = 0;
};

// a·b for a layer size made of two options (a frame's values times the frames of a context):
// UsageError "<what>: a x b is not a layer size" when either is negative or the product does
// not fit in 64 bits.
int64_t checked_size(int64_t a, int64_t b, const std::string& what);
// 2·context + 1, the frames of a ±context window, checked the same way.
int64_t window_frames(int64_t context, const std::string& what);

}  // namespace motion::nn
