// Scaling of per-subject feature sets before Table 3.2's symmetric KL (docs/fidelity.md item 7):
// z-scoring each subject removes exactly the differences between subjects the KL measures.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/eval/divergence.h"

using namespace motion::eval;

TEST_CASE("subject scaling: pooled keeps between-subject differences, per-subject removes them", "[divergence]") {
  torch::manual_seed(11);
  // Two subjects whose features differ in mean (by 3) and scale (×2) only.
  auto base_a = torch::randn({4000, 2}, torch::kFloat64);
  auto base_b = torch::randn({4000, 2}, torch::kFloat64);
  std::vector<torch::Tensor> sets{base_a, 3.0 + 2.0 * base_b};
  const double none = mean_symmetric_kl(scale_subject_sets(sets, SubjectScaling::kNone));
  const double pooled = mean_symmetric_kl(scale_subject_sets(sets, SubjectScaling::kPooled));
  const double per = mean_symmetric_kl(scale_subject_sets(sets, SubjectScaling::kPerSubject));
  // The histogram KL's bins span the union's range, so one affine map of both sets leaves it
  // unchanged (up to rounding at a bin edge); per-subject z-scores turn both into standard
  // normals: only sampling noise is left.
  CHECK(pooled == Approx(none).epsilon(1e-3));
  CHECK(none > 2.0);
  CHECK(per < 0.1);
  // Closed form of the per-subject z-score: each set has mean 0 and unit (population) variance.
  auto z = scale_subject_sets(sets, SubjectScaling::kPerSubject);
  CHECK(z[1].mean(0).abs().max().item<double>() < 1e-12);
  CHECK(z[1].std(0, false).sub(1).abs().max().item<double>() < 1e-12);
  // Pooled: the union has mean 0, unit variance; the sets keep their offset.
  auto p = scale_subject_sets(sets, SubjectScaling::kPooled);
  CHECK(torch::cat(p, 0).mean(0).abs().max().item<double>() < 1e-12);
  CHECK((p[1].mean(0) - p[0].mean(0)).min().item<double>() > 1.0);
  // A constant dimension keeps unit scale instead of dividing by zero.
  auto c = scale_subject_sets({torch::ones({5, 1}), torch::ones({3, 1})}, SubjectScaling::kPerSubject);
  CHECK(torch::equal(c[0], torch::zeros({5, 1}, torch::kFloat64)));
  CHECK(subject_scaling_from_string("per_subject") == SubjectScaling::kPerSubject);
  CHECK_THROWS_AS(subject_scaling_from_string("subject"), motion::UsageError);
  CHECK_THROWS_AS(scale_subject_sets({torch::ones({5, 1}), torch::ones({3, 2})}, SubjectScaling::kNone),
                  motion::ShapeError);
}
