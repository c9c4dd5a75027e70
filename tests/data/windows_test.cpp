#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/data/windows.h"

using namespace motion::data;

namespace {

// Reference: explicit per-position loop.
torch::Tensor reference(const torch::Tensor& x, const std::vector<int64_t>& anchors, WindowSpec w,
                        EdgeRule rule, int64_t begin, int64_t end) {
  auto out = torch::zeros({static_cast<int64_t>(anchors.size()), w.size(), x.size(1)}, x.dtype());
  for (size_t b = 0; b < anchors.size(); ++b)
    for (int64_t k = 0; k < w.size(); ++k) {
      int64_t t = anchors[b] - w.before + k;
      if (t < begin || t >= end) {
        if (rule == EdgeRule::kZero) continue;
        t = t < begin ? begin : end - 1;
      }
      out[static_cast<int64_t>(b)][k] = x[t];
    }
  return out;
}

}  // namespace

TEST_CASE("context windows at the edges: clamp and zero", "[windows]") {
  auto x = torch::arange(40, torch::kFloat32).reshape({20, 2});  // row t = (2t, 2t+1)
  const std::vector<int64_t> anchors{5, 6, 7, 10, 14, 15};
  const WindowSpec w = WindowSpec::context(3);
  for (EdgeRule rule : {EdgeRule::kClamp, EdgeRule::kZero}) {
    auto got = gather_windows(x, torch::tensor(anchors), w, rule, 5, 16);
    CHECK(torch::equal(got, reference(x, anchors, w, rule, 5, 16)));
  }
  // Spot values: anchor 5 with clamp repeats row 5 three times before it.
  auto c = gather_windows(x, torch::tensor(std::vector<int64_t>{5}), w, EdgeRule::kClamp, 5, 16);
  CHECK(c[0][0][0].item<float>() == 10);
  CHECK(c[0][2][0].item<float>() == 10);
  CHECK(c[0][3][0].item<float>() == 10);
  CHECK(c[0][4][0].item<float>() == 12);
  auto z = gather_windows(x, torch::tensor(std::vector<int64_t>{15}), w, EdgeRule::kZero, 5, 16);
  CHECK(z[0][3][0].item<float>() == 30);
  CHECK(z[0][4].abs().sum().item<float>() == 0);
  auto inside = window_inside(torch::tensor(std::vector<int64_t>{15}), w, 5, 16);
  CHECK(inside.sum().item<int64_t>() == 4);
  // Drop: anchors too close to an edge are not produced, and gather refuses them.
  auto a = anchor_frames(5, 16, w, 1, EdgeRule::kDrop);
  CHECK(a.front() == 8);
  CHECK(a.back() == 12);
  CHECK(a.size() == 5);
  CHECK_THROWS_AS(gather_windows(x, torch::tensor(std::vector<int64_t>{6}), w, EdgeRule::kDrop, 5, 16),
                  motion::ShapeError);
  CHECK_THROWS_AS(gather_windows(x, torch::tensor(std::vector<int64_t>{4}), w, EdgeRule::kClamp, 5, 16),
                  motion::ShapeError);
  // 51-frame windows (ch. 3) on a short sequence still equal the reference.
  auto y = torch::randn({30, 3});
  std::vector<int64_t> all(30);
  for (int64_t t = 0; t < 30; ++t) all[t] = t;
  CHECK(torch::equal(gather_windows(y, torch::tensor(all), WindowSpec::context(25)),
                     reference(y, all, WindowSpec::context(25), EdgeRule::kClamp, 0, 30)));
}

TEST_CASE("anchors, blocks and chunks", "[windows]") {
  auto keep = torch::zeros({20}, torch::kBool);
  keep.slice(0, 4, 9).fill_(true);
  CHECK(anchor_frames(0, 20, {0, 0}, 2, EdgeRule::kClamp, keep) == std::vector<int64_t>{4, 6, 8});
  // Post-filter blocks 50 / 25 over 130 frames: 0, 25, 50, and one more ending at 130.
  CHECK(block_starts(0, 130, 50, 25) == std::vector<int64_t>{0, 25, 50, 75, 80});
  CHECK(block_starts(0, 125, 50, 25) == std::vector<int64_t>{0, 25, 50, 75});
  CHECK(block_starts(0, 130, 50, 25, false) == std::vector<int64_t>{0, 25, 50, 75});
  CHECK(block_starts(0, 40, 50, 25).empty());
  CHECK(block_starts(10, 70, 30, 30) == std::vector<int64_t>{10, 40});
  auto ch = sequence_chunks(3, 25, 10);
  REQUIRE(ch.size() == 3);
  CHECK(ch[0].first);
  CHECK_FALSE(ch[1].first);
  CHECK(ch[2].begin == 23);
  CHECK(ch[2].end == 25);
  CHECK(sequence_chunks(3, 25, 10, 5).size() == 2);
  CHECK(edge_rule_from_string("zero") == EdgeRule::kZero);
  CHECK_THROWS_AS(edge_rule_from_string("wrap"), motion::UsageError);
}
