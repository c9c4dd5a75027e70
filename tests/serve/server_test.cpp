// serve::Server on loopback: what a client receives equals `motion synth --stream` of the same
// audio and chunking; faults (vanishing, garbage, oversize, not reading, floods) leave the
// server up and the other sessions exact; stop() drains. Every wait is bounded by a timeout.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <boost/asio/connect.hpp>
#include <boost/asio/ip/tcp.hpp>
#include <boost/asio/read.hpp>
#include <boost/asio/write.hpp>

#include <algorithm>
#include <cerrno>
#include <cmath>
#include <chrono>
#include <filesystem>
#include <fstream>
#include <thread>
#include <unistd.h>

#include "common/scratch_dir.h"
#include "export/test_specs.h"
#include "libmotion/audio/io.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/export/skeleton.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/serve/client.h"
#include "libmotion/serve/server.h"

namespace fs = std::filesystem;
namespace ex = motion::exporting;
namespace sv = motion::serve;
namespace net = boost::asio;
using tcp = net::ip::tcp;

namespace {

fs::path scratch() {
  static const fs::path dir = [] {
    auto d = ::motion::testing::scratch_path("server_test");
    fs::remove_all(d);
    fs::create_directories(d);
    return d;
  }();
  return dir;
}

const char* const kWalk = MOTION_TEST_FIXTURES_DIR "/motion/pymo_walk_120fps.bvh";  // Hips, Spine, Head, ...

// head.pt (4 kHz, 100 fps, 3 channels), body.pt (2 kHz, 20 fps, 9 channels: Hips, Spine, Head,
// with the skeleton of kWalk recorded) and bare.pt (the same body without a skeleton).
const std::vector<sv::ModelEntry>& models() {
  static const std::vector<sv::ModelEntry> m = [] {
    torch::manual_seed(11);
    ex::export_model(motion::test::small_spec(true), (scratch() / "head.pt").string());
    ex::PipelineSpec body = motion::test::small_body_spec();
    ex::export_model(body, (scratch() / "bare.pt").string());
    body.skeleton = ex::skeleton_text(motion::motion::read_bvh(kWalk), body.channels, body.fps, kWalk);
    ex::export_model(body, (scratch() / "body.pt").string());
    return sv::load_models({(scratch() / "head.pt").string(), (scratch() / "body.pt").string(),
                            (scratch() / "bare.pt").string()});
  }();
  return m;
}

// `motion synth --stream` of `audio` (a file) in chunks of chunk_ms.
torch::Tensor synth_stream(const std::string& model, const std::string& audio, double chunk_ms) {
  const std::string out = (scratch() / (fs::path(model).stem().string() + "_" + fs::path(audio).stem().string() + "_ref.npy")).string();
  const std::string cmd = std::string(MOTION_CLI) + " -q synth --model " + (scratch() / model).string() + " --audio " + audio +
                          " --out " + out + " --stream --chunk-ms " + std::to_string(chunk_ms) + " > /dev/null";
  REQUIRE(std::system(cmd.c_str()) == 0);
  return motion::core::read_npy(out).to(torch::kFloat32);
}

torch::Tensor as_tensor(const sv::Frames& f) {
  return torch::from_blob(const_cast<float*>(f.values.data()), {static_cast<int64_t>(f.size()), f.dim}, torch::kFloat32).clone();
}

// Streams float32 samples in chunks of `chunk` and returns every frame received.
sv::Frames stream_float(sv::Client& c, const torch::Tensor& x, int64_t chunk, int64_t from = 0, int64_t to = -1) {
  if (to < 0) to = x.size(0);
  sv::Frames got;
  for (int64_t pos = from; pos < to; pos += chunk) {
    const int64_t n = std::min(chunk, to - pos);
    got.append(c.send_float32(x.data_ptr<float>() + pos, static_cast<size_t>(n)));
  }
  return got;
}

void check_frames(const sv::Frames& got, const torch::Tensor& expect, double fps) {
  REQUIRE(static_cast<int64_t>(got.size()) == expect.size(0));
  for (size_t t = 0; t < got.size(); ++t) {
    REQUIRE(got.index[t] == static_cast<int64_t>(t));
    REQUIRE(got.time[t] == Approx(t / fps).margin(1e-5));
  }
  const double diff = (as_tensor(got) - expect).abs().max().item<double>();
  CAPTURE(diff);
  CHECK(diff <= 1e-6);
}

struct Running {
  std::unique_ptr<sv::Server> server;
  std::thread thread;
  explicit Running(sv::ServerOptions o) {
    o.host = "127.0.0.1";
    o.port = 0;
    server = std::make_unique<sv::Server>(models(), o);
    thread = std::thread([this] { server->run(); });
  }
  ~Running() {
    if (thread.joinable()) {
      server->stop();
      thread.join();
    }
  }
  uint16_t port() const { return server->port(); }
};

// VmRSS (resident now) or VmHWM (peak resident) of this process, MB.
double status_mb(const std::string& key = "VmRSS") {
  std::ifstream f("/proc/self/status");
  std::string line;
  while (std::getline(f, line))
    if (line.rfind(key + ":", 0) == 0) return std::stod(line.substr(key.size() + 1)) / 1024.0;
  FAIL("no " + key + " in /proc/self/status");
  return 0;
}

// A raw TCP connection that writes `bytes` and waits (bounded) for the server to close it.
bool closed_by_server(uint16_t port, const std::string& bytes, double timeout_s = 5) {
  net::io_context ioc;
  tcp::socket s(ioc);
  s.connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
  boost::system::error_code ec;
  if (!bytes.empty()) net::write(s, net::buffer(bytes), ec);
  struct timeval tv{static_cast<long>(timeout_s), 0};
  setsockopt(s.native_handle(), SOL_SOCKET, SO_RCVTIMEO, &tv, sizeof tv);
  char buf[4096];
  for (int i = 0; i < 1000; ++i) {
    const ssize_t n = ::recv(s.native_handle(), buf, sizeof buf, 0);
    if (n == 0) return true;                       // orderly close
    if (n < 0) return errno == ECONNRESET;         // reset counts; a timeout does not
  }
  return false;
}

// Waits (at most 2 s) until the server reports `n` open sessions.
bool wait_sessions(uint16_t port, int n) {
  for (int i = 0; i < 100; ++i) {
    const auto [status, body] = sv::http_get("127.0.0.1", port, "/health");
    if (status == 200 && nlohmann::json::parse(body)["sessions"] == n) return true;
    std::this_thread::sleep_for(std::chrono::milliseconds(20));
  }
  return false;
}

}  // namespace

TEST_CASE("motion received over the socket equals motion synth --stream, head and body", "[serve][server]") {
  Running srv({});
  for (const std::string name : {"head", "body"}) {
    CAPTURE(name);
    const ex::Model& model = *(name == "head" ? models()[0] : models()[1]).model;
    const double rate = model.sample_rate();
    const torch::Tensor wave = motion::test::test_waveform(static_cast<int64_t>(rate * 6.3), rate, 4);
    const std::string npy = (scratch() / (name + "_wave.npy")).string();
    motion::core::write_npy(npy, wave);
    const torch::Tensor expect = synth_stream(name + ".pt", npy, 40);
    for (const char* output : {"json", "binary"}) {
      CAPTURE(output);
      sv::Client c("127.0.0.1", srv.port(), 10);
      const auto ready = c.start({{"model", name}, {"format", "float32"}, {"output", output}});
      CHECK(ready["latency_s"].get<double>() == Approx(model.meta()["latency_s"].get<double>()));
      sv::Frames got = stream_float(c, wave, std::llround(0.040 * rate));
      nlohmann::json end;
      got.append(c.end(&end));
      CHECK(end["reason"] == "client");
      check_frames(got, expect, model.fps());
    }
  }
  // int16 at the file's own rate (16 kHz), resampled by the server as synth resamples the file.
  const std::string wav = std::string(MOTION_TEST_FIXTURES_DIR) + "/audio/speech16k.wav";
  const torch::Tensor expect = synth_stream("head.pt", wav, 40);
  const torch::Tensor x = motion::audio::read_audio(wav).samples[0];
  std::vector<int16_t> pcm(static_cast<size_t>(x.size(0)));
  for (size_t i = 0; i < pcm.size(); ++i) pcm[i] = static_cast<int16_t>(std::lround(x[static_cast<int64_t>(i)].item<float>() * 32768));
  sv::Client c("127.0.0.1", srv.port(), 10);
  const auto ready = c.start({{"model", "head"}, {"sample_rate", 16000}});
  CHECK(ready["resampler_delay_s"].get<double>() > 0);
  sv::Frames got;
  for (size_t pos = 0; pos < pcm.size(); pos += 640) got.append(c.send_int16(pcm.data() + pos, std::min<size_t>(640, pcm.size() - pos)));
  got.append(c.end());
  check_frames(got, expect, 100);
}

TEST_CASE("GET /model describes a model and hands over the skeleton its file records", "[serve][server][model]") {
  Running srv({});
  const motion::motion::Bvh walk = motion::motion::read_bvh(kWalk);
  const auto [bs, bb] = sv::http_get("127.0.0.1", srv.port(), "/model?name=body");
  REQUIRE(bs == 200);
  const auto body = nlohmann::json::parse(bb);
  CHECK(body["model"] == "body");
  CHECK(body["fps"] == 20.0);
  CHECK(body["channels"] == nlohmann::json(models()[1].model->channels()));
  CHECK(body["latency_s"].get<double>() == Approx(models()[1].model->meta()["latency_s"].get<double>()));
  REQUIRE(body["skeleton"].is_object());
  // The BVH text parses to the reference's hierarchy with its first frame.
  const motion::motion::Bvh got = motion::motion::parse_bvh(body["skeleton"]["bvh"].get<std::string>());
  CHECK(got.joint_names() == walk.joint_names());
  CHECK((got.motion[0] - walk.motion[0]).abs().max().item<double>() < 1e-6);
  // The viewer's body track of it (docs/viewer.md): every joint with its parent, offset and
  // channels, and the one frame.
  const auto& track = body["skeleton"]["viewer"]["tracks"][0];
  CHECK(track["kind"] == "body");
  REQUIRE(track["joints"].size() == walk.joints.size());
  for (size_t i = 0; i < walk.joints.size(); ++i) {
    CHECK(track["joints"][i]["name"] == walk.joints[i].name);
    CHECK(track["joints"][i]["parent"] == walk.joints[i].parent);
    CHECK(track["joints"][i]["channels"].size() == walk.joints[i].channels.size());
  }
  REQUIRE(track["frames"].size() == 1);
  CHECK(track["frames"][0].size() == static_cast<size_t>(walk.channel_count()));
  // No skeleton in the file, a head model: null.
  const auto [ns, nb] = sv::http_get("127.0.0.1", srv.port(), "/model?name=bare");
  REQUIRE(ns == 200);
  CHECK(nlohmann::json::parse(nb)["skeleton"].is_null());
  CHECK(nlohmann::json::parse(sv::http_get("127.0.0.1", srv.port(), "/model?name=head").second)["skeleton"].is_null());
  // An unknown name, or none with several models: 404 listing the models.
  const auto [us, ub] = sv::http_get("127.0.0.1", srv.port(), "/model?name=nobody");
  CHECK(us == 404);
  CHECK(nlohmann::json::parse(ub)["models"] == nlohmann::json({"head", "body", "bare"}));
  CHECK(sv::http_get("127.0.0.1", srv.port(), "/model").first == 404);
}

TEST_CASE("every frame arrives within the announced latency, counted in samples", "[serve][server][latency]") {
  // After the client has sent s samples at rate r and read the server's answer to that chunk,
  // every frame t with t / fps <= s / r - latency_s must be in hand: the announcement bounds the
  // model's latency and what the resampler holds back, whatever the wall clock does. And it is
  // not padded: some frame arrives exactly at the bound, in the answer to the chunk that makes
  // it due and not one frame earlier, so that a bound one frame smaller fails at some chunk
  // (an announcement one frame more than needed is caught). With fixed latency the frames are
  // released at the announced bound; without, each as soon as it is determined, so at the
  // model's rate (no resampler) the bound is also the latency the model really needs.
  Running srv({});
  for (const std::string name : {"head", "body"}) {
    const ex::Model& model = *(name == "head" ? models()[0] : models()[1]).model;
    const double fps = model.fps();
    for (const double rate : {model.sample_rate(), 16000.0, 44100.0, 48000.0}) {
      for (const bool fixed : {true, false}) {
        if (!fixed && rate != 16000.0 && rate != model.sample_rate()) continue;
        CAPTURE(name, rate, fixed);
        const torch::Tensor wave = motion::test::test_waveform(static_cast<int64_t>(rate * 5), rate, 6);
        sv::Client c("127.0.0.1", srv.port(), 10);
        const auto ready = c.start({{"model", name}, {"format", "float32"}, {"sample_rate", rate}, {"fixed_latency", fixed}});
        const double latency = ready["latency_s"].get<double>();
        CHECK(latency == Approx(ready["model_latency_s"].get<double>() + ready["resampler_delay_s"].get<double>()));
        if (rate == model.sample_rate()) CHECK(ready["resampler_delay_s"] == 0.0);
        // Frames t with t / fps <= s / rate - lat: how many the client must hold after s samples.
        auto due = [&](int64_t s, double lat) -> int64_t {
          const double t = (static_cast<double>(s) / rate - lat) * fps;
          return t < 0 ? 0 : static_cast<int64_t>(std::floor(t + 1e-9)) + 1;
        };
        const int64_t chunk = std::llround(0.040 * rate);
        int64_t received = 0, late = 0, one_frame_less_fails = 0;
        for (int64_t pos = 0; pos < wave.size(0); pos += chunk) {
          const int64_t n = std::min(chunk, wave.size(0) - pos);
          const sv::Frames f = c.send_float32(wave.data_ptr<float>() + pos, static_cast<size_t>(n));
          for (size_t i = 0; i < f.size(); ++i) REQUIRE(f.index[i] == received + static_cast<int64_t>(i));
          received += static_cast<int64_t>(f.size());
          if (received < due(pos + n, latency)) {
            if (late++ == 0) UNSCOPED_INFO("after " << pos + n << " samples " << received << " frames, due " << due(pos + n, latency));
          }
          if (received < due(pos + n, latency - 1 / fps)) ++one_frame_less_fails;
        }
        CHECK(late == 0);
        if (fixed || rate == model.sample_rate()) CHECK(one_frame_less_fails > 0);
        CHECK(received > 0);
        c.end();
      }
    }
  }
}

TEST_CASE("faults on loopback leave the server up and the other sessions exact", "[serve][server][faults]") {
  sv::ServerOptions o;
  o.max_sessions = 6;
  o.max_pending_http = 4;
  o.max_message_bytes = 256 * 1024;
  o.max_pending_bytes = 256 * 1024;
  o.handshake_timeout_s = 2;
  o.idle_timeout_s = 300;  // `good` waits through the faults
  Running srv(o);
  const uint16_t port = srv.port();
  const ex::Model& model = *models()[0].model;
  const torch::Tensor wave = motion::test::test_waveform(4000 * 8, 4000, 9);
  const std::string npy = (scratch() / "faults_wave.npy").string();
  motion::core::write_npy(npy, wave);
  const torch::Tensor expect = synth_stream("head.pt", npy, 40);

  // A session that stays open through every fault below.
  sv::Client good("127.0.0.1", port, 10);
  good.start({{"model", "head"}, {"format", "float32"}});
  sv::Frames got = stream_float(good, wave, 160, 0, 4000 * 2);
  const double rss0 = status_mb(), hwm0 = status_mb("VmHWM");

  for (int round = 0; round < 3; ++round) {
    // A client vanishing mid-stream: the socket goes away without a close frame.
    {
      auto v = std::make_unique<sv::Client>("127.0.0.1", port, 10);
      v->start({{"model", "body"}, {"format", "float32"}});
      stream_float(*v, motion::test::test_waveform(2000, 2000), 80);
      v.reset();
    }
    // Garbage bytes instead of HTTP: the connection closes.
    std::string junk(3000, '\0');
    for (size_t i = 0; i < junk.size(); ++i) junk[i] = static_cast<char>((i * 7919 + round) & 0xff);
    CHECK(closed_by_server(port, junk));
    // Garbage inside a session: an error message, then the close.
    {
      sv::Client c("127.0.0.1", port, 10);
      c.send_text("{\"type\": \"start\", oops");
      const sv::Message m = c.read();
      CHECK(nlohmann::json::parse(m.payload)["type"] == "error");
      CHECK_THROWS_WITH(c.read(), Catch::Contains("1008"));
    }
    {
      sv::Client c("127.0.0.1", port, 10);
      c.start({{"model", "head"}});
      const char odd[3] = {1, 2, 3};
      c.send_binary(odd, 3);
      CHECK_THROWS_WITH(sv::parse_frames(c.read()), Catch::Contains("not whole int16 samples"));
      CHECK_THROWS(c.read());
    }
    // An oversize message: closed with 1009.
    {
      sv::Client c("127.0.0.1", port, 10);
      c.start({{"model", "head"}});
      std::vector<char> big(o.max_message_bytes + 2, 0);
      c.send_binary(big.data(), big.size());
      CHECK_THROWS_WITH(c.read(), Catch::Contains("1009"));
    }
    // A client that sends and never reads: dropped once its unsent output passes the bound.
    {
      sv::Client c("127.0.0.1", port, 10);
      c.start({{"model", "head"}, {"format", "float32"}});
      const torch::Tensor big = motion::test::test_waveform(4000 * 12, 4000, 3);  // 192 KB messages
      bool dropped = false;
      for (int i = 0; i < 400 && !dropped; ++i) {
        try {
          c.send_binary(big.data_ptr<float>(), static_cast<size_t>(big.size(0)) * 4);
        } catch (const motion::IoError& e) {
          CHECK_THAT(e.what(), !Catch::Contains("timed out"));  // the server cut it
          dropped = true;
        }
      }
      CHECK(dropped);
    }
    // A flood of connections beyond the limit: the extra ones are closed at once.
    {
      net::io_context ioc;
      std::vector<tcp::socket> flood;
      for (int i = 0; i < 40; ++i) {
        flood.emplace_back(ioc);
        flood.back().connect(tcp::endpoint(net::ip::make_address("127.0.0.1"), port));
      }
      // Polled without blocking for at most 5 s.
      int closed = 0;
      std::vector<bool> done(flood.size(), false);
      const auto deadline = std::chrono::steady_clock::now() + std::chrono::seconds(5);
      while (closed < 40 - 9 && std::chrono::steady_clock::now() < deadline) {
        for (size_t i = 0; i < flood.size(); ++i) {
          char b;
          if (!done[i] && ::recv(flood[i].native_handle(), &b, 1, MSG_DONTWAIT) == 0) {
            done[i] = true;
            ++closed;
          }
        }
        std::this_thread::sleep_for(std::chrono::milliseconds(20));
      }
      // Sessions + pending HTTP = 10 slots, one held by `good`: at least 40 - 9 are refused.
      CHECK(closed >= 40 - 9);
      // The open session still streams meanwhile.
      got.append(stream_float(good, wave, 160, 4000 * (2 + round), 4000 * (3 + round)));
    }
    std::this_thread::sleep_for(std::chrono::milliseconds(100));  // the flood's sockets close
    // Sessions beyond max_sessions are refused with 503 (5 more fit beside `good`).
    REQUIRE(wait_sessions(port, 1));
    {
      std::vector<std::unique_ptr<sv::Client>> full;
      for (int i = 0; i < 5; ++i) full.push_back(std::make_unique<sv::Client>("127.0.0.1", port, 10));
      CHECK_THROWS_WITH(sv::Client("127.0.0.1", port, 10), Catch::Contains("cannot open a session"));
    }
  }
  // Health and metrics answer; the faults were counted.
  const auto [hs, hb] = sv::http_get("127.0.0.1", port, "/health");
  CHECK(hs == 200);
  CHECK(nlohmann::json::parse(hb)["status"] == "ok");
  const auto [ms, mb] = sv::http_get("127.0.0.1", port, "/metrics");
  CHECK(ms == 200);
  const auto metrics = nlohmann::json::parse(mb);
  CHECK(metrics["errors"].get<int>() >= 3 * 4);
  CHECK(metrics["sessions"]["refused"].get<int>() >= 3 * 31);
  CHECK(metrics["chunk_compute_ms"]["p99"].get<double>() > 0);
  CHECK(sv::http_get("127.0.0.1", port, "/nothing").first == 404);

  got.append(stream_float(good, wave, 160, 4000 * 5, wave.size(0)));
  nlohmann::json end;
  got.append(good.end(&end));
  check_frames(got, expect, model.fps());
  const double rss1 = status_mb(), hwm1 = status_mb("VmHWM");
  std::cerr << "serve faults: VmRSS " << rss0 << " MB before, " << rss1 << " MB after 3 rounds of faults; VmHWM " << hwm0
            << " MB before, " << hwm1 << " MB after\n";
  CHECK(rss1 - rss0 < 64);
  CHECK(hwm1 - hwm0 < 64);
}

TEST_CASE("an idle session is closed; stop() drains an open session with its last frames", "[serve][server]") {
  sv::ServerOptions o;
  o.idle_timeout_s = 0.5;
  Running srv(o);
  {
    sv::Client idle("127.0.0.1", srv.port(), 10);
    idle.start({{"model", "head"}});
    const auto t0 = std::chrono::steady_clock::now();
    CHECK_THROWS(idle.read());
    CHECK(std::chrono::steady_clock::now() - t0 < std::chrono::seconds(5));
  }
  const ex::Model& model = *models()[1].model;
  const torch::Tensor wave = motion::test::test_waveform(2000 * 3, 2000, 5);
  sv::Client c("127.0.0.1", srv.port(), 10);
  c.start({{"model", "body"}, {"format", "float32"}});
  sv::Frames got = stream_float(c, wave, 80);
  srv.server->stop();
  // The rest of the frames, then the end message, then the close.
  got.append(sv::parse_frames(c.read()));
  const auto end = nlohmann::json::parse(c.read().payload);
  CHECK(end["reason"] == "shutdown");
  CHECK(end["frames"] == model.forward(wave).size(0));
  CHECK(static_cast<int64_t>(got.size()) == model.forward(wave).size(0));
  CHECK((as_tensor(got) - model.forward(wave)).abs().max().item<double>() < 1e-5);
  CHECK_THROWS_WITH(c.read(), Catch::Contains("1001"));  // going away; answering it lets run() end
  srv.thread.join();  // run() returned
  CHECK_THROWS_AS(sv::Client("127.0.0.1", srv.port(), 2), motion::IoError);
}
