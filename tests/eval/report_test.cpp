// Report writing, thesis table layouts, SVG writer, speaking masks, evaluate() and chance level.
#include <catch2/catch.hpp>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <fstream>
#include <sstream>

#include "common/scratch_dir.h"
#include "common/cca_reference.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/eval/chance.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/report.h"

using namespace motion::eval;
namespace fs = std::filesystem;

namespace {
fs::path scratch(const std::string& name) {
  auto p = ::motion::testing::scratch_path("eval_test_" + name);
  fs::remove_all(p);
  return p;
}
torch::Tensor smooth_motion(int64_t T, int64_t D, uint64_t seed) {
  torch::manual_seed(seed);
  auto x = torch::randn({T, D}, torch::kFloat64);
  // Moving average of 25 frames → smooth, head-motion-like curves.
  auto k = torch::ones({D, 1, 25}, torch::kFloat64) / 25;
  return torch::conv1d(x.t().unsqueeze(0), k, {}, 1, 12, 1, D).squeeze(0).t().contiguous();
}
}  // namespace

TEST_CASE("Report writes results.json, results.md and figures", "[report]") {
  auto dir = scratch("report");
  Report r("Test run");
  r.results()["nmse"] = 0.5;
  r.add_text("Some text.");
  r.add_table("twv", thesis_table_3_5({{"A", "M_MFCC", 0.677, 0.005, 0.269}, {"A", "M_CCCAE", 0.5, 0.01, 0.401}}));
  r.add_figure("bars", bar_figure("NMSE per subject", "NMSE", {"A", "B"}, {{"M_MFCC", {1.4, 1.2}}, {"M_AE", {1.0, 0.9}}}),
               "Per-subject NMSE");
  r.write(dir.string());
  auto j = nlohmann::json::parse(motion::core::read_file((dir / "results.json").string()));
  CHECK(j["nmse"] == 0.5);
  CHECK(j["tables"]["twv"]["header"] == nlohmann::json({"Subject", "System", "P_miss", "P_FA", "TWV"}));
  CHECK(j["tables"]["twv"]["rows"][0][4] == "0.269");
  auto md = motion::core::read_file((dir / "results.md").string());
  CHECK(md.find("# Test run") == 0);
  CHECK(md.find("| Subject | System | P_miss | P_FA | TWV |") != std::string::npos);
  CHECK(md.find("| A | M_MFCC | 0.677 | 0.005 | 0.269 |") != std::string::npos);
  CHECK(md.find("](figures/bars.svg)") != std::string::npos);
  auto svg = motion::core::read_file((dir / "figures" / "bars.svg").string());
  CHECK(svg.find("<svg") != std::string::npos);
  CHECK(svg.find("</svg>") != std::string::npos);
  // Four bars: 2 categories × 2 series (plus the frame and legend rects).
  size_t bars = 0;
  for (size_t p = svg.find("<rect"); p != std::string::npos; p = svg.find("<rect", p + 1)) ++bars;
  CHECK(bars >= 4);
  // No temporary files are left behind.
  for (const auto& e : fs::recursive_directory_iterator(dir))
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
  CHECK_THROWS_AS(r.add_table("twv", MarkdownTable{}), motion::UsageError);
  CHECK_THROWS_AS(r.add_table("bad name", MarkdownTable{}), motion::UsageError);
  fs::remove_all(dir);
}

TEST_CASE("Report into an unusable directory is an IoError", "[report]") {
  auto f = scratch("file");
  { std::ofstream(f.string()) << "x"; }
  Report r("x");
  CHECK_THROWS_AS(r.write(f.string()), motion::IoError);
  fs::remove_all(f);
}

TEST_CASE("Thesis table layouts", "[report]") {
  auto t31 = thesis_table_3_1({{30, {0.2, std::nullopt, 0.221}, {0.3, 0.25, 0.248}}});
  CHECK(t31.header.size() == 7);
  CHECK(t31.rows[0] == std::vector<std::string>{"30", "0.200", "–", "0.221", "0.300", "0.250", "0.248"});
  auto t52 = thesis_table_5_2({{"MFCC", {{1, 0.48}, {7, 0.57}}}});
  CHECK(t52.header == std::vector<std::string>{"Feature", "width 1", "width 3", "width 5", "width 7"});
  CHECK(t52.rows[0] == std::vector<std::string>{"MFCC", "0.480", "–", "–", "0.570"});
  // Chance columns appear only when given.
  auto c31 = thesis_table_3_1({{30, {0.2, std::nullopt, 0.221}, {0.3, 0.25, 0.248}, {0.01, std::nullopt, 0.02}}});
  REQUIRE(c31.header.size() == 10);
  CHECK(c31.header[7] == "CCA chance train");
  CHECK(c31.rows[0][7] == "0.010");
  CHECK(c31.rows[0][8] == "–");
  auto c52 = thesis_table_5_2({{"MFCC", {{1, 0.48}, {7, 0.57}}, {{7, 0.35}}}}, {1, 7});
  CHECK(c52.header == std::vector<std::string>{"Feature", "width 1", "chance 1", "width 7", "chance 7"});
  CHECK(c52.rows[0] == std::vector<std::string>{"MFCC", "0.480", "–", "0.570", "0.350"});
  CHECK(thesis_table_3_3({{"M_MFCC", {1.42, {}, 1.42}, {0.41, {}, 0.41}}}).header.size() == 5);
  CHECK(thesis_table_5_3({{"M_MFCC", {0.1, 0.2, {}}, {0.5, 0.6, {}}}}).rows[0][2] == "0.200");
  CHECK(thesis_table_3_2({{"MFCC", 6.0}}).rows[0][1] == "6.000");
  CHECK(thesis_table_3_4({{"A", 0.12}}).header[1] == "Local CCA (unsynchronised)");
}

TEST_CASE("SVG writer: escaping, ticks", "[report]") {
  CHECK(svg_escape("a<b & \"c\">") == "a&lt;b &amp; &quot;c&quot;&gt;");
  auto t = nice_ticks(0, 1, 5);
  REQUIRE(t.size() == 6);
  CHECK(t[1] == Approx(0.2));
  auto u = nice_ticks(-3, 17, 4);
  CHECK(u.front() == Approx(0));
  CHECK(u[1] == Approx(5));
  CHECK_THROWS_AS(Plot("x", "", "").line({1, 2}, {1}, "red"), motion::ShapeError);
}

TEST_CASE("Speaking masks from turns and from per-frame columns", "[eval]") {
  auto dir = scratch("mask");
  fs::create_directories(dir);
  const auto turns = (dir / "turns.csv").string();
  { std::ofstream(turns) << "start,end,speaker\n0.0,0.05,0\n0.05,0.10,1\n0.12,0.135,0\n"; }
  auto m = read_speaking_mask(turns, 20, 100);
  // Frames 0..4 (t < 0.05) and 12, 13 (0.12 ≤ t < 0.135).
  std::vector<int64_t> expected{0, 1, 2, 3, 4, 12, 13};
  auto idx = m.nonzero().reshape({-1});
  REQUIRE(idx.size(0) == 7);
  for (int64_t i = 0; i < 7; ++i) CHECK(idx[i].item<int64_t>() == expected[i]);
  CHECK(mask_spans(m) == std::vector<std::pair<int64_t, int64_t>>{{0, 5}, {12, 14}});
  const auto col = (dir / "mask.csv").string();
  { std::ofstream(col) << "speaking\n1\n0\n1\n"; }
  CHECK(read_speaking_mask(col, 3, 100).sum().item<int64_t>() == 2);
  CHECK_THROWS_AS(read_speaking_mask(col, 4, 100), motion::ParseError);
  { std::ofstream(col) << "speaking\n1\n2\n1\n"; }
  CHECK_THROWS_WITH(read_speaking_mask(col, 3, 100), Catch::Contains("mask.csv:3"));
  fs::remove_all(dir);
}

TEST_CASE("evaluate: rotation angle peaks, pooled column peaks, JSON", "[eval]") {
  auto ref = smooth_motion(1500, 3, 1);
  auto pred = 0.5 * ref + 0.2 * smooth_motion(1500, 3, 2);
  EvalOptions o;
  auto e = evaluate(ref, pred, {"rx", "ry", "rz"}, {}, o);
  CHECK(e.peak_signal_is_angle);
  CHECK(e.ref_peak_signal.size(1) == 1);
  CHECK(torch::allclose(e.ref_peak_signal.squeeze(1), ref.norm(2, 1)));
  CHECK(e.twv.n_true == static_cast<int64_t>(find_peaks(ref.norm(2, 1)).size()));
  auto j = e.to_json();
  CHECK(j["twv"]["n_true"] == e.twv.n_true);
  // NMSE and local CCA against values computed here: the closed form mean_d(MSE_d / var_d)
  // (population variance of the reference) and the QR route of tests/common/cca_reference.h.
  const auto r64 = ref.to(torch::kFloat64), p64 = pred.to(torch::kFloat64);
  const double nmse_ref =
      ((p64 - r64).pow(2).mean(0) / (r64 - r64.mean(0, true)).pow(2).mean(0)).mean().item<double>();
  CHECK(j["nmse"].get<double>() == Approx(nmse_ref).epsilon(1e-9));
  CHECK(j["local_cca"].get<double>() == Approx(motion::test::qr_local_cca(ref, pred)).epsilon(1e-6));
  // Six columns (two joints of positions): peaks per column, counts pooled.
  auto ref6 = smooth_motion(800, 6, 3), pred6 = smooth_motion(800, 6, 4);
  o.positions = true;
  auto e6 = evaluate(ref6, pred6, {}, {}, o);
  CHECK_FALSE(e6.peak_signal_is_angle);
  int64_t n_true = 0, n_correct = 0, n_spurious = 0;
  double n_nt = 0;
  for (int64_t c = 0; c < 6; ++c) {
    auto t = twv(find_peaks(ref6.select(1, c)), find_peaks(pred6.select(1, c)), 800);
    n_true += t.n_true, n_correct += t.n_correct, n_spurious += t.n_spurious, n_nt += t.n_nt;
  }
  CHECK(e6.twv.n_true == n_true);
  CHECK(e6.twv.n_correct == n_correct);
  CHECK(e6.twv.p_fa == Approx(n_spurious / n_nt));
  REQUIRE(e6.position_error);
  CHECK(e6.position_error->per_joint.size() == 2);
  CHECK(e6.kinematics.ref.velocity.per_joint.size() == 2);
  // Short streams: no local CCA window, reported as null with a reason.
  auto s = evaluate(ref.slice(0, 0, 200), pred.slice(0, 0, 200), {}, {}, EvalOptions{});
  CHECK_FALSE(s.local_cca);
  CHECK(s.to_json()["local_cca"].is_null());
  CHECK_THROWS_AS(evaluate(ref, pred.slice(0, 0, 100)), motion::ShapeError);
}

TEST_CASE("Chance level: unsynchronised motion correlates far less than synchronised", "[eval]") {
  auto ref = smooth_motion(6000, 3, 5);
  auto other = smooth_motion(6000, 3, 6);
  auto sync = local_cca(ref, ref + 0.05 * other).score;
  auto chance = chance_level(ref, {other});
  auto shuffled = shuffled_chance_level(ref);
  CHECK(sync > 0.95);
  CHECK(chance.mean < 0.35);
  CHECK(shuffled.scores.size() == 5);
  CHECK(shuffled.mean < 0.35);
  // permute_blocks moves whole blocks.
  auto x = torch::arange(6, torch::kFloat64).unsqueeze(1);
  auto p = permute_blocks(x, 2, {2, 0, 1});
  CHECK(torch::equal(p.squeeze(1), torch::tensor({4.0, 5.0, 0.0, 1.0, 2.0, 3.0}, torch::kFloat64)));
  CHECK_THROWS_AS(shuffled_chance_level(ref.slice(0, 0, 500)), motion::ShapeError);
}
