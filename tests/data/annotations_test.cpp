#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>

#include "common/scratch_dir.h"
#include "libmotion/core/error.h"
#include "libmotion/data/annotations.h"

namespace fs = std::filesystem;
using namespace motion::data;

namespace {

std::string scratch(const std::string& name) {
  fs::path d = ::motion::testing::scratch_path("corpora_ann");
  fs::create_directories(d);
  return (d / name).string();
}

std::string write(const std::string& name, const std::string& text) {
  const std::string p = scratch(name);
  std::ofstream(p) << text;
  return p;
}

}  // namespace

TEST_CASE("turns csv: parse, mask by the half-open frame rule", "[annotations]") {
  auto p = write("a_turns.csv", "start,end,speaker\n1.0,1.5,0\n0.2,0.9,1\n2.005,2.015,0\n2.015,2.02,0\n");
  auto turns = read_turns_csv(p);
  REQUIRE(turns.size() == 4);
  CHECK(turns[1].speaker == 1);
  auto m = intervals_to_mask(turns, 300, 100.0);
  // [1.0, 1.5) at 100 fps: frames 100..149; [2.005, 2.015): frame 201; [2.015, 2.02): none.
  auto expect = torch::zeros({300}, torch::kBool);
  expect.slice(0, 100, 150).fill_(true);
  expect[201] = true;
  CHECK(torch::equal(m, expect));
  auto partner = intervals_to_mask(turns, 300, 100.0, 1);
  CHECK(partner.sum().item<int64_t>() == 70);  // [0.2, 0.9): frames 20..89
  CHECK(partner[20].item<bool>());
  CHECK_FALSE(partner[90].item<bool>());
  // Other column order and header-only files.
  auto q = write("b_turns.csv", "speaker,start,end\n0,0.5,0.6\n");
  CHECK(intervals_to_mask(read_turns_csv(q), 100, 100.0).sum().item<int64_t>() == 10);
  CHECK(read_turns_csv(write("c_turns.csv", "start,end,speaker\n")).empty());
}

TEST_CASE("turns csv: bad input names file and line", "[annotations]") {
  auto check = [](const std::string& text, const std::string& needle) {
    auto p = write("bad_turns.csv", text);
    try {
      read_turns_csv(p);
      FAIL("no error for: " << text);
    } catch (const motion::Error& e) {
      const std::string w = e.what();
      CHECK(w.find("bad_turns.csv") != std::string::npos);
      CHECK(w.find(needle) != std::string::npos);
    }
  };
  check("start,end,speaker\n1.0,0.5,0\n", ":2:");
  check("start,end,speaker\n0,1,0\n1.0,2.0,3\n", ":3:");
  check("start,end,speaker\n0,1,0\n1.0,abc,0\n", ":3");
  check("start,stop,speaker\n0,1,0\n", "end");
  check("", "empty");
  CHECK_THROWS_AS(read_turns_csv(scratch("missing_turns.csv")), motion::IoError);
}

TEST_CASE("IEMOCAP transcription: wearer and partner", "[annotations]") {
  auto p = write("Ses01F_impro01.txt",
                 "Ses01F_impro01_F000 [006.2901-008.2357]: Excuse me.\n"
                 "Ses01F_impro01_M000 [007.5712-010.4750]: Do you have your forms?\n"
                 "M: [BREATHING]\n"
                 "Ses01F_impro01_F001 [010.0100-011.3925]: Yeah.\r\n");
  CHECK(iemocap_wearer("Ses01F_impro01") == 'F');
  CHECK(iemocap_wearer("Ses05M_script02_1") == 'M');
  CHECK_THROWS_AS(iemocap_wearer("Recording_001"), motion::ParseError);
  auto u = read_iemocap_transcription(p, 'F');
  REQUIRE(u.size() == 3);
  CHECK(u[0].start == Approx(6.2901));
  CHECK(u[0].end == Approx(8.2357));
  CHECK(u[0].speaker == 0);
  CHECK(u[1].speaker == 1);
  CHECK(u[2].speaker == 0);
  auto m = intervals_to_mask(u, 1200, 120.0);
  // ceil(6.2901*120) = 755 .. ceil(8.2357*120) = 989 (exclusive); 1202..1367 beyond 1200.
  CHECK(m.sum().item<int64_t>() == 989 - 755);  // the third starts after 1200 frames
  CHECK(m[755].item<bool>());
  CHECK_FALSE(m[754].item<bool>());
  auto bad = write("bad.txt", "Ses01F_impro01_F000 [6.29-x]: Hi.\n");
  try {
    read_iemocap_transcription(bad, 'F');
    FAIL("no error");
  } catch (const motion::ParseError& e) {
    CHECK(e.line() == 1);
    CHECK(std::string(e.what()).find("bad.txt") != std::string::npos);
  }
  try {
    read_iemocap_transcription(write("bad2.txt", "\nSes01F_impro01_X000 [6.29-7.0]: Hi.\n"), 'F');
    FAIL("no error");
  } catch (const motion::ParseError& e) {
    CHECK(e.line() == 2);
  }
  try {
    read_iemocap_transcription(write("bad3.txt", "Ses01F_impro01_F000 6.29-7.0: Hi.\n"), 'F');
    FAIL("no error");
  } catch (const motion::ParseError& e) {
    CHECK(e.line() == 1);
    CHECK(std::string(e.what()).find("bad3.txt") != std::string::npos);
  }
}

TEST_CASE("Trinity transcript JSON: words and word-gap merging", "[annotations]") {
  auto p = write("Recording_001.json", R"([
    {"alternatives": [{"transcript": "so", "words": [
      {"start_time": "1.2s", "end_time": "1.5s", "word": "so"},
      {"start_time": "1.6s", "end_time": "2.0s", "word": "then"}]}]},
    {"alternatives": []},
    {"alternatives": [{"words": [{"start_time": 3, "end_time": "3.25s", "word": "ok"}]}]}
  ])");
  auto w = read_trinity_transcript(p);
  REQUIRE(w.size() == 3);
  CHECK(w[1].start == Approx(1.6));
  CHECK(w[2].start == Approx(3.0));
  auto m = intervals_to_mask(w, 80, 20.0);
  // 20 fps: [1.2,1.5) -> 24..29, [1.6,2.0) -> 32..39, [3,3.25) -> 60..64
  CHECK(m.sum().item<int64_t>() == 6 + 8 + 5);
  auto merged = intervals_to_mask(w, 80, 20.0, 0, 0.25);
  CHECK(merged.slice(0, 24, 40).all().item<bool>());  // the 0.1 s hole is filled
  CHECK_FALSE(merged[45].item<bool>());               // the 1 s pause is not
  CHECK_THROWS_AS(read_trinity_transcript(write("b1.json", "[{\"alt")), motion::ParseError);
  CHECK_THROWS_AS(read_trinity_transcript(write("b2.json",
      R"([{"alternatives": [{"words": [{"start_time": "1.2q", "end_time": "2s"}]}]}])")),
      motion::ParseError);
  CHECK_THROWS_AS(read_trinity_transcript(write("b3.json", R"({"a": 1})")), motion::ParseError);
  // A number past double is JSON's out_of_range, not a parse error: still one error naming the file.
  CHECK_THROWS_WITH(read_trinity_transcript(write("b4.json", R"([{"alternatives": [{"words": [{"start_time": 1e999}]}]}])")),
                    Catch::Contains("b4.json") && Catch::Contains("number overflow"));
}
