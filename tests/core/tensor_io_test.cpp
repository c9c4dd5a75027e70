#include <sys/wait.h>
#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <thread>
#include <torch/torch.h>

#include "common/scratch_dir.h"
#include "common/reference_tools.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"

namespace fs = std::filesystem;
using namespace motion::core;

namespace {
fs::path scratch(const std::string& name) {
  fs::path d = ::motion::testing::scratch_path("test");
  fs::create_directories(d);
  return d / name;
}
void write_text(const fs::path& p, const std::string& s) { std::ofstream(p) << s; }
std::string error_of(const fs::path& p, CsvReadOptions o = {}) {
  try {
    read_csv(p.string(), o);
  } catch (const motion::Error& e) {
    return e.what();
  }
  return "";
}
}  // namespace

TEST_CASE("CSV round trip keeps names and values", "[io]") {
  auto t = torch::randn({50, 4}, torch::kFloat64) * 1e3;
  auto p = scratch("rt.csv");
  write_csv(p.string(), t, {"a", "b", "c", "d"}, 17);
  auto back = read_csv(p.string());
  CHECK(back.columns == std::vector<std::string>{"a", "b", "c", "d"});
  CHECK(torch::equal(back.data, t));  // 17 significant digits round-trip doubles exactly
  CHECK(back.column("c") == 2);
}

TEST_CASE("CSV errors name file, line and column", "[io]") {
  auto p = scratch("bad.csv");
  write_text(p, "x,y\n1,2\n3,abc\n");
  CHECK(error_of(p) == p.string() + ":3: non-numeric cell 'abc' in column 'y'");
  write_text(p, "x,y\n1,2\n3,\n");
  CHECK(error_of(p) == p.string() + ":3: empty cell in column 'y'");
  write_text(p, "x,y\n1,2\n3\n");
  CHECK(error_of(p) == p.string() + ":3: row has 1 cells, header has 2");
  write_text(p, "x,y\n1,2,3\n");
  CHECK(error_of(p).find(":2: row has more than") != std::string::npos);
  write_text(p, "x,y\n1,nan\n");
  CHECK(error_of(p) == p.string() + ":2: NaN in column 'y'");
  CsvReadOptions allow;
  allow.allow_nan = true;
  CHECK(error_of(p, allow).empty());
  write_text(p, "");
  CHECK(error_of(p).find("empty CSV file") != std::string::npos);
  CHECK(error_of(scratch("missing.csv")).find("cannot open") != std::string::npos);
}

TEST_CASE("NPY round trip for several dtypes", "[io]") {
  for (auto dt : {torch::kFloat32, torch::kFloat64, torch::kInt64}) {
    auto t = (torch::randn({7, 3}) * 100).to(dt);
    auto p = scratch("a.npy");
    write_npy(p.string(), t);
    auto back = read_npy(p.string());
    CHECK(back.scalar_type() == dt);
    CHECK(torch::equal(back, t));
  }
  auto one = torch::arange(5, torch::kFloat32);
  write_npy(scratch("b.npy").string(), one);
  CHECK(read_npy(scratch("b.npy").string()).sizes() == one.sizes());
}

TEST_CASE("numpy reads our NPY and we read numpy's", "[io][python]") {
  const std::string py = MOTION_PYTHON;
  if (!motion::test::require_tool(motion::test::python_has(py, "numpy"), "numpy (" + py + ")")) return;
  auto t = torch::arange(12, torch::kFloat64).reshape({3, 4}) / 7.0;
  auto ours = scratch("ours.npy"), theirs = scratch("theirs.npy");
  write_npy(ours.string(), t);
  // numpy checks our file against the closed form arange(12)/7 and writes a Fortran-order file.
  const std::string cmd = py + " -c \"import numpy as np; a=np.load('" + ours.string() +
                          "'); assert a.shape==(3,4) and a.dtype==np.float64; "
                          "assert np.array_equal(a, np.arange(12).reshape(3,4)/7.0); "
                          "np.save('" + theirs.string() +
                          "', np.asfortranarray(np.arange(6,dtype=np.float32).reshape(2,3)))\"";
  REQUIRE(system(cmd.c_str()) == 0);
  auto back = read_npy(theirs.string());
  CHECK(torch::equal(back, torch::arange(6, torch::kFloat32).reshape({2, 3})));
}

TEST_CASE("atomic writes leave no partial file when interrupted", "[io]") {
  auto p = scratch("atomic.csv");
  fs::remove(p);
  // Handshake: the child writes one byte to a pipe once 100 000 lines are in its stream (and
  // flushed to its temporary file), then keeps writing; the parent kills it only after reading
  // that byte, so the kill always lands in the middle of a write.
  int ready[2];
  REQUIRE(pipe(ready) == 0);
  pid_t child = fork();
  REQUIRE(child >= 0);
  if (child == 0) {
    close(ready[0]);
    write_file_atomic(p.string(), [&](std::ostream& out) {
      for (int i = 0;; ++i) {
        out << i << "\n";
        if (i == 100000) {
          out.flush();
          const char byte = 1;
          if (::write(ready[1], &byte, 1) != 1) _exit(3);
        }
        if (i % 1000 == 0) std::this_thread::sleep_for(std::chrono::milliseconds(1));
      }
    });
    _exit(0);
  }
  close(ready[1]);
  char byte = 0;
  const ssize_t got = ::read(ready[0], &byte, 1);
  close(ready[0]);
  REQUIRE(got == 1);  // the child is writing (0 would mean it died before the handshake)
  // Mid-write: the child's hidden temporary exists and holds data, the target does not.
  const std::string child_temp = ".atomic.csv.tmp-" + std::to_string(child) + "-";
  uintmax_t temp_bytes = 0;
  for (const auto& e : fs::directory_iterator(p.parent_path()))
    if (e.path().filename().string().rfind(child_temp, 0) == 0) temp_bytes = fs::file_size(e.path());
  CHECK(temp_bytes > 500000);
  CHECK_FALSE(fs::exists(p));
  kill(child, SIGKILL);
  int status = 0;
  waitpid(child, &status, 0);
  CHECK(WIFSIGNALED(status));
  CHECK_FALSE(fs::exists(p));

  // A writer that throws leaves neither the target nor its temporary file. (The killed child
  // may leave its hidden temporary, named with its pid, but never a partial target.)
  const std::string own_temp = "atomic.csv.tmp-" + std::to_string(getpid()) + "-";
  CHECK_THROWS(write_file_atomic(p.string(), [](std::ostream& out) {
    out << "partial";
    throw std::runtime_error("boom");
  }));
  CHECK_FALSE(fs::exists(p));
  for (const auto& e : fs::directory_iterator(p.parent_path()))
    CHECK(e.path().filename().string().find(own_temp) == std::string::npos);

  // An existing file is replaced whole.
  write_file_atomic(p.string(), [](std::ostream& out) { out << "x\n1\n"; });
  CHECK(read_file(p.string()) == "x\n1\n");
  CHECK_THROWS_AS(write_file_atomic("/nonexistent-dir/a.csv", [](std::ostream&) {}), motion::IoError);
}
