// Speed of the corpus loaders and of window batching (docs/performance.md, "Other areas").
//
// - LoadCorpus/<layout>: data::load_corpus of a datagen corpus (2 x 2 x 1 min, written once to
//   $CORPORA_BENCH_DIR, default /dev/shm) with the default wave features, no cache; then the
//   same with every feature read from a warm cache (LoadCorpusCached). items = corpus seconds.
// - WindowEpoch/<context>: one epoch of data::WindowDataset batches (512 windows of ±context
//   frames of [T, 100] features plus one motion frame of 3 values) through
//   torch::data::make_data_loader with SeededRandomSampler, 20 recordings x 6000 frames of
//   random data (the chapter-3 shape: 100-sample waveform windows at 100 fps). items =
//   windows. bench/corpora_bench.py does the same with a torch DataLoader in Python.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>
#include <fstream>
#include <memory>

#include "libmotion/data/corpus.h"
#include "libmotion/data/dataset.h"
#include "libmotion/data/synth/corpus.h"

namespace fs = std::filesystem;
namespace data = motion::data;
namespace synth = motion::data::synth;

namespace {

std::string bench_dir() {
  const char* env = std::getenv("CORPORA_BENCH_DIR");
  return std::string(env ? env : "/dev/shm") + "/libmotion_corpora_bench";
}

// The corpus of `layout` (written on first use).
std::string corpus(synth::Layout layout) {
  const std::string root = bench_dir() + "/" + synth::layout_name(layout);
  if (!fs::exists(root + "/.done")) {
    synth::CorpusOptions o;
    o.layout = layout;
    o.subjects = 2;
    o.recordings = 2;
    o.minutes = 1.0;
    o.seed = 5;
    o.jobs = 2;
    synth::write_corpus(root, o);
    std::ofstream(root + "/.done") << "ok\n";
  }
  return root;
}

void BM_LoadCorpus(benchmark::State& state) {
  const auto layout = static_cast<synth::Layout>(state.range(0));
  const std::string root = corpus(layout);
  const auto dl = data::layout_from_string(synth::layout_name(layout));
  data::LoadConfig cfg;
  double seconds = 0;
  for (auto _ : state) {
    auto c = data::load_corpus(dl, root, cfg);
    seconds = 0;
    for (const auto& r : c.recordings) seconds += r.duration();
    benchmark::DoNotOptimize(c);
  }
  state.SetLabel(synth::layout_name(layout));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(seconds));
}

void BM_LoadCorpusCached(benchmark::State& state) {
  const std::string root = corpus(synth::Layout::kUoe);
  data::LoadConfig cfg;
  cfg.cache_dir = bench_dir() + "/cache";
  data::load_corpus(data::Layout::kUoe, root, cfg);  // warm
  int64_t hits = 0;
  for (auto _ : state) {
    auto c = data::load_corpus(data::Layout::kUoe, root, cfg);
    hits = c.cache_hits;
    benchmark::DoNotOptimize(c);
  }
  state.counters["cache_hits"] = static_cast<double>(hits);
  state.SetItemsProcessed(state.iterations() * 4 * 60);
}

data::Recordings random_recordings() {
  static data::Recordings recs = [] {
    torch::manual_seed(3);
    auto v = std::make_shared<std::vector<data::Recording>>();
    for (int k = 0; k < 20; ++k) {
      data::Recording r;
      r.subject = "S";
      r.id = "r" + std::to_string(k);
      r.fps = 100;
      r.features = torch::randn({6000, 100});
      r.motion = torch::randn({6000, 3});
      r.speaking = torch::ones({6000}, torch::kBool);
      r.valid = torch::ones({6000}, torch::kBool);
      r.motion_channels = {"rx", "ry", "rz"};
      v->push_back(std::move(r));
    }
    return data::Recordings(v);
  }();
  return recs;
}

void BM_WindowEpoch(benchmark::State& state) {
  auto recs = random_recordings();
  std::vector<data::Segment> segs;
  for (size_t k = 0; k < recs->size(); ++k) segs.push_back({k, 0, 6000});
  data::WindowDatasetOptions wo;
  wo.feature_window = data::WindowSpec::context(state.range(0));
  data::WindowDataset ds(recs, segs, wo);
  const size_t n = ds.size().value();
  auto loader = torch::data::make_data_loader(ds, data::SeededRandomSampler(n, 7),
                                              torch::data::DataLoaderOptions(512));
  int64_t windows = 0;
  for (auto _ : state) {
    for (auto& b : *loader) {
      windows += b.features.size(0);
      benchmark::DoNotOptimize(b.features.data_ptr<float>());
    }
  }
  state.SetItemsProcessed(windows);
  state.SetLabel("±" + std::to_string(state.range(0)) + " x 100 features, batch 512");
}

}  // namespace

BENCHMARK(BM_LoadCorpus)->Arg(0)->Arg(1)->Arg(2)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_LoadCorpusCached)->Unit(benchmark::kMillisecond)->UseRealTime();
BENCHMARK(BM_WindowEpoch)->Arg(25)->Arg(3)->Unit(benchmark::kMillisecond)->UseRealTime();

int main(int argc, char** argv) {
  torch::set_num_threads(1);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  fs::remove_all(bench_dir());
  return 0;
}
