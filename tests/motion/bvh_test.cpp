// BVH reading, writing, forward kinematics, joint selection and frame-rate conversion.
// FK reference: Blender 3.4's BVH importer (tests/fixtures/motion/blender_fk.py).
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>
#include <filesystem>
#include <fstream>

#include "common/scratch_dir.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/motion/rotations.h"

using namespace motion::motion;
using torch::indexing::Slice;
namespace fs = std::filesystem;

namespace {

const char* kWalk = MOTION_TEST_FIXTURES_DIR "/motion/pymo_walk_120fps.bvh";

double max_abs(const torch::Tensor& x) { return x.abs().max().item<double>(); }

fs::path scratch(const std::string& name) {
  auto dir = ::motion::testing::scratch_path("bvh_test");
  fs::create_directories(dir);
  return dir / name;
}

// Error message of parsing `text`, "" if it parses.
std::string parse_error(const std::string& text) {
  try {
    parse_bvh(text, "t.bvh");
  } catch (const motion::ParseError& e) {
    return e.what();
  }
  return "";
}

const char* kSmall =
    "HIERARCHY\n"                                          // 1
    "ROOT Hips\n"                                          // 2
    "{\n"                                                  // 3
    "  OFFSET 5 5 5\n"                                     // 4
    "  CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"  // 5
    "  JOINT Arm\n"                                        // 6
    "  {\n"                                                // 7
    "    OFFSET 1 0 0\n"                                   // 8
    "    CHANNELS 3 Yrotation Xrotation Zrotation\n"        // 9
    "    End Site\n"                                       // 10
    "    {\n"                                              // 11
    "      OFFSET 0 2 0\n"                                 // 12
    "    }\n"                                              // 13
    "  }\n"                                                // 14
    "}\n"                                                  // 15
    "MOTION\n"                                             // 16
    "Frames: 2\n"                                          // 17
    "Frame Time: 0.05\n"                                   // 18
    "1 2 3 90 0 0 0 0 0\n"                                 // 19
    "0 0 0 0 0 0 0 0 90\n";                                // 20

}  // namespace

TEST_CASE("BVH hierarchy and motion of a small file", "[bvh]") {
  auto b = parse_bvh(kSmall, "small.bvh");
  REQUIRE(b.joints.size() == 2);
  CHECK(b.joints[0].name == "Hips");
  CHECK(b.joints[1].parent == 0);
  CHECK(b.joints[0].rotation_order() == "ZXY");
  CHECK(b.joints[1].rotation_order() == "YXZ");
  CHECK(b.joints[1].first_channel == 6);
  CHECK(b.joints[1].has_end_site);
  CHECK(b.joints[1].end_site[1] == 2);
  CHECK(b.frames() == 2);
  CHECK(b.channel_count() == 9);
  CHECK(b.frame_time == 0.05);
  CHECK(b.channel_names()[3] == "Hips_Zrotation");
  // Frame 0: root at its position channels (1,2,3), turned 90 deg about Z: the arm's offset
  // (1,0,0) becomes (0,1,0). Frame 1: root at the origin (position channels, not the OFFSET).
  auto p = forward_kinematics(b);
  CHECK(max_abs(p[0][0] - torch::tensor({1.0, 2.0, 3.0}, torch::kFloat64)) < 1e-12);
  CHECK(max_abs(p[0][1] - torch::tensor({1.0, 3.0, 3.0}, torch::kFloat64)) < 1e-12);
  CHECK(max_abs(p[1][1] - torch::tensor({1.0, 0.0, 0.0}, torch::kFloat64)) < 1e-12);
  // The arm's own rotation turns its children, not itself: global rotation = Rz(90).
  auto g = global_rotations(b);
  CHECK(max_abs(g[1][1] - axis_rotation(2, torch::tensor(M_PI / 2, torch::kFloat64))) < 1e-12);
  // Channel order matters: Zrotation Xrotation Yrotation is L = Rz Rx Ry.
  auto l = local_rotations(parse_bvh(std::string(kSmall).replace(std::string(kSmall).find("1 2 3 90 0 0"), 12,
                                                                   "1 2 3 30 40 50"),
                                     "x"));
  auto expect = euler_to_matrix(torch::tensor({30.0, 40.0, 50.0}, torch::kFloat64), "ZXY", true);
  CHECK(max_abs(l[0][0] - expect) < 1e-12);
}

TEST_CASE("forward kinematics of the PyMO walk matches Blender's importer", "[bvh]") {
  auto b = read_bvh(kWalk);
  CHECK(b.joints.size() == 23);
  CHECK(b.frames() == 1064);
  CHECK(b.channel_count() == 72);
  CHECK(std::abs(b.frame_time - 0.008333) < 1e-12);
  auto ref = motion::core::read_csv(MOTION_TEST_FIXTURES_DIR "/motion/pymo_walk_blender_fk.csv");
  auto frames = ref.data.select(1, 0).to(torch::kInt64);
  auto pos = positions_clip(b);
  CHECK(pos.fps == Approx(120.0048).epsilon(1e-6));
  REQUIRE(std::vector<std::string>(ref.columns.begin() + 1, ref.columns.end()) == pos.channels);
  auto ours = pos.data.index_select(0, frames);
  auto theirs = ref.data.index({Slice(), Slice(1, torch::indexing::None)});
  // Blender evaluates in float32: positions of ~100 cm agree to ~1e-4 cm.
  double err = max_abs(ours - theirs);
  INFO("max |ours - blender| = " << err << " cm");
  CHECK(err < 1e-3);
  CHECK(max_abs(theirs) > 50);  // the fixture is not degenerate
}

TEST_CASE("BVH read -> write -> read reproduces the file", "[bvh]") {
  auto b = read_bvh(kWalk);
  auto path = scratch("walk.bvh").string();
  write_bvh(path, b);
  auto c = read_bvh(path);
  REQUIRE(c.joints.size() == b.joints.size());
  for (size_t i = 0; i < b.joints.size(); ++i) {
    CHECK(c.joints[i].name == b.joints[i].name);
    CHECK(c.joints[i].parent == b.joints[i].parent);
    CHECK(c.joints[i].offset == b.joints[i].offset);
    CHECK(c.joints[i].channels == b.joints[i].channels);
    CHECK(c.joints[i].has_end_site == b.joints[i].has_end_site);
    CHECK(c.joints[i].end_site == b.joints[i].end_site);
  }
  CHECK(c.frame_time == b.frame_time);
  CHECK(max_abs(c.motion - b.motion) < 1e-6);
}

TEST_CASE("BVH written from rotations in each joint's channel order", "[bvh]") {
  auto b = read_bvh(kWalk);
  // Rotations -> Euler channels of each joint's own order -> file -> back.
  auto rebuilt = bvh_from_rotations(b, local_rotations(b), local_translations(b), b.fps());
  auto path = scratch("walk_rot.bvh").string();
  write_bvh(path, rebuilt);
  auto c = read_bvh(path);
  CHECK(max_abs(forward_kinematics(c) - forward_kinematics(b)) < 1e-6);
  CHECK(max_abs(local_rotations(c) - local_rotations(b)) < 1e-9);
  // The walk's angles are in the canonical ranges, so the channels themselves come back.
  CHECK(max_abs(c.motion - b.motion) < 1e-6);
  // A mixed channel order (ZXY root, YXZ child) and random rotations.
  auto s = parse_bvh(kSmall, "small.bvh");
  torch::manual_seed(5);
  auto R = rotvec_to_matrix(torch::randn({2, 2, 3}, torch::kFloat64));
  auto t = local_translations(s);
  auto w = bvh_from_rotations(s, R, t, 20);
  CHECK(max_abs(local_rotations(parse_bvh(format_bvh(w), "w")) - R) < 1e-9);
  // Rotation vectors of chosen joints, written back.
  auto rv = rotvec_clip(b, {"Spine", "Head"});
  CHECK(rv.channels[0] == "Spine_rx");
  auto back = bvh_from_rotvec_clip(b, rv, b.motion.index({Slice(), Slice(0, 3)}));
  auto lr = local_rotations(back), lb = local_rotations(b);
  CHECK(max_abs(lr.select(1, 1) - lb.select(1, 1)) < 1e-9);
  CHECK(max_abs(lr.select(1, 2) - lb.select(1, 2)) < 1e-9);
  CHECK(max_abs(forward_kinematics(back).select(1, 0) - forward_kinematics(b).select(1, 0)) < 1e-9);
  CHECK_THROWS_AS(bvh_from_rotations(b, R, t, 20), motion::ShapeError);
}

TEST_CASE("BVH layout variants: braces on the joint line, no frames", "[bvh]") {
  std::string text = kSmall;
  text.replace(text.find("ROOT Hips\n{"), 11, "ROOT Hips {");
  text.replace(text.find("JOINT Arm\n  {"), 13, "JOINT Arm {");
  auto b = parse_bvh(text, "braces.bvh");
  CHECK(b.joint_names() == std::vector<std::string>{"Hips", "Arm"});
  CHECK(max_abs(forward_kinematics(b) - forward_kinematics(parse_bvh(kSmall, "s"))) == 0);
  std::string empty = std::string(kSmall).substr(0, std::string(kSmall).find("Frames: 2")) + "Frames: 0\nFrame Time: 0.05\n";
  auto e = parse_bvh(empty, "empty.bvh");
  CHECK(e.frames() == 0);
  CHECK(forward_kinematics(e).size(0) == 0);
  CHECK(parse_bvh(format_bvh(e), "e2").frames() == 0);
}

TEST_CASE("BVH errors name the line", "[bvh]") {
  std::string ok = kSmall;
  CHECK(parse_error(ok).empty());
  // Truncated: the last frame line is missing.
  auto truncated = ok.substr(0, ok.find("0 0 0 0 0 0 0 0 90"));
  CHECK_THAT(parse_error(truncated), Catch::StartsWith("t.bvh:19:") && Catch::Contains("truncated"));
  // Cut in the middle of the hierarchy.
  CHECK_THAT(parse_error(ok.substr(0, ok.find("End Site"))), Catch::Contains("end of file"));
  // Wrong value count on line 20.
  auto short_row = ok;
  short_row.replace(short_row.find("0 0 0 0 0 0 0 0 90"), 18, "0 0 0 0 0 0 0 90");
  CHECK_THAT(parse_error(short_row), Catch::StartsWith("t.bvh:20:") && Catch::Contains("8 values"));
  // Non-numeric value on line 19.
  auto bad = ok;
  bad.replace(bad.find("1 2 3 90"), 8, "1 x 3 90");
  CHECK_THAT(parse_error(bad), Catch::StartsWith("t.bvh:19:") && Catch::Contains("'x'"));
  auto nan = ok;
  nan.replace(nan.find("1 2 3 90"), 8, "1 nan 3 90");
  CHECK_THAT(parse_error(nan), Catch::StartsWith("t.bvh:19:"));
  // Unknown channel on line 9.
  auto chan = ok;
  chan.replace(chan.find("Yrotation Xrotation Zrotation"), 9, "Wrotation");
  CHECK_THAT(parse_error(chan), Catch::StartsWith("t.bvh:9:") && Catch::Contains("Wrotation"));
  // Bad offset on line 8.
  auto off = ok;
  off.replace(off.find("OFFSET 1 0 0"), 12, "OFFSET 1 0 z");
  CHECK_THAT(parse_error(off), Catch::StartsWith("t.bvh:8:"));
  // More frame lines than declared.
  CHECK_THAT(parse_error(ok + "0 0 0 0 0 0 0 0 0\n"), Catch::StartsWith("t.bvh:21:"));
  // Bad frame count.
  auto frames = ok;
  frames.replace(frames.find("Frames: 2"), 9, "Frames: two");
  CHECK_THAT(parse_error(frames), Catch::StartsWith("t.bvh:17:"));
  CHECK_THROWS_AS(read_bvh("/nonexistent/x.bvh"), motion::IoError);
  // An absurd frame count is over the limit (docs/limits.md); one under the limit but beyond
  // the text is a truncated file, not an allocation failure.
  auto huge = ok;
  huge.replace(huge.find("Frames: 2"), 9, "Frames: 999999999999999");
  CHECK_THAT(parse_error(huge), Catch::StartsWith("t.bvh:17:") && Catch::Contains("999999999999999 exceeds the limit"));
  auto many = ok;
  many.replace(many.find("Frames: 2"), 9, "Frames: 9999999");
  CHECK_THAT(parse_error(many), Catch::Contains("truncated") && Catch::Contains("9999999"));
  // A truncated copy of the real file names its last line.
  auto text = motion::core::read_file(kWalk);
  auto cut = text.substr(0, text.size() / 2);
  cut = cut.substr(0, cut.rfind('\n') + 1);
  int64_t lines = std::count(cut.begin(), cut.end(), '\n');
  CHECK_THAT(parse_error(cut), Catch::StartsWith("t.bvh:" + std::to_string(lines) + ":"));
}

TEST_CASE("joint selection by name", "[bvh]") {
  auto b = read_bvh(kWalk);
  auto idx = select_joints(b, {"Head", "Hips"});
  CHECK(idx == std::vector<int64_t>{2, 0});
  auto c = positions_clip(b, {"Head", "LeftHand"});
  CHECK(c.channels == std::vector<std::string>{"Head_X", "Head_Y", "Head_Z", "LeftHand_X", "LeftHand_Y", "LeftHand_Z"});
  auto all = forward_kinematics(b);
  CHECK(max_abs(c.data.index({Slice(), Slice(0, 3)}) - all.select(1, 2)) < 1e-12);
  CHECK_THROWS_WITH(select_joints(b, {"Neck1"}), Catch::Contains("Neck1") && Catch::Contains("Hips"));
  CHECK(genea_upper_body_joints().size() == 15);
  CHECK(genea_upper_body_joints().front() == "Spine");
  CHECK(genea_upper_body_joints().back() == "LeftHand");
}

TEST_CASE("BVH frame-rate conversion interpolates rotations as rotations", "[bvh]") {
  // A joint turning at constant angular velocity about a fixed oblique axis, written as ZXY
  // Euler channels: slerp reproduces the rotation at any in-between time exactly, linear
  // interpolation of the Euler numbers would not.
  const double fps = 60, w = 2.0;  // rad/s
  const int64_t T = 121;
  auto axis = torch::tensor({0.48, 0.6, 0.64}, torch::kFloat64);
  auto times = torch::arange(T, torch::kFloat64) / fps;
  auto R = rotvec_to_matrix(times.unsqueeze(1) * w * axis);
  Bvh skel = parse_bvh(kSmall, "small.bvh");
  auto rot = torch::eye(3, torch::kFloat64).expand({T, 2, 3, 3}).clone();
  rot.select(1, 0).copy_(R);
  auto tr = torch::zeros({T, 2, 3}, torch::kFloat64);
  tr.select(1, 0).select(1, 0).copy_(times * 10);  // root moves 10 units/s along x
  tr.select(1, 1).select(1, 0).fill_(1);
  auto b = bvh_from_rotations(skel, rot, tr, fps);
  for (double target : {20.0, 25.0, 47.3, 100.0}) {
    INFO("target fps " << target);
    auto r = resample(b, target);
    const int64_t T2 = static_cast<int64_t>(std::floor(T * target / fps + 1e-9));
    REQUIRE(r.frames() == T2);
    CHECK(r.frame_time == Approx(1.0 / target));
    auto t2 = (torch::arange(T2, torch::kFloat64) / target).clamp_max((T - 1) / fps);
    auto expect = rotvec_to_matrix(t2.unsqueeze(1) * w * axis);
    CHECK(max_abs(local_rotations(r).select(1, 0) - expect) < 1e-9);
    CHECK(max_abs(r.motion.select(1, 0) - t2 * 10) < 1e-9);
    // The naive alternative (linear in Euler degrees) is measurably off at 47.3 fps.
    if (target == 47.3) {
      auto clip = b.to_clip();
      clip.representation = Representation::kMixed;
      auto lin = resample(clip, target);
      Bvh l = b;
      l.motion = lin.data;
      CHECK(max_abs(local_rotations(l).select(1, 0) - expect) > 1e-4);
    }
  }
  // 120 -> 40 on the real walk: every third frame exactly.
  auto walk = read_bvh(kWalk);
  auto r = resample(walk, walk.fps() / 3);
  CHECK(r.frames() == 354);
  auto every3 = forward_kinematics(walk).index({Slice(0, 354 * 3, 3)});
  CHECK(max_abs(forward_kinematics(r) - every3) < 1e-9);
}

TEST_CASE("GENEA-style skeleton: 15 upper-body joints, 45 position columns", "[bvh]") {
  // Hips -> Spine..Spine3 -> Neck -> Neck1 -> Head, shoulders/arms/hands off Spine3, a finger
  // and a leg that are not selected. Offsets 10 along y for the spine chain, +-x for arms.
  struct J { const char* name; const char* parent; double x, y, z; };
  const std::vector<J> joints = {
      {"Hips", "", 0, 90, 0},          {"Spine", "Hips", 0, 10, 0},     {"Spine1", "Spine", 0, 10, 0},
      {"Spine2", "Spine1", 0, 10, 0},  {"Spine3", "Spine2", 0, 10, 0},  {"Neck", "Spine3", 0, 10, 0},
      {"Neck1", "Neck", 0, 5, 0},      {"Head", "Neck1", 0, 5, 0},      {"RightShoulder", "Spine3", -5, 8, 0},
      {"RightArm", "RightShoulder", -10, 0, 0}, {"RightForeArm", "RightArm", -25, 0, 0},
      {"RightHand", "RightForeArm", -25, 0, 0}, {"RightHandThumb1", "RightHand", -3, 0, 2},
      {"LeftShoulder", "Spine3", 5, 8, 0},      {"LeftArm", "LeftShoulder", 10, 0, 0},
      {"LeftForeArm", "LeftArm", 25, 0, 0},     {"LeftHand", "LeftForeArm", 25, 0, 0},
      {"RightUpLeg", "Hips", -10, 0, 0}};
  std::function<std::string(const std::string&, int)> emit = [&](const std::string& name, int depth) {
    std::string ind(depth, ' ');
    const J* j = nullptr;
    for (const auto& x : joints)
      if (name == x.name) j = &x;
    std::string s = ind + (depth == 0 ? "ROOT " : "JOINT ") + name + "\r\n" + ind + "{\r\n";
    s += ind + " OFFSET " + std::to_string(j->x) + " " + std::to_string(j->y) + " " + std::to_string(j->z) + "\r\n";
    s += ind + (depth == 0 ? " CHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\r\n"
                           : " CHANNELS 3 Zrotation Xrotation Yrotation\r\n");
    bool leaf = true;
    for (const auto& x : joints)
      if (name == x.parent) {
        s += emit(x.name, depth + 1);
        leaf = false;
      }
    if (leaf) s += ind + " End Site\r\n" + ind + " {\r\n" + ind + "  OFFSET 0 1 0\r\n" + ind + " }\r\n";
    return s + ind + "}\r\n";
  };
  std::string text = "HIERARCHY\r\n" + emit("Hips", 0) + "MOTION\r\nFrames: 3\r\nFrame Time: 0.0166667\r\n";
  const int64_t C = 6 + 3 * (static_cast<int64_t>(joints.size()) - 1);
  for (int f = 0; f < 3; ++f) {
    for (int64_t c = 0; c < C; ++c) text += (c ? " " : "") + std::string(c == 1 ? "90" : "0");
    text += "\r\n";  // Windows line ends
  }
  auto b = parse_bvh(text, "genea.bvh");
  CHECK(b.joints.size() == joints.size());
  CHECK(b.joints[0].rotation_order() == "ZXY");
  auto clip = positions_clip(b, genea_upper_body_joints());
  REQUIRE(clip.dims() == 45);
  CHECK(clip.channels[0] == "Spine_X");
  CHECK(clip.channels[44] == "LeftHand_Z");
  // Rest pose (all rotations 0): global position = root position + sum of offsets.
  CHECK(clip.data[0][clip.channel("Head_Y")].item<double>() == Approx(90 + 4 * 10 + 10 + 5 + 5));
  CHECK(clip.data[2][clip.channel("LeftHand_X")].item<double>() == Approx(5 + 10 + 25 + 25));
  CHECK(clip.data[1][clip.channel("RightHand_Y")].item<double>() == Approx(90 + 40 + 8));
  auto r = resample(b, 20);
  CHECK(r.frames() == 1);
}
