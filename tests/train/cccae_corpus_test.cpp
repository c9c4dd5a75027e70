// CCCAE α = 1 vs α = 0 on a datagen UoE corpus with the thesis's input (thesis ch. 3): raw 4 kHz
// waveform vectors, 100 samples (25 ms) per 100-fps frame. A plain AE spends its small
// bottleneck on reconstructing the waveform; the CCA term makes it keep what goes with the head
// motion. Scored with eval::local_cca on a held-out recording.
#include <catch2/catch.hpp>
#include <torch/torch.h>
#include <unistd.h>

#include <filesystem>
#include <string>

#include "common/scratch_dir.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/synth/corpus.h"
#include "libmotion/eval/cca.h"
#include "libmotion/nn/cccae.h"
#include "libmotion/train/dataset.h"
#include "libmotion/train/trainer.h"

using namespace motion;
namespace fs = std::filesystem;

namespace {

fs::path fresh(const std::string& name) {
  fs::path d = ::motion::testing::scratch_path("cccae_corpus_" + name);
  fs::remove_all(d);
  return d;
}

}  // namespace

TEST_CASE("CCCAE on datagen waveform frames, per-element mean reconstruction: alpha = 1 keeps clearly more head "
          "motion than alpha = 0",
          "[train][cccae][datagen]") {
  // The weighting under test: `reconstruction: mean` with α = 1 (eq. 3.1's sum with α = B·dx =
  // 50 000 at batch 500 and 100 dims; tests/nn/networks_test.cpp checks the equivalence).
  const fs::path root = fresh("uoe");
  data::synth::CorpusOptions co;
  co.layout = data::synth::Layout::kUoe;
  co.subjects = 1;
  co.recordings = 3;
  co.minutes = 0.5;
  co.seed = 11;
  co.sample_rate = 16000;
  data::synth::write_corpus(root.string(), co);
  data::LoadConfig lc;  // wave features: 100 samples at 4 kHz per 100-fps frame
  const data::Corpus c = data::load_corpus(data::Layout::kUoe, root.string(), lc);
  REQUIRE(c.recordings.size() == 3);
  REQUIRE(c.recordings[0].features.size(1) == 100);

  // rec01 + rec02 train, rec03 held out; features standardised on the training frames.
  auto xtr = torch::cat({c.recordings[0].features, c.recordings[1].features});
  auto ytr = torch::cat({c.recordings[0].motion, c.recordings[1].motion});
  auto mean = xtr.mean(0), sd = xtr.std(0) + 1e-6;
  auto ymean = ytr.mean(0), ysd = ytr.std(0) + 1e-6;
  xtr = (xtr - mean) / sd;
  ytr = (ytr - ymean) / ysd;
  auto xte = (c.recordings[2].features - mean) / sd;
  auto yte = c.recordings[2].motion.to(torch::kDouble);
  train::TensorDataset ds(xtr, ytr);

  double score[2];
  for (int a = 0; a < 2; ++a) {
    torch::manual_seed(5);
    auto m = std::make_shared<nn::CccaeImpl>(nn::CccaeOptions(100)
                                                 .hidden({256, 128})
                                                 .bottleneck(3)
                                                 .alpha(a)
                                                 .reconstruction(nn::Reconstruction::kMean));
    train::TrainerOptions o;
    o.epochs = 10;
    o.batch_size = 500;
    o.learning_rate = 1e-3;
    o.progress = 0;
    o.seed = 5;
    const fs::path dir = fresh("run" + std::to_string(a));
    fs::create_directories(dir);
    train::Trainer tr(m, o, dir.string());
    tr.fit(ds);
    torch::NoGradGuard ng;
    m->eval();
    auto z = m->encode(xte).to(torch::kDouble);
    score[a] = eval::local_cca(z, yte).score;
    fs::remove_all(dir);
  }
  fs::remove_all(root);
  WARN("datagen uoe, 4 kHz waveform frames, held-out recording: local CCA bottleneck vs head "
       "motion: alpha=0 "
       << score[0] << ", alpha=1 " << score[1]);
  // Measured (corpus seeds 11, 3, 4; torch seeds 5, 1, 9): alpha=0 0.006-0.02, alpha=1
  // 0.11-0.14. The plain AE's bottleneck is uncorrelated with the motion.
  CHECK(score[0] < 0.05);
  CHECK(score[1] > score[0] + 0.08);
}
