// Evaluation benchmarks: AMPD peaks of a 30 000-frame signal (a random signal, where the
// exact scale-search pruning helps least, and a smooth head-motion-like signal), TWV matching
// of ~3 000 peaks, and kinematics + histograms of a 30 000 × 45 body stream.
// Threads: MOTION_INTRA_OP_THREADS (default 1). Run with bench/eval_bench.sh, which also runs
// the numpy counterpart bench/eval_bench.py.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include "libmotion/core/threads.h"
#include "libmotion/eval/kinematics.h"
#include "libmotion/eval/peaks.h"
#include "libmotion/eval/twv.h"

namespace {

torch::Tensor smooth_signal(int64_t n) {
  torch::manual_seed(0);
  auto x = torch::randn({1, 1, n}, torch::kFloat64);
  auto k = torch::ones({1, 1, 25}, torch::kFloat64) / 25;  // 0.25 s moving average at 100 fps
  return torch::conv1d(x, k, {}, 1, 12).reshape({-1}).contiguous();
}

void BM_AmpdRandom(benchmark::State& state) {
  torch::manual_seed(0);
  auto x = torch::randn({state.range(0)}, torch::kFloat64);
  int64_t peaks = 0;
  for (auto _ : state) peaks = static_cast<int64_t>(motion::eval::find_peaks(x).size());
  state.SetLabel("N=" + std::to_string(state.range(0)) + " peaks=" + std::to_string(peaks));
}
BENCHMARK(BM_AmpdRandom)->Arg(30000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_AmpdSmooth(benchmark::State& state) {
  auto x = smooth_signal(state.range(0));
  motion::eval::AmpdResult r;
  for (auto _ : state) r = motion::eval::ampd(x);
  state.SetLabel("N=" + std::to_string(state.range(0)) + " lambda=" + std::to_string(r.scale) +
                 " peaks=" + std::to_string(r.peaks.size()));
}
BENCHMARK(BM_AmpdSmooth)->Arg(30000)->Unit(benchmark::kMillisecond)->UseRealTime();

// The exact scale search's worst case: a line with one spike (after detrending, one maximum
// at every scale, so no scale's bound falls below the best count and all L = N/2 scales are
// counted: ~N^2/4 comparisons).
void BM_AmpdWorst(benchmark::State& state) {
  auto x = torch::arange(state.range(0), torch::kFloat64) * 0.01;
  x[state.range(0) / 2] += 1000;
  motion::eval::AmpdResult r;
  for (auto _ : state) r = motion::eval::ampd(x);
  state.SetLabel("N=" + std::to_string(state.range(0)) + " lambda=" + std::to_string(r.scale) +
                 " peaks=" + std::to_string(r.peaks.size()) + " scales=" + std::to_string(r.max_scale));
}
BENCHMARK(BM_AmpdWorst)->Arg(30000)->Unit(benchmark::kMillisecond)->UseRealTime();

// A still prediction (constant angle): valley-shaped, answered in O(N).
void BM_AmpdStill(benchmark::State& state) {
  auto x = torch::full({state.range(0)}, 0.3, torch::kFloat64);
  motion::eval::AmpdResult r;
  for (auto _ : state) r = motion::eval::ampd(x);
  state.SetLabel("N=" + std::to_string(state.range(0)) + " peaks=" + std::to_string(r.peaks.size()));
}
BENCHMARK(BM_AmpdStill)->Arg(30000)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_Twv(benchmark::State& state) {
  auto ref = motion::eval::find_peaks(smooth_signal(30000));
  std::vector<int64_t> pred;
  for (size_t i = 0; i < ref.size(); ++i) pred.push_back(ref[i] + static_cast<int64_t>(i % 41) - 20);
  std::sort(pred.begin(), pred.end());
  pred.erase(std::unique(pred.begin(), pred.end()), pred.end());
  for (auto _ : state) benchmark::DoNotOptimize(motion::eval::twv(ref, pred, 30000).twv);
  state.SetLabel(std::to_string(ref.size()) + " peaks");
}
BENCHMARK(BM_Twv)->Unit(benchmark::kMicrosecond)->UseRealTime();

void BM_Kinematics(benchmark::State& state) {
  torch::manual_seed(1);
  auto ref = torch::randn({30000, 45}, torch::kFloat64).cumsum(0);
  auto pred = torch::randn({30000, 45}, torch::kFloat64).cumsum(0);
  motion::eval::KinematicsOptions o;
  o.fps = 20;
  o.joint_dims = 3;
  for (auto _ : state) benchmark::DoNotOptimize(motion::eval::compare_kinematics(ref, pred, o).hellinger_speed);
  state.SetLabel("30000x45, 15 joints, ref+pred");
}
BENCHMARK(BM_Kinematics)->Unit(benchmark::kMillisecond)->UseRealTime();

}  // namespace

int main(int argc, char** argv) {
  motion::core::ThreadConfig::from_env().apply();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
