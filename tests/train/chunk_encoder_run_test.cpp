// train::load_chunk_encoder: a finished postfilter run as FGD's feature space (docs/metrics.md).
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <fstream>
#include <string>

#include "common/scratch_dir.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/weights.h"
#include "libmotion/train/chunk_encoder_run.h"

namespace {
void write(const std::string& path, const std::string& text) { std::ofstream(path) << text; }
}  // namespace

TEST_CASE("A postfilter run loads as a chunk encoder equal to its network's bottleneck", "[chunk_encoder]") {
  const std::string model = "type: postfilter\nwindow: 6\nhop: 3\ndim: 2\nhidden: [8]\nbottleneck: 3\n";
  const std::string dir = motion::testing::fresh_dir("fgd_run").string();
  write(dir + "/config.yaml",
        "model:\n  type: postfilter\n  window: 6\n  hop: 3\n  dim: 2\n  hidden: [8]\n  bottleneck: 3\n");
  torch::manual_seed(11);
  auto net = std::dynamic_pointer_cast<motion::nn::PostFilterAeImpl>(
      motion::nn::build_network(motion::core::ConfigNode::load_string(model)));
  REQUIRE(net);
  motion::nn::save_weights(*net, dir + "/model.pt");

  const auto run = motion::train::load_chunk_encoder(dir);
  CHECK(run.encoder.window == 6);
  CHECK(run.encoder.dims == 2);
  CHECK(run.encoder.codes == 3);
  CHECK(run.encoder.source == dir);
  CHECK_FALSE(run.motion_norm.fitted());
  // The loaded weights, not a fresh initialisation: the codes equal the saved network's.
  const auto chunks = torch::randn({5, 12}, torch::kFloat64);
  torch::NoGradGuard ng;
  net->eval();
  const auto want = net->encode(chunks.to(torch::kFloat)).to(torch::kFloat64);
  const auto got = run.encoder.encode(chunks);
  CHECK(got.scalar_type() == torch::kFloat64);
  CHECK(torch::allclose(got, want, 0, 0));

  // Not a postfilter run: the model key is named.
  const std::string other = motion::testing::fresh_dir("not_fgd_run").string();
  write(other + "/config.yaml",
        "model:\n  type: regressor\n  feature_dim: 2\n  context: 1\n  output_dim: 3\n  hidden: [5]\n");
  motion::nn::save_weights(*net, other + "/model.pt");
  try {
    motion::train::load_chunk_encoder(other);
    FAIL("a non-postfilter run was accepted");
  } catch (const motion::ConfigError& e) {
    CHECK_THAT(e.what(), Catch::Contains("model.type") && Catch::Contains("postfilter"));
  }
  CHECK_THROWS_AS(motion::train::load_chunk_encoder(dir + "/absent"), motion::IoError);
}
