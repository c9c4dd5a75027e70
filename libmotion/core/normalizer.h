#pragma once
// Per-dimension z-score normalisation (thesis ch. 3: every feature is normalised per dimension
// (zero mean, unit variance), with the statistics from the training set only).
//
//   core::Normalizer norm;
//   for (auto& x : training_sequences) norm.accumulate(x);   // x: [T, D] (or [..., D])
//   norm.finalize();
//   y = norm.apply(x);          // (x - mean) / std, in x's dtype
//   x = norm.invert(y);         // y * std + mean
//   norm.save("norm.json");     // or .npy: a [2, D] float64 array, row 0 mean, row 1 std
//
//   // or, on the masked rows of several sequences at once, float32 out:
//   auto n = core::Normalizer::fit(sequences, masks);
//   y = n.apply(x, torch::kFloat32);
//
// std is the population standard deviation (divisor N) over all accumulated frames; a
// dimension whose std is below `min_std` (kMinStd = 1e-8 unless the caller says otherwise:
// constant in training) gets std = 1, so it is centred but not scaled. Statistics are kept in
// float64: each batch's mean (torch mean) and population variance (torch var), merged across
// batches with Chan et al.'s parallel update, so many sequences of any length can be fed one
// at a time. One batch gives exactly torch's x.mean(0) and x.std(0, unbiased=false).
#include <torch/types.h>

#include <optional>
#include <string>
#include <vector>

namespace motion::core {

class Normalizer {
 public:
  // The std floor: a dimension whose training std is below it is taken as constant.
  static constexpr double kMinStd = 1e-8;

  Normalizer() = default;
  // From known statistics: mean and std [D] (any floating dtype, std > 0).
  Normalizer(torch::Tensor mean, torch::Tensor std);

  // Adds frames x [..., D] (the last dimension is the feature). NaN or inf: ShapeError.
  void accumulate(const torch::Tensor& x);
  // Adds the frames of x [..., D] where mask [...] (bool, or 0/1 of any dtype, x's leading
  // shape) is true. ShapeError when the shapes differ.
  void accumulate(const torch::Tensor& x, const torch::Tensor& mask);
  // Computes mean/std from what was accumulated. ShapeError if nothing was.
  void finalize(double min_std = kMinStd);
  // accumulate(x) + finalize() on one tensor.
  static Normalizer fit(const torch::Tensor& x, double min_std = kMinStd);
  // Fits on the concatenation of the sequences `frames` [T_i, D] (only the rows where
  // masks[i] [T_i] is true, for each i < masks.size() whose mask is defined), as one batch.
  // ShapeError when `frames` is empty, a sequence is not [T, D], the dims differ, or fewer
  // than 2 frames remain (a standard deviation needs two). (A braced `fit({x})` picks the
  // single-tensor overload above.)
  static Normalizer fit(const std::vector<torch::Tensor>& frames,
                        const std::vector<torch::Tensor>& masks = {}, double min_std = kMinStd);

  bool fitted() const { return mean_.defined(); }
  int64_t dims() const { return fitted() ? mean_.size(0) : 0; }
  int64_t count() const { return count_; }  // frames the statistics came from
  const torch::Tensor& mean() const { return mean_; }  // [D] float64
  const torch::Tensor& std() const { return std_; }    // [D] float64, every entry >= min_std

  // (x - mean) / std and its inverse, computed in float64, returned as `dtype` (default: x's
  // dtype when floating, else float32); x is [..., D]. ShapeError if D differs or the
  // normaliser is not fitted.
  torch::Tensor apply(const torch::Tensor& x, std::optional<torch::ScalarType> dtype = std::nullopt) const;
  torch::Tensor invert(const torch::Tensor& y, std::optional<torch::ScalarType> dtype = std::nullopt) const;

  // .json: {"mean": [...], "std": [...], "count": N}; .npy: [2, D] float64. Atomic writes.
  void save(const std::string& path) const;
  // ParseError naming the file for malformed content (missing keys, lengths differ, std <= 0).
  static Normalizer load(const std::string& path);

 private:
  void check(const torch::Tensor& x, const char* what) const;
  torch::Tensor mean_, std_;
  torch::Tensor acc_mean_, acc_var_;  // running statistics (float64, population variance)
  int64_t count_ = 0;
};

}  // namespace motion::core
