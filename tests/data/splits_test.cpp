#include <catch2/catch.hpp>

#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/data/splits.h"

using namespace motion::data;
using motion::core::ConfigNode;

namespace {

std::vector<RecordingKey> corpus(int subjects, int recordings) {
  std::vector<RecordingKey> out;
  for (int s = 0; s < subjects; ++s)
    for (int r = recordings - 1; r >= 0; --r)  // unsorted on purpose
      out.push_back({std::string(1, char('A' + s)), std::string(1, char('A' + s)) + "_r" +
                                                          std::to_string(r), 1000 + r, 100.0});
  return out;
}

}  // namespace

TEST_CASE("per-subject split 6/2/2 by sorted recording id", "[splits]") {
  auto recs = corpus(3, 11);
  auto c = SplitConfig::from_config(ConfigNode::load_string("mode: per_subject\n"));
  auto s = make_split(recs, c);
  CHECK(s.train.size() == 18);
  CHECK(s.valid.size() == 6);
  CHECK(s.test.size() == 6);
  CHECK(s.unused.size() == 3);  // the 11th recording of each subject
  // Sorted ids of A: r0 r1 r10 r2 r3 r4 | r5 r6 | r7 r8 | r9 (train | valid | test | unused).
  std::vector<std::string> valid;
  for (const auto& g : s.valid)
    if (recs[g.recording].subject == "A") valid.push_back(recs[g.recording].id);
  CHECK(valid == std::vector<std::string>{"A_r5", "A_r6"});
  for (const auto& g : s.train) CHECK(g.frames() == recs[g.recording].frames);
  auto only = SplitConfig::from_config(
      ConfigNode::load_string("mode: per_subject\ntrain: 1\nvalid: 1\ntest: 1\nsubjects: [B]\n"));
  auto s2 = make_split(recs, only);
  CHECK(s2.train.size() == 1);
  CHECK(recs[s2.train[0].recording].subject == "B");
  CHECK(s2.unused.size() == 30);
  // Too few recordings, unknown subject, unknown key: errors naming the key.
  CHECK_THROWS_AS(make_split(corpus(1, 5), c), motion::ConfigError);
  auto bad = SplitConfig::from_config(ConfigNode::load_string("subjects: [Z]\n"));
  CHECK_THROWS_WITH(make_split(recs, bad), Catch::Contains("Z"));
  CHECK_THROWS_WITH(SplitConfig::from_config(ConfigNode::load_string("mode: per_subject\ntrian: 6\n")),
                    Catch::Contains("trian"));
  CHECK_THROWS_WITH(SplitConfig::from_config(ConfigNode::load_string("mode: random\n")),
                    Catch::Contains("mode"));
}

TEST_CASE("listed split", "[splits]") {
  auto recs = corpus(2, 3);
  auto c = SplitConfig::from_config(ConfigNode::load_string(
      "mode: listed\nlists:\n  A: {train: [A_r0, A_r2], test: [A_r1]}\n  B: {valid: [B_r1]}\n"));
  auto s = make_split(recs, c);
  CHECK(s.train.size() == 2);
  CHECK(s.test.size() == 1);
  CHECK(s.valid.size() == 1);
  CHECK(s.unused.size() == 2);
  auto dup = SplitConfig::from_config(ConfigNode::load_string(
      "mode: listed\nlists:\n  A: {train: [A_r0], test: [A_r0]}\n"));
  CHECK_THROWS_WITH(make_split(recs, dup), Catch::Contains("twice"));
  auto unknown = SplitConfig::from_config(
      ConfigNode::load_string("mode: listed\nlists:\n  A: {train: [A_r9]}\n"));
  CHECK_THROWS_WITH(make_split(recs, unknown), Catch::Contains("A_r9"));
}

TEST_CASE("Trinity split: 25 s from the middle of each take validate", "[splits]") {
  std::vector<RecordingKey> recs{{"trinity", "Recording_001", 12001, 20.0},
                                 {"trinity", "Recording_002", 6000, 20.0},
                                 {"trinity", "Recording_003", 4000, 20.0}};
  auto c = SplitConfig::from_config(
      ConfigNode::load_string("mode: middle\nvalid_seconds: 25\ntest: [Recording_003]\n"));
  auto s = make_split(recs, c);
  REQUIRE(s.valid.size() == 2);
  // 25 s at 20 fps = 500 frames centred: (12001 - 500) / 2 = 5750 .. 6250.
  CHECK(s.valid[0] == Segment{0, 5750, 6250});
  CHECK(s.valid[1] == Segment{1, 2750, 3250});
  REQUIRE(s.train.size() == 4);
  CHECK(s.train[0] == Segment{0, 0, 5750});
  CHECK(s.train[1] == Segment{0, 6250, 12001});
  REQUIRE(s.test.size() == 1);
  CHECK(s.test[0] == Segment{2, 0, 4000});
  // Every frame of the training takes lands in exactly one part.
  int64_t total = 0;
  for (const auto& g : s.train) total += g.frames();
  for (const auto& g : s.valid) total += g.frames();
  CHECK(total == 12001 + 6000);
  std::vector<RecordingKey> short_take{{"trinity", "Recording_004", 400, 20.0}};
  CHECK_THROWS_WITH(make_split(short_take, c), Catch::Contains("Recording_004"));
}
