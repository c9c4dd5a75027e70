// Training throughput of the thesis's networks at their batch sizes: one training step as the
// trainer makes it (FusedAdam, gradients dropped instead of zeroed, forward, loss, backward,
// Adam step) per iteration. Counters: frames_per_s on wall time (UseRealTime), cpu_ms =
// process CPU time per step (all threads; the figure to compare while the machine is loaded),
// frames_per_cpu_s, and for the FNN M and the matmul GFLOP/s on both clocks. BM_FnnM_Phases
// splits the FNN step into drop/zero gradients, forward + loss, backward, Adam (wall and CPU ms
// each), with torch::optim::Adam (arg 0) and FusedAdam (arg 1); BM_FnnM_Gemms times the step's
// matrix products alone; BM_FnnM_PeakRatio the step and the 2048² matmul in turn, for their
// ratio; BM_NormalizedMse the frame-to-sequence loss alone, plain expression (arg 0) and fused
// (arg 1). Argument intra_op: threads.
// Python counterpart: bench/train_bench.py; bench/train_bench.sh runs both, interleaved.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <time.h>

#include <algorithm>
#include <iostream>
#include <chrono>
#include <vector>

#include "libmotion/cpu/blas_threads.h"
#include "libmotion/cpu/malloc_tuning.h"
#include "libmotion/nn/cccae.h"
#include "libmotion/nn/double_dcccae.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/layers.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/regressor.h"
#include "libmotion/train/optim.h"

using namespace motion::nn;
using motion::train::FusedAdam;

namespace {

double cpu_seconds() {
  timespec ts{};
  clock_gettime(CLOCK_PROCESS_CPUTIME_ID, &ts);
  return static_cast<double>(ts.tv_sec) + 1e-9 * static_cast<double>(ts.tv_nsec);
}

double wall_seconds() {
  return std::chrono::duration<double>(std::chrono::steady_clock::now().time_since_epoch()).count();
}

// The median of v (the upper one for an even count); 0 for none.
double median(std::vector<double> v) {
  if (v.empty()) return 0;
  std::nth_element(v.begin(), v.begin() + static_cast<std::ptrdiff_t>(v.size() / 2), v.end());
  return v[v.size() / 2];
}

// Google Benchmark's timed loop over `step` (one call each iteration): the process CPU seconds
// the calls took, summed.
template <typename F>
double timed_cpu(benchmark::State& state, F&& step) {
  double cpu = 0;
  for (auto _ : state) {
    const double c0 = cpu_seconds();
    step();
    cpu += cpu_seconds() - c0;
  }
  return cpu;
}

// Floating-point operations of one training step of a dense stack: forward 2·B·Σ in·out,
// weight gradients the same, input gradients for every layer but the first.
double dense_step_flops(const std::vector<int64_t>& sizes, int64_t batch) {
  double all = 0, first = 0;
  for (size_t i = 0; i + 1 < sizes.size(); ++i) {
    double f = 2.0 * batch * sizes[i] * sizes[i + 1];
    all += f;
    if (i == 0) first = f;
  }
  return 3 * all - first;
}

const std::vector<int64_t> kFnnSizes{1530, 4096, 2048, 1024, 512, 256, 64, 3};

void set_counters(benchmark::State& state, double cpu, int64_t frames, double flops) {
  const double n = static_cast<double>(state.iterations());
  state.counters["cpu_ms"] = 1e3 * cpu / n;
  if (frames > 0) {  // none for the bare matrix products
    state.counters["frames_per_s"] = benchmark::Counter(
        static_cast<double>(frames), benchmark::Counter::kIsIterationInvariantRate);
    state.counters["frames_per_cpu_s"] = static_cast<double>(frames) * n / cpu;
  }
  if (flops > 0) {
    state.counters["GFLOP_per_s"] =
        benchmark::Counter(flops / 1e9, benchmark::Counter::kIsIterationInvariantRate);
    state.counters["GFLOP_per_cpu_s"] = flops / 1e9 * n / cpu;
  }
}

// One training step as the trainer makes it: gradients dropped, forward + loss, backward, Adam.
torch::Tensor train_step(NetworkImpl& net, FusedAdam& opt, const torch::Tensor& x,
                         const torch::Tensor& y) {
  opt.zero_grad_to_none();
  auto l = net.loss(x, y).total;
  l.backward();
  opt.step();
  return l;
}

void run_steps(benchmark::State& state, NetworkImpl& net, const torch::Tensor& x,
               const torch::Tensor& y, int64_t frames_per_step, double flops_per_step = 0) {
  torch::set_num_threads(static_cast<int>(state.range(0)));
  FusedAdam opt(net.parameters(), torch::optim::AdamOptions(2e-4));
  net.train();
  auto step = [&] { return train_step(net, opt, x, y); };
  step();  // warm-up (allocates the Adam state)
  const double cpu = timed_cpu(state, [&] { benchmark::DoNotOptimize(step().data_ptr()); });
  set_counters(state, cpu, frames_per_step, flops_per_step);
}

void BM_Cccae(benchmark::State& state) {  // ch. 3 embedding, α = 1, batch 256 (ours)
  torch::manual_seed(0);
  CccaeImpl net(CccaeOptions(100));
  run_steps(state, net, torch::randn({256, 100}), torch::randn({256, 3}), 256);
}

void BM_FnnM(benchmark::State& state) {  // ch. 3 regressor M on a 30-dim feature; arg batch
  torch::manual_seed(0);
  RegressorImpl net(RegressorOptions::m(30));
  const int64_t b = state.range(1);
  run_steps(state, net, torch::randn({b, 1530}), torch::randn({b, 3}), b,
            dense_step_flops(kFnnSizes, b));
}

// Where the FNN step's time goes, per phase, in wall ms (*_ms) and process CPU ms (*_cpu_ms).
// Arg fused 0: torch::optim::Adam with zero_grad() (zeroed gradients, accumulated into);
// 1: FusedAdam, gradients dropped. One intra-op thread.
void BM_FnnM_Phases(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::manual_seed(0);
  RegressorImpl net(RegressorOptions::m(30));
  const int64_t b = 256;
  auto x = torch::randn({b, 1530}), y = torch::randn({b, 3});
  const bool fused = state.range(0) == 1;
  torch::optim::Adam plain(net.parameters(), torch::optim::AdamOptions(2e-4));
  FusedAdam fast(net.parameters(), torch::optim::AdamOptions(2e-4));
  double cpu[4] = {0, 0, 0, 0}, wall[4] = {0, 0, 0, 0};
  auto step = [&](bool timed) {
    double c = cpu_seconds(), w = wall_seconds();
    auto lap = [&](int i) {
      const double now_c = cpu_seconds(), now_w = wall_seconds();
      if (timed) {
        cpu[i] += now_c - c;
        wall[i] += now_w - w;
      }
      c = now_c;
      w = now_w;
    };
    if (fused) fast.zero_grad_to_none(); else plain.zero_grad();
    lap(0);
    auto l = net.loss(x, y).total;
    lap(1);
    l.backward();
    lap(2);
    if (fused) fast.step(); else plain.step();
    lap(3);
  };
  step(false);
  for (auto _ : state) step(true);
  const double n = static_cast<double>(state.iterations());
  const char* names[4] = {"grad_reset", "forward", "backward", "adam"};
  for (int i = 0; i < 4; ++i) {
    state.counters[std::string(names[i]) + "_ms"] = 1e3 * wall[i] / n;
    state.counters[std::string(names[i]) + "_cpu_ms"] = 1e3 * cpu[i] / n;
  }
  const double flops = dense_step_flops(kFnnSizes, b) / 1e9 * n;
  state.counters["GFLOP_per_s"] = flops / (wall[0] + wall[1] + wall[2] + wall[3]);
  state.counters["GFLOP_per_cpu_s"] = flops / (cpu[0] + cpu[1] + cpu[2] + cpu[3]);
}

// The FNN M step's matrix products alone, same shapes, into preallocated outputs (no bias, no
// activation, no Adam): forward x·Wᵀ, weight gradient Gᵀ·x and input gradient G·W per layer
// (none for the first). The ceiling the whole step could reach on this machine's BLAS.
struct FnnGemms {
  struct Layer {
    torch::Tensor x, w, g, y, gw, gx;
  };
  std::vector<Layer> layers;
  explicit FnnGemms(int64_t b) {
    for (size_t i = 0; i + 1 < kFnnSizes.size(); ++i) {
      const int64_t n = kFnnSizes[i], k = kFnnSizes[i + 1];
      layers.push_back({torch::randn({b, n}), torch::randn({k, n}), torch::randn({b, k}),
                        torch::empty({b, k}), torch::empty({k, n}), torch::empty({b, n})});
    }
  }
  void run() {
    for (auto& l : layers) torch::mm_out(l.y, l.x, l.w.t());
    for (size_t i = layers.size(); i-- > 0;) {
      auto& l = layers[i];
      torch::mm_out(l.gw, l.g.t(), l.x);
      if (i > 0) torch::mm_out(l.gx, l.g, l.w);
    }
  }
};

void BM_FnnM_Gemms(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::manual_seed(0);
  const int64_t b = 256;
  FnnGemms gemms(b);
  gemms.run();
  set_counters(state, timed_cpu(state, [&] { gemms.run(); }), 0, dense_step_flops(kFnnSizes, b));
}

void BM_LstmMR(benchmark::State& state) {  // ch. 4 MR: 32 runs of 100 frames (ours)
  torch::manual_seed(0);
  RegressorImpl net(RegressorOptions::mr(30));
  run_steps(state, net, torch::randn({32, 100, 1530}), torch::randn({32, 100, 3}), 3200);
}

void BM_LstmMR2(benchmark::State& state) {
  torch::manual_seed(0);
  RegressorImpl net(RegressorOptions::mr2(30));
  run_steps(state, net, torch::randn({32, 100, 1530}), torch::randn({32, 100, 3}), 3200);
}

void BM_PostFilter(benchmark::State& state) {  // 150-256-64-256-150, batch 256 (ours)
  torch::manual_seed(0);
  PostFilterAeImpl net(PostFilterOptions{});
  auto x = torch::randn({256, 150});
  run_steps(state, net, x, x, 256);
}

void BM_FrameToSequence(benchmark::State& state) {  // ch. 5 regressor, batch 4096
  torch::manual_seed(0);
  // Blocks of 30 frames (§5.4.2.2's reading, docs/fidelity.md), as bench/train_bench.py.
  FrameToSequenceImpl net(FrameToSequenceOptions{}.motion_frames(30));
  run_steps(state, net, torch::randn({4096, 256}), torch::randn({4096, 1350}), 4096);
}

// The frame-to-sequence step's loss alone, forward + backward on its [4096, 1350] output: arg 0
// the plain LibTorch expression mean((pred − target)² / var) (what normalized_mse ran before),
// arg 1 normalized_mse (one fused pass each way). Process CPU ms per evaluation.
void BM_NormalizedMse(benchmark::State& state) {
  torch::set_num_threads(1);
  torch::manual_seed(0);
  auto pred = torch::randn({4096, 1350}).requires_grad_(true);
  auto target = torch::randn({4096, 1350});
  auto var = torch::ones({1350});
  const bool fused = state.range(0) == 1;
  auto step = [&] {
    pred.mutable_grad() = torch::Tensor();
    auto l = fused ? normalized_mse(pred, target, var)
                   : ((pred - target).pow(2) / var.clamp_min(1e-12)).mean();
    l.backward();
    return l;
  };
  step();
  const double cpu = timed_cpu(state, [&] { benchmark::DoNotOptimize(step().data_ptr()); });
  state.counters["cpu_ms"] = 1e3 * cpu / static_cast<double>(state.iterations());
}

void BM_DoubleDcccae(benchmark::State& state) {  // ch. 5 embedding, batch 4096
  torch::manual_seed(0);
  DoubleDcccaeImpl net(DoubleDcccaeOptions{}.motion_frames(30));  // as BM_FrameToSequence
  run_steps(state, net, torch::randn({4096, 3500}), torch::randn({4096, 1350}), 4096);
}

// The FNN M step (one intra-op thread, as BM_FnnM) and the 2048² matmul of BM_MatmulPeak in
// turn in every iteration, each timed on its own: on a host whose speed drifts by 15-30 %
// between runs, the ratio of the two is then measured over the same minutes. Arg products 0:
// the step as the trainer makes it; 1: the step's matrix products alone (as BM_FnnM_Gemms).
// Counters: the medians of the wall ms, their GFLOP/s, and peak_pct = the median over
// iterations of (step GFLOP/s) / (matmul GFLOP/s of the same iteration) in %.
void BM_FnnM_PeakRatio(benchmark::State& state) {
  torch::set_num_threads(1);
  const bool products = state.range(0) == 1;
  const int64_t b = state.range(1), n = 2048;
  torch::manual_seed(0);
  RegressorImpl net(RegressorOptions::m(30));
  FusedAdam opt(net.parameters(), torch::optim::AdamOptions(2e-4));
  net.train();
  auto x = torch::randn({b, 1530}), y = torch::randn({b, 3});
  FnnGemms gemms(products ? b : 1);
  auto step = [&] {
    if (products)
      gemms.run();
    else
      benchmark::DoNotOptimize(train_step(net, opt, x, y).data_ptr());
  };
  auto ma = torch::randn({n, n}), mb = torch::randn({n, n}), mc = torch::empty({n, n});
  auto matmul = [&] {
    torch::mm_out(mc, ma, mb);
    benchmark::DoNotOptimize(mc.data_ptr());
  };
  auto timed = [](auto&& f) {
    const double t0 = wall_seconds();
    f();
    return wall_seconds() - t0;
  };
  step();
  matmul();
  const double step_flops = dense_step_flops(kFnnSizes, b), mm_flops = 2.0 * n * n * n;
  std::vector<double> step_s, mm_s, pct;
  for (auto _ : state) {
    step_s.push_back(timed(step));
    mm_s.push_back(timed(matmul));
    pct.push_back(100.0 * (step_flops / step_s.back()) / (mm_flops / mm_s.back()));
  }
  const double mm = median(mm_s), sm = median(step_s);
  state.counters["matmul_ms"] = 1e3 * mm;
  state.counters["matmul_GFLOP_per_s"] = mm_flops / mm / 1e9;
  state.counters["step_ms"] = 1e3 * sm;
  state.counters["step_GFLOP_per_s"] = step_flops / sm / 1e9;
  state.counters["peak_pct"] = median(pct);
}

void BM_MatmulPeak(benchmark::State& state) {  // float32 [2048, 2048] x [2048, 2048]
  torch::set_num_threads(static_cast<int>(state.range(0)));
  const int64_t n = 2048;
  auto a = torch::randn({n, n});
  auto b = torch::randn({n, n});
  auto c = torch::empty({n, n});
  torch::mm_out(c, a, b);
  const double cpu = timed_cpu(state, [&] {
    torch::mm_out(c, a, b);
    benchmark::DoNotOptimize(c.data_ptr());
  });
  set_counters(state, cpu, 0, 2.0 * n * n * n);
}

}  // namespace

// Wall-clock rates (UseRealTime): intra-op threads run outside the benchmark thread.
BENCHMARK(BM_MatmulPeak)->ArgName("intra_op")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Cccae)->ArgName("intra_op")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
// batch 256 is the recipes' (ours); 1024 shows what the per-step costs that grow with the
// weights, not the batch (Adam, OpenBLAS packing the weight matrices), amount to.
BENCHMARK(BM_FnnM)->ArgNames({"intra_op", "batch"})->Args({1, 256})->Args({2, 256})->Args({1, 1024})->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FnnM_Gemms)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FnnM_PeakRatio)->ArgNames({"products", "batch"})->Args({0, 256})->Args({1, 256})->Args({0, 1024})->MinTime(4)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FnnM_Phases)->ArgName("fused")->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LstmMR)->ArgName("intra_op")->Arg(1)->Arg(2)->UseRealTime()->Iterations(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_LstmMR2)->ArgName("intra_op")->Arg(1)->Arg(2)->UseRealTime()->Iterations(3)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_PostFilter)->ArgName("intra_op")->Arg(1)->Arg(2)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FrameToSequence)->ArgName("intra_op")->Arg(1)->Arg(2)->UseRealTime()->Iterations(5)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_NormalizedMse)->ArgName("fused")->Arg(0)->Arg(1)->UseRealTime()->Unit(benchmark::kMillisecond);
BENCHMARK(BM_DoubleDcccae)->ArgName("intra_op")->Arg(1)->Arg(2)->UseRealTime()->Iterations(1)->Unit(benchmark::kMillisecond);
// The BLAS's own thread count (OpenBLAS: one per CPU unless OPENBLAS_NUM_THREADS says otherwise).
// The malloc settings every motion process runs with (cpu/malloc_tuning.h; MOTION_MALLOC=system
// for glibc's defaults).
int main(int argc, char** argv) {
  try {
    benchmark::AddCustomContext("malloc", motion::cpu::tune_malloc().description);
  } catch (const std::exception& e) {  // a bad MOTION_MALLOC
    std::cerr << "bench_train: " << e.what() << std::endl;
    return 1;
  }
  benchmark::AddCustomContext("blas_threads", std::to_string(motion::cpu::blas_threads()));
  benchmark::Initialize(&argc, argv);
  if (benchmark::ReportUnrecognizedArguments(argc, argv)) return 1;
  benchmark::RunSpecifiedBenchmarks();
  benchmark::Shutdown();
  return 0;
}
