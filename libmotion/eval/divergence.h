#pragma once
// Symmetric Kullback–Leibler divergence between two feature sets (thesis Table 3.2),
// estimated from histograms per dimension (the thesis does not state its estimator; this one is
// ours and configurable).
//
// For sets P [n1, D] and Q [n2, D] (rows = frames), per dimension d:
//   * edges: `bins` equal bins over [min, max] of P_d ∪ Q_d (shared by both sets); a constant
//     dimension in both sets contributes 0;
//   * additive smoothing: p_b = (count_b + α) / (n1 + α·bins), likewise q_b (α = `smoothing`,
//     a pseudo-count per bin, so that empty bins do not make KL infinite);
//   * SKL_d = KL(p‖q) + KL(q‖p) = Σ_b (p_b − q_b) · ln(p_b / q_b)   (nats).
// The result is the mean of SKL_d over dimensions. mean_symmetric_kl averages over all
// unordered pairs of sets (the thesis averages over subject pairs).
#include <torch/types.h>

#include <cstdint>
#include <string>
#include <vector>

namespace motion::eval {

struct SymmetricKlOptions {
  int64_t bins = 50;       // per dimension (ours)
  double smoothing = 0.5;  // α, pseudo-count added to every bin (ours; Jeffreys' 1/2)
  void validate() const;   // UsageError unless bins ≥ 1 and smoothing > 0
};

struct SymmetricKlResult {
  double mean = 0;              // over dimensions
  std::vector<double> per_dim;  // SKL_d
};

// ShapeError unless both are 2-D with the same number of columns and ≥ 1 row each.
SymmetricKlResult symmetric_kl(const torch::Tensor& p, const torch::Tensor& q,
                               const SymmetricKlOptions& options = {});

// Mean of symmetric_kl(sets[i], sets[j]).mean over all i < j (ShapeError with fewer than 2 sets).
double mean_symmetric_kl(const std::vector<torch::Tensor>& sets, const SymmetricKlOptions& options = {});

// How per-subject feature sets are scaled before a cross-subject comparison (Table 3.2's KL,
// Fig. 3.6's t-SNE; docs/fidelity.md item 7):
//   kPooled (default): one z-score per dimension with the statistics of all sets pooled, which
//     keeps the differences between subjects the comparison measures (the histogram KL above
//     is unchanged by it: its bins span the union's range; t-SNE gets comparable dims);
//   kNone: the sets as given;
//   kPerSubject: each set z-scored with its own statistics (as the speaker-dependent models
//     see their features), which removes the between-subject mean and scale differences.
// Constant dimensions keep a unit scale. Sets [n_i, D] float; returns float64 copies.
enum class SubjectScaling { kPooled, kNone, kPerSubject };
std::string to_string(SubjectScaling s);                        // "pooled", "none", "per_subject"
SubjectScaling subject_scaling_from_string(const std::string& s);  // UsageError listing the three
std::vector<torch::Tensor> scale_subject_sets(const std::vector<torch::Tensor>& sets, SubjectScaling scaling);

}  // namespace motion::eval
