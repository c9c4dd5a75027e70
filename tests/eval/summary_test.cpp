// eval::summarise: each mean is the plain mean of the per-evaluation metric, TWV pools the peak
// counts (P_miss = 1 − ΣN_correct/ΣN_true), NaN where no evaluation has the metric.
#include <torch/torch.h>

#include <ATen/CPUGeneratorImpl.h>
#include <catch2/catch.hpp>

#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/eval/summary.h"

using namespace motion;
using namespace motion::eval;

namespace {

// Head-like rotation streams: smooth noise, the prediction a noisy copy.
std::pair<torch::Tensor, torch::Tensor> streams(int64_t t, uint64_t seed) {
  auto g = at::make_generator<at::CPUGeneratorImpl>(seed);
  auto ref = torch::randn({t, 3}, g, torch::kFloat64).cumsum(0) * 0.01;
  auto pred = ref + 0.01 * torch::randn({t, 3}, g, torch::kFloat64);
  return {ref.to(torch::kFloat32), pred.to(torch::kFloat32)};
}

}  // namespace

TEST_CASE("summarise: means of the per-recording metrics, pooled TWV", "[summary]") {
  EvalOptions o;
  o.local_cca.window = 100;
  o.local_cca.hop = 50;
  std::vector<Evaluation> evals;
  for (uint64_t seed : {1, 2, 3}) {
    auto [ref, pred] = streams(seed == 3 ? 80 : 400, seed);  // the third is too short for local CCA
    evals.push_back(evaluate(ref, pred, {"rx", "ry", "rz"}, {}, o));
  }
  REQUIRE(evals[0].local_cca);
  REQUIRE_FALSE(evals[2].local_cca);
  const std::vector<double> mse = {0.5, 1.0, 3.0};
  const auto s = summarise(evals, mse);
  CHECK(s.sequences == 3);
  CHECK(s.nmse == Approx((evals[0].nmse.nmse + evals[1].nmse.nmse + evals[2].nmse.nmse) / 3));
  CHECK(s.local_cca == Approx((evals[0].local_cca->score + evals[1].local_cca->score) / 2));
  CHECK(s.mse == Approx(1.5));
  CHECK(s.jerk == Approx((evals[0].kinematics.pred.jerk.mean + evals[1].kinematics.pred.jerk.mean +
                          evals[2].kinematics.pred.jerk.mean) / 3));
  CHECK(s.speed_ref == Approx((evals[0].kinematics.ref.velocity.mean + evals[1].kinematics.ref.velocity.mean +
                               evals[2].kinematics.ref.velocity.mean) / 3));
  int64_t n_true = 0, n_correct = 0;
  for (const auto& e : evals) {
    n_true += e.twv.n_true;
    n_correct += e.twv.n_correct;
  }
  CHECK(s.twv.n_true == n_true);
  CHECK(s.twv.n_correct == n_correct);
  REQUIRE(n_true > 0);
  CHECK(s.twv.p_miss == Approx(1.0 - static_cast<double>(n_correct) / static_cast<double>(n_true)));
  CHECK(std::isnan(s.mae));  // rotations, not positions
  CHECK(std::isnan(s.beat_alignment));  // no onsets given
  const auto j = s.to_json();
  CHECK(j["nmse"].get<double>() == s.nmse);
  CHECK(j["twv"]["n_true"].get<int64_t>() == n_true);
  CHECK(j["sequences"].get<int64_t>() == 3);

  // Without the extra MSE, and with none at all.
  CHECK(std::isnan(summarise(evals).mse));
  const auto none = summarise({});
  CHECK(none.sequences == 0);
  CHECK(std::isnan(none.nmse));
  CHECK(none.twv.n_true == 0);
  CHECK_THROWS_AS(summarise(evals, {1.0}), UsageError);
}

TEST_CASE("summarise: beat alignment, mean over the evaluations that have a score", "[summary]") {
  EvalOptions o;
  o.beat.joint_dims = 3;
  std::vector<Evaluation> evals;
  for (uint64_t seed : {4, 5, 6}) {
    auto [ref, pred] = streams(200, seed);
    if (seed != 6) o.onsets = std::vector<double>{0.5, 1.0 * static_cast<double>(seed)};
    else o.onsets.reset();  // the third has no onsets: left out of the means
    evals.push_back(evaluate(ref, pred, {"rx", "ry", "rz"}, {}, o));
  }
  REQUIRE(evals[0].beat_pred->score);
  REQUIRE(evals[1].beat_ref->score);
  REQUIRE_FALSE(evals[2].beat_pred);
  const auto s = summarise(evals);
  CHECK(s.beat_alignment == Approx((*evals[0].beat_pred->score + *evals[1].beat_pred->score) / 2));
  CHECK(s.beat_alignment_ref == Approx((*evals[0].beat_ref->score + *evals[1].beat_ref->score) / 2));
  CHECK(s.to_json()["beat_alignment"].get<double>() == s.beat_alignment);
}

TEST_CASE("mean_of: mean, NaN for none", "[summary]") {
  CHECK(mean_of({1.0, 2.0, 6.0}) == Approx(3.0));
  CHECK(std::isnan(mean_of({})));
}
