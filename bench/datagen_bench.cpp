// Speed of the synthetic-corpus generator (docs/performance.md, "Other areas").
// Per component for one 60 s recording, and whole corpora written to disk. The figure that
// matters is corpus minutes per second: items_per_second below counts corpus seconds.
#include <benchmark/benchmark.h>
#include <torch/torch.h>

#include <cstdlib>
#include <filesystem>

#include "libmotion/data/synth/body.h"
#include "libmotion/data/synth/corpus.h"
#include "libmotion/data/synth/model.h"

namespace synth = motion::data::synth;

namespace {

constexpr double kSeconds = 60.0;

synth::Conversation conversation() {
  return synth::generate_conversation(synth::make_subject(1, 0), synth::make_subject(1, 1),
                                      kSeconds, 7);
}

void BM_Conversation(benchmark::State& state) {
  for (auto _ : state) benchmark::DoNotOptimize(conversation());
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kSeconds));
}

void BM_Speech(benchmark::State& state) {
  const auto c = conversation();
  const double sr = static_cast<double>(state.range(0));
  for (auto _ : state) benchmark::DoNotOptimize(synth::synthesize_speech(c.prosody[0], kSeconds, sr, 3));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kSeconds));
}

void BM_Channels(benchmark::State& state) {
  const auto c = conversation();
  const auto a = synth::synthesize_speech(c.prosody[0], kSeconds, 16000, 3);
  const auto b = synth::synthesize_speech(c.prosody[1], kSeconds, 16000, 4);
  for (auto _ : state) benchmark::DoNotOptimize(synth::record_channels(a, b, 16000, 5, 3));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kSeconds));
}

void BM_HeadAndMarkers(benchmark::State& state) {
  const auto c = conversation();
  for (auto _ : state) {
    auto h = synth::generate_head(c, 100, 3);
    benchmark::DoNotOptimize(synth::generate_markers(h, 3));
  }
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kSeconds));
}

void BM_Body(benchmark::State& state) {
  const auto c = conversation();
  const auto h = synth::generate_head(c, 60, 3);
  for (auto _ : state) benchmark::DoNotOptimize(synth::generate_body(c, h, 3));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kSeconds));
}

// BVH text of one 60 s take: the synthetic formatter (fixed 4 decimals, to_chars) against
// motion::format_bvh ("%.10g").
void BM_FormatBodyBvh(benchmark::State& state) {
  const auto c = conversation();
  const auto b = synth::generate_body(c, synth::generate_head(c, 60, 3), 3);
  for (auto _ : state) benchmark::DoNotOptimize(synth::format_body_bvh(b));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kSeconds));
}

void BM_MotionFormatBvh(benchmark::State& state) {
  const auto c = conversation();
  const auto b = synth::to_bvh(synth::generate_body(c, synth::generate_head(c, 60, 3), 3));
  for (auto _ : state) benchmark::DoNotOptimize(motion::motion::format_bvh(b));
  state.SetItemsProcessed(state.iterations() * static_cast<int64_t>(kSeconds));
}

// A whole corpus (2 subjects x 2 recordings x 1 min) written under $DATAGEN_BENCH_DIR
// (default /dev/shm, i.e. memory: the generator's own cost; a disk folder adds its fsyncs).
void BM_Corpus(benchmark::State& state) {
  const char* env = std::getenv("DATAGEN_BENCH_DIR");
  const std::string dir = std::string(env ? env : "/dev/shm") + "/libmotion_datagen_bench";
  synth::CorpusOptions o;
  o.layout = static_cast<synth::Layout>(state.range(0));
  o.subjects = 2;
  o.recordings = 2;
  o.minutes = 1.0;
  o.jobs = static_cast<int>(state.range(1));
  for (auto _ : state) benchmark::DoNotOptimize(synth::write_corpus(dir, o));
  std::filesystem::remove_all(dir);
  state.SetLabel(synth::layout_name(o.layout) + " jobs=" + std::to_string(o.jobs));
  state.SetItemsProcessed(state.iterations() * 4 * 60);
}

}  // namespace

BENCHMARK(BM_Conversation)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Speech)->Arg(16000)->Arg(44100)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Channels)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_HeadAndMarkers)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Body)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_FormatBodyBvh)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_MotionFormatBvh)->Unit(benchmark::kMillisecond);
BENCHMARK(BM_Corpus)->Args({0, 1})->Args({1, 1})->Args({2, 1})->Args({0, 2})
    ->Unit(benchmark::kMillisecond)->UseRealTime();

int main(int argc, char** argv) {
  torch::set_num_threads(1);
  benchmark::Initialize(&argc, argv);
  benchmark::RunSpecifiedBenchmarks();
  return 0;
}
