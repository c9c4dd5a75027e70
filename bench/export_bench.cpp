// Export and inference benchmarks on a pipeline of the thesis's sizes (SPEC §3, random
// weights): framing 100/40 at 4 kHz, CCCAE encoder 100 -> 512 -> 256 -> 30, +-25 context,
// regressor M 1530 -> 4096 -> 2048 -> 1024 -> 512 -> 256 -> 64 -> 3 (or MR: LSTM 256 in place
// of the 4096 layer), post-filter 150 -> 256 -> 64 -> 256 -> 150 over 50/25 windows.
//   BM_Synth/<seconds>/<variant>: batch synthesis (streaming path in 60 s blocks); counter rtf =
//                              compute time / audio duration. 3600 s = one hour of audio.
//   BM_StreamChunk/<ms>:       one live chunk; counters p50/p90/p99/max ms and share of the
//                              chunk's duration (p99_share).
//   BM_Load:                   start-up: torch::jit::load of the file and meta.json.
//   BM_SynthBody/<seconds>/<variant>: the chapter-5 body system (export/from_run.h
//                              body_pipeline, random weights) through synthesize (one batch:
//                              body models do not stream); variant 0 = ch5.yaml's sizes (500-sample
//                              frames at 4 kHz, 20 fps, 7 x 500 -> 1024 -> 512 -> 256, FNN 256 -> 512
//                              -> 512 -> 90, decoder 90 -> 256 -> 512 -> 1350 = 30 x 45, post-filter
//                              30 x 45 -> 512 -> 128), 1 = tiny.yaml's (50 samples at 2 kHz, 37 of 45
//                              columns modelled, 10-frame blocks).
// peak_rss_mb counters: the process's peak resident memory so far (getrusage).
// Counterpart: bench/export_bench.py (the same file in Python torch); bench/export_bench.sh
// runs both, single-threaded.
#include <benchmark/benchmark.h>
#include <sys/resource.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <filesystem>

#include "libmotion/core/threads.h"
#include "libmotion/export/from_run.h"
#include "libmotion/export/model.h"
#include "libmotion/export/stream.h"
#include "libmotion/export/synth.h"
#include "libmotion/nn/dcccae.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/postfilter.h"

namespace ex = motion::exporting;

namespace {

ex::Layer dense(int64_t in, int64_t out, const std::string& act) {
  return ex::Layer::dense(torch::randn({out, in}) / std::sqrt(static_cast<double>(in)), torch::zeros({out}), act);
}

// variant 0: regressor M of the thesis's sizes; 1: MR (LSTM 256 in place of the 4096 layer);
// 2: the M the chapter-3 recipe's demo.yaml trains (1530 -> 512 -> 256 -> 64 -> 3).
ex::PipelineSpec thesis_spec(int variant) {
  const bool lstm = variant == 1;
  torch::manual_seed(1);
  ex::PipelineSpec s;
  s.stages.push_back(ex::Stage::framing(100, 40));
  s.stages.push_back(ex::Stage::normalize(torch::zeros({100}), torch::full({100}, 0.1)));
  s.stages.push_back(ex::Stage::network({dense(100, 512, "tanh"), dense(512, 256, "tanh"), dense(256, 30, "identity")}, "encoder"));
  s.stages.push_back(ex::Stage::context(25, 25));
  std::vector<ex::Layer> reg;
  if (lstm) {
    const double k = 1.0 / 16;
    reg.push_back(ex::Layer::lstm(torch::rand({1024, 1530}) * 2 * k - k, torch::rand({1024, 256}) * 2 * k - k,
                                  torch::zeros({1024}), torch::zeros({1024})));
    reg.push_back(dense(256, 2048, "tanh"));
  } else if (variant == 0) {
    reg.push_back(dense(1530, 4096, "tanh"));
    reg.push_back(dense(4096, 2048, "tanh"));
  }
  if (variant == 2) {
    reg.push_back(dense(1530, 512, "tanh"));
  } else {
    for (auto [i, o] : std::vector<std::pair<int64_t, int64_t>>{{2048, 1024}, {1024, 512}})
      reg.push_back(dense(i, o, "tanh"));
  }
  for (auto [i, o] : std::vector<std::pair<int64_t, int64_t>>{{512, 256}, {256, 64}})
    reg.push_back(dense(i, o, "tanh"));
  reg.push_back(dense(64, 3, "identity"));
  s.stages.push_back(ex::Stage::network(reg, "regressor"));
  s.stages.push_back(ex::Stage::window_filter(50, 25, {dense(150, 256, "tanh"), dense(256, 64, "tanh"), dense(64, 256, "tanh"), dense(256, 150, "identity")}));
  s.stages.push_back(ex::Stage::denormalize(torch::zeros({3}), torch::full({3}, 0.1)));
  s.channels = {"rx", "ry", "rz"};
  return s;
}

const std::string& model_path(int variant) {
  static std::string paths[3];
  static const char* names[3] = {"motion_bench_m.pt", "motion_bench_mr.pt", "motion_bench_m_demo.pt"};
  std::string& p = paths[variant];
  if (p.empty()) {
    p = (std::filesystem::temp_directory_path() / names[variant]).string();
    ex::export_model(thesis_spec(variant), p);
  }
  return p;
}

// CPU seconds of this process (user + system), for figures that a loaded machine distorts.
double cpu_seconds() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_utime.tv_sec + u.ru_stime.tv_sec) +
         1e-6 * static_cast<double>(u.ru_utime.tv_usec + u.ru_stime.tv_usec);
}

double peak_rss_mb() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return static_cast<double>(u.ru_maxrss) / 1024.0;
}

torch::Tensor speech_like(int64_t n) {
  torch::Tensor t = torch::arange(n, torch::kFloat32) / 4000;
  return 0.3 * torch::sin(2 * M_PI * 180 * t) * (0.6 + 0.4 * torch::sin(2 * M_PI * 3 * t)) + 0.05 * torch::randn({n});
}

// Times ex::synthesize of `seconds` of audio per iteration: counters rtf (wall), rtf_cpu, cpu_s,
// peak_rss_mb.
void time_synthesis(benchmark::State& state, const ex::Model& model, double seconds) {
  const torch::Tensor x = speech_like(static_cast<int64_t>(seconds * model.sample_rate()));
  double total = 0, cpu = 0;
  for (auto _ : state) {
    const auto a = std::chrono::steady_clock::now();
    const double c = cpu_seconds();
    torch::Tensor y = ex::synthesize(model, x, 60);
    benchmark::DoNotOptimize(y.data_ptr());
    cpu += cpu_seconds() - c;
    total += std::chrono::duration<double>(std::chrono::steady_clock::now() - a).count();
  }
  state.counters["rtf"] = total / static_cast<double>(state.iterations()) / seconds;
  state.counters["rtf_cpu"] = cpu / static_cast<double>(state.iterations()) / seconds;
  state.counters["cpu_s"] = cpu / static_cast<double>(state.iterations());
  state.counters["peak_rss_mb"] = peak_rss_mb();
}

void BM_Synth(benchmark::State& state) {
  motion::core::ThreadConfig::from_env().apply();
  const ex::Model model = ex::Model::load(model_path(static_cast<int>(state.range(1))));
  time_synthesis(state, model, static_cast<double>(state.range(0)));
}
// One hour: the recipe's demo-size M (variant 2); the thesis-size M and MR over one minute
// (one hour of those takes ~35 / ~5 MFLOP per frame x 360 000 frames; run
// --benchmark_filter=BM_Synth/3600/0 for it).
BENCHMARK(BM_Synth)->Args({60, 0})->Args({60, 1})->Args({3600, 2})->Iterations(1)->Unit(benchmark::kSecond)->UseRealTime();

void BM_StreamChunk(benchmark::State& state) {
  motion::core::ThreadConfig::from_env().apply();
  const double chunk_ms = static_cast<double>(state.range(0));
  const ex::Model model = ex::Model::load(model_path(static_cast<int>(state.range(1))));
  const auto chunk = static_cast<int64_t>(chunk_ms * 4);
  const torch::Tensor x = speech_like(chunk * 1500);
  ex::Streamer s(model);
  std::vector<double> ms;
  int64_t pos = 0;
  const double cpu0 = cpu_seconds();
  for (auto _ : state) {
    if (pos + chunk > x.size(0)) {
      s.reset();
      pos = 0;
    }
    const auto a = std::chrono::steady_clock::now();
    torch::Tensor y = s.push(x.slice(0, pos, pos + chunk));
    benchmark::DoNotOptimize(y.data_ptr());
    ms.push_back(std::chrono::duration<double, std::milli>(std::chrono::steady_clock::now() - a).count());
    pos += chunk;
  }
  std::sort(ms.begin(), ms.end());
  auto pct = [&](double p) { return ms[std::min(ms.size() - 1, static_cast<size_t>(p * static_cast<double>(ms.size())))]; };
  state.counters["p50_ms"] = pct(0.5);
  state.counters["p90_ms"] = pct(0.9);
  state.counters["p99_ms"] = pct(0.99);
  state.counters["max_ms"] = ms.back();
  state.counters["p99_share"] = pct(0.99) / chunk_ms;
  state.counters["cpu_ms_mean"] = (cpu_seconds() - cpu0) * 1e3 / static_cast<double>(ms.size());
  state.counters["peak_rss_mb"] = peak_rss_mb();
}
BENCHMARK(BM_StreamChunk)->Args({10, 0})->Args({40, 0})->Args({100, 0})->Args({40, 1})->Args({40, 2})->Iterations(1000)->Unit(benchmark::kMillisecond);

// The body system's file (variant 0: ch5.yaml sizes, 1: tiny.yaml sizes), random weights.
const std::string& body_model_path(int variant) {
  static std::string paths[2];
  std::string& p = paths[variant];
  if (!p.empty()) return p;
  namespace nn = motion::nn;
  const bool tiny = variant == 1;
  torch::manual_seed(3);
  const int64_t frame = tiny ? 50 : 500, emb = tiny ? 16 : 256, memb = tiny ? 8 : 90, blocks = tiny ? 10 : 30;
  const int64_t dim = tiny ? 37 : 45;
  const std::vector<int64_t> mhidden = tiny ? std::vector<int64_t>{64} : std::vector<int64_t>{512, 256};
  ex::BodySystem b;
  b.encoder = nn::DoubleDcccae(nn::DoubleDcccaeOptions()
                                   .wave_frame_dim(frame)
                                   .wave_hidden(tiny ? std::vector<int64_t>{64} : std::vector<int64_t>{1024, 512})
                                   .wave_embedding(emb)
                                   .motion_dim(dim)
                                   .motion_frames(blocks)
                                   .motion_hidden(mhidden)
                                   .motion_embedding(memb)).ptr();
  b.regressor = nn::FrameToSequence(nn::FrameToSequenceOptions()
                                        .wave_embedding(emb)
                                        .hidden(tiny ? std::vector<int64_t>{32} : std::vector<int64_t>{512, 512})
                                        .motion_embedding(memb)
                                        .decoder_hidden(mhidden)
                                        .motion_dim(dim)
                                        .motion_frames(blocks)).ptr();
  b.postfilter = nn::PostFilterAe(nn::PostFilterOptions()
                                      .window(tiny ? 10 : 30)
                                      .hop(tiny ? 5 : 15)
                                      .dim(dim)
                                      .hidden(std::vector<int64_t>{tiny ? 64 : 512})
                                      .bottleneck(tiny ? 16 : 128)).ptr();
  for (auto* n : {&b.encoder, &b.regressor, &b.postfilter}) (*n)->eval();
  auto norm = [](int64_t d, double scale) {
    motion::train::Standardizer s;
    s.mean = torch::zeros({d}, torch::kFloat64);
    s.std = torch::full({d}, scale, torch::kFloat64);
    return s;
  };
  b.wave_norm = norm(frame, 0.1);
  b.embedding_norm = norm(emb, 1.0);
  b.motion_norm = norm(dim, 0.3);
  b.sample_rate = tiny ? 2000 : 4000;
  b.fps = 20;
  for (const auto& j : {"Spine", "Spine1", "Spine2", "Spine3", "Neck", "Neck1", "Head", "RightShoulder", "RightArm",
                        "RightForeArm", "RightHand", "LeftShoulder", "LeftArm", "LeftForeArm", "LeftHand"})
    for (const char* a : {"_rx", "_ry", "_rz"}) b.channels.push_back(std::string(j) + a);
  b.modelled = torch::arange(dim, torch::kLong);
  b.values = torch::zeros({45}, torch::kFloat64);
  p = (std::filesystem::temp_directory_path() / (tiny ? "motion_bench_body_tiny.pt" : "motion_bench_body.pt")).string();
  ex::export_model(ex::body_pipeline(b), p);
  return p;
}

void BM_SynthBody(benchmark::State& state) {
  motion::core::ThreadConfig::from_env().apply();
  const double seconds = static_cast<double>(state.range(0));
  const ex::Model model = ex::Model::load(body_model_path(static_cast<int>(state.range(1))));
  time_synthesis(state, model, seconds);
}
BENCHMARK(BM_SynthBody)->Args({60, 0})->Args({60, 1})->Iterations(3)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Load(benchmark::State& state) {
  const std::string& p = model_path(0);
  for (auto _ : state) {
    ex::Model m = ex::Model::load(p);
    benchmark::DoNotOptimize(&m);
  }
  state.counters["file_mb"] = static_cast<double>(std::filesystem::file_size(p)) / 1e6;
}
BENCHMARK(BM_Load)->Unit(benchmark::kMillisecond);

}  // namespace

BENCHMARK_MAIN();
