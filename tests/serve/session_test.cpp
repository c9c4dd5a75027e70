// serve::Session: the streaming protocol without the network (docs/serve.md).
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <filesystem>
#include <limits>
#include <unistd.h>

#include "common/scratch_dir.h"
#include "export/test_specs.h"
#include "libmotion/export/model.h"
#include "libmotion/serve/client.h"
#include "libmotion/serve/session.h"

namespace fs = std::filesystem;
namespace ex = motion::exporting;
namespace sv = motion::serve;

namespace {

std::vector<sv::ModelEntry> head_models() {
  static std::vector<sv::ModelEntry> models = [] {
    const auto dir = ::motion::testing::scratch_path("session_test");
    fs::create_directories(dir);
    torch::manual_seed(5);
    ex::export_model(motion::test::small_spec(false), (dir / "head.pt").string());
    return sv::load_models({(dir / "head.pt").string()});
  }();
  return models;
}

std::string bytes_of(const std::vector<int16_t>& v) {
  std::string s;
  for (int16_t x : v) {
    s.push_back(static_cast<char>(static_cast<uint16_t>(x) & 0xff));
    s.push_back(static_cast<char>(static_cast<uint16_t>(x) >> 8));
  }
  return s;
}

}  // namespace

TEST_CASE("a session's frames are the model's batch output of the decoded int16 audio", "[serve][session]") {
  const auto models = head_models();
  const ex::Model& model = *models[0].model;
  const int64_t n = 4000 * 3 + 17;
  std::vector<int16_t> pcm(n);
  const torch::Tensor w = motion::test::test_waveform(n);
  for (int64_t i = 0; i < n; ++i) pcm[i] = static_cast<int16_t>(std::lround(w[i].item<float>() * 30000));
  // Reference: the whole signal through Model::forward, decoded as int16 / 32768.
  const torch::Tensor x = torch::from_blob(pcm.data(), {n}, torch::kInt16).to(torch::kFloat32) / 32768.0;
  const torch::Tensor expect = model.forward(x);
  for (const char* output : {"json", "binary"}) {
    CAPTURE(output);
    sv::Session s(models, 7);
    const auto ready = nlohmann::json::parse(s.on_text(std::string("{\"type\":\"start\",\"output\":\"") + output + "\"}").at(0).payload);
    CHECK(ready["type"] == "ready");
    CHECK(ready["session"] == 7);
    CHECK(ready["latency_s"].get<double>() == Approx(model.meta()["latency_s"].get<double>()));
    CHECK(ready["resampler_delay_s"] == 0.0);
    CHECK(ready["channels"] == nlohmann::json({"rx", "ry", "rz"}));
    sv::Frames got;
    const std::string all = bytes_of(pcm);
    for (int64_t pos = 0; pos < n; pos += 333) {
      const auto chunk = all.substr(2 * pos, 2 * 333);
      const sv::Message m = s.on_audio(chunk.data(), chunk.size());
      CHECK(m.binary == (std::string(output) == "binary"));
      got.append(sv::parse_frames(m));
    }
    const auto last = s.finish();
    REQUIRE(last.size() == 2);
    got.append(sv::parse_frames(last[0]));
    const auto end = nlohmann::json::parse(last[1].payload);
    CHECK(end["type"] == "end");
    CHECK(end["frames"] == expect.size(0));
    CHECK(end["samples"] == n);
    REQUIRE(static_cast<int64_t>(got.size()) == expect.size(0));
    REQUIRE(got.dim == 3);
    for (size_t t = 0; t < got.size(); ++t) {
      REQUIRE(got.index[t] == static_cast<int64_t>(t));
      REQUIRE(got.time[t] == Approx(t / 100.0).margin(1e-6));
    }
    const torch::Tensor g = torch::from_blob(got.values.data(), {expect.size(0), 3}, torch::kFloat32);
    CHECK((g - expect).abs().max().item<double>() < 1e-5);
    CHECK(s.chunks() == (n + 332) / 333);
    CHECK(s.chunk_ms().size() == static_cast<size_t>(s.chunks()));
  }
}

TEST_CASE("float32 audio at a declared rate is resampled to the model's", "[serve][session]") {
  const auto models = head_models();
  sv::Session s(models, 1);
  const auto ready = nlohmann::json::parse(s.on_text(R"({"type":"start","format":"float32","sample_rate":16000})").at(0).payload);
  CHECK(ready["input_rate"] == 16000.0);
  CHECK(ready["sample_rate"] == 4000.0);
  CHECK(ready["resampler_delay_s"].get<double>() > 0);
  CHECK(ready["latency_s"].get<double>() > ready["model_latency_s"].get<double>());
  std::vector<float> x(16000 * 2, 0.1f);
  sv::Frames got;
  for (size_t pos = 0; pos < x.size(); pos += 640) got.append(sv::parse_frames(s.on_audio(x.data() + pos, 640 * 4)));
  got.append(sv::parse_frames(s.finish()[0]));
  CHECK(got.size() == 200);  // 2 s at 100 fps
  CHECK(s.audio_seconds() == Approx(2.0));
}

TEST_CASE("malformed or out-of-order messages are protocol errors", "[serve][session]") {
  const auto models = head_models();
  auto started = [&](const char* start) {
    auto s = std::make_unique<sv::Session>(models, 1);
    s->on_text(start);
    return s;
  };
  {
    sv::Session s(models, 1);
    const char pcm[4] = {0, 0, 0, 0};
    CHECK_THROWS_WITH(s.on_audio(pcm, 4), Catch::Contains("before \"start\""));
    CHECK_THROWS_WITH(s.on_text("not json"), Catch::Contains("JSON object"));
    CHECK_THROWS_WITH(s.on_text("[1,2]"), Catch::Contains("JSON object"));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"hello"})"), Catch::Contains("unknown message type"));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"end"})"), Catch::Contains("before \"start\""));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"start","rate":16000})"), Catch::Contains("unknown key \"rate\""));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"start","model":"nope"})"), Catch::Contains("unknown model \"nope\""));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"start","format":"int24"})"), Catch::Contains("int16 or float32"));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"start","output":"xml"})"), Catch::Contains("json or binary"));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"start","sample_rate":5})"), Catch::Contains("sample_rate"));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"start","sample_rate":"fast"})"), Catch::Contains("must be a number"));
    CHECK_THROWS_WITH(s.on_text(R"({"type":"start","fixed_latency":1})"), Catch::Contains("true or false"));
    CHECK_FALSE(s.started());
  }
  {
    auto s = started(R"({"type":"start"})");
    CHECK_THROWS_WITH(s->on_text(R"({"type":"start"})"), Catch::Contains("twice"));
    const char odd[3] = {1, 2, 3};
    CHECK_THROWS_WITH(s->on_audio(odd, 3), Catch::Contains("not whole int16 samples"));
    CHECK_THROWS_WITH(s->on_text(R"({"type":"end","now":true})"), Catch::Contains("no other key"));
    CHECK(s->on_text(R"({"type":"end"})").size() == 2);  // shorter than a frame: no frame, an end
    CHECK_THROWS_WITH(s->on_audio(odd, 2), Catch::Contains("after \"end\""));
    CHECK(s->finish().empty());
  }
  {
    auto s = started(R"({"type":"start","format":"float32"})");
    const float bad[2] = {0.5f, std::numeric_limits<float>::quiet_NaN()};
    CHECK_THROWS_WITH(s->on_audio(bad, sizeof bad), Catch::Contains("sample 1 is not finite"));
  }
  CHECK(nlohmann::json::parse(sv::error_message("x").payload) == nlohmann::json({{"type", "error"}, {"message", "x"}}));
  CHECK_THROWS_WITH(sv::parse_frames(sv::error_message("boom")), Catch::Contains("boom"));
  CHECK_THROWS_AS(sv::load_models({}), motion::UsageError);
}

TEST_CASE("percentile is the nearest rank", "[serve][session]") {
  CHECK(sv::percentile({}, 0.99) == 0);
  CHECK(sv::percentile({3, 1, 2}, 0.5) == 2);
  std::vector<double> v(100);
  for (int i = 0; i < 100; ++i) v[i] = 100 - i;  // 1..100
  CHECK(sv::percentile(v, 0.99) == 99);
  CHECK(sv::percentile(v, 1.0) == 100);
  CHECK(sv::percentile(v, 0.0) == 1);
}
