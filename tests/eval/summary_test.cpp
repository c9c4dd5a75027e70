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

TEST_CASE("mean_over: per-subject means skipping missing values, counts summed", "[summary]") {
  Summary a, b, c;
  a.sequences = 2, b.sequences = 3, c.sequences = 1;
  a.nmse = 0.5, b.nmse = 0.8, c.nmse = 1.1;
  a.local_cca = 0.2, b.local_cca = std::nan(""), c.local_cca = 0.6;  // b has no score
  a.mse = b.mse = c.mse = std::nan("");
  a.twv.twv = 0.1, b.twv.twv = 0.4, c.twv.twv = -0.2;
  a.twv.p_miss = 0.5, b.twv.p_miss = 0.25, c.twv.p_miss = 0.75;
  a.twv.n_true = 4, b.twv.n_true = 8, c.twv.n_true = 4;
  a.twv.n_correct = 2, b.twv.n_correct = 6, c.twv.n_correct = 1;
  a.speed = 1, b.speed = 2, c.speed = 6;
  const Summary m = mean_over({a, b, c});
  CHECK(m.sequences == 6);
  CHECK(m.nmse == Approx((0.5 + 0.8 + 1.1) / 3));
  CHECK(m.local_cca == Approx(0.4));  // (0.2 + 0.6) / 2: the subject without a score is left out
  CHECK(std::isnan(m.mse));
  CHECK(m.twv.twv == Approx((0.1 + 0.4 - 0.2) / 3));
  CHECK(m.twv.p_miss == Approx(0.5));
  CHECK(m.twv.n_true == 16);
  CHECK(m.twv.n_correct == 9);
  CHECK(m.speed == Approx(3.0));
  CHECK(std::isnan(mean_over({}).nmse));
}

TEST_CASE("Summary::from_json reads what results.json holds; bad entries name the key", "[summary]") {
  const auto j = nlohmann::json::parse(R"({"sequences": 3, "nmse": 0.75, "local_cca": null, "mse": null,
    "twv": {"p_miss": 0.5, "p_fa": 0.01, "twv": 0.2, "n_true": 10, "n_correct": 5, "n_spurious": 2},
    "speed": 1.5, "acceleration": 2.5, "jerk": 3.5, "speed_ref": 1, "acceleration_ref": 2, "jerk_ref": 3,
    "hellinger_speed": 0.1, "hellinger_acceleration": 0.2, "hellinger_jerk": 0.3, "mae": null,
    "beat_alignment": 0.4, "beat_alignment_ref": 0.5})");
  const Summary s = Summary::from_json(j);
  CHECK(s.sequences == 3);
  CHECK(s.nmse == 0.75);
  CHECK(std::isnan(s.local_cca));
  CHECK(s.twv.twv == 0.2);
  CHECK(s.twv.n_correct == 5);
  CHECK(s.jerk_ref == 3);
  CHECK(s.beat_alignment_ref == 0.5);
  auto missing = j;
  missing.erase("nmse");
  CHECK_THROWS_WITH(Summary::from_json(missing), Catch::Contains("'nmse'"));
  auto bad = j;
  bad["twv"]["n_true"] = 2.5;
  CHECK_THROWS_WITH(Summary::from_json(bad), Catch::Contains("'n_true'"));
}
