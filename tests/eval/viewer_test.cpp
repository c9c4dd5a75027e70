// The browser viewer's page: what it embeds (motion, skeleton, audio, scripts) and the errors of
// its inputs. The page in a browser: tests/cli/viewer_test.sh.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <unistd.h>

#include "common/scratch_dir.h"
#include "libmotion/audio/io.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/report.h"
#include "libmotion/eval/viewer.h"
#include "libmotion/motion/readers.h"

using namespace motion::eval;
namespace fs = std::filesystem;

namespace {

fs::path scratch(const std::string& name) {
  auto p = ::motion::testing::scratch_path("viewer_test") / name;
  fs::create_directories(p.parent_path());
  fs::remove_all(p);
  return p;
}

void write_text(const fs::path& p, const std::string& text) { std::ofstream(p) << text; }

const char* kBvh = R"(HIERARCHY
ROOT Hips
{
	OFFSET 0 90 0
	CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
	JOINT Spine
	{
		OFFSET 0 10 0
		CHANNELS 3 Zrotation Xrotation Yrotation
		End Site
		{
			OFFSET 0 20 0
		}
	}
}
MOTION
Frames: 3
Frame Time: 0.05
1 90 2 10 20 30 0 0 0
1.5 91 2 11 21 31 5 6 7
2 92 2 12 22 32 -5 -6 -7
)";

motion::motion::Clip head_clip(int64_t T, double fps) {
  motion::motion::Clip c;
  c.data = torch::linspace(-0.5, 0.5, T * 3, torch::kFloat64).reshape({T, 3});
  c.fps = fps;
  c.channels = {"rx", "ry", "rz"};
  c.representation = motion::motion::Representation::kRotvec;
  return c;
}

// The JSON between <script id="motion-data" ...> and </script>.
nlohmann::json page_data(const std::string& html) {
  const std::string open = "<script id=\"motion-data\" type=\"application/json\">";
  const auto a = html.find(open);
  REQUIRE(a != std::string::npos);
  const auto b = html.find("</script>", a);
  return nlohmann::json::parse(html.substr(a + open.size(), b - a - open.size()));
}

std::string base64_decode(const std::string& s) {
  auto value = [](char c) -> int {
    if (c >= 'A' && c <= 'Z') return c - 'A';
    if (c >= 'a' && c <= 'z') return c - 'a' + 26;
    if (c >= '0' && c <= '9') return c - '0' + 52;
    return c == '+' ? 62 : 63;
  };
  std::string out;
  for (size_t i = 0; i + 3 < s.size(); i += 4) {
    const int v = (value(s[i]) << 18) | (value(s[i + 1]) << 12) | ((s[i + 2] == '=' ? 0 : value(s[i + 2])) << 6) |
                  (s[i + 3] == '=' ? 0 : value(s[i + 3]));
    out += char((v >> 16) & 255);
    if (s[i + 2] != '=') out += char((v >> 8) & 255);
    if (s[i + 3] != '=') out += char(v & 255);
  }
  return out;
}

}  // namespace

TEST_CASE("load_viewer_track reads head CSV, NPY and BVH, and names bad inputs", "[viewer]") {
  const auto dir = scratch("tracks");
  fs::create_directories(dir);
  motion::motion::write_uoe_head((dir / "head.csv").string(), head_clip(7, 25));
  auto head = load_viewer_track((dir / "head.csv").string(), "ref");
  CHECK(head.kind == ViewerTrack::Kind::kHead);
  CHECK(head.fps() == 25);
  CHECK(head.frames() == 7);
  CHECK(torch::allclose(head.head.data, head_clip(7, 25).data, 0, 1e-11));

  motion::core::write_npy((dir / "head.npy").string(), head_clip(5, 1).data);
  CHECK(load_viewer_track((dir / "head.npy").string(), "p", 20).fps() == 20);
  CHECK_THROWS_WITH(load_viewer_track((dir / "head.npy").string(), "p"), Catch::Contains("carries no frame rate"));
  motion::core::write_npy((dir / "wide.npy").string(), torch::zeros({5, 4}, torch::kFloat64));
  CHECK_THROWS_WITH(load_viewer_track((dir / "wide.npy").string(), "p", 20),
                    Catch::Contains("wide.npy") && Catch::Contains("unknown layout") && Catch::Contains("[5, 4]"));
  // The CSV's time column and a given fps must agree.
  CHECK_THROWS_WITH(load_viewer_track((dir / "head.csv").string(), "p", 20), Catch::Contains("25") &&
                    Catch::Contains("not the 20"));

  write_text(dir / "layout.csv", "time,a,b,c\n0,1,2,3\n0.04,1,2,3\n");
  CHECK_THROWS_AS(load_viewer_track((dir / "layout.csv").string(), "p"), motion::ParseError);
  CHECK_THROWS_WITH(load_viewer_track((dir / "layout.csv").string(), "p"),
                    Catch::Contains("layout.csv:1:") && Catch::Contains("unknown column layout"));
  CHECK_THROWS_WITH(load_viewer_track((dir / "missing.csv").string(), "p"), Catch::Contains("missing.csv"));
  CHECK_THROWS_AS(load_viewer_track((dir / "head.txt").string(), "p"), motion::Error);
  write_text(dir / "head.txt", "x");
  CHECK_THROWS_WITH(load_viewer_track((dir / "head.txt").string(), "p"), Catch::Contains("unknown motion file type"));

  write_text(dir / "body.bvh", kBvh);
  auto body = load_viewer_track((dir / "body.bvh").string(), "b");
  CHECK(body.kind == ViewerTrack::Kind::kBody);
  CHECK(body.frames() == 3);
  CHECK(std::abs(body.fps() - 20) < 1e-9);
  write_text(dir / "cut.bvh", std::string(kBvh).substr(0, std::string(kBvh).size() - 20));
  CHECK_THROWS_AS(load_viewer_track((dir / "cut.bvh").string(), "b"), motion::ParseError);
  fs::remove_all(dir);
}

TEST_CASE("the page embeds the motion, the skeleton and the scripts", "[viewer]") {
  const auto dir = scratch("page");
  fs::create_directories(dir);
  write_text(dir / "body.bvh", kBvh);
  ViewerPage page;
  page.title = "a </script> title & more";
  page.tracks.push_back(load_viewer_track((dir / "body.bvh").string(), "reference"));
  page.tracks.push_back(load_viewer_track((dir / "body.bvh").string(), "</script><b>"));
  page.speaking = {{0.0, 0.05, 0}, {0.05, 0.1, 1}};
  const std::string html = viewer_html(page);
  // One closing tag per script element: the title and names cannot end one early.
  size_t scripts = 0;
  for (size_t pos = 0; (pos = html.find("</script>", pos)) != std::string::npos; ++pos) ++scripts;
  CHECK(scripts == 5);
  CHECK(html.find("<title>a &lt;/script&gt; title &amp; more</title>") != std::string::npos);
  // three.js r111 and OrbitControls inlined: no network.
  CHECK(html.find("REVISION=\"111\"") != std::string::npos);
  CHECK(html.find("THREE.OrbitControls") != std::string::npos);
  CHECK(html.find("src=\"http") == std::string::npos);
  CHECK(html.find("<link") == std::string::npos);
  CHECK(html.find("src=\"data:") == std::string::npos);  // no audio given

  const auto d = page_data(html);
  CHECK(d["fps"].get<double>() == Approx(20));
  CHECK(d["tracks"][1]["name"] == "</script><b>");
  const auto& t = d["tracks"][0];
  CHECK(t["kind"] == "body");
  REQUIRE(t["joints"].size() == 2);
  CHECK(t["joints"][0]["name"] == "Hips");
  CHECK(t["joints"][0]["parent"] == -1);
  CHECK(t["joints"][0]["offset"] == nlohmann::json({0.0, 90.0, 0.0}));
  CHECK(t["joints"][0]["channels"] ==
        nlohmann::json({"Xposition", "Yposition", "Zposition", "Zrotation", "Xrotation", "Yrotation"}));
  CHECK(t["joints"][0]["end"].is_null());
  CHECK(t["joints"][1]["parent"] == 0);
  CHECK(t["joints"][1]["end"] == nlohmann::json({0.0, 20.0, 0.0}));
  // Frames as in the file (the values of kBvh's last line).
  CHECK(t["frames"][2] == nlohmann::json({2.0, 92.0, 2.0, 12.0, 22.0, 32.0, -5.0, -6.0, -7.0}));
  CHECK(d["speaking"] == nlohmann::json({{0.0, 0.05, 0}, {0.05, 0.1, 1}}));
  CHECK(d["genea_joints"].size() == 15);

  // Head values with 7 significant digits, NaN (lost tracking) as null.
  ViewerPage hp;
  auto c = head_clip(4, 20);
  c.data[1][2] = std::nan("");
  c.data[2][0] = 1.234567891;
  hp.tracks.push_back({"h", ViewerTrack::Kind::kHead, c, {}});
  const auto hd = nlohmann::json::parse(viewer_data_json(hp));
  CHECK(hd["tracks"][0]["frames"][1][2].is_null());
  CHECK(hd["tracks"][0]["frames"][2][0].get<double>() == 1.234568);
  CHECK(hd["layout"] == "side");
  fs::remove_all(dir);
}

TEST_CASE("the page embeds the audio as 16-bit WAV that decodes to the input", "[viewer]") {
  const auto dir = scratch("audio");
  fs::create_directories(dir);
  motion::audio::Audio a;
  const int64_t n = 1601;
  auto t = torch::arange(n, torch::kFloat32) / 8000;
  a.samples = torch::stack({0.5 * torch::sin(2 * M_PI * 440 * t), 0.25 * torch::cos(2 * M_PI * 100 * t)});
  a.sample_rate = 8000;
  motion::audio::write_audio((dir / "in.wav").string(), a, {motion::audio::SampleFormat::kFloat32});
  ViewerPage page;
  page.tracks.push_back({"h", ViewerTrack::Kind::kHead, head_clip(3, 20), {}});
  page.audio = (dir / "in.wav").string();
  page.audio_channel = 1;
  const std::string html = viewer_html(page);
  const std::string key = "src=\"data:audio/wav;base64,";
  const auto a0 = html.find(key);
  REQUIRE(a0 != std::string::npos);
  const auto a1 = html.find('"', a0 + key.size());
  const std::string wav = base64_decode(html.substr(a0 + key.size(), a1 - a0 - key.size()));
  {
    std::ofstream f(dir / "out.wav", std::ios::binary);
    f << wav;
  }
  // libsndfile reads what the page embeds: channel 1, same rate, within half a 16-bit step.
  const auto back = motion::audio::read_audio((dir / "out.wav").string());
  CHECK(back.sample_rate == 8000);
  REQUIRE(back.channels() == 1);
  REQUIRE(back.frames() == n);
  CHECK((back.samples[0] - a.samples[1]).abs().max().item<float>() < 0.51f / 32768);

  // A part of the audio: samples [400, 800) of channel 1.
  page.audio_begin = 0.05;
  page.audio_end = 0.1;
  {
    const std::string h = viewer_html(page);
    const auto b0 = h.find(key);
    std::ofstream f(dir / "part.wav", std::ios::binary);
    f << base64_decode(h.substr(b0 + key.size(), h.find('"', b0 + key.size()) - b0 - key.size()));
  }
  const auto part = motion::audio::read_audio((dir / "part.wav").string());
  REQUIRE(part.frames() == 400);
  CHECK((part.samples[0] - a.samples[1].slice(0, 400, 800)).abs().max().item<float>() < 0.51f / 32768);
  page.audio_begin = 0.3;
  CHECK_THROWS_WITH(viewer_html(page), Catch::Contains("is empty or outside the audio"));
  page.audio_begin = page.audio_end = 0;

  page.audio_channel = 2;
  CHECK_THROWS_WITH(viewer_html(page), Catch::Contains("no channel 2"));
  fs::remove_all(dir);
}

TEST_CASE("write_viewer refuses bad pages and writes nothing", "[viewer]") {
  const auto dir = scratch("errors");
  fs::create_directories(dir);
  const auto out = (dir / "v.html").string();
  ViewerPage page;
  CHECK_THROWS_WITH(write_viewer(out, page), Catch::Contains("no motion"));
  page.tracks.push_back({"ref", ViewerTrack::Kind::kHead, head_clip(3, 20), {}});
  page.tracks.push_back({"pred", ViewerTrack::Kind::kHead, head_clip(3, 25), {}});
  CHECK_THROWS_AS(write_viewer(out, page), motion::UsageError);
  CHECK_THROWS_WITH(write_viewer(out, page), Catch::Contains("mismatched frame rates") && Catch::Contains("'ref'") &&
                                                 Catch::Contains("'pred'"));
  page.tracks[1].head.fps = 20;
  write_text(dir / "body.bvh", kBvh);
  page.tracks.push_back(load_viewer_track((dir / "body.bvh").string(), "body"));
  CHECK_THROWS_WITH(write_viewer(out, page), Catch::Contains("separate pages"));
  page.tracks.pop_back();
  page.audio = (dir / "missing.wav").string();
  CHECK_THROWS_WITH(write_viewer(out, page), Catch::Contains("missing.wav"));
  write_text(dir / "noise.wav", "RIFF not really");
  page.audio = (dir / "noise.wav").string();
  CHECK_THROWS_AS(write_viewer(out, page), motion::IoError);
  page.audio.clear();
  page.speaking = {{2.0, 1.0, 0}};
  CHECK_THROWS_WITH(write_viewer(out, page), Catch::Contains("ends before it starts"));
  page.speaking.clear();
  CHECK(!fs::exists(out));
  CHECK_THROWS_AS(write_viewer((dir / "no" / "v.html").string(), page), motion::IoError);
  write_viewer(out, page);
  CHECK(fs::file_size(out) > 800000);  // three.js alone is 850 kB
  CHECK(std::distance(fs::directory_iterator(dir), fs::directory_iterator()) == 3);  // no temporary left
  fs::remove_all(dir);
}

TEST_CASE("mask_turns makes one turn per run of speaking frames", "[viewer]") {
  auto m = torch::tensor({0, 1, 1, 0, 0, 1, 0, 1, 1, 1}, torch::kInt64).to(torch::kBool);
  const auto turns = mask_turns(m, 10, 1);
  REQUIRE(turns.size() == 3);
  CHECK(turns[0].start == Approx(0.1));
  CHECK(turns[0].end == Approx(0.3));
  CHECK(turns[1].start == Approx(0.5));
  CHECK(turns[1].end == Approx(0.6));
  CHECK(turns[2].start == Approx(0.7));
  CHECK(turns[2].end == Approx(1.0));
  CHECK(turns[2].speaker == 1);
  // Each frame's time lies in a turn exactly when the mask is set (the rule of intervals_to_mask).
  CHECK(torch::equal(motion::data::intervals_to_mask(turns, 10, 10, 1), m));
  CHECK(mask_turns(torch::zeros({4}, torch::kBool), 10).empty());
}

TEST_CASE("a report links its viewer pages", "[viewer][report]") {
  const auto dir = scratch("report");
  Report r("Viewer links");
  ViewerPage page;
  page.tracks.push_back({"reference", ViewerTrack::Kind::kHead, head_clip(3, 20), {}});
  page.tracks.push_back({"M_CCCAE", ViewerTrack::Kind::kHead, head_clip(3, 20), {}});
  r.add_viewer("rec1.M_CCCAE", page, "rec1: reference vs M_CCCAE");
  CHECK_THROWS_WITH(r.add_viewer("rec1.M_CCCAE", page, "again"), Catch::Contains("duplicate viewer"));
  page.tracks[1].head.fps = 25;
  CHECK_THROWS_WITH(r.add_viewer("rec2", page, "bad"), Catch::Contains("mismatched frame rates"));
  r.write(dir.string());
  CHECK(fs::file_size(dir / "viewers" / "rec1.M_CCCAE.html") > 800000);
  CHECK(!fs::exists(dir / "viewers" / "rec2.html"));
  const std::string md = motion::core::read_file((dir / "results.md").string());
  CHECK(md.find("- [rec1: reference vs M_CCCAE](viewers/rec1.M_CCCAE.html)") != std::string::npos);
  CHECK(safe_name("S1 take/2.a-b") == "S1_take_2.a-b");
  fs::remove_all(dir);
}
