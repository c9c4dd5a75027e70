// Evaluation benchmarks: AMPD peaks of 30 000-sample signals (five kinds, below) with each
// counting kernel (auto = the CPU's widest; avx2; baseline = SSE2 on int16 ranks; float64 =
// SSE2 on the samples), TWV matching of the smooth signal's peaks, and kinematics + histograms
// of a 30 000 × 45 body stream (reference + prediction), and FGD of a 10-minute take
// (12 000 frames × 45 at 20 fps, reference + prediction) in the learned space of
// models/fgd_ae.yaml's autoencoder (features, Gaussians, Fréchet distance, diversity) and on raw
// 30-frame chunks.
// Threads: MOTION_INTRA_OP_THREADS (default 1). Run with bench/eval_bench.sh, which also runs
// the numpy counterpart bench/eval_bench.py.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <cstdio>
#include <string>

#include "libmotion/core/threads.h"
#include "libmotion/eval/fgd.h"
#include "libmotion/eval/kinematics.h"
#include "libmotion/eval/peaks.h"
#include "libmotion/eval/twv.h"
#include "libmotion/nn/postfilter.h"

namespace {

torch::Tensor smooth_signal(int64_t n) {
  torch::manual_seed(0);
  auto x = torch::randn({1, 1, n}, torch::kFloat64);
  auto k = torch::ones({1, 1, 25}, torch::kFloat64) / 25;  // 0.25 s moving average at 100 fps
  return torch::conv1d(x, k, {}, 1, 12).reshape({-1}).contiguous();
}

// The signals of the AMPD cases (N samples):
//   random  white noise: c_k ≈ (N − 2k)/3, bound (a) ≈ (N − k)/2 prunes from k ≈ N/3;
//   smooth  25-sample moving average of white noise (head-motion-like; λ = 140);
//   spike   a line with one spike: after detrending one maximum at every scale; bound (b)
//           leaves the spike as the only candidate, so one scale is counted;
//   valley  bound (b)'s weak case: a parabola with a noisy bottom and the two end samples
//           pulled far down, so every bottom sample has a smaller one within a few samples and
//           another at the ends, while c_k is small at every k: all ≈ N/2 scales are counted;
//   still   a constant (valley-shaped: one O(N) pass, no search).
enum AmpdSignal : int64_t { kRandom, kSmooth, kSpike, kValley, kStill };
const char* const kSignalNames[] = {"random", "smooth", "spike", "valley", "still"};

torch::Tensor ampd_signal(int64_t which, int64_t n) {
  switch (which) {
    case kRandom:
      torch::manual_seed(0);
      return torch::randn({n}, torch::kFloat64);
    case kSmooth:
      return smooth_signal(n);
    case kSpike: {
      auto x = torch::arange(n, torch::kFloat64) * 0.01;
      x[n / 2] += 1000;
      return x;
    }
    case kValley: {
      torch::manual_seed(0);
      auto t = (torch::arange(n, torch::kFloat64) - n / 2) / (n / 2);
      auto x = t.pow(2) + 1e-6 * torch::randn({n}, torch::kFloat64);
      x[0] = x[n - 1] = -10;
      return x;
    }
    default:
      return torch::full({n}, 0.3, torch::kFloat64);
  }
}

// Args: signal, kernel (motion::eval::AmpdKernel).
void BM_Ampd(benchmark::State& state) {
  const auto kernel = static_cast<motion::eval::AmpdKernel>(state.range(1));
  if (!motion::eval::ampd_kernel_supported(kernel)) {
    state.SkipWithError("kernel not supported by this CPU");
    return;
  }
  const int64_t n = 30000;
  auto x = ampd_signal(state.range(0), n);
  motion::eval::AmpdOptions o;
  o.kernel = kernel;
  motion::eval::AmpdResult r;
  for (auto _ : state) r = motion::eval::ampd(x, o);
  const auto used = kernel == motion::eval::AmpdKernel::kAuto ? motion::eval::ampd_auto_kernel() : kernel;
  state.SetLabel(std::string(kSignalNames[state.range(0)]) + " N=" + std::to_string(n) + " kernel=" +
                 motion::eval::ampd_kernel_name(used) + " lambda=" + std::to_string(r.scale) +
                 " peaks=" + std::to_string(r.peaks.size()) + " scales_counted=" +
                 std::to_string(r.scales_counted) + "/" + std::to_string(r.max_scale) +
                 " comparisons=" + std::to_string(r.comparisons));
}
void ampd_args(benchmark::internal::Benchmark* b) {
  using K = motion::eval::AmpdKernel;
  for (int64_t s : {kRandom, kSmooth, kSpike, kValley})
    for (K k : {K::kAuto, K::kAvx2, K::kBaseline, K::kFloat64}) b->Args({s, static_cast<int64_t>(k)});
  b->Args({kStill, static_cast<int64_t>(K::kAuto)});
}
BENCHMARK(BM_Ampd)->Apply(ampd_args)->Unit(benchmark::kMillisecond)->UseRealTime();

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
  double h = 0;
  for (auto _ : state) h = motion::eval::compare_kinematics(ref, pred, o).hellinger_speed;
  char buf[32];
  std::snprintf(buf, sizeof buf, "%.6f", h);
  state.SetLabel(std::string("30000x45, 15 joints, ref+pred hellinger_speed=") + buf);
}
BENCHMARK(BM_Kinematics)->Unit(benchmark::kMillisecond)->UseRealTime();

// A 10-minute take at 20 fps, 45 dims (GENEA's 15 upper-body joints), and a prediction.
std::pair<torch::Tensor, torch::Tensor> ten_minute_take() {
  torch::manual_seed(2);
  auto ref = torch::randn({12000, 45}, torch::kFloat64).cumsum(0) * 0.1;
  auto pred = torch::randn({12000, 45}, torch::kFloat64).cumsum(0) * 0.1;
  return {ref, pred};
}

// The extractor of models/fgd_ae.yaml (window 30, 1350 → 256 → 32), weights as initialised:
// its cost does not depend on the trained values.
void BM_Fgd(benchmark::State& state) {
  const auto [ref, pred] = ten_minute_take();
  torch::manual_seed(3);
  auto net = std::make_shared<motion::nn::PostFilterAeImpl>(
      motion::nn::PostFilterOptions().window(30).hop(15).dim(45).hidden({256}).bottleneck(32));
  const motion::eval::FgdExtractor fx(net->chunk_encoder(), motion::core::Normalizer(ref.mean(0), ref.std(0)));
  motion::eval::FgdResult r;
  for (auto _ : state) r = motion::eval::compare_features(fx.features(ref, 15), fx.features(pred, 15));
  char buf[96];
  std::snprintf(buf, sizeof buf, "12000x45 ref+pred, %lld chunks of 30, 32 features, fgd=%.6g",
                static_cast<long long>(r.ref_chunks), r.fgd);
  state.SetLabel(buf);
}
BENCHMARK(BM_Fgd)->Unit(benchmark::kMillisecond)->UseRealTime();

void BM_FgdRaw(benchmark::State& state) {
  const auto [ref, pred] = ten_minute_take();
  motion::eval::FgdResult r;
  for (auto _ : state)
    r = motion::eval::compare_features(motion::eval::motion_chunks(ref, 30, 15), motion::eval::motion_chunks(pred, 30, 15));
  char buf[96];
  std::snprintf(buf, sizeof buf, "12000x45 ref+pred, %lld chunks of 30 (1350 dims), fgd=%.6g",
                static_cast<long long>(r.ref_chunks), r.fgd);
  state.SetLabel(buf);
}
BENCHMARK(BM_FgdRaw)->Unit(benchmark::kMillisecond)->UseRealTime()->Iterations(1);

}  // namespace

int main(int argc, char** argv) {
  motion::core::ThreadConfig::from_env().apply();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
