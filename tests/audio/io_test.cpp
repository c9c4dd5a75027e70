// Audio file I/O: round trips through libsndfile, channel selection, and bad files.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cstdio>
#include <filesystem>
#include <fstream>

#include "common/scratch_dir.h"
#include "libmotion/audio/io.h"
#include "libmotion/core/error.h"

using namespace motion;
namespace fs = std::filesystem;

namespace {

std::string scratch(const std::string& name) {
  fs::path dir = ::motion::testing::scratch_path("audio_io");
  fs::create_directories(dir);
  return (dir / name).string();
}

audio::Audio three_channel_tone(double rate, int64_t n) {
  torch::Tensor t = torch::arange(n, torch::kFloat64) / rate;
  torch::Tensor s = torch::stack({0.5 * torch::sin(2 * M_PI * 220.0 * t), 0.25 * torch::sin(2 * M_PI * 330.0 * t),
                                  torch::where(torch::fmod(t, 1.0) < 0.01, torch::full_like(t, 0.9), torch::zeros_like(t))});
  return {s.to(torch::kFloat32), rate};
}

}  // namespace

TEST_CASE("WAV/FLAC round trips keep channels, rate and samples", "[audio][io]") {
  auto a = three_channel_tone(44100, 44100 / 2);
  struct Case {
    const char* name;
    audio::SampleFormat format;
    double tol;
  };
  for (Case c : {Case{"x16.wav", audio::SampleFormat::kPcm16, 1.0 / 32768 + 1e-7},
                 Case{"x24.wav", audio::SampleFormat::kPcm24, 1.0 / 8388608 + 1e-7},
                 Case{"xf.wav", audio::SampleFormat::kFloat32, 0.0},
                 Case{"x16.flac", audio::SampleFormat::kPcm16, 1.0 / 32768 + 1e-7}}) {
    INFO(c.name);
    const std::string p = scratch(c.name);
    audio::write_audio(p, a, {c.format});
    auto b = audio::read_audio(p);
    REQUIRE(b.channels() == 3);
    REQUIRE(b.frames() == a.frames());
    REQUIRE(b.sample_rate == 44100);
    CHECK((b.samples - a.samples).abs().max().item<float>() <= c.tol);
  }
}

TEST_CASE("OGG Vorbis writes and reads back a similar signal", "[audio][io]") {
  auto a = three_channel_tone(22050, 22050);
  const std::string p = scratch("x.ogg");
  audio::write_audio(p, a);
  auto b = audio::read_audio(p);
  REQUIRE(b.channels() == 3);
  REQUIRE(b.sample_rate == 22050);
  REQUIRE(std::abs(b.frames() - a.frames()) < 2048);
  const int64_t n = std::min(a.frames(), b.frames());
  // Lossy: check the 220 Hz channel correlates strongly.
  torch::Tensor x = a.samples[0].slice(0, 0, n), y = b.samples[0].slice(0, 0, n);
  const double r = ((x * y).sum() / (x.norm() * y.norm())).item<double>();
  CHECK(r > 0.95);
}

TEST_CASE("channel picks and mix-down", "[audio][io]") {
  auto a = three_channel_tone(16000, 1600);
  CHECK(torch::equal(audio::channel(a, 1), a.samples[1]));
  CHECK(torch::allclose(audio::mix_down(a), (a.samples[0] + a.samples[1] + a.samples[2]) / 3));
  CHECK(torch::equal(audio::select_channel(a, -1), audio::mix_down(a)));
  CHECK(torch::equal(audio::select_channel(a, 2), a.samples[2]));
  CHECK_THROWS_AS(audio::channel(a, 3), ShapeError);
  CHECK_THROWS_AS(audio::channel(a, -2), ShapeError);
}

TEST_CASE("reads the recorded voice of alsa-utils", "[audio][io]") {
  const std::string p = "/usr/share/sounds/alsa/Front_Center.wav";
  INFO("needs alsa-utils (scripts/setup.sh)");
  REQUIRE(fs::exists(p));
  auto a = audio::read_audio(p);
  CHECK(a.channels() == 1);
  CHECK(a.sample_rate == 48000);
  CHECK(a.frames() == 68545);  // soxi's count
  CHECK(a.samples.abs().max().item<float>() <= 1.0f);
  CHECK(a.samples.abs().max().item<float>() > 0.1f);
}

TEST_CASE("bad audio files fail with the file named", "[audio][io]") {
  auto expect_io = [](const std::string& p, const std::string& what) {
    try {
      audio::read_audio(p);
      FAIL("no error for " << p);
    } catch (const IoError& e) {
      CHECK(std::string(e.what()).find(p) != std::string::npos);
      CHECK(std::string(e.what()).find(what) != std::string::npos);
    }
  };
  expect_io(scratch("missing.wav"), "no such file");
  {
    std::ofstream(scratch("garbage.wav")) << "this is not audio at all, just some text\n";
    expect_io(scratch("garbage.wav"), "cannot read audio");
  }
  {
    std::ofstream(scratch("empty.wav"));
    expect_io(scratch("empty.wav"), "cannot read audio");
  }
  {
    // A valid header with zero samples.
    audio::Audio z{torch::zeros({1, 0}), 16000};
    audio::write_audio(scratch("nosamples.wav"), z);
    expect_io(scratch("nosamples.wav"), "no samples");
  }
  {
    // Truncated: cut a 1 s 16-bit WAV in half.
    auto a = three_channel_tone(16000, 16000);
    const std::string p = scratch("trunc.wav");
    audio::write_audio(p, a);
    fs::resize_file(p, fs::file_size(p) / 2);
    expect_io(p, "truncated");
  }
  expect_io(::motion::testing::program_scratch().str(), "folder");
}

TEST_CASE("write_audio is atomic and rejects bad input", "[audio][io]") {
  const std::string p = scratch("bad.wav");
  std::remove(p.c_str());
  CHECK_THROWS_AS(audio::write_audio(p, {torch::zeros({1, 10}), 0}), ShapeError);
  CHECK_THROWS_AS(audio::write_audio(p, {torch::full({1, 10}, NAN), 16000}), ShapeError);
  {
    auto one_bad = torch::zeros({2, 1000}, torch::kFloat64);
    one_bad[1][999] = 1e300;  // finite as a double, infinite as the float32 that is written
    CHECK_THROWS_WITH(audio::write_audio(p, {one_bad, 16000}), Catch::Contains("NaN or infinity"));
  }
  CHECK_THROWS_AS(audio::write_audio(scratch("x.mp3"), {torch::zeros({1, 10}), 16000}), IoError);
  CHECK_THROWS_AS(audio::write_audio("/nonexistent/dir/x.wav", {torch::zeros({1, 10}), 16000}), IoError);
  CHECK(!fs::exists(p));
  // Mono [n] is accepted.
  audio::write_audio(p, {torch::zeros({10}), 8000});
  CHECK(audio::read_audio(p).channels() == 1);
  // Only the final file is left in the folder (no temporaries).
  for (const auto& e : fs::directory_iterator(fs::path(p).parent_path()))
    CHECK(e.path().filename().string().find(".tmp-") == std::string::npos);
}
