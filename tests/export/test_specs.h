#pragma once
// Small random pipelines of the thesis's shape (framing 100/40 at 4 kHz, normaliser, encoder,
// +-context, FNN or LSTM regressor, 50/25 post-filter, de-normaliser) for the export tests.
#include <torch/torch.h>

#include "libmotion/export/pipeline.h"
#include "libmotion/export/spec_io.h"

namespace motion::test {

inline exporting::Layer random_dense(int64_t in, int64_t out, const std::string& act, double scale = 1.0) {
  return exporting::Layer::dense(torch::randn({out, in}) * (scale / std::sqrt(static_cast<double>(in))),
                                 torch::randn({out}) * 0.1, act);
}

inline exporting::Layer random_lstm(int64_t in, int64_t hidden) {
  const double s = 1.0 / std::sqrt(static_cast<double>(hidden));
  return exporting::Layer::lstm(torch::rand({4 * hidden, in}) * 2 * s - s, torch::rand({4 * hidden, hidden}) * 2 * s - s,
                                torch::rand({4 * hidden}) * 2 * s - s, torch::rand({4 * hidden}) * 2 * s - s);
}

// lstm: the regressor has an LSTM layer (MR-like); otherwise dense only (M-like).
inline exporting::PipelineSpec small_spec(bool lstm, int64_t context = 25, int64_t emb = 6) {
  using exporting::Stage;
  exporting::PipelineSpec spec;
  spec.sample_rate = 4000;
  spec.fps = 100;
  spec.stages.push_back(Stage::framing(100, 40));
  spec.stages.push_back(Stage::normalize(torch::randn({100}) * 0.01, torch::rand({100}) * 0.2 + 0.05, "input"));
  spec.stages.push_back(Stage::network({random_dense(100, 24, "relu"), random_dense(24, emb, "tanh")}, "encoder"));
  spec.stages.push_back(Stage::normalize(torch::randn({emb}) * 0.1, torch::rand({emb}) + 0.5, "embedding"));
  spec.stages.push_back(Stage::context(context, context));
  std::vector<exporting::Layer> reg;
  const int64_t in = (2 * context + 1) * emb;
  if (lstm) {
    reg = {random_lstm(in, 16), random_dense(16, 12, "relu"), random_dense(12, 3, "identity")};
  } else {
    reg = {random_dense(in, 32, "relu"), random_dense(32, 12, "relu"), random_dense(12, 3, "identity")};
  }
  spec.stages.push_back(Stage::network(reg, "regressor"));
  spec.stages.push_back(Stage::window_filter(50, 25, {random_dense(150, 20, "relu"), random_dense(20, 150, "identity")}));
  spec.stages.push_back(Stage::denormalize(torch::randn({3}) * 0.05, torch::rand({3}) * 0.2 + 0.05, "motion"));
  spec.channels = {"rx", "ry", "rz"};
  spec.representation = "rotvec";
  return spec;
}

// A small random body pipeline of the chapter-5 system's shape (export/from_run.h
// body_pipeline): 2 kHz, 20 fps (hop 100), window 50, context +-3, a network to blocks of 6
// frames of 5 values, block overlap (2 before, 3 after), a 10/5 sine^2 post-filter, de-normaliser,
// and the 5 modelled columns filled into 9 channels (3 joints).
inline exporting::PipelineSpec small_body_spec() {
  using exporting::Stage;
  exporting::PipelineSpec spec;
  spec.sample_rate = 2000;
  spec.fps = 20;
  spec.stages.push_back(Stage::framing(50, 100));
  spec.stages.push_back(Stage::normalize(torch::randn({50}) * 0.01, torch::rand({50}) * 0.2 + 0.05, "wave"));
  spec.stages.push_back(Stage::context(3, 3));
  spec.stages.push_back(Stage::network({random_dense(350, 16, "tanh"), random_dense(16, 30, "identity")}, "regressor"));
  spec.stages.push_back(Stage::block_overlap(2, 3));
  spec.stages.push_back(Stage::window_filter(10, 5, {random_dense(50, 16, "tanh"), random_dense(16, 50, "identity")},
                                             exporting::sine2_weights(10)));
  spec.stages.push_back(Stage::denormalize(torch::randn({5}) * 0.05, torch::rand({5}) * 0.2 + 0.05, "motion"));
  spec.stages.push_back(Stage::fill_columns(torch::tensor({0, 2, 4, 5, 7}, torch::kInt64), torch::randn({9})));
  for (const char* j : {"Hips", "Spine", "Head"})
    for (const char* a : {"_rx", "_ry", "_rz"}) spec.channels.push_back(std::string(j) + a);
  spec.representation = "rotvec";
  return spec;
}

// A speech-like test signal: two tones under a slow envelope plus noise, in [-1, 1].
inline torch::Tensor test_waveform(int64_t n, double sample_rate = 4000, uint64_t seed = 1) {
  auto gen = at::detail::createCPUGenerator(seed);
  torch::Tensor t = torch::arange(n, torch::kFloat64) / sample_rate;
  torch::Tensor x = 0.4 * torch::sin(2 * M_PI * 180 * t) + 0.2 * torch::sin(2 * M_PI * 620 * t);
  x = x * (0.6 + 0.4 * torch::sin(2 * M_PI * 3 * t)) + 0.05 * torch::randn({n}, gen, torch::kFloat64);
  return x.clamp(-1, 1).to(torch::kFloat32);
}

}  // namespace motion::test
