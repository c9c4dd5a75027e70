#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <set>

#include "libmotion/core/error.h"
#include "libmotion/data/dataset.h"

using namespace motion::data;

namespace {

// Recording r: features row t = (1000 r + t, -(1000 r + t)), motion row t = 1000 r + t + 0.5.
Recording make(int r, int64_t T) {
  Recording rec;
  rec.subject = "S";
  rec.id = "r" + std::to_string(r);
  rec.fps = 100;
  auto t = torch::arange(T, torch::kFloat32) + 1000.0f * r;
  rec.features = torch::stack({t, -t}, 1);
  rec.motion = (t + 0.5f).unsqueeze(1);
  rec.speaking = torch::zeros({T}, torch::kBool);
  rec.speaking.slice(0, T / 2, T).fill_(true);
  rec.valid = torch::ones({T}, torch::kBool);
  rec.motion_channels = {"m"};
  return rec;
}

Recordings corpus() {
  auto v = std::make_shared<std::vector<Recording>>();
  v->push_back(make(0, 40));
  v->push_back(make(1, 30));
  v->back().valid[10] = false;  // a masked gap frame
  return v;
}

std::vector<Segment> whole(const Recordings& r) {
  std::vector<Segment> s;
  for (size_t i = 0; i < r->size(); ++i) s.push_back({i, 0, (*r)[i].frames()});
  return s;
}

}  // namespace

TEST_CASE("window dataset: contents, edges, speaking and valid filters", "[dataset]") {
  auto recs = corpus();
  WindowDatasetOptions o;
  o.feature_window = WindowSpec::context(3);
  WindowDataset ds(recs, whole(recs), o);
  // All 40 frames of r0 plus 29 valid anchors of r1.
  REQUIRE(ds.size().value() == 69);
  std::vector<size_t> idx{0, 45, 39, 3};
  auto b = ds.get_batch(idx);
  REQUIRE(b.features.sizes() == torch::IntArrayRef({4, 14}));
  REQUIRE(b.motion.sizes() == torch::IntArrayRef({4, 1}));
  for (int64_t k = 0; k < 4; ++k) {
    auto [r, t] = ds.anchor(idx[static_cast<size_t>(k)]);
    CHECK(b.recording[k].item<int64_t>() == static_cast<int64_t>(r));
    CHECK(b.frame[k].item<int64_t>() == t);
    CHECK(b.motion[k][0].item<float>() == 1000.0f * r + t + 0.5f);
    const int64_t T = (*recs)[r].frames();
    for (int64_t j = 0; j < 7; ++j) {
      const int64_t u = std::min<int64_t>(std::max<int64_t>(t - 3 + j, 0), T - 1);  // clamp
      CHECK(b.features[k][2 * j].item<float>() == 1000.0f * r + u);
      CHECK(b.features[k][2 * j + 1].item<float>() == -(1000.0f * r + u));
    }
  }
  // Training: speaking frames only; the masked frame is never an anchor.
  o.speaking_only = true;
  o.speaking_reach = 0;  // the centre frame alone (the Fig. 3.2 rule has its own test)
  WindowDataset tr(recs, whole(recs), o);
  CHECK(tr.size().value() == 20 + 15);
  for (size_t i = 0; i < tr.size().value(); ++i) {
    auto [r, t] = tr.anchor(i);
    CHECK((*recs)[r].speaking[t].item<bool>());
  }
  // Motion window ±2 (stacked targets) excludes anchors whose window touches the masked frame.
  WindowDatasetOptions m;
  m.feature_window = {0, 0};
  m.motion_window = WindowSpec::context(2);
  WindowDataset st(recs, {{1, 0, 30}}, m);
  CHECK(st.size().value() == 30 - 5);
  // Post-filter blocks: 10 frames, hop 5, inside the segment only (drop), motion only.
  WindowDatasetOptions pf;
  pf.with_features = false;
  pf.motion_window = WindowSpec::block(10);
  pf.hop = 5;
  pf.edge = EdgeRule::kDrop;
  WindowDataset blocks(recs, {{0, 0, 40}}, pf);
  CHECK(blocks.size().value() == 7);  // starts 0, 5, ..., 30
  auto bb = blocks.get_batch(std::vector<size_t>{6});
  CHECK_FALSE(bb.features.defined());
  CHECK(bb.motion.sizes() == torch::IntArrayRef({1, 10}));
  CHECK(bb.motion[0][0].item<float>() == 30.5f);
  CHECK(bb.motion[0][9].item<float>() == 39.5f);
  CHECK(bb.motion_inside.all().item<bool>());
  CHECK_THROWS_AS(ds.get_batch(std::vector<size_t>{69}), motion::ShapeError);
}

TEST_CASE("seeded sampler: same seed same batches, epochs differ, covers everything", "[dataset]") {
  auto recs = corpus();
  WindowDataset ds(recs, whole(recs), {});
  auto run = [&](uint64_t seed, int epochs) {
    std::vector<std::vector<int64_t>> frames;
    auto loader = torch::data::make_data_loader(
        ds, SeededRandomSampler(ds.size().value(), seed), torch::data::DataLoaderOptions(16));
    for (int e = 0; e < epochs; ++e) {
      std::vector<int64_t> ep;
      for (WindowBatch& b : *loader) {
        CHECK(b.features.size(0) <= 16);
        for (int64_t k = 0; k < b.frame.size(0); ++k)
          ep.push_back(b.recording[k].item<int64_t>() * 1000 + b.frame[k].item<int64_t>());
      }
      frames.push_back(ep);
    }
    return frames;
  };
  auto a = run(7, 2), b = run(7, 2), c = run(8, 1);
  CHECK(a == b);
  CHECK(a[0] != a[1]);
  CHECK(a[0] != c[0]);
  std::set<int64_t> seen(a[0].begin(), a[0].end());
  CHECK(seen.size() == ds.size().value());
  CHECK(a[0].size() == ds.size().value());
  // save / load resumes mid-epoch exactly.
  SeededRandomSampler s(100, 3);
  s.reset();
  s.next(10);
  torch::serialize::OutputArchive out;
  s.save(out);
  auto expect = s.next(10).value();
  std::stringstream buf;
  out.save_to(buf);
  torch::serialize::InputArchive in;
  in.load_from(buf);
  SeededRandomSampler r(1, 0);
  r.load(in);
  CHECK(r.next(10).value() == expect);
}

TEST_CASE("sequence dataset: padding, masks and carried state order", "[dataset]") {
  auto recs = corpus();
  SequenceDatasetOptions o;
  o.chunk_length = 16;
  o.speaking_only = true;
  o.speaking_reach = 0;
  SequenceDataset ds(recs, whole(recs), o);
  REQUIRE(ds.size().value() == 3 + 2);  // 40 = 16+16+8, 30 = 16+14
  auto b = ds.get_batch(std::vector<size_t>{2, 4, kNoChunk});
  REQUIRE(b.features.sizes() == torch::IntArrayRef({3, 14, 2}));
  CHECK(b.lengths[0].item<int64_t>() == 8);
  CHECK(b.lengths[1].item<int64_t>() == 14);
  CHECK(b.lengths[2].item<int64_t>() == 0);
  CHECK(b.mask.sum(1)[0].item<int64_t>() == 8);
  CHECK(b.features[0][7][0].item<float>() == 39.0f);
  CHECK(b.features[0][8].abs().sum().item<float>() == 0);  // padding is zero
  CHECK(b.motion[1][0][0].item<float>() == 1016.5f);
  CHECK_FALSE(b.first[0].item<bool>());
  CHECK(b.recording[2].item<int64_t>() == -1);
  // loss_mask: speaking (r0 frames >= 20 all in chunk 2) and valid.
  CHECK(b.loss_mask[0].sum().item<int64_t>() == 8);
  CHECK(b.loss_mask[1].sum().item<int64_t>() == 14);  // r1 frames 16..29 speak (>= 15)

  // Carried state: each row walks whole segments in order; every chunk exactly once.
  CarriedStateSampler cs(ds, 2, 11);
  cs.reset();
  std::vector<std::vector<size_t>> rows(2);
  while (auto idx = cs.next(2))
    for (size_t r = 0; r < 2; ++r)
      if ((*idx)[r] != kNoChunk) rows[r].push_back((*idx)[r]);
  std::set<size_t> all;
  for (const auto& row : rows) {
    for (size_t k = 0; k < row.size(); ++k) {
      all.insert(row[k]);
      const auto& c = ds.chunks()[row[k]];
      if (!c.chunk.first) {  // continues the previous chunk of the same row
        const auto& p = ds.chunks()[row[k - 1]];
        CHECK(p.segment == c.segment);
        CHECK(p.chunk.end == c.chunk.begin);
      }
    }
  }
  CHECK(all.size() == ds.size().value());
  CHECK_THROWS_AS(cs.next(3), motion::ShapeError);
}

TEST_CASE("speaking rule of Fig. 3.2 on a hand-made mask", "[dataset]") {
  // 200 frames: listening 0..9, speaking 10..119, listening 120..125, speaking 126..199.
  Recording rec;
  rec.subject = "S";
  rec.id = "fig32";
  rec.fps = 100;
  const int64_t T = 200;
  rec.features = torch::arange(T, torch::kFloat32).unsqueeze(1);
  rec.motion = torch::zeros({T, 1});
  rec.speaking = torch::zeros({T}, torch::kBool);
  rec.speaking.slice(0, 10, 120).fill_(true);
  rec.speaking.slice(0, 126, T).fill_(true);
  rec.valid = torch::ones({T}, torch::kBool);
  rec.motion_channels = {"m"};
  // By hand: t qualifies when t-20..t+20 (inside the recording) all speak: 30..99 and 146..199.
  std::set<int64_t> expect;
  for (int64_t t = 30; t <= 99; ++t) expect.insert(t);
  for (int64_t t = 146; t < T; ++t) expect.insert(t);
  auto mask = speaking_contexts(rec.speaking, 20);
  std::set<int64_t> got;
  for (int64_t t = 0; t < T; ++t)
    if (mask[t].item<bool>()) got.insert(t);
  CHECK(got == expect);
  CHECK(torch::equal(speaking_contexts(rec.speaking, 0), rec.speaking));
  CHECK_THROWS_AS(speaking_contexts(rec.speaking, -1), motion::UsageError);
  CHECK_THROWS_AS(speaking_contexts(rec.speaking.to(torch::kInt64), 2), motion::ShapeError);

  auto recs = std::make_shared<const std::vector<Recording>>(std::vector<Recording>{rec});
  WindowDatasetOptions o;  // ±25 context, the default reach 20
  o.speaking_only = true;
  REQUIRE(o.speaking_reach == 20);
  WindowDataset ds(recs, {{0, 0, T}}, o);
  std::set<int64_t> anchors;
  for (size_t i = 0; i < ds.size().value(); ++i) anchors.insert(ds.anchor(i).second);
  CHECK(anchors == expect);
  // Frame 30's context 5..55 has its 5 outermost frames (5..9) listening: used. Frame 29's
  // frame 9 is at t - 20: not used.
  CHECK(anchors.count(30) == 1);
  CHECK(anchors.count(29) == 0);
  auto b = ds.get_batch(std::vector<size_t>{0});
  CHECK(b.features[0][0].item<float>() == 5.0f);
  // The centre-only rule keeps every speaking frame.
  o.speaking_reach = 0;
  WindowDataset centre(recs, {{0, 0, T}}, o);
  CHECK(centre.size().value() == 110 + 74);
  // Sequences: the loss mask follows the same rule.
  SequenceDatasetOptions so;
  so.chunk_length = T;
  so.speaking_only = true;
  SequenceDataset seq(recs, {{0, 0, T}}, so);
  auto sb = seq.get_batch(std::vector<size_t>{0});
  CHECK(torch::equal(sb.loss_mask[0], mask));
}
