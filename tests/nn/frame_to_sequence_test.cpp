// overlap_blocks: the synthesis step of the chapter-5 frame-to-sequence regressor.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/nn/frame_to_sequence.h"

using namespace motion;
using namespace motion::nn;

namespace {
// Block t of y: frames t − before .. t − before + L − 1; frames outside y are filled with a
// value far from y (they must be dropped, not averaged in).
torch::Tensor cut_blocks(const torch::Tensor& y, int64_t length, int64_t before) {
  const int64_t t = y.size(0), d = y.size(1);
  auto b = torch::full({t, length, d}, 1e6, torch::kFloat32);
  for (int64_t s = 0; s < t; ++s)
    for (int64_t j = 0; j < length; ++j) {
      const int64_t f = s - before + j;
      if (f >= 0 && f < t) b[s][j] = y[f];
    }
  return b.reshape({t, length * d});
}
}  // namespace

TEST_CASE("overlap_blocks: blocks cut from a sequence give the sequence back", "[nn][f2s]") {
  torch::manual_seed(3);
  for (auto [length, before] : {std::pair<int64_t, int64_t>{30, 15}, {10, 5}, {7, 0}, {7, 6}, {1, 0}}) {
    INFO("length " << length << " before " << before);
    for (int64_t t : {1, 5, 64}) {
      auto y = torch::randn({t, 4});
      auto out = overlap_blocks(cut_blocks(y, length, before), length, 4, before);
      REQUIRE(out.sizes() == y.sizes());
      CHECK(torch::allclose(out, y, 1e-5, 1e-6));
    }
  }
}

TEST_CASE("overlap_blocks: the mean of the covering block frames (per-frame loop)", "[nn][f2s]") {
  torch::manual_seed(4);
  const int64_t t = 23, length = 6, before = 2, d = 3;
  auto blocks = torch::randn({t, length * d}, torch::kFloat64);
  auto out = overlap_blocks(blocks, length, d, before).to(torch::kFloat64);
  auto acc = blocks.accessor<double, 2>();
  for (int64_t f = 0; f < t; ++f)
    for (int64_t k = 0; k < d; ++k) {
      double sum = 0;
      int n = 0;
      for (int64_t s = 0; s < t; ++s) {
        const int64_t j = f - s + before;  // frame f is frame j of block s
        if (j >= 0 && j < length) {
          sum += acc[s][j * d + k];
          ++n;
        }
      }
      CHECK(out[f][k].item<double>() == Approx(sum / n).epsilon(1e-6));
    }
}

TEST_CASE("overlap_blocks: bad shapes are ShapeErrors", "[nn][f2s]") {
  CHECK_THROWS_AS(overlap_blocks(torch::zeros({5, 7}), 2, 4, 0), ShapeError);
  CHECK_THROWS_AS(overlap_blocks(torch::zeros({5}), 2, 4, 0), ShapeError);
  CHECK_THROWS_AS(overlap_blocks(torch::zeros({5, 8}), 2, 4, 2), ShapeError);
  CHECK_THROWS_AS(overlap_blocks(torch::zeros({5, 8}), 2, 4, -1), ShapeError);
}
