// Replays every libFuzzer seed and every input a harness once found (tests/fixtures/fuzz/<name>/)
// through the harness's own check, so each fix stays fixed in the default test run
// (docs/fuzzing.md). A file that makes a reader throw anything but motion::Error, break a
// round trip or crash fails here.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <functional>
#include <iterator>
#include <map>

#include "common/scratch_dir.h"
#include "common/fuzz_targets.h"

namespace fs = std::filesystem;

namespace {

using Target = std::function<void(const uint8_t*, size_t, const std::string&)>;

const std::map<std::string, Target>& targets() {
  static const std::map<std::string, Target> t = {
      {"bvh", motion::fuzz::bvh},         {"csv", motion::fuzz::csv},   {"npy", motion::fuzz::npy},
      {"yaml", motion::fuzz::yaml},       {"audio", motion::fuzz::audio}, {"iemocap", motion::fuzz::iemocap},
      {"uoe", motion::fuzz::uoe},         {"transcripts", motion::fuzz::transcripts},
      {"normalizer", motion::fuzz::normalizer}};
  return t;
}

}  // namespace

TEST_CASE("fuzz seeds and regression inputs replay cleanly", "[fuzz]") {
  const fs::path scratch = ::motion::testing::scratch_path("fuzz_replay");
  fs::create_directories(scratch);
  for (const auto& [name, target] : targets()) {
    const fs::path dir = fs::path(MOTION_TEST_FIXTURES_DIR) / "fuzz" / name;
    int replayed = 0;
    for (const auto& entry : fs::directory_iterator(dir)) {
      std::ifstream in(entry.path(), std::ios::binary);
      const std::string bytes((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
      INFO(entry.path().string());
      CHECK_NOTHROW(target(reinterpret_cast<const uint8_t*>(bytes.data()), bytes.size(), scratch.string()));
      ++replayed;
    }
    INFO("harness " << name);
    CHECK(replayed > 0);
  }
  fs::remove_all(scratch);
}
