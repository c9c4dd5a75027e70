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
  standardise(d, "wave", /*drop_constant_motion=*/true);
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
  CHECK_THROWS_AS(standardise(flat, "wave", true), ShapeError);
}
