// Input limits checked before allocation (docs/limits.md): each hostile header or document
// gets one error naming the file and the limit, and the peak memory of the failed read stays
// within 100 MB of what the test process held before it.
#include <fcntl.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <torch/torch.h>
#include <vector>

#include "common/scratch_dir.h"
#include "common/npy_literal.h"
#include "common/peak_memory.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/limits.h"
#include "libmotion/core/tensor_io.h"

namespace fs = std::filesystem;
using namespace motion::core;
using motion::test::peak_growth;

namespace {

constexpr int64_t kBudget = 100ll << 20;  // issue's bound: 100 MB over the start-up footprint

fs::path scratch(const std::string& name) {
  fs::path d = ::motion::testing::scratch_path("limits");
  fs::create_directories(d);
  return d / name;
}

// Runs `read` expecting a motion::Error; returns its message and checks the peak memory.
std::string failure_of(const std::function<void()>& read) {
  std::string message;
  const int64_t growth = peak_growth([&] {
    try {
      read();
    } catch (const motion::Error& e) {
      message = e.what();
    }
  });
  INFO("peak growth " << growth / (1 << 20) << " MB, message: " << message);
  CHECK(growth < kBudget);
  return message;
}

// A .npy file whose header says `shape` but which holds only `values` doubles.
void write_npy_header_only(const fs::path& p, const std::string& shape, int values) {
  motion::test::write_npy_f8_literal(p.string(), shape, std::vector<double>(values, 1.0));
}

}  // namespace

TEST_CASE("peak memory measurement sees an allocation", "[limits]") {
  // The check below would be empty if clear_refs did not reset the peak: 200 MB touched.
  const int64_t growth = peak_growth([] {
    std::vector<char> big(200 << 20, 1);
    REQUIRE(big[12345] == 1);
  });
  CHECK(growth > (190 << 20));
  CHECK(peak_growth([] {}) < (8 << 20));
}

TEST_CASE("CSV line of 1 GB is refused after the line limit, not read whole", "[limits][io]") {
  const auto p = scratch("long_line.csv");
  {
    std::ofstream o(p);
    o << "a,b\n1,2\n";
  }
  // Extend the file to 1 GB + 8 bytes without writing it (sparse): line 3 is 1 GB of NUL bytes.
  const int fd = ::open(p.c_str(), O_WRONLY);
  REQUIRE(fd >= 0);
  REQUIRE(::ftruncate(fd, (1ll << 30) + 8) == 0);
  ::close(fd);
  const std::string msg = failure_of([&] { read_csv(p.string()); });
  CHECK_THAT(msg, Catch::Contains(p.string() + ":3:"));
  CHECK_THAT(msg, Catch::Contains("limit of " + std::to_string(input_limits().line_bytes) + " bytes"));
  CHECK_THAT(msg, Catch::Contains("MOTION_MAX_LINE_BYTES"));
  fs::remove(p);
}

TEST_CASE("CSV line limit can be raised and lowered", "[limits][io]") {
  const auto p = scratch("lines.csv");
  {
    std::ofstream o(p);
    o << "a,b\n" << std::string(40, ' ') << "1,2\n";
  }
  const InputLimits saved = input_limits();
  InputLimits small = saved;
  small.line_bytes = 32;
  set_input_limits(small);
  std::string msg;
  try {
    read_csv(p.string());
  } catch (const motion::ParseError& e) {
    msg = e.what();
  }
  set_input_limits(saved);
  CHECK_THAT(msg, Catch::Contains(p.string() + ":2: line longer than the limit of 32 bytes"));
  // At the default limit the same file reads, the padded row included.
  auto t = read_csv(p.string());
  REQUIRE(t.rows() == 1);
  CHECK(t.data[0][1].item<double>() == 2.0);
}

TEST_CASE("NPY header with a huge shape is refused before allocation", "[limits][io]") {
  const auto p = scratch("huge.npy");
  write_npy_header_only(p, "(1000000000, 1000)", 3);
  const std::string msg = failure_of([&] { read_npy(p.string()); });
  CHECK_THAT(msg, Catch::Contains(p.string()));
  CHECK_THAT(msg, Catch::Contains("1000000000000 values of 8 bytes"));
  CHECK_THAT(msg, Catch::Contains("more than the 24 data bytes the file holds"));

  // A product that overflows 64 bits must not wrap around to a small allocation.
  write_npy_header_only(p, "(4294967296, 4294967296, 16)", 0);
  const std::string wrap = failure_of([&] { read_npy(p.string()); });
  CHECK_THAT(wrap, Catch::Contains("multiply to more than 2^63"));
  // An empty array whose other dimensions LibTorch cannot size (the npy harness's finding).
  write_npy_header_only(p, "(0, 4294967296, 4294967296)", 0);
  CHECK_THAT(failure_of([&] { read_npy(p.string()); }), Catch::Contains("multiply to more than 2^63"));
  write_npy_header_only(p, "(0, 3)", 0);
  CHECK(read_npy(p.string()).sizes() == torch::IntArrayRef({0, 3}));

  write_npy_header_only(p, "(3, -2)", 6);
  CHECK_THAT(failure_of([&] { read_npy(p.string()); }), Catch::Contains("bad dimension '-2'"));
  write_npy_header_only(p, "(3, x)", 6);
  CHECK_THAT(failure_of([&] { read_npy(p.string()); }), Catch::Contains("bad dimension 'x'"));
}

TEST_CASE("NPY reads exactly what the header declares", "[limits][io]") {
  const auto p = scratch("ok.npy");
  motion::test::write_npy_f8_literal(p.string(), "(2, 3)", {1, 2, 3, 4, 5, 6});
  auto t = read_npy(p.string());
  REQUIRE(t.sizes() == torch::IntArrayRef({2, 3}));
  CHECK(t[1][2].item<double>() == 6.0);
  motion::test::write_npy_f8_literal(p.string(), "(0, 3)", {});
  CHECK(read_npy(p.string()).sizes() == torch::IntArrayRef({0, 3}));
  motion::test::write_npy_f8_literal(p.string(), "()", {7});
  CHECK(read_npy(p.string()).item<double>() == 7.0);
}

TEST_CASE("YAML alias bomb is refused without expanding it", "[limits][config]") {
  // "Billion laughs": nine levels of ten aliases each expand to 10^9 leaves.
  std::string doc = "l0: &l0 [lol, lol, lol, lol, lol, lol, lol, lol, lol, lol]\n";
  for (int i = 1; i <= 9; ++i) {
    doc += "l" + std::to_string(i) + ": &l" + std::to_string(i) + " [";
    for (int k = 0; k < 10; ++k) doc += (k ? ", *l" : "*l") + std::to_string(i - 1);
    doc += "]\n";
  }
  const std::string msg = failure_of([&] { ConfigNode::load_string(doc, "bomb.yaml"); });
  CHECK_THAT(msg, Catch::StartsWith("bomb.yaml:"));
  CHECK_THAT(msg, Catch::Contains("more than " + std::to_string(input_limits().yaml_nodes) + " nodes"));
  CHECK_THAT(msg, Catch::Contains("MOTION_MAX_YAML_NODES"));

  // An anchor whose node refers to itself expands without end.
  CHECK_THAT(failure_of([] { ConfigNode::load_string("a: &x [1, *x]\n", "cycle.yaml"); }),
             Catch::Contains("MOTION_MAX_YAML_NODES"));

  // Aliases of a modest document still load.
  auto ok = ConfigNode::load_string("base: &b {width: 3}\nmodel: *b\n", "ok.yaml");
  CHECK(ok.child("model").required<int>("width") == 3);
}
