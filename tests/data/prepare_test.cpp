// data::prepare_head_corpus / standardise: the same frames for every feature kind, normalisers
// fitted on the training segments only (the training frames come out with mean 0 and unit
// variance, checked directly), the other parts standardised with those statistics (the raw
// corpus recovered by inverting them), constant motion columns set aside.
#include <ATen/CPUGeneratorImpl.h>
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <filesystem>
#include <unistd.h>

#include "common/scratch_dir.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/head_reference.h"
#include "libmotion/data/prepare.h"
#include "libmotion/data/synth/corpus.h"

namespace fs = std::filesystem;
using namespace motion;
using namespace motion::data;

namespace {

fs::path fresh(const std::string& name) {
  fs::path d = ::motion::testing::scratch_path("corpora_prepare_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// Column means and population standard deviations of frames [T, D] (float64).
std::pair<torch::Tensor, torch::Tensor> moments(const torch::Tensor& x) {
  auto d = x.to(torch::kFloat64);
  return {d.mean(0), d.std(0, /*unbiased=*/false)};
}

}  // namespace

TEST_CASE("prepare_head_corpus: split, feature kinds and per-subject normalisers", "[prepare]") {
  const auto root = fresh("head");
  synth::CorpusOptions o;
  o.subjects = 2;
  o.recordings = 3;
  o.minutes = 0.1;
  o.seed = 5;
  synth::write_corpus((root / "corpus").string(), o);
  const auto split = core::ConfigNode::load_string("mode: per_subject\ntrain: 1\nvalid: 1\ntest: 1\n", "split.yaml");
  PrepareOptions po;
  po.kinds = {"wave", "mfcc"};
  REQUIRE(po.head_reference == HeadReference::kRecordingMean);
  const auto subjects = prepare_head_corpus(Layout::kUoe, (root / "corpus").string(), split, 100,
                                            (root / "cache").string(), po);
  REQUIRE(subjects.size() == 2);

  // The raw corpus, to compare with.
  LoadConfig lc;
  lc.fps = 100;
  lc.features.fps = 100;
  lc.features.kind = audio::FeatureKind::kMfcc;
  const auto raw = load_corpus(Layout::kUoe, (root / "corpus").string(), lc);
  for (const auto& s : subjects) {
    INFO("subject " << s.name);
    for (const auto& part : split_parts()) {
      REQUIRE(s.parts.at(part).at("wave").size() == 1);
      const auto& w = s.parts.at(part).at("wave").front();
      const auto& m = s.parts.at(part).at("mfcc").front();
      CHECK(w.id == m.id);
      CHECK(w.x.size(0) == m.x.size(0));
      CHECK(torch::equal(w.y, m.y));
      CHECK(w.fps == 100);
      CHECK(w.subject == s.name);
      // Inverting the normalisers gives the corpus's own frames back, the head rotations
      // relative to the recording's mean orientation (the default reference, data/head_reference.h).
      const Recording* r = nullptr;
      for (const auto& x : raw.recordings)
        if (x.subject == s.name && x.id == m.id) r = &x;
      REQUIRE(r != nullptr);
      const auto seg = r->features.slice(0, m.begin, m.begin + m.x.size(0));
      CHECK(torch::allclose(s.feature_norm.at("mfcc").invert(m.x, torch::kFloat32), seg, 1e-4, 1e-3));
      const auto relative = relative_to(r->motion, mean_orientation(r->motion, r->valid));
      CHECK(torch::allclose(s.motion_norm.invert(m.y, torch::kFloat32),
                            relative.slice(0, m.begin, m.begin + m.x.size(0)), 1e-5, 1e-5));
    }
    // Training frames: zero mean, unit variance per column; the held-out ones are not.
    const auto [mean, std] = moments(s.parts.at("train").at("mfcc").front().x);
    CHECK(mean.abs().max().item<double>() < 1e-4);
    CHECK((std - 1).abs().max().item<double>() < 1e-3);
    const auto& tr = s.parts.at("train").at("wave").front();
    const auto [ym, ys] = moments(tr.y.index({tr.valid}));
    CHECK(ym.abs().max().item<double>() < 1e-4);
    CHECK((ys - 1).abs().max().item<double>() < 1e-3);
    const auto [tm, tsd] = moments(s.parts.at("test").at("mfcc").front().x);
    CHECK(tm.abs().max().item<double>() > 1e-3);
    CHECK(s.test_ids.size() == 1);
    CHECK(s.channels == s.all_channels);  // head motion: every column kept
  }
  // A split that leaves a subject without test recordings names the split.
  const auto no_test = core::ConfigNode::load_string("mode: per_subject\ntrain: 2\nvalid: 1\ntest: 0\n", "split.yaml");
  CHECK_THROWS_AS(prepare_head_corpus(Layout::kUoe, (root / "corpus").string(), no_test, 100,
                                      (root / "cache").string(), po),
                  ConfigError);
  fs::remove_all(root);
}

TEST_CASE("standardise: constant motion columns are set aside and restored at their mean", "[prepare]") {
  PreparedData d;
  d.name = "toy";
  d.all_channels = {"a", "b", "c"};
  auto g = at::make_generator<at::CPUGeneratorImpl>(9);
  for (const std::string part : {"train", "valid"}) {
    Sequence q;
    q.id = part;
    q.fps = 20;
    const int64_t t = part == "train" ? 50 : 20;
    q.x = torch::randn({t, 2}, g);
    auto y = torch::randn({t, 3}, g);
    y.select(1, 1).fill_(0.25);  // column b never moves
    q.y = y;
    q.speaking = torch::ones({t}, torch::kBool);
    q.valid = torch::ones({t}, torch::kBool);
    d.parts[part]["wave"].push_back(q);
  }
  const auto raw_valid = d.parts["valid"]["wave"].front().y.clone();
  PrepareOptions drop;
  drop.drop_constant_motion = true;
  standardise(d, "wave", drop);
  CHECK(d.channels == std::vector<std::string>{"a", "c"});
  CHECK(d.motion_dims() == 2);
  CHECK(d.parts["valid"]["wave"].front().y.size(1) == 2);
  CHECK(d.full_motion["valid"].front().size(1) == 3);
  // Back to every column in motion units: the modelled ones inverted, b at its training value.
  const auto full = d.to_full(d.parts["valid"]["wave"].front().y);
  CHECK(torch::allclose(full, raw_valid, 1e-5, 1e-5));

  PreparedData flat = d;
  for (auto& [part, kinds] : flat.parts)
    for (auto& q : kinds["wave"]) q.y = torch::full({q.y.size(0), 2}, 1.0);
  flat.all_channels = {"a", "c"};
  flat.full_motion.clear();
  CHECK_THROWS_AS(standardise(flat, "wave", drop), ShapeError);
}

namespace {

// A recording of T frames: features [T, 2], motion [T, 3] (column 2 never moves), every
// other frame speaking, frames 5..9 invalid; no frame rate given (fps 0, as arrays have none).
Recording toy_recording(const std::string& id, int64_t t, at::Generator& g) {
  Recording r;
  r.subject = "s";
  r.id = id;
  r.features = torch::randn({t, 2}, g) * 3 + 1;
  r.motion = torch::randn({t, 3}, g);
  r.motion.select(1, 2).fill_(0.5);
  r.speaking = torch::arange(t) % 2 == 0;
  r.valid = torch::ones({t}, torch::kBool);
  r.valid.slice(0, 5, 10).fill_(false);
  r.motion_channels = {"a", "b", "c"};
  return r;
}

}  // namespace

TEST_CASE("prepare_recordings: the split's segments of loaded recordings, standardised with "
          "the training frames' statistics", "[prepare]") {
  auto g = at::make_generator<at::CPUGeneratorImpl>(4);
  const std::vector<Recording> recs = {toy_recording("r0", 60, g), toy_recording("r1", 50, g),
                                       toy_recording("r2", 40, g)};
  Split split;
  split.train = {{0, 0, 60}, {1, 0, 20}};
  split.valid = {{1, 20, 50}};
  split.test = {{2, 0, 40}};  // not asked for below
  PrepareOptions po;
  po.kinds = {"features"};
  po.parts = {"train", "valid"};
  const auto d = prepare_recordings(recs, split, po, "toy");
  CHECK(d.name == "toy");
  CHECK(d.parts.count("test") == 0);
  REQUIRE(d.parts.at("train").at("features").size() == 2);
  REQUIRE(d.parts.at("valid").at("features").size() == 1);
  const auto& v = d.parts.at("valid").at("features").front();
  CHECK(v.id == "r1");
  CHECK(v.begin == 20);
  CHECK(v.fps == 0);
  CHECK(v.x.size(0) == 30);
  // The reference statistics, straight from the raw training frames: every feature frame, the
  // valid motion frames (frames 5..9 of every recording are invalid).
  const auto train_x = torch::cat({recs[0].features, recs[1].features.slice(0, 0, 20)});
  const auto [x_mean, x_std] = moments(train_x);
  const auto train_y = torch::cat({recs[0].motion.index({recs[0].valid}),
                                   recs[1].motion.slice(0, 0, 20).index({recs[1].valid.slice(0, 0, 20)})});
  auto [y_mean, y_std] = moments(train_y);
  y_std[2] = 1;  // the constant column: the normaliser's floor, std 1 (kept: no drop asked for)
  CHECK(torch::allclose(d.feature_norm.at("features").mean(), x_mean, 0, 1e-12));
  CHECK(torch::allclose(d.feature_norm.at("features").std(), x_std, 0, 1e-12));
  CHECK(torch::allclose(d.motion_norm.mean(), y_mean, 0, 1e-12));
  CHECK(torch::allclose(d.motion_norm.std(), y_std, 0, 1e-12));
  CHECK(d.channels == std::vector<std::string>{"a", "b", "c"});
  // The validation segment standardised with those statistics; masks sliced with it.
  const auto raw_x = recs[1].features.slice(0, 20, 50).to(torch::kFloat64);
  CHECK(torch::allclose(v.x.to(torch::kFloat64), (raw_x - x_mean) / x_std, 1e-5, 1e-5));
  const auto raw_y = recs[1].motion.slice(0, 20, 50).to(torch::kFloat64);
  CHECK(torch::allclose(v.y.to(torch::kFloat64), (raw_y - y_mean) / y_std, 1e-5, 1e-5));
  CHECK(torch::equal(v.speaking, recs[1].speaking.slice(0, 20, 50)));

  Split none;
  none.valid = {{0, 0, 60}};
  CHECK_THROWS_AS(prepare_recordings(recs, none, po, "toy"), UsageError);
  Split outside;
  outside.train = {{3, 0, 10}};
  CHECK_THROWS_AS(prepare_recordings(recs, outside, po, "toy"), UsageError);
  PrepareOptions two = po;
  two.kinds = {"wave", "mfcc"};
  CHECK_THROWS_AS(prepare_recordings(recs, split, two, "toy"), UsageError);
}

TEST_CASE("standardise: features or motion left as loaded; kinds without feature columns",
          "[prepare]") {
  auto g = at::make_generator<at::CPUGeneratorImpl>(5);
  const std::vector<Recording> recs = {toy_recording("r0", 30, g), toy_recording("r1", 30, g)};
  Split split;
  split.train = {{0, 0, 30}};
  split.valid = {{1, 0, 30}};
  PrepareOptions po;
  po.kinds = {"features"};
  po.parts = {"train", "valid"};
  po.normalize_features = false;
  auto d = prepare_recordings(recs, split, po, "raw_x");
  CHECK(d.feature_norm.empty());
  CHECK(d.motion_norm.fitted());
  CHECK(torch::equal(d.parts["valid"]["features"].front().x, recs[1].features));
  po.normalize_features = true;
  po.normalize_motion = false;
  d = prepare_recordings(recs, split, po, "raw_y");
  CHECK(d.feature_norm.count("features") == 1);
  CHECK_FALSE(d.motion_norm.fitted());
  CHECK(torch::equal(d.parts["valid"]["features"].front().y, recs[1].motion));

  // Motion-only data (a post-filter's): no feature columns, so no feature normaliser.
  auto bare = recs;
  for (auto& r : bare) r.features = torch::zeros({r.frames(), 0});
  po.normalize_motion = true;
  d = prepare_recordings(bare, split, po, "motion_only");
  CHECK(d.feature_norm.empty());
  CHECK(d.parts["train"]["features"].front().x.size(1) == 0);
  CHECK(d.motion_norm.fitted());
}
