// Local CCA of a set under its fitting protocol (eval/set_cca.h, Table 5.2) on a planted
// relation where the protocols differ, and the time-shuffled chance level.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/eval/set_cca.h"

using namespace motion::eval;

namespace {

// n sequences of T frames: X [T, 2] standard normal, Y = X_{:, dim} + 0.1·noise.
ViewPairs planted(int64_t n, int64_t T, int64_t dim, uint64_t seed) {
  torch::manual_seed(seed);
  ViewPairs v;
  for (int64_t i = 0; i < n; ++i) {
    auto x = torch::randn({T, 2}, torch::kFloat64);
    auto y = x.select(1, dim).unsqueeze(1) + 0.1 * torch::randn({T, 1}, torch::kFloat64);
    v.emplace_back(x, y);
  }
  return v;
}

SetCcaOptions opts(CcaFit fit) {
  SetCcaOptions o;
  o.fit = fit;
  o.local.window = 60;
  o.local.hop = 30;
  return o;
}

}  // namespace

TEST_CASE("set local CCA: per-set and training-set fits on a planted relation", "[cca]") {
  // Training: Y follows X_0; validation: Y follows X_1. A fit on each evaluated set finds the
  // relation of that set (Pearson ≈ 1/sqrt(1 + 0.01) = 0.995 in every window); the training
  // fit projects the validation X on X_0, independent of its Y (≈ 0).
  const auto train = planted(3, 600, 0, 1), valid = planted(3, 600, 1, 2);
  const double r = 1.0 / std::sqrt(1.01);
  auto per_set = set_local_cca(valid, train, opts(CcaFit::kEvaluatedSet));
  auto trained = set_local_cca(valid, train, opts(CcaFit::kTrainingSet));
  auto per_seq = set_local_cca(valid, train, opts(CcaFit::kPerSequence));
  CHECK(per_set.sequences == 3);
  CHECK(per_set.score == Approx(r).margin(0.01));
  CHECK(per_seq.score == Approx(r).margin(0.01));
  CHECK(std::abs(trained.score) < 0.1);
  // On the training set itself both pooled fits are the same fit.
  CHECK(set_local_cca(train, train, opts(CcaFit::kTrainingSet)).score ==
        Approx(set_local_cca(train, train, opts(CcaFit::kEvaluatedSet)).score).epsilon(1e-12));
  CHECK(cca_fit_from_string("training_set") == CcaFit::kTrainingSet);
  CHECK(to_string(CcaFit::kEvaluatedSet) == "evaluated_set");
  CHECK_THROWS_AS(cca_fit_from_string("train"), motion::UsageError);
}

TEST_CASE("set local CCA: too few frames or no full window give NaN with a note", "[cca]") {
  const auto short_seqs = planted(2, 40, 0, 3);  // 40 < window 60
  auto r = set_local_cca(short_seqs, {}, opts(CcaFit::kEvaluatedSet));
  CHECK(std::isnan(r.score));
  CHECK(r.note.find("full window") != std::string::npos);
  auto wide = ViewPairs{{torch::randn({100, 150}, torch::kFloat64), torch::randn({100, 3}, torch::kFloat64)}};
  auto w = set_local_cca(wide, {}, opts(CcaFit::kEvaluatedSet));
  CHECK(std::isnan(w.score));
  CHECK(w.note.find("fewer frames") != std::string::npos);
  CHECK_THROWS_AS(set_local_cca({{torch::randn({10, 2}), torch::randn({9, 1})}}, {}, opts(CcaFit::kEvaluatedSet)),
                  motion::ShapeError);
}

TEST_CASE("CCA chance level: time-shuffled pairs of the same sizes", "[cca]") {
  // The planted relation scores 0.995; shuffled in time it falls to about 0 when the views are
  // narrow (2 and 1 dims over 1800 frames)...
  const auto valid = planted(3, 600, 1, 4);
  auto c = set_local_cca_chance(valid, {}, opts(CcaFit::kEvaluatedSet), {3, 7});
  REQUIRE(c.scores.size() == 3);
  CHECK(std::abs(c.mean) < 0.1);
  // The permutation keeps the frames of Y (same sizes, same values), only their order changes.
  auto s = time_shuffled(valid, 7);
  CHECK(torch::allclose(std::get<0>(std::get<1>(s[0]).sort(0)), std::get<0>(std::get<1>(valid[0]).sort(0))));
  CHECK_FALSE(torch::equal(std::get<1>(s[0]), std::get<1>(valid[0])));
  CHECK(torch::equal(std::get<0>(s[0]), std::get<0>(valid[0])));
  // ... but with wide views and few frames independent data already correlate strongly.
  torch::manual_seed(5);
  ViewPairs wide{{torch::randn({400, 120}, torch::kFloat64), torch::randn({400, 6}, torch::kFloat64)}};
  auto w = set_local_cca_chance(wide, {}, opts(CcaFit::kEvaluatedSet), {2, 1});
  CHECK(w.mean > 0.4);
  CHECK_THROWS_AS(set_local_cca_chance(valid, {}, opts(CcaFit::kEvaluatedSet), {0, 1}), motion::UsageError);
}

TEST_CASE("set local CCA, training-set fit: an exact linear map scores 1 on every set", "[cca]") {
  // Motion that is an exact linear map of the features: the projections fitted on the
  // training pairs correlate it perfectly in every window of the other sets too.
  torch::manual_seed(11);
  const auto m = torch::randn({4, 3}, torch::kFloat64);
  ViewPairs train, valid;
  for (int i = 0; i < 3; ++i) {
    auto x = torch::randn({120, 4}, torch::kFloat64);
    (i < 2 ? train : valid).emplace_back(x, x.mm(m));
  }
  auto o = opts(CcaFit::kTrainingSet);
  o.local.window = 40;
  o.local.hop = 20;
  o.reg = 1e-9;
  CHECK(set_local_cca(train, train, o).score == Approx(1.0).margin(1e-6));
  CHECK(set_local_cca(valid, train, o).score == Approx(1.0).margin(1e-6));
  // Fewer training frames than dimensions: no fit, a note saying so.
  const ViewPairs few{{std::get<0>(train[0]).slice(0, 0, 3), std::get<1>(train[0]).slice(0, 0, 3)}};
  const auto r = set_local_cca(valid, few, o);
  CHECK(std::isnan(r.score));
  CHECK(r.note.find("fewer frames") != std::string::npos);
  CHECK(std::isnan(set_local_cca(valid, {}, o).score));
}
