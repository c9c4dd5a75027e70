// IEMOCAP MOCAP_head and UoE-style marker / rotation-vector files.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/scratch_dir.h"
#include "libmotion/core/error.h"
#include "libmotion/motion/kabsch.h"
#include "libmotion/motion/readers.h"
#include "libmotion/motion/rotations.h"

using namespace motion::motion;
using torch::indexing::Slice;
namespace fs = std::filesystem;

namespace {

double max_abs(const torch::Tensor& x) { return x.abs().max().item<double>(); }

std::string write_text(const std::string& name, const std::string& text) {
  auto dir = ::motion::testing::scratch_path("readers_test");
  fs::create_directories(dir);
  auto p = (dir / name).string();
  std::ofstream(p) << text;
  return p;
}

std::string error_of(const std::function<void()>& f) {
  try {
    f();
  } catch (const motion::Error& e) {
    return e.what();
  }
  return "";
}

}  // namespace

TEST_CASE("IEMOCAP MOCAP_head: columns by name, degrees converted", "[readers]") {
  // Columns in another order than the corpus, plus an extra one; 4-decimal times at 120 fps.
  std::string text = "Frame# Time yaw pitch roll tra_x tra_y tra_z extra\n";
  const int64_t T = 12;
  for (int64_t i = 0; i < T; ++i) {
    char buf[256];
    double yaw = i == 3 ? 90.0 : 0.0, pitch = i == 4 ? 30.0 : 0.0, roll = i == 5 ? -45.0 : 0.0;
    std::snprintf(buf, sizeof buf, "%ld %.4f %g %g %g %g %g %g 7\n", static_cast<long>(i + 1), (i + 1) / 120.0, yaw,
                  pitch, roll, 1.5 * i, -2.0, 3.25);
    text += buf;
  }
  text.replace(text.rfind("0 0 0"), 5, "NaN NaN NaN");  // lost tracking in the last frame
  auto path = write_text("Ses01F_impro01.txt", text);
  auto h = read_iemocap_head(path);
  CHECK(h.angles.fps == 120);
  CHECK(h.angles.frames() == T);
  CHECK(h.angles.channels == std::vector<std::string>{"pitch", "roll", "yaw"});
  CHECK(h.angles.data[3][2].item<double>() == 90.0);
  CHECK(h.angles.data[4][0].item<double>() == 30.0);
  // Default sequence "xzy": pitch about x, roll about z, yaw about y.
  CHECK(max_abs(h.rotation.data[3] - torch::tensor({0.0, M_PI / 2, 0.0}, torch::kFloat64)) < 1e-12);
  CHECK(max_abs(h.rotation.data[4] - torch::tensor({M_PI / 6, 0.0, 0.0}, torch::kFloat64)) < 1e-12);
  CHECK(max_abs(h.rotation.data[5] - torch::tensor({0.0, 0.0, -M_PI / 4}, torch::kFloat64)) < 1e-12);
  CHECK(h.rotation.data[T - 1].isnan().all().item<bool>());
  CHECK(h.translation.data[2][0].item<double>() == 3.0);
  CHECK(h.translation.channels[2] == "tra_z");
  CHECK(h.time[0].item<double>() == Approx(0.0083));
  // Combined rotation against scipy: Rotation.from_euler('xzy', [10, 20, 30], degrees=True).as_rotvec()
  // = [0.26026043, 0.5473806, 0.29531805] (printed by /usr/bin/python3, scipy 1.10).
  auto r = matrix_to_rotvec(euler_to_matrix(torch::tensor({10.0, 20.0, 30.0}, torch::kFloat64), "xzy", true));
  CHECK(max_abs(r - torch::tensor({0.26026043, 0.5473806, 0.29531805}, torch::kFloat64)) < 1e-7);
  // Written back in the corpus layout and read again.
  auto out = write_text("written.txt", "");
  write_iemocap_head(out, h.angles, h.translation);
  auto h2 = read_iemocap_head(out);
  CHECK(h2.angles.fps == 120);
  CHECK(torch::allclose(h2.angles.data, h.angles.data, 1e-9, 1e-9, /*equal_nan=*/true));
  CHECK(torch::allclose(h2.translation.data, h.translation.data));
}

TEST_CASE("IEMOCAP MOCAP_head errors", "[readers]") {
  auto missing = write_text("m.txt", "Frame# Time pitch roll tra_x tra_y tra_z\n1 0.0083 0 0 0 0 0\n");
  CHECK_THAT(error_of([&] { read_iemocap_head(missing); }), Catch::Contains("m.txt:1:") && Catch::Contains("yaw"));
  auto ragged = write_text("r.txt", "Frame# Time pitch roll yaw tra_x tra_y tra_z\n1 0.0083 0 0 0 0 0 0\n2 0.0167 0 0 0 0 0\n");
  CHECK_THAT(error_of([&] { read_iemocap_head(ragged); }), Catch::Contains("r.txt:3:"));
  auto word = write_text("w.txt", "Frame# Time pitch roll yaw tra_x tra_y tra_z\n1 0.0083 0 abc 0 0 0 0\n");
  CHECK_THAT(error_of([&] { read_iemocap_head(word); }), Catch::Contains("w.txt:2:") && Catch::Contains("roll"));
  // A dropped frame (time jumps two steps) on line 4.
  auto gap = write_text("g.txt",
                        "Frame# Time pitch roll yaw tra_x tra_y tra_z\n1 0.0083 0 0 0 0 0 0\n2 0.0167 0 0 0 0 0 0\n"
                        "4 0.0333 0 0 0 0 0 0\n5 0.0417 0 0 0 0 0 0\n6 0.0500 0 0 0 0 0 0\n7 0.0583 0 0 0 0 0 0\n"
                        "8 0.0667 0 0 0 0 0 0\n9 0.0750 0 0 0 0 0 0\n10 0.0833 0 0 0 0 0 0\n");
  CHECK_THAT(error_of([&] { read_iemocap_head(gap); }), Catch::Contains("g.txt:4:"));
  CHECK_THAT(error_of([&] { read_iemocap_head(write_text("e.txt", "\n\n")); }), Catch::Contains("empty"));
  // A units line after the header is skipped; a second one is an error on its line.
  const std::string hdr = "Frame# Time pitch roll yaw tra_x tra_y tra_z\n#    s    deg deg deg mm mm mm\n";
  std::string rows;
  for (int i = 1; i <= 5; ++i) rows += std::to_string(i) + " " + std::to_string(i / 120.0) + " 1 2 3 4 5 6\n";
  auto units = read_iemocap_head(write_text("u.txt", hdr + rows));
  CHECK(units.angles.frames() == 5);
  CHECK(units.angles.data[4][2].item<double>() == 3);
  CHECK_THAT(error_of([&] { read_iemocap_head(write_text("u2.txt", hdr + "x y z\n" + rows)); }),
             Catch::Contains("u2.txt:3:"));
}

TEST_CASE("UoE-style marker and head CSV files", "[readers]") {
  std::string text = "time,fh_x,fh_y,fh_z,lt_x,lt_y,lt_z,rt_x,rt_y,rt_z\n";
  for (int i = 0; i < 5; ++i) {
    char buf[256];
    std::snprintf(buf, sizeof buf, "%.2f,%d,1,2,%s,4,5,6,7,8\n", i / 100.0, i, i == 2 ? "NaN" : "3");
    text += buf;
  }
  auto path = write_text("s1_rec1_markers.csv", text);
  auto m = read_uoe_markers(path);
  CHECK(m.fps == 100);
  CHECK(m.representation == Representation::kPosition);
  CHECK(m.frames() == 5);
  CHECK(m.dims() == 9);
  CHECK(marker_names(m) == std::vector<std::string>{"fh", "lt", "rt"});
  CHECK(std::isnan(m.data[2][3].item<double>()));
  CHECK(m.data[4][0].item<double>() == 4);
  CHECK(marker_tensor(m).sizes() == torch::IntArrayRef({5, 3, 3}));
  auto out = write_text("w_markers.csv", "");
  write_uoe_markers(out, m);
  auto m2 = read_uoe_markers(out);
  CHECK(m2.channels == m.channels);
  CHECK(torch::allclose(m2.data, m.data, 1e-12, 1e-12, true));

  // Head rotation vectors.
  Clip head;
  torch::manual_seed(2);
  head.data = torch::randn({250, 3}, torch::kFloat64) * 0.2;
  head.fps = 100;
  head.channels = {"rx", "ry", "rz"};
  head.representation = Representation::kRotvec;
  auto hp = write_text("s1_rec1_head.csv", "");
  write_uoe_head(hp, head);
  auto h2 = read_uoe_head(hp);
  CHECK(h2.fps == 100);
  CHECK(max_abs(h2.data - head.data) < 1e-12);

  // Errors name the line.
  auto bad_cols = write_text("b.csv", "time,a_x,a_y,b_z\n0,1,2,3\n0.01,1,2,3\n");
  CHECK_THAT(error_of([&] { read_uoe_markers(bad_cols); }), Catch::Contains("b.csv:1:") && Catch::Contains("a_z"));
  auto no_time = write_text("n.csv", "t,a_x,a_y,a_z\n0,1,2,3\n");
  CHECK_THAT(error_of([&] { read_uoe_markers(no_time); }), Catch::Contains("time"));
  auto inf = write_text("i.csv", "time,a_x,a_y,a_z\n0,1,2,3\n0.01,1,inf,3\n");
  CHECK_THAT(error_of([&] { read_uoe_markers(inf); }), Catch::Contains("i.csv:3:"));
  auto gap = write_text("gap.csv", "time,rx,ry,rz\n0,0,0,0\n0.01,0,0,0\n0.02,0,0,0\n0.05,0,0,0\n0.06,0,0,0\n"
                                   "0.07,0,0,0\n0.08,0,0,0\n0.09,0,0,0\n0.1,0,0,0\n");
  CHECK_THAT(error_of([&] { read_uoe_head(gap); }), Catch::Contains("gap.csv:5:"));
  auto word = write_text("word.csv", "time,rx,ry,rz\n0,0,0,0\n0.01,0,x,0\n");
  CHECK_THAT(error_of([&] { read_uoe_head(word); }), Catch::Contains("word.csv:3:"));
  CHECK_THROWS_AS(read_uoe_head("/nonexistent/head.csv"), motion::IoError);
}

TEST_CASE("marker files through the rigid fit", "[readers][kabsch]") {
  // Markers written by write_uoe_markers, read back, fitted: the known rotation returns.
  const int64_t T = 100;
  auto ref = torch::tensor({{70.0, 0.0, 0.0}, {-70.0, 0.0, 5.0}, {0.0, 80.0, 30.0}, {0.0, -10.0, 100.0}},
                           torch::kFloat64);
  auto rv = torch::stack({torch::sin(torch::arange(T, torch::kFloat64) * 0.05) * 0.3,
                          torch::cos(torch::arange(T, torch::kFloat64) * 0.03) * 0.2 - 0.2,
                          torch::zeros({T}, torch::kFloat64)},
                         1);
  auto X = rotvec_to_matrix(rv).matmul(ref.transpose(0, 1)).transpose(1, 2) + 500;
  X.index_put_({Slice(40, 45), 1}, std::nan(""));
  Clip c;
  c.data = X.reshape({T, 12});
  c.fps = 100;
  c.channels = {"a_x", "a_y", "a_z", "b_x", "b_y", "b_z", "c_x", "c_y", "c_z", "d_x", "d_y", "d_z"};
  c.representation = Representation::kPosition;
  auto p = write_text("fit_markers.csv", "");
  write_uoe_markers(p, c);
  auto h = head_motion(read_uoe_markers(p));
  CHECK(h.valid.all().item<bool>());  // 3 markers left in frames 40..44
  CHECK(max_abs(h.rotation.data - rv) < 1e-8);
}
