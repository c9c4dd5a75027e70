// Audio header limits (docs/limits.md): a header claiming ~10^12 samples fails before any
// buffer is allocated for it, and a header lying below the limit costs only the samples the
// file really holds. Peak memory within 100 MB of the process's own before the read.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <torch/torch.h>

#include "common/scratch_dir.h"
#include "common/peak_memory.h"
#include "libmotion/audio/io.h"
#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"

namespace fs = std::filesystem;

namespace {

constexpr int64_t kBudget = 100ll << 20;

std::string scratch(const std::string& name) {
  fs::path dir = ::motion::testing::scratch_path("audio_limits");
  fs::create_directories(dir);
  return (dir / name).string();
}

// A FLAC stream of only its STREAMINFO block (FLAC format, "METADATA_BLOCK_STREAMINFO"): 48 kHz,
// 16 bit, `channels` channels, declaring `frames` samples per channel (36 bits), and no audio.
void write_flac_header(const std::string& path, int channels, uint64_t frames) {
  std::string b = "fLaC";
  b += std::string("\x80\x00\x00\x22", 4);  // last block, type 0 (STREAMINFO), 34 bytes
  b += std::string("\x10\x00\x10\x00", 4);  // min/max block size 4096
  b += std::string(6, '\0');                // min/max frame size unknown
  const uint64_t v = (uint64_t{48000} << 44) | (uint64_t(channels - 1) << 41) | (uint64_t{15} << 36) | frames;
  for (int i = 7; i >= 0; --i) b += static_cast<char>((v >> (8 * i)) & 0xff);
  b += std::string(16, '\0');  // MD5 unknown
  std::ofstream(path, std::ios::binary) << b;
}

std::string read_failure(const std::string& p) {
  std::string message;
  const int64_t growth = motion::test::peak_growth([&] {
    try {
      motion::audio::read_audio(p);
    } catch (const motion::IoError& e) {
      message = e.what();
    }
  });
  INFO("peak growth " << growth / (1 << 20) << " MB, message: " << message);
  CHECK(growth < kBudget);
  return message;
}

}  // namespace

TEST_CASE("audio header claiming 5.5e11 samples fails before allocation", "[audio][io][limits]") {
  const std::string p = scratch("huge.flac");
  write_flac_header(p, 8, (uint64_t{1} << 36) - 1);  // 68719476735 frames x 8 channels
  const std::string msg = read_failure(p);
  CHECK_THAT(msg, Catch::StartsWith(p + ": audio header declares 68719476735 frames x 8 channels"));
  CHECK_THAT(msg, Catch::Contains("sample count 549755813880 exceeds the limit of " +
                                  std::to_string(motion::core::input_limits().audio_samples)));
  CHECK_THAT(msg, Catch::Contains("MOTION_MAX_AUDIO_SAMPLES"));
}

TEST_CASE("audio header lying below the limit costs only what the file holds", "[audio][io][limits]") {
  // 10^9 declared samples (4 GB as float32) are under the default limit; the file has none.
  const std::string p = scratch("liar.flac");
  write_flac_header(p, 1, 1000000000);
  const std::string msg = read_failure(p);
  CHECK_THAT(msg, Catch::StartsWith(p + ": audio file is truncated or corrupt: read 0 of 1000000000"));
}

TEST_CASE("audio sample limit can be lowered", "[audio][io][limits]") {
  const std::string p = scratch("tone.wav");
  motion::audio::write_audio(p, {torch::zeros({2, 1000}), 16000});
  const auto saved = motion::core::input_limits();
  auto small = saved;
  small.audio_samples = 1999;
  motion::core::set_input_limits(small);
  std::string msg;
  try {
    motion::audio::read_audio(p);
  } catch (const motion::IoError& e) {
    msg = e.what();
  }
  small.audio_samples = 2000;
  motion::core::set_input_limits(small);
  const auto a = motion::audio::read_audio(p);
  motion::core::set_input_limits(saved);
  CHECK_THAT(msg, Catch::Contains("sample count 2000 exceeds the limit of 1999"));
  CHECK(a.frames() == 1000);
  CHECK(a.channels() == 2);
}
