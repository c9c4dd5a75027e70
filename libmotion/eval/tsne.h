#pragma once
// Exact t-SNE (van der Maaten & Hinton, JMLR 2008) of feature frames, for the thesis's
// pictures of per-subject feature clouds (thesis ch. 3). O(n²) time and memory per iteration, so
// inputs are subsampled to at most `max_points` rows (uniformly without replacement, seeded).
//
//   p_{j|i} ∝ exp(−β_i ‖x_i − x_j‖²), β_i by bisection so that the entropy of P_i is
//   ln(perplexity); P = (P_{·|·} + P_{·|·}ᵀ) / 2n.
//   q_ij = (1 + ‖y_i − y_j‖²)^{-1} / Σ_{k≠l} (1 + ‖y_k − y_l‖²)^{-1}.
//   ∂KL/∂y_i = 4 Σ_j (p_ij − q_ij)(y_i − y_j)(1 + ‖y_i − y_j‖²)^{-1}.
// Optimisation as in the paper's reference code: gradient descent with momentum 0.5 for the
// first 250 iterations and 0.8 after, early exaggeration ×12 for the first 250, adaptive
// gains (+0.2 / ×0.8, floor 0.01), y initialised N(0, 10⁻⁴ I). The learning rate defaults to
// max(n / exaggeration / 4, 50) rather than the paper's fixed 200, which overshoots on small
// subsamples (on 120 points it left 2 of 3 separated clusters' points stranded).
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

#include "libmotion/eval/svg.h"

namespace motion::eval {

struct TsneOptions {
  int64_t dims = 2;
  double perplexity = 30;
  int64_t iterations = 1000;
  double learning_rate = 0;  // 0 = max(n / early_exaggeration / 4, 50) (Belkina et al. 2019, sklearn's "auto")
  double early_exaggeration = 12;
  int64_t exaggeration_iterations = 250;
  int64_t max_points = 1000;  // subsample above this
  uint64_t seed = 0;
  void validate() const;      // UsageError on non-positive sizes or rates
};

struct TsneResult {
  torch::Tensor embedding;       // [n, dims] float64
  std::vector<int64_t> indices;  // input rows used (ascending), n of them
  double kl = 0;                 // final KL(P‖Q)
};

// x [N, D]; ShapeError if N < 3 or perplexity ≥ n − 1 (after subsampling).
TsneResult tsne(const torch::Tensor& x, const TsneOptions& options = {});

// Scatter plot of an embedding [n, 2], one colour per group (labels[i] indexes names).
Figure tsne_figure(const torch::Tensor& embedding, const std::vector<int64_t>& labels,
                   const std::vector<std::string>& names, const std::string& title = "t-SNE");

}  // namespace motion::eval
