// Motion benchmarks: BVH parsing, forward kinematics, frame-rate conversion, batched
// rotation conversions, the rigid-body fit. Inputs: the real PyMO walk (MOTION_WALK_BVH env var,
// default tests/fixtures/motion/pymo_walk_120fps.bvh from the checkout's root) and seeded random rotations/markers.
// Counterpart: bench/motion_bench.py; both run by bench/motion_bench.sh.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/threads.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/motion/kabsch.h"
#include "libmotion/motion/rotations.h"

namespace mm = motion::motion;

namespace {

std::string walk_path() {
  const char* env = std::getenv("MOTION_WALK_BVH");
  return env ? env : "tests/fixtures/motion/pymo_walk_120fps.bvh";
}

// The walk with its motion repeated 10 times (10640 frames): a file of a few MB.
const std::string& tiled_path() {
  static std::string path = [] {
    auto b = mm::read_bvh(walk_path());
    b.motion = b.motion.repeat({10, 1});
    auto p = (std::filesystem::temp_directory_path() / "motion_bench_walk10.bvh").string();
    mm::write_bvh(p, b, 7);
    return p;
  }();
  return path;
}

void BM_ReadBvh(benchmark::State& state) {
  const auto& p = tiled_path();
  int64_t frames = 0;
  for (auto _ : state) {
    auto b = mm::read_bvh(p);
    frames = b.frames();
    benchmark::DoNotOptimize(b.motion.data_ptr());
  }
  state.SetItemsProcessed(state.iterations() * frames);
  state.counters["frames"] = static_cast<double>(frames);
}

void BM_ForwardKinematics(benchmark::State& state) {
  auto b = mm::read_bvh(walk_path());
  for (auto _ : state) benchmark::DoNotOptimize(mm::forward_kinematics(b).data_ptr());
  state.SetItemsProcessed(state.iterations() * b.frames());
}

void BM_Resample120to20(benchmark::State& state) {
  auto b = mm::read_bvh(walk_path());
  for (auto _ : state) benchmark::DoNotOptimize(mm::resample(b, 20.0).motion.data_ptr());
  state.SetItemsProcessed(state.iterations() * b.frames());
}

void BM_RotvecMatrixRoundTrip(benchmark::State& state) {
  torch::manual_seed(0);
  auto r = torch::randn({100000, 3}, torch::kFloat64);
  for (auto _ : state) benchmark::DoNotOptimize(mm::matrix_to_rotvec(mm::rotvec_to_matrix(r)).data_ptr());
  state.SetItemsProcessed(state.iterations() * r.size(0));
}

void BM_EulerZXY(benchmark::State& state) {
  torch::manual_seed(0);
  auto m = mm::rotvec_to_matrix(torch::randn({100000, 3}, torch::kFloat64));
  for (auto _ : state) benchmark::DoNotOptimize(mm::euler_to_matrix(mm::matrix_to_euler(m, "ZXY"), "ZXY").data_ptr());
  state.SetItemsProcessed(state.iterations() * m.size(0));
}

void BM_RigidFit(benchmark::State& state) {
  // 5 minutes at 100 Hz, 5 markers, 10 % lost.
  torch::manual_seed(0);
  const int64_t T = 30000;
  auto ref = torch::randn({5, 3}, torch::kFloat64) * 80;
  auto R = mm::rotvec_to_matrix(torch::randn({T, 3}, torch::kFloat64) * 0.3);
  auto X = R.matmul(ref.t()).transpose(1, 2) + torch::randn({T, 5, 3}, torch::kFloat64) * 0.2;
  X = torch::where((torch::rand({T, 5, 1}) < 0.1).expand({T, 5, 3}), torch::full_like(X, NAN), X);
  for (auto _ : state) benchmark::DoNotOptimize(mm::rigid_fit(X, ref).rotation.data_ptr());
  state.SetItemsProcessed(state.iterations() * T);
}

}  // namespace

BENCHMARK(BM_ReadBvh)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_ForwardKinematics)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Resample120to20)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RotvecMatrixRoundTrip)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_EulerZXY)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_RigidFit)->Unit(benchmark::kMillisecond);

int main(int argc, char** argv) {
  motion::core::ThreadConfig::from_env().apply();
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
