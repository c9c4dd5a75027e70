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
#include "common/fuzz_targets_config.h"
#include "common/fuzz_targets_export.h"

namespace fs = std::filesystem;

namespace {

using Target = std::function<void(const uint8_t*, size_t, const std::string&)>;

const std::map<std::string, Target>& targets() {
  static const std::map<std::string, Target> t = {
      {"bvh", motion::fuzz::bvh},         {"csv", motion::fuzz::csv},   {"npy", motion::fuzz::npy},
      {"yaml", motion::fuzz::yaml},       {"audio", motion::fuzz::audio}, {"iemocap", motion::fuzz::iemocap},
      {"uoe", motion::fuzz::uoe},         {"transcripts", motion::fuzz::transcripts},
      {"normalizer", motion::fuzz::normalizer},   {"model", motion::fuzz::model_meta},
      {"serve", motion::fuzz::serve_session},     {"manifest", motion::fuzz::run_manifest},
      {"pipeline", motion::fuzz::pipeline_file}, {"config", motion::fuzz::config}};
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
  // The folder stays until the program ends: the export targets keep their base model and run
  // directory in the first scratch folder they are given.
}

namespace {

std::string read_fixture(const std::string& rel) {
  std::ifstream in(fs::path(MOTION_TEST_FIXTURES_DIR) / "fuzz" / rel, std::ios::binary);
  REQUIRE(in);
  return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

}  // namespace

// The inputs the harnesses found, or that were written from what they found, are not only
// survived but refused, each with the error that names the file (docs/fuzzing.md, findings).
TEST_CASE("fuzz findings are refused with an error naming the file", "[fuzz]") {
  const fs::path scratch = ::motion::testing::scratch_path("fuzz_replay");
  fs::create_directories(scratch);
  SECTION("BVH: Frames without any channel") {
    const std::string text = read_fixture("bvh/timeout_no_channels_9m_frames.bvh");
    CHECK_THROWS_WITH(::motion::motion::parse_bvh(text, "in.bvh"),
                      Catch::Contains("in.bvh:") && Catch::Contains("no joint declares CHANNELS"));
  }
  SECTION("YAML: an anchor inside itself stops at the node limit") {
    const std::string text = read_fixture("yaml/timeout_self_alias.yaml");
    CHECK_THROWS_WITH(::motion::core::ConfigNode::load_string(text, "in.yaml"),
                      Catch::Contains("in.yaml") && Catch::Contains("MOTION_MAX_YAML_NODES"));
  }
  SECTION("model files whose meta.json misdescribes the module") {
    for (const char* name : {"review_output_dim_float.json", "review_channel_not_string.json",
                             "review_context_huge.json", "review_window_filter_width.json"}) {
      CAPTURE(name);
      const std::string meta = read_fixture(std::string("model/") + name);
      const std::string path = (scratch / "m.pt").string();
      motion::fuzz::write_model_with_meta(path, reinterpret_cast<const uint8_t*>(meta.data()), meta.size(), scratch.string());
      try {
        const auto m = ::motion::exporting::Model::load(path);
        motion::fuzz::exercise_model(m);
        FAIL("the file loaded and streamed");
      } catch (const ::motion::IoError& e) {
        CHECK_THAT(std::string(e.what()), Catch::Contains(path));
      }
    }
  }
  SECTION("serve: a MOFR count that wraps around, frames that are not objects") {
    const std::string mofr = read_fixture("serve/review_mofr_count_overflow.bin");
    CHECK_THROWS_AS(::motion::serve::parse_frames({true, mofr}), ::motion::serve::ProtocolError);
    for (const char* text : {"{\"type\":\"frames\",\"frames\":[\"x\"]}",
                             "{\"type\":\"frames\",\"frames\":[{\"index\":0,\"time\":0,\"values\":[1]},"
                             "{\"index\":1,\"time\":0.01,\"values\":[1,2]}]}",
                             "[\"frames\"]", "{\"type\":7}"})
      CHECK_THROWS_AS(::motion::serve::parse_frames({false, text}), ::motion::serve::ProtocolError);
  }
  SECTION("config: a corpus root whose name the system refuses, values refused only later") {
    const auto doc = [](const std::string& text) { return ::motion::core::ConfigNode::load_string(text, "in.yaml"); };
    // A name of over 255 bytes (with a NUL in it, which ends the message as what() shows it):
    // std::filesystem's status() threw filesystem_error (ENAMETOOLONG).
    const std::string text = read_fixture("config/crash_corpus_root_name_too_long.yaml");
    CHECK_THROWS_WITH(::motion::recipes::CorpusSpec::from_config(doc(text).child("corpus")),
                      Catch::StartsWith("in.yaml:6: corpus.root: corpus root '"));
    // A synthetic corpus's sizes were checked only when its first stage ran.
    CHECK_THROWS_WITH(::motion::recipes::CorpusSpec::from_config(
                          doc("layout: uoe\nsynthetic: {subjects: 2, recordings: 3, minutes: -1}\n")),
                      Catch::Contains("in.yaml:2: synthetic.minutes: a recording must last"));
    // A filter's factory refusal passed through make_filter without the file.
    CHECK_THROWS_WITH(::motion::motion::make_filter(doc("type: savitzky_golay\nwindow: 4\n")),
                      Catch::Contains("in.yaml") && Catch::Contains("window must be odd"));
  }
  SECTION("export.yaml with a collection key where a key is looked up") {
    const fs::path run = fs::path(motion::fuzz::head_run_dir(scratch.string()));
    const std::string text = read_fixture("manifest/crash_sequence_key_in_fail.yaml");
    std::ofstream(run / "export.yaml", std::ios::binary) << text;
    CHECK_THROWS_AS(::motion::exporting::run_pipeline(run.string()), ::motion::ConfigError);
  }
}
