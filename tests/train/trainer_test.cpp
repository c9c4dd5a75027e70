// Trainer: windows, learning, metrics log, early stopping, layer-wise pre-training, SIGINT,
// exact resume after an abrupt stop, and the CCCAE's CCA term on a planted relation.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <torch/torch.h>
#include <unistd.h>

#include <csignal>
#include <filesystem>
#include <fstream>
#include <map>

#include "common/scratch_dir.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/eval/cca.h"
#include "libmotion/nn/cccae.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/regressor.h"
#include "libmotion/nn/weights.h"
#include "libmotion/data/recording.h"
#include "libmotion/train/dataset.h"
#include "libmotion/train/trainer.h"

using namespace motion;
using namespace ::motion::train;
namespace fs = std::filesystem;

namespace {

std::string fresh_dir(const std::string& name) {
  auto d = ::motion::testing::scratch_path("train_test_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d.string();
}

std::vector<std::string> lines_of(const std::string& path) {
  std::vector<std::string> out;
  std::ifstream in(path);
  std::string l;
  while (std::getline(in, l)) out.push_back(l);
  return out;
}

// y_t = A·x_t + noise, a learnable relation.
TensorDataset linear_data(int64_t n, uint64_t seed) {
  auto g = at::make_generator<at::CPUGeneratorImpl>(seed);
  auto x = torch::randn({n, 6}, g);
  auto a = torch::tensor({{1.0f, -0.5f}, {0.3f, 0.8f}, {0.0f, 0.2f}, {-1.0f, 0.1f}, {0.5f, 0.5f},
                          {0.2f, -0.7f}});
  auto y = x.mm(a) + 0.05 * torch::randn({n, 2}, g);
  return TensorDataset(x, y);
}

std::shared_ptr<nn::RegressorImpl> small_regressor(double dropout = 0) {
  return std::make_shared<nn::RegressorImpl>(nn::RegressorOptions(6)
                                                 .context(0)
                                                 .output_dim(2)
                                                 .hidden({nn::LayerSpec::linear(16),
                                                          nn::LayerSpec::linear(8)})
                                                 .dropout(dropout));
}

bool same_weights(torch::nn::Module& a, torch::nn::Module& b) {
  auto pa = a.named_parameters();
  auto pb = b.named_parameters();
  for (auto& p : pa)
    if (!torch::equal(p.value(), pb[p.key()])) return false;
  return true;
}

}  // namespace

TEST_CASE("LayoutDataset cuts corpus items as a network layout asks", "[train][data]") {
  auto x = torch::arange(10, torch::kFloat).view({10, 1});
  auto y = torch::arange(10, torch::kFloat).view({10, 1}) * 10;
  auto speaking = torch::ones({10}, torch::kBool);
  speaking[3] = false;
  auto rec = [&](const torch::Tensor& f, const torch::Tensor& m, const torch::Tensor& sp) {
    data::Recording r;
    r.subject = "S";
    r.id = "r";
    r.fps = 100;
    r.features = f;
    r.motion = m;
    r.speaking = sp;
    r.valid = torch::ones({m.size(0)}, torch::kBool);
    r.motion_channels = {"m"};
    return r;
  };
  auto one = std::make_shared<std::vector<data::Recording>>();
  one->push_back(rec(x, y, speaking));
  nn::DataLayout l;
  l.input_before = 2;
  l.input_after = 1;
  l.target_after = 1;
  // The cutting itself is tested with the centre-frame speaking rule (speaking_reach 0); Fig. 3.2's
  // t ± 20 rule (the default) would leave these 10 frames without an item, so it is checked below
  // with a reach of 2 that the 10 frames can show.
  LayoutOptions centre;
  centre.speaking_reach = 0;
  LayoutDataset d(one, {{0, 0, 10}}, l, centre);
  CHECK(!d.sequences());
  CHECK(d.size() == 9);  // the listening frame 3 is no item
  CHECK(d.input_dim() == 4);
  CHECK(d.target_dim() == 2);
  auto b = d.get(torch::tensor({0, 8}, torch::kLong));  // frames 0 and 9
  CHECK(torch::equal(b.input, torch::tensor({{0.f, 0.f, 0.f, 1.f}, {7.f, 8.f, 9.f, 9.f}})));
  CHECK(torch::equal(b.target, torch::tensor({{0.f, 10.f}, {90.f, 90.f}})));
  CHECK(!b.mask.defined());
  LayoutOptions all;
  all.speaking_only = false;
  CHECK(LayoutDataset(one, {{0, 0, 10}}, l, all).size() == 10);
  // Speaking within ±2 of the anchor: frames 1..5 see the listening frame 3; 0, 6, 7, 8, 9 remain
  // (the reach is clipped at the recording's ends).
  LayoutOptions reach2;
  reach2.speaking_reach = 2;
  LayoutDataset r2(one, {{0, 0, 10}}, l, reach2);
  REQUIRE(r2.size() == 5);
  CHECK(torch::equal(r2.get(torch::tensor({0, 1, 4}, torch::kLong)).target.select(1, 0),
                     torch::tensor({0.f, 60.f, 90.f})));
  CHECK(LayoutOptions().speaking_reach == 20);  // Fig. 3.2's rule is the default
  // Sequence items: chunks of 4 frames with a context per frame; every frame is in the chunk,
  // the listening one is masked out of the loss.
  auto two = std::make_shared<std::vector<data::Recording>>(*one);
  two->push_back(rec(x + 100, y, torch::ones({10}, torch::kBool)));
  l.target_after = 0;
  l.sequence_length = 4;
  LayoutOptions so;
  so.min_length = 4;
  so.speaking_reach = 0;
  LayoutDataset s(two, {{0, 0, 10}, {1, 0, 10}}, l, so);
  CHECK(s.sequences());
  CHECK(s.size() == 4);  // two full chunks per 10-frame recording
  CHECK(s.input_dim() == 4);
  auto sb = s.get(torch::tensor({0, 2}, torch::kLong));
  CHECK(sb.input.sizes() == std::vector<int64_t>{2, 4, 4});
  CHECK(torch::equal(sb.input[1][0], torch::tensor({100.f, 100.f, 100.f, 101.f})));
  CHECK(torch::equal(sb.input[0][3], torch::tensor({1.f, 2.f, 3.f, 4.f})));
  CHECK(torch::equal(sb.target[0].reshape(-1), torch::tensor({0.f, 10.f, 20.f, 30.f})));
  CHECK(torch::equal(sb.mask, torch::tensor({{true, true, true, false}, {true, true, true, true}})));
  // The target variance counts loss frames only: recording 0 without frame 3, recording 1 all.
  {
    std::vector<float> v;
    for (int k : {0, 1, 2, 4, 5, 6, 7, 0, 1, 2, 3, 4, 5, 6, 7}) v.push_back(10.f * k);
    auto t = torch::tensor(v, torch::kDouble);
    CHECK(s.target_variance()[0].item<double>() ==
          Approx(t.var(0, /*unbiased=*/false).item<double>()).epsilon(1e-5));
  }
  // Post-filter layout takes its inputs from the motion.
  nn::DataLayout pf;
  pf.target_is_input = true;
  pf.input_after = pf.target_after = 2;
  auto motion_only = std::make_shared<std::vector<data::Recording>>();
  motion_only->push_back(rec(torch::zeros({10, 0}), y, speaking));
  LayoutDataset p(motion_only, {{0, 0, 10}}, pf, centre);
  auto pb = p.get(torch::tensor({1}, torch::kLong));
  CHECK(torch::equal(pb.input, pb.target));
  CHECK(torch::equal(pb.input, torch::tensor({{10.f, 20.f, 30.f}})));
  auto bad = std::make_shared<std::vector<data::Recording>>();
  bad->push_back(rec(x, y.slice(0, 0, 9), speaking.slice(0, 0, 9)));
  CHECK_THROWS_AS(LayoutDataset(bad, {{0, 0, 9}}, l, centre), ShapeError);
  CHECK_THROWS_AS(d.get(torch::tensor({9}, torch::kLong)), ShapeError);
}

TEST_CASE("Trainer learns, logs one JSON line per epoch and saves the final model",
          "[train]") {
  torch::manual_seed(1);
  auto dir = fresh_dir("learn");
  auto model = small_regressor();
  TrainerOptions o;
  o.epochs = 30;
  o.batch_size = 32;
  o.learning_rate = 3e-3;
  o.progress = 0;
  Trainer t(model, o, dir);
  auto train = linear_data(512, 1);
  auto valid = linear_data(128, 2);
  auto r = t.fit(train, &valid);
  CHECK(!r.interrupted);
  CHECK(r.steps == 30 * 16);
  auto lines = lines_of(dir + "/metrics.jsonl");
  REQUIRE(lines.size() == 30);
  auto first = nlohmann::json::parse(lines.front());
  auto last = nlohmann::json::parse(lines.back());
  CHECK(last["epoch"] == 30);
  CHECK(last["stage"] == "full");
  const double v_first = first["valid_loss"].get<double>();
  const double v_last = last["valid_loss"].get<double>();
  CHECK(v_last < 0.1 * v_first);
  CHECK(fs::exists(dir + "/model.pt"));
  CHECK(fs::exists(dir + "/checkpoint.pt"));
  auto reloaded = small_regressor();
  nn::load_weights(*reloaded, dir + "/model.pt");
  CHECK(same_weights(*reloaded, *model));
}

TEST_CASE("Early stopping stops after `patience` epochs without improvement", "[train]") {
  auto dir = fresh_dir("early");
  TrainerOptions o;
  o.epochs = 50;
  o.batch_size = 64;
  o.patience = 2;
  o.min_delta = 1e9;  // nothing after the first epoch counts as an improvement
  o.progress = 0;
  Trainer t(small_regressor(), o, dir);
  auto train = linear_data(256, 3);
  auto valid = linear_data(64, 4);
  auto r = t.fit(train, &valid);
  CHECK(r.early_stopped);
  CHECK(r.best_epoch == 1);
  CHECK(lines_of(dir + "/metrics.jsonl").size() == 3);
}

TEST_CASE("restore_best: the final weights are the best validation epoch's, or the last epoch's",
          "[train]") {
  // Validation data with the opposite relation (y = -A·x): the better the network fits its
  // training data, the worse it validates, so the best validation epoch is the first.
  auto train = linear_data(512, 5);
  const auto flipped = linear_data(128, 6);
  TensorDataset valid(flipped.inputs(), -flipped.targets());
  auto train_mse = [&](nn::RegressorImpl& m) {
    torch::NoGradGuard ng;
    return (m.forward(train.inputs()) - train.targets()).pow(2).mean().item<double>();
  };
  std::map<bool, double> fitted;
  for (const bool restore : {true, false}) {
    torch::manual_seed(2);
    auto dir = fresh_dir(restore ? "restore_best" : "restore_last");
    auto model = small_regressor();
    TrainerOptions o;
    o.epochs = 6;
    o.batch_size = 32;
    o.learning_rate = 3e-3;
    o.restore_best = restore;
    o.progress = 0;
    Trainer t(model, o, dir);
    auto r = t.fit(train, &valid);
    REQUIRE(r.best_epoch == 1);
    auto best = small_regressor();
    nn::load_weights(*best, dir + "/best.pt");
    auto saved = small_regressor();
    nn::load_weights(*saved, dir + "/model.pt");
    CHECK(same_weights(*saved, *model));
    CHECK(same_weights(*model, *best) == restore);
    fitted[restore] = train_mse(*model);
    if (!restore) CHECK(fitted[restore] < 0.5 * train_mse(*best));  // the last epoch fits its data better
  }
  CHECK(fitted[false] < 0.5 * fitted[true]);
}

TEST_CASE("Layer-wise pre-training trains each stage's layers only", "[train]") {
  torch::manual_seed(5);
  auto dir = fresh_dir("pretrain");
  auto model = small_regressor();
  auto before_out = model->named_parameters()["output.weight"].clone();
  auto before_h1 = model->named_parameters()["hidden1.weight"].clone();
  TrainerOptions o;
  o.epochs = 0;  // pre-training stages only
  o.pretrain_epochs = 2;
  o.batch_size = 64;
  o.progress = 0;
  Trainer t(model, o, dir);
  auto train = linear_data(256, 5);
  t.fit(train);
  auto lines = lines_of(dir + "/metrics.jsonl");
  REQUIRE(lines.size() == 2);  // one pre-training stage (hidden0 + its head) × 2 epochs
  CHECK(nlohmann::json::parse(lines[0])["stage"] == "pretrain0");
  CHECK(torch::equal(model->named_parameters()["output.weight"], before_out));
  CHECK(torch::equal(model->named_parameters()["hidden1.weight"], before_h1));
  CHECK(!torch::equal(model->named_parameters()["pretrain_head0.weight"],
                      small_regressor()->named_parameters()["pretrain_head0.weight"]));
}

TEST_CASE("Resume after an abrupt stop equals an uninterrupted run (deterministic)",
          "[train][resume]") {
  TrainerOptions o;
  o.epochs = 4;
  o.batch_size = 32;
  o.pretrain_epochs = 1;
  o.deterministic = true;
  o.checkpoint_every = 5;
  o.progress = 0;
  o.seed = 11;
  auto train = linear_data(300, 6);  // 9 batches per epoch
  auto valid = linear_data(64, 7);
  // Dropout makes the global RNG matter.
  torch::manual_seed(3);
  auto a = small_regressor(0.2);
  auto dir_a = fresh_dir("resume_a");
  Trainer ta(a, o, dir_a);
  ta.set_extra("stats", torch::arange(3));
  auto ra = ta.fit(train, &valid);
  REQUIRE(!ra.interrupted);

  // Stopped before the first checkpoint: nothing to resume from.
  {
    auto dir0 = fresh_dir("resume_none");
    Trainer t0(small_regressor(0.2), o, dir0);
    t0.set_step_hook([](int64_t step) { return step < 3; });
    REQUIRE(t0.fit(train, &valid).interrupted);
    Trainer t1(small_regressor(0.2), o, dir0);
    CHECK(!t1.resume());
  }
  // Mid-epoch in pre-training, just after a checkpoint, mid-epoch in the full stage, late.
  for (int64_t stop : {7, 11, 16, 23, 40}) {
    INFO("stopped after step " << stop);
    torch::manual_seed(3);
    auto b = small_regressor(0.2);
    auto dir_b = fresh_dir("resume_b" + std::to_string(stop));
    {
      Trainer tb(b, o, dir_b);
      tb.set_extra("stats", torch::arange(3));
      tb.set_step_hook([stop](int64_t step) { return step < stop; });  // "crash", no save
      REQUIRE(tb.fit(train, &valid).interrupted);
    }
    // Another process would start from scratch: fresh weights and a scrambled RNG.
    torch::manual_seed(999);
    auto c = small_regressor(0.2);
    Trainer tc(c, o, dir_b);
    REQUIRE(tc.resume());
    CHECK(torch::equal(tc.extra().at("stats"), torch::arange(3)));
    auto rc = tc.fit(train, &valid);
    CHECK(rc.steps == ra.steps);
    CHECK(same_weights(*c, *a));
    CHECK(lines_of(dir_b + "/metrics.jsonl").size() == lines_of(dir_a + "/metrics.jsonl").size());
  }
}

TEST_CASE("SIGINT saves a checkpoint and stops cleanly", "[train][signal]") {
  auto dir = fresh_dir("sigint");
  TrainerOptions o;
  o.epochs = 100;
  o.batch_size = 32;
  o.progress = 0;
  Trainer t(small_regressor(), o, dir);
  t.set_step_hook([](int64_t step) {
    if (step == 4) std::raise(SIGINT);
    return true;
  });
  auto train = linear_data(256, 8);
  FitResult r;
  {
    InterruptGuard guard;
    r = t.fit(train);
  }
  clear_interrupt();
  CHECK(r.interrupted);
  CHECK(r.steps == 4);
  CHECK(fs::exists(dir + "/checkpoint.pt"));
  CHECK(!fs::exists(dir + "/model.pt"));
  Trainer again(small_regressor(), o, dir);
  REQUIRE(again.resume());
}

TEST_CASE("CCCAE, per-element mean reconstruction: alpha = 1 gives a clearly higher local CCA with motion than alpha = 0",
          "[train][cccae]") {
  // The weighting under test: `reconstruction: mean` with α = 1, i.e. eq. 3.1's summed error
  // with α = B·dx (the same objective up to the factor B·dx, tests/nn/networks_test.cpp). Under
  // the sum with α = 1 the CCA term is B·dx = 20 000 times weaker here and hardly moves training.
  // Planted relation: 3-D smooth "motion" s_t is mixed weakly into 40-dim frames dominated by
  // 12 strong, smooth nuisance sources; a 6-dim bottleneck cannot keep everything, so the plain
  // AE keeps the nuisance (largest variance) and the CCCAE must keep s.
  auto g = at::make_generator<at::CPUGeneratorImpl>(42);
  auto smooth = [&](int64_t t, int64_t d, double a) {
    auto e = torch::randn({t, d}, g, torch::kDouble);
    auto out = torch::zeros({t, d}, torch::kDouble);
    for (int64_t i = 1; i < t; ++i) out[i] = a * out[i - 1] + e[i];
    return out / out.std(0, true, true);
  };
  const int64_t t = 8000;
  auto s = smooth(t, 3, 0.95);
  auto nuis = smooth(t, 12, 0.9) * 3.0;
  auto ws = torch::randn({3, 40}, g, torch::kDouble) * 0.3;
  auto wn = torch::randn({12, 40}, g, torch::kDouble);
  auto x = (s.mm(ws) + nuis.mm(wn) + 0.3 * torch::randn({t, 40}, g, torch::kDouble));
  x = ((x - x.mean(0)) / x.std(0, true, true)).to(torch::kFloat);
  auto y = s.to(torch::kFloat);
  const int64_t split = 6000;
  TensorDataset train(x.slice(0, 0, split), y.slice(0, 0, split));
  double score[2];
  for (int a = 0; a < 2; ++a) {
    torch::manual_seed(7);
    auto m = std::make_shared<nn::CccaeImpl>(
        nn::CccaeOptions(40).hidden({64}).bottleneck(6).alpha(a).reconstruction(nn::Reconstruction::kMean));
    TrainerOptions o;
    o.epochs = 12;
    o.batch_size = 500;
    o.learning_rate = 2e-3;
    o.progress = 0;
    Trainer tr(m, o, fresh_dir("cccae" + std::to_string(a)));
    tr.fit(train);
    torch::NoGradGuard ng;
    m->eval();
    auto z = m->encode(x.slice(0, split)).to(torch::kDouble);
    score[a] = eval::local_cca(z, y.slice(0, split).to(torch::kDouble)).score;
  }
  WARN("local CCA (test frames) bottleneck vs motion: alpha=0 " << score[0] << ", alpha=1 "
                                                                 << score[1]);
  CHECK(score[1] > score[0] + 0.2);
  CHECK(score[1] > 0.7);
}

TEST_CASE("Post-filter AE trains on clean windows and filters a stream", "[train][postfilter]") {
  torch::manual_seed(9);
  auto tt = torch::arange(3000, torch::kFloat) / 100.0;
  auto y = torch::stack({torch::sin(2.1 * tt), torch::sin(0.7 * tt + 1), torch::cos(1.3 * tt)}, 1);
  auto m = std::make_shared<nn::PostFilterAeImpl>(nn::PostFilterOptions().hidden({64}).bottleneck(16));
  auto recs = std::make_shared<std::vector<data::Recording>>(1);
  auto& rec = recs->front();
  rec.subject = "S";
  rec.id = "r";
  rec.fps = 100;
  rec.features = torch::zeros({y.size(0), 0});
  rec.motion = y;
  rec.speaking = rec.valid = torch::ones({y.size(0)}, torch::kBool);
  rec.motion_channels = {"a", "b", "c"};
  LayoutOptions every5;
  every5.hop = 5;
  LayoutDataset d(recs, {{0, 0, y.size(0)}}, m->layout(), every5);
  m->set_target_variance(d.target_variance());
  TrainerOptions o;
  o.epochs = 40;
  o.batch_size = 100;
  o.learning_rate = 2e-3;
  o.progress = 0;
  Trainer tr(m, o, fresh_dir("postfilter"));
  auto r = tr.fit(d);
  CHECK(r.last.train_loss < 0.05);
  // Filtering a noisy version brings it closer to the clean stream.
  auto noisy = y + 0.3 * torch::randn_like(y);
  auto filtered = m->filter(noisy);
  const double before = (noisy - y).pow(2).mean().item<double>();
  const double after = (filtered - y).pow(2).mean().item<double>();
  WARN("post-filter MSE to clean: noisy " << before << ", filtered " << after);
  CHECK(after < 0.5 * before);
}

TEST_CASE("load_weights: tensors of another shape or missing tensors are an error naming the file "
          "and the tensor, and leave the model unchanged", "[train]") {
  torch::manual_seed(5);
  auto dir = fresh_dir("load_weights");
  const std::string path = dir + "/model.pt";
  auto saved = small_regressor();  // 6 -> 16 -> 8 -> 2
  nn::save_weights(*saved, path);
  auto same = small_regressor();
  nn::load_weights(*same, path);
  CHECK(same_weights(*same, *saved));

  auto wider = std::make_shared<nn::RegressorImpl>(
      nn::RegressorOptions(6).context(0).output_dim(2).hidden({nn::LayerSpec::linear(16), nn::LayerSpec::linear(9)}));
  std::map<std::string, torch::Tensor> original;
  for (const auto& p : wider->named_parameters()) original[p.key()] = p.value().clone();
  std::string what;
  try {
    nn::load_weights(*wider, path);
  } catch (const IoError& e) {
    what = e.what();
  }
  INFO(what);
  CHECK(what.find(path) != std::string::npos);
  CHECK(what.find("[8, 16]") != std::string::npos);  // the file's shape
  CHECK(what.find("[9, 16]") != std::string::npos);  // the model's
  std::string name;
  for (const auto& p : wider->named_parameters())
    if (p.value().sizes().equals({9, 16})) name = p.key();
  REQUIRE(!name.empty());
  CHECK(what.find("'" + name + "'") != std::string::npos);
  for (const auto& p : wider->named_parameters()) {
    CHECK(p.value().sizes().equals(original[p.key()].sizes()));
    CHECK(torch::equal(p.value(), original[p.key()]));
  }

  auto deeper = std::make_shared<nn::RegressorImpl>(nn::RegressorOptions(6).context(0).output_dim(2).hidden(
      {nn::LayerSpec::linear(16), nn::LayerSpec::linear(8), nn::LayerSpec::linear(4)}));
  auto before = deeper->named_parameters().values().front().clone();
  CHECK_THROWS_AS(nn::load_weights(*deeper, path), IoError);
  CHECK_THROWS_WITH(nn::load_weights(*deeper, path), Catch::Contains(path));
  CHECK(torch::equal(deeper->named_parameters().values().front(), before));
  CHECK_THROWS_WITH(nn::load_weights(*deeper, dir + "/none.pt"), Catch::Contains("none.pt"));
}
