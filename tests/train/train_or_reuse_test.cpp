// train::train_or_reuse: a finished folder is reused only for the same training key (the
// weights file untouched, the same predictions), retrained when a setting or the data change,
// loaded as it is with Reuse::load_only; and the key follows every input it names.
#include <ATen/CPUGeneratorImpl.h>
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <iterator>
#include <unistd.h>

#include "common/scratch_dir.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/nn/run_sequence.h"
#include "libmotion/train/train_or_reuse.h"

namespace fs = std::filesystem;
using namespace motion;

namespace {

std::string fresh_dir(const std::string& name) {
  auto d = ::motion::testing::scratch_path("reuse_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

std::string bytes(const std::string& path) {
  std::ifstream in(path, std::ios::binary);
  return {std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>()};
}

// y = x·A: a relation a regressor learns.
std::vector<data::Sequence> sequences(int64_t n, uint64_t seed) {
  torch::manual_seed(static_cast<int64_t>(seed));
  const auto a = torch::tensor({{0.5f, -1.0f}, {0.2f, 0.3f}, {-0.4f, 0.1f}});
  std::vector<data::Sequence> out;
  for (int64_t i = 0; i < n; ++i) {
    data::Sequence q;
    q.subject = "s";
    q.id = "r" + std::to_string(i);
    q.fps = 100;
    q.x = torch::randn({60, 3});
    q.y = q.x.mm(a);
    q.speaking = torch::ones({60}, torch::kBool);
    q.valid = torch::ones({60}, torch::kBool);
    out.push_back(q);
  }
  return out;
}

const char* kModel = "type: regressor\nfeature_dim: 3\ncontext: 1\noutput_dim: 2\nhidden: [8]\n";
const char* kTrain = "epochs: 2\nbatch_size: 32\nlearning_rate: 1.0e-2\npatience: 0\ndeterministic: true\nprogress: 0\n";

}  // namespace

TEST_CASE("train_or_reuse: reuse by key, retrain on change, load_only", "[train_or_reuse]") {
  const auto dir = fresh_dir("keyed");
  const auto model = core::ConfigNode::load_string(kModel, "model.yaml");
  const auto train = core::ConfigNode::load_string(kTrain, "train.yaml");
  const auto tr = sequences(3, 1), va = sequences(1, 2);
  auto net = train::train_or_reuse(model, train, tr, va, dir + "/m", "m");
  REQUIRE(fs::exists(dir + "/m/model.pt"));
  const auto key = bytes(dir + "/m/key.txt");
  CHECK(key == train::training_key(model, train, tr, va) + "\n");
  const auto weights = bytes(dir + "/m/model.pt");
  const auto y1 = nn::run_sequence(*net, tr.front().x);

  // Same inputs: loaded, not trained (the weights file is byte for byte the same), same output.
  auto again = train::train_or_reuse(model, train, tr, va, dir + "/m", "m");
  CHECK(bytes(dir + "/m/model.pt") == weights);
  CHECK(torch::equal(nn::run_sequence(*again, tr.front().x), y1));

  // Another seed: another key, trained afresh.
  const auto train2 = core::ConfigNode::load_string(std::string(kTrain) + "seed: 7\n", "train.yaml");
  CHECK(train::training_key(model, train2, tr, va) != train::training_key(model, train, tr, va));
  train::train_or_reuse(model, train2, tr, va, dir + "/m", "m");
  CHECK(bytes(dir + "/m/model.pt") != weights);
  CHECK(bytes(dir + "/m/key.txt") == train::training_key(model, train2, tr, va) + "\n");

  // Other data: another key.
  auto tr2 = tr;
  tr2.front().y = tr2.front().y + 1e-3;
  CHECK(train::training_key(model, train, tr2, va) != train::training_key(model, train, tr, va));
  CHECK(train::training_key(model, train, tr, va, "x") != train::training_key(model, train, tr, va));

  // load_only: whatever the key, the folder is read and left alone; IoError when empty.
  const auto now = bytes(dir + "/m/model.pt");
  train::train_or_reuse(model, train, tr2, va, dir + "/m", "m", {}, train::Reuse::load_only);
  CHECK(bytes(dir + "/m/model.pt") == now);
  CHECK_THROWS_AS(train::train_or_reuse(model, train, tr, va, dir + "/none", "none", {}, train::Reuse::load_only),
                  IoError);
  fs::remove_all(dir);
}

TEST_CASE("sequence_dataset: frame items of whole sequences; a frame rate of 0 is not known, a "
          "negative one is refused", "[train_or_reuse]") {
  auto seqs = sequences(2, 3);
  nn::DataLayout layout;
  layout.input_before = layout.input_after = 1;
  const auto ds = train::sequence_dataset(seqs, layout);
  CHECK(ds.size() == 120);
  CHECK(ds.input_dim() == 9);
  seqs.front().fps = 0;  // arrays: no time base
  CHECK(train::sequence_dataset(seqs, layout).size() == 120);
  seqs.front().fps = -20;
  CHECK_THROWS_AS(train::sequence_dataset(seqs, layout), ShapeError);
  seqs.front().fps = std::nan("");
  CHECK_THROWS_AS(train::sequence_dataset(seqs, layout), ShapeError);
}
