// BVH limits (docs/limits.md): a header declaring 10^9 frames, a hierarchy of 10^6 joints or
// joints nested 10^6 deep each fail with the file, the line and the limit named, within
// 100 MB of the process's memory before the read.
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <torch/torch.h>

#include "common/scratch_dir.h"
#include "common/peak_memory.h"
#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"
#include "libmotion/motion/bvh.h"

namespace fs = std::filesystem;
using motion::core::input_limits;

namespace {

constexpr int64_t kBudget = 100ll << 20;

fs::path scratch(const std::string& name) {
  fs::path d = ::motion::testing::scratch_path("bvh_limits");
  fs::create_directories(d);
  return d / name;
}

std::string read_failure(const fs::path& p) {
  std::string message;
  const int64_t growth = motion::test::peak_growth([&] {
    try {
      motion::motion::read_bvh(p.string());
    } catch (const motion::ParseError& e) {
      message = e.what();
    }
  });
  INFO("peak growth " << growth / (1 << 20) << " MB, message: " << message);
  CHECK(growth < kBudget);
  return message;
}

const char* kOneJoint =
    "HIERARCHY\nROOT Hips\n{\n  OFFSET 0 0 0\n  CHANNELS 3 Xrotation Yrotation Zrotation\n}\nMOTION\n";

}  // namespace

TEST_CASE("BVH declaring 10^9 frames fails at the Frames line", "[bvh][limits]") {
  const auto p = scratch("frames.bvh");
  std::ofstream(p) << kOneJoint << "Frames: 1000000000\nFrame Time: 0.01\n0 0 0\n";
  const std::string msg = read_failure(p);
  CHECK_THAT(msg, Catch::StartsWith(p.string() + ":8: Frames: frame count 1000000000 exceeds the limit of " +
                                    std::to_string(input_limits().bvh_frames)));
  CHECK_THAT(msg, Catch::Contains("MOTION_MAX_BVH_FRAMES"));
}

TEST_CASE("BVH frame limit can be lowered and raised", "[bvh][limits]") {
  const std::string text = std::string(kOneJoint) + "Frames: 3\nFrame Time: 0.01\n1 2 3\n4 5 6\n7 8 9\n";
  const auto saved = input_limits();
  auto small = saved;
  small.bvh_frames = 2;
  motion::core::set_input_limits(small);
  std::string msg;
  try {
    motion::motion::parse_bvh(text, "three.bvh");
  } catch (const motion::ParseError& e) {
    msg = e.what();
  }
  small.bvh_frames = 3;
  motion::core::set_input_limits(small);
  const auto bvh = motion::motion::parse_bvh(text, "three.bvh");
  motion::core::set_input_limits(saved);
  CHECK_THAT(msg, Catch::Contains("frame count 3 exceeds the limit of 2"));
  CHECK(bvh.frames() == 3);
  CHECK(bvh.motion[2][0].item<double>() == 7.0);
}

TEST_CASE("BVH with 10^6 joints fails at the joint over the limit", "[bvh][limits]") {
  const auto p = scratch("joints.bvh");
  const int64_t limit = input_limits().bvh_joints;
  {
    std::ofstream o(p);
    o << "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\nCHANNELS 0\n";
    for (int i = 0; i < 1000000; ++i) o << "JOINT j" << i << "\n{\nOFFSET 0 0 0\n}\n";
    o << "}\nMOTION\nFrames: 0\nFrame Time: 0.01\n";
  }
  const std::string msg = read_failure(p);
  // Joint number limit + 1 is the limit-th JOINT after the ROOT: its name is on line 6 + 4 (limit - 1).
  CHECK_THAT(msg, Catch::StartsWith(p.string() + ":" + std::to_string(6 + 4 * (limit - 1)) + ": joint count " +
                                    std::to_string(limit + 1) + " exceeds the limit of " + std::to_string(limit)));
  CHECK_THAT(msg, Catch::Contains("MOTION_MAX_BVH_JOINTS"));
  fs::remove(p);
}

TEST_CASE("BVH nesting joints 10^6 deep fails instead of exhausting the stack", "[bvh][limits]") {
  const auto p = scratch("deep.bvh");
  {
    std::ofstream o(p);
    o << "HIERARCHY\nROOT r\n{\nOFFSET 0 0 0\n";
    for (int i = 0; i < 1000000; ++i) o << "JOINT j" << i << "\n{\nOFFSET 0 0 0\n";
    for (int i = 0; i <= 1000000; ++i) o << "}\n";
    o << "MOTION\nFrames: 0\nFrame Time: 0.01\n";
  }
  const std::string msg = read_failure(p);
  CHECK_THAT(msg, Catch::Contains("joint nesting depth " + std::to_string(input_limits().bvh_depth + 1) +
                                  " exceeds the limit of " + std::to_string(input_limits().bvh_depth)));
  CHECK_THAT(msg, Catch::Contains("MOTION_MAX_BVH_DEPTH"));
  fs::remove(p);
}
