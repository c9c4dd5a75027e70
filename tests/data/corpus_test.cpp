#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/scratch_dir.h"
#include "libmotion/audio/io.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/corpus.h"

namespace fs = std::filesystem;
using namespace motion::data;

namespace {

fs::path fresh(const std::string& name) {
  fs::path d = ::motion::testing::scratch_path("corpora_" + name);
  fs::remove_all(d);
  fs::create_directories(d);
  return d;
}

// A UoE-style recording by hand: 3-channel 16 kHz audio of `seconds` with an impulse on the
// target channel at `impulse_s`; head rotation at 100 Hz with `motion_rows` rows, a spike in rx
// at row `spike`, NaN rows in [gap0, gap1); turns: the target speaks in [1.0, 2.0).
void write_uoe(const fs::path& root, const std::string& subject, const std::string& id,
               double seconds, double impulse_s, int64_t motion_rows, int64_t spike,
               int64_t gap0 = 0, int64_t gap1 = 0) {
  fs::create_directories(root / subject);
  const double sr = 16000;
  const int64_t n = std::llround(seconds * sr);
  motion::audio::Audio a;
  a.sample_rate = sr;
  a.samples = torch::zeros({3, n});
  a.samples[0][std::llround(impulse_s * sr)] = 0.9f;
  a.samples[1].normal_(0, 0.01);
  motion::audio::write_audio((root / subject / (id + ".wav")).string(), a);
  auto head = torch::zeros({motion_rows, 4}, torch::kFloat64);
  for (int64_t t = 0; t < motion_rows; ++t) {
    head[t][0] = double(t) / 100.0;
    head[t][3] = 0.001 * double(t);
  }
  head[spike][1] = 0.5;
  for (int64_t t = gap0; t < gap1; ++t) head[t].slice(0, 1, 4).fill_(std::nan(""));
  motion::core::write_csv((root / subject / (id + "_head.csv")).string(), head,
                          {"time", "rx", "ry", "rz"});
  std::ofstream(root / subject / (id + "_turns.csv")) << "start,end,speaker\n1.0,2.0,0\n2.0,2.5,1\n";
}

}  // namespace

TEST_CASE("UoE corpus: an audio impulse lands on the expected motion frame", "[corpus]") {
  auto root = fresh("uoe_align");
  write_uoe(root, "A", "rec01", 3.0, 1.23, 300, 123, 200, 203);
  LoadConfig cfg;  // wave features: 4 kHz, 25 ms windows (100 samples), 100 fps
  Corpus c = load_corpus(Layout::kUoe, root.string(), cfg);
  REQUIRE(c.recordings.size() == 1);
  const Recording& r = c.recordings[0];
  CHECK(r.frames() == 300);
  CHECK(r.fps == 100);
  REQUIRE(r.features.sizes() == torch::IntArrayRef({300, 100}));
  // The impulse sits at the centre sample (index 50 = W/2) of frame 123 = 1.23 s * 100 fps.
  // Frames overlap (25 ms windows, 10 ms hop): the same sample is also column 90 of frame 122
  // and column 10 of frame 124, and nowhere else.
  auto mag = r.features.abs();
  const float peak = mag.max().item<float>();
  CHECK(peak > 0.15f);  // 0.9 / 4 after 16 kHz -> 4 kHz (a band-limited impulse)
  CHECK(mag[123][50].item<float>() == peak);
  CHECK(mag[122][90].item<float>() == peak);
  CHECK(mag[124][10].item<float>() == peak);
  CHECK(mag.eq(peak).sum().item<int64_t>() == 3);
  // The motion spike of row 123 is at frame 123 too.
  CHECK(r.motion.select(1, 0).argmax().item<int64_t>() == 123);
  // Speaking: [1.0, 2.0) -> frames 100..199; partner turns are not the target's.
  CHECK(r.speaking.sum().item<int64_t>() == 100);
  CHECK(r.speaking[100].item<bool>());
  CHECK_FALSE(r.speaking[200].item<bool>());
  // The 3-frame gap is interpolated (rz is linear in t about z: exact), counted, not masked.
  CHECK(r.gaps.filled_frames == 3);
  CHECK(r.valid.all().item<bool>());
  CHECK(r.motion[201][2].item<float>() == Approx(0.201).margin(1e-6));
}

TEST_CASE("UoE corpus: lengths, missing files, empty corpus, long gaps", "[corpus]") {
  auto root = fresh("uoe_bad");
  // 3.0 s audio, 3.3 s motion: within the 1 s tolerance -> trimmed to 300 frames.
  write_uoe(root, "A", "rec01", 3.0, 1.0, 330, 10, 50, 80);
  Corpus c = load_corpus(Layout::kUoe, root.string(), {});
  CHECK(c.recordings[0].frames() == 300);
  CHECK(c.recordings[0].trimmed_s == Approx(0.3));
  CHECK(c.gaps.masked_frames == 30);  // a 30-frame gap exceeds max_gap_frames = 10
  CHECK(c.recordings[0].valid.sum().item<int64_t>() == 270);
  // 5 s of motion: beyond the tolerance, one error naming both lengths and both files.
  write_uoe(root, "B", "rec02", 3.0, 1.0, 500, 10);
  try {
    load_corpus(Layout::kUoe, root.string(), {});
    FAIL("no error");
  } catch (const motion::ShapeError& e) {
    const std::string w = e.what();
    CHECK(w.find("rec02.wav") != std::string::npos);
    CHECK(w.find("rec02_head.csv") != std::string::npos);
    CHECK(w.find("300 frames") != std::string::npos);
    CHECK(w.find("500 frames") != std::string::npos);
  }
  fs::remove(root / "B" / "rec02_turns.csv");
  CHECK_THROWS_WITH(scan_corpus(Layout::kUoe, root.string()), Catch::Contains("rec02_turns.csv"));
  ScanOptions skip;
  skip.skip_incomplete = true;
  auto s = scan_corpus(Layout::kUoe, root.string(), skip);
  CHECK(s.recordings.size() == 1);
  REQUIRE(s.skipped.size() == 1);
  CHECK(s.skipped[0].first.find("rec02_turns.csv") != std::string::npos);
  auto empty = fresh("uoe_empty");
  CHECK_THROWS_WITH(scan_corpus(Layout::kUoe, empty.string()), Catch::Contains("empty corpus"));
  CHECK_THROWS_AS(scan_corpus(Layout::kTrinity, empty.string()), motion::IoError);
  CHECK_THROWS_AS(layout_from_string("cmu"), motion::UsageError);
  // A turns file that does not parse names the file and line.
  std::ofstream(root / "A" / "rec01_turns.csv") << "start,end,speaker\n1.0,x,0\n";
  CHECK_THROWS_WITH(load_corpus(Layout::kUoe, root.string(), {}, skip),
                    Catch::Contains("rec01_turns.csv:2"));
}

TEST_CASE("feature cache is reused across loads", "[corpus][cache]") {
  auto root = fresh("uoe_cache");
  write_uoe(root, "A", "rec01", 2.0, 1.0, 200, 10);
  write_uoe(root, "A", "rec02", 2.0, 0.5, 200, 10);
  LoadConfig cfg;
  cfg.cache_dir = (root / ".cache").string();
  Corpus a = load_corpus(Layout::kUoe, root.string(), cfg);
  CHECK(a.cache_misses == 2);
  CHECK(a.cache_hits == 0);
  Corpus b = load_corpus(Layout::kUoe, root.string(), cfg);
  CHECK(b.cache_hits == 2);
  CHECK(torch::equal(a.recordings[1].features, b.recordings[1].features));
  cfg.features.wave.window_ms = 50;  // another config: new entries
  Corpus d = load_corpus(Layout::kUoe, root.string(), cfg);
  CHECK(d.cache_misses == 2);
  CHECK(d.recordings[0].features.size(1) == 200);
}

namespace {

// An IEMOCAP-layout dialog by hand: mono 16 kHz audio of `seconds`, MOCAP_head rows at
// Time = first_time + k / 120 (4 decimals, as in the corpus) with pitch = 10 * Time degrees
// (a pure rotation about x: slerp between rows is exactly linear in the angle), and one
// utterance of the F actor in [0.5, 1.5).
void write_iemocap(const fs::path& root, double seconds, double first_time) {
  const fs::path d = root / "Session1" / "dialog";
  for (const char* s : {"wav", "MOCAP_head", "transcriptions"}) fs::create_directories(d / s);
  motion::audio::Audio a;
  a.sample_rate = 16000;
  a.samples = torch::zeros({1, std::llround(seconds * 16000)});
  a.samples.normal_(0, 0.01);
  motion::audio::write_audio((d / "wav" / "Ses01F_impro01.wav").string(), a);
  std::ofstream m(d / "MOCAP_head" / "Ses01F_impro01.txt");
  m << "Frame# Time pitch roll yaw tra_x tra_y tra_z\n";
  char line[160];
  for (int64_t k = 0; first_time + k / 120.0 < seconds - 1e-9; ++k) {
    const double t = first_time + k / 120.0;
    std::snprintf(line, sizeof line, "%lld %.4f %.4f 0 0 0 0 0\n",
                  static_cast<long long>(std::llround(t * 120)), t, 10.0 * t);
    m << line;
  }
  std::ofstream(d / "transcriptions" / "Ses01F_impro01.txt")
      << "Ses01F_impro01_F000 [000.5000-001.5000]: Hello there.\n"
      << "Ses01F_impro01_M000 [001.6000-002.4000]: Yes.\n";
}

}  // namespace

TEST_CASE("IEMOCAP: motion is aligned to the audio by the MOCAP_head Time column", "[corpus]") {
  const double kDegToRad = M_PI / 180.0;
  LoadConfig cfg;
  cfg.compute_features = false;
  SECTION("Time = Frame# / 120 (first row at 1/120 s)") {
    auto root = fresh("iemocap_time");
    write_iemocap(root, 3.0, 1.0 / 120);
    Corpus c = load_corpus(Layout::kIemocap, root.string(), cfg);
    const Recording& r = c.recordings[0];
    REQUIRE(r.frames() == 300);
    CHECK(r.subject == "Ses01F");
    // Frame t at t / 100 s has pitch 10 t / 100 degrees; frame 0 (8.3 ms before the first row)
    // holds the first row. Taking row 0 to be at time 0 would add 10 / 120 degrees everywhere.
    for (int64_t t = 1; t < 300; ++t)
      CHECK(r.motion[t][0].item<double>() == Approx(10.0 * t / 100.0 * kDegToRad).margin(2e-6));
    CHECK(r.motion[0][0].item<double>() == Approx(10.0 / 120.0 * kDegToRad).margin(2e-6));
    CHECK(r.valid.all().item<bool>());
    CHECK(c.gaps.before_start_frames == 0);
    CHECK(r.speaking.sum().item<int64_t>() == 100);  // the F actor's [0.5, 1.5)
  }
  SECTION("motion starting 0.5 s after the audio: the frames before it are masked") {
    auto root = fresh("iemocap_late");
    write_iemocap(root, 3.0, 0.5);
    Corpus c = load_corpus(Layout::kIemocap, root.string(), cfg);
    const Recording& r = c.recordings[0];
    REQUIRE(r.frames() == 300);
    CHECK(c.gaps.before_start_frames == 50);  // t / 100 < 0.5 - 1/120: t = 0..49
    CHECK(r.valid.slice(0, 0, 50).any().item<bool>() == false);
    CHECK(r.valid.slice(0, 50).all().item<bool>());
    CHECK(r.motion.slice(0, 0, 50).abs().max().item<float>() == 0.0f);
    for (int64_t t = 50; t < 300; t += 7)
      CHECK(r.motion[t][0].item<double>() == Approx(10.0 * t / 100.0 * kDegToRad).margin(2e-6));
  }
}
