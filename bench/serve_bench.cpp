// Concurrent real-time streams through `motion serve` on loopback (docs/serve.md; figures in
// docs/performance.md, "Serving").
//
//   bench_serve --model NAME=PATH [--model ...] [--seconds 10] [--chunk-ms 40] [--max-streams 64]
//
// For each model: a Server with ONE thread (all sessions' synthesis on one core) and N = 1, 2,
// 4, ... clients (then bisection between the last N that kept up and the first that did not),
// each sending chunk-ms of int16 audio every chunk-ms, in real time, for --seconds; the N
// clients start staggered evenly over one chunk. Per chunk: its latency, from sending it to
// receiving its frames message. Per frame t: its end-to-end latency, from the moment its audio
// (time t / fps) was spoken — a chunk is sent when its last sample has been captured — to the
// frame's arrival; that is the model's fixed latency plus chunking, compute and transport.
// N streams are sustained when the p99 chunk latency over all of them is under the chunk
// duration. Server compute: the server's own time per audio message (decoding, resampling,
// synthesis, encoding; /metrics over the last 10 s of the level). One JSON line per (model, N),
// then a summary line per model.
#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <algorithm>
#include <chrono>
#include <cmath>
#include <iostream>
#include <thread>

#include "libmotion/serve/client.h"
#include "libmotion/serve/server.h"

namespace sv = motion::serve;
using Clock = std::chrono::steady_clock;

namespace {

struct StreamResult {
  std::vector<double> chunk_ms, e2e_ms;
  int64_t frames = 0;
  std::string error;
};

void one_stream(uint16_t port, const std::string& model, double rate, double fps, double seconds, double chunk_ms,
                Clock::time_point t0, StreamResult& r) {
  try {
    sv::Client c("127.0.0.1", port, 60);
    c.start({{"model", model}, {"format", "int16"}});
    const auto chunk = static_cast<int64_t>(std::llround(rate * chunk_ms / 1000));
    const auto dur = std::chrono::duration<double>(chunk_ms / 1000);
    const auto n_chunks = static_cast<int64_t>(seconds * 1000 / chunk_ms);
    std::vector<int16_t> pcm(static_cast<size_t>(chunk));
    for (int64_t k = 0; k < n_chunks; ++k) {
      for (int64_t i = 0; i < chunk; ++i) {  // speech-like: a tone under a 3 Hz envelope
        const double t = static_cast<double>(k * chunk + i) / rate;
        pcm[static_cast<size_t>(i)] = static_cast<int16_t>(9000 * std::sin(2 * M_PI * 180 * t) * (0.6 + 0.4 * std::sin(2 * M_PI * 3 * t)));
      }
      std::this_thread::sleep_until(t0 + std::chrono::duration_cast<Clock::duration>(dur * k));
      const auto a = Clock::now();
      const sv::Frames f = c.send_int16(pcm.data(), pcm.size());
      const auto b = Clock::now();
      r.chunk_ms.push_back(std::chrono::duration<double, std::milli>(b - a).count());
      // Frame t's audio was spoken at t0 - chunk + t / fps (chunk k is sent at t0 + k * chunk).
      for (size_t i = 0; i < f.size(); ++i) {
        const auto spoken = t0 - std::chrono::duration_cast<Clock::duration>(dur) +
                            std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(f.index[i] / fps));
        r.e2e_ms.push_back(std::chrono::duration<double, std::milli>(b - spoken).count());
      }
      r.frames += static_cast<int64_t>(f.size());
    }
    c.end();
  } catch (const std::exception& e) {
    r.error = e.what();
  }
}

struct Level {
  int streams = 0;
  double chunk_p50 = 0, chunk_p99 = 0, e2e_p50 = 0, e2e_p99 = 0, compute_p50 = 0, compute_p99 = 0;
  bool sustained = false;
  std::string error;
};

Level run_level(sv::Server& server, const sv::ModelEntry& m, int n, double seconds, double chunk_ms) {
  std::vector<StreamResult> results(static_cast<size_t>(n));
  std::vector<std::thread> threads;
  const auto start = Clock::now() + std::chrono::milliseconds(200);
  for (int i = 0; i < n; ++i) {
    const auto t0 = start + std::chrono::duration_cast<Clock::duration>(std::chrono::duration<double>(chunk_ms / 1000 * i / n));
    threads.emplace_back(one_stream, server.port(), m.name, m.model->sample_rate(), m.model->fps(), seconds, chunk_ms, t0,
                         std::ref(results[static_cast<size_t>(i)]));
  }
  for (auto& t : threads) t.join();
  Level l;
  l.streams = n;
  std::vector<double> chunk, e2e;
  for (const auto& r : results) {
    if (!r.error.empty() && l.error.empty()) l.error = r.error;
    chunk.insert(chunk.end(), r.chunk_ms.begin(), r.chunk_ms.end());
    e2e.insert(e2e.end(), r.e2e_ms.begin(), r.e2e_ms.end());
  }
  l.chunk_p50 = sv::percentile(chunk, 0.5);
  l.chunk_p99 = sv::percentile(chunk, 0.99);
  l.e2e_p50 = sv::percentile(e2e, 0.5);
  l.e2e_p99 = sv::percentile(e2e, 0.99);
  const nlohmann::json compute = server.metrics()["chunk_compute_ms"];  // the last 10 s of this level
  l.compute_p50 = compute["p50"].get<double>();
  l.compute_p99 = compute["p99"].get<double>();
  l.sustained = l.error.empty() && l.chunk_p99 < chunk_ms;
  return l;
}

}  // namespace

int main(int argc, char** argv) {
  std::vector<std::string> specs;
  double seconds = 10, chunk_ms = 40;
  int max_streams = 64;
  for (int i = 1; i < argc; ++i) {
    const std::string a = argv[i];
    auto next = [&]() -> std::string {
      if (i + 1 >= argc) throw std::runtime_error(a + " needs a value");
      return argv[++i];
    };
    if (a == "--model") specs.push_back(next());
    else if (a == "--seconds") seconds = std::stod(next());
    else if (a == "--chunk-ms") chunk_ms = std::stod(next());
    else if (a == "--max-streams") max_streams = std::stoi(next());
    else {
      std::cerr << "usage: bench_serve --model NAME=PATH [...] [--seconds S] [--chunk-ms MS] [--max-streams N]\n";
      return 2;
    }
  }
  torch::set_num_threads(1);
  spdlog::set_level(spdlog::level::warn);  // no per-session lines
  const auto models = sv::load_models(specs);
  for (const auto& m : models) {
    sv::ServerOptions o;
    o.port = 0;
    o.threads = 1;
    o.max_sessions = max_streams + 1;
    sv::Server server({m}, o);
    std::thread serving([&] { server.run(); });
    std::vector<Level> levels;
    auto measure = [&](int n) {
      const Level l = run_level(server, m, n, seconds, chunk_ms);
      std::cout << nlohmann::json{{"model", m.name}, {"streams", n}, {"chunk_ms", chunk_ms}, {"seconds", seconds},
                                  {"chunk_latency_ms", {{"p50", l.chunk_p50}, {"p99", l.chunk_p99}}},
                                  {"server_compute_ms", {{"p50", l.compute_p50}, {"p99", l.compute_p99}}},
                                  {"end_to_end_ms", {{"p50", l.e2e_p50}, {"p99", l.e2e_p99}}},
                                  {"latency_s", m.model->meta()["latency_s"]},
                                  {"sustained", l.sustained}, {"error", l.error}}
                       .dump()
                << std::endl;
      levels.push_back(l);
      return l.sustained;
    };
    int good = 0, bad = 0;
    for (int n = 1; n <= max_streams; n *= 2) {
      if (!measure(n)) {
        bad = n;
        break;
      }
      good = n;
    }
    while (bad > 0 && bad - good > 1) {
      const int mid = (good + bad) / 2;
      (measure(mid) ? good : bad) = mid;
    }
    std::cout << nlohmann::json{{"model", m.name}, {"max_sustained_streams", good},
                                {"first_failing", bad > 0 ? nlohmann::json(bad) : nlohmann::json("none up to --max-streams")}}
                     .dump()
              << std::endl;
    server.stop();
    serving.join();
  }
  return 0;
}
