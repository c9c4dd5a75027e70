#include <unistd.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>
#include <torch/torch.h>

#include "common/scratch_dir.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/progress.h"
#include "libmotion/core/threads.h"

using namespace motion::core;

TEST_CASE("the loaded BLAS is found in the process maps", "[threads]") {
  auto a = torch::ones({32, 32});
  (void)a.mm(a);
  const std::string path = loaded_blas_path();
  INFO(path);
  CHECK(path != "unknown");
  CHECK(loaded_blas_name() != "unknown");
}

TEST_CASE("thread config applies and rejects bad values", "[threads]") {
  ThreadConfig c;
  c.intra_op = 2;
  c.apply();
  CHECK(torch::get_num_threads() == 2);
  c.intra_op = 1;
  c.apply();
  CHECK(torch::get_num_threads() == 1);
  auto bad = ConfigNode::load_string("intra_op: 0\n", "t.yaml");
  CHECK_THROWS_WITH(ThreadConfig::from_config(bad), "t.yaml:1: intra_op: must be >= 1");
  // The thread keys that went with the hand-written thread pool are unknown keys now.
  auto old = ConfigNode::load_string("intra_op: 1\noptimizer: 2\n", "t.yaml");
  CHECK_THROWS_WITH(ThreadConfig::from_config(old), Catch::Contains("optimizer"));
  // The measured defaults (docs/performance.md, "Threads"): one intra-op thread for every
  // thesis network but the double DCCCAE; a kind's default is its row's ("regressor" stands
  // for the regressor_* rows).
  CHECK(network_thread_defaults().size() == 7);
  for (const auto& [name, intra] : network_thread_defaults()) {
    INFO(name);
    CHECK(intra == (name == "double_dcccae" ? 2 : ThreadConfig().intra_op));
    if (name.rfind("regressor_", 0) != 0) CHECK(network_intra_op_default(name) == intra);
  }
  CHECK(network_intra_op_default("regressor") == 1);
  CHECK(network_intra_op_default("double_dcccae") == 2);
  CHECK(network_intra_op_default("no_such_network") == 1);
}

TEST_CASE("hashes are stable, content-based and distinguish inputs", "[hash]") {
  // XXH3-128 of the empty input, from the xxHash reference (xxhsum -H2 on an empty file).
  CHECK(hash_bytes("") == "99aa06d3014798d86001c324468d497f");
  CHECK(hash_bytes("a") != hash_bytes("b"));
  const auto dir = ::motion::testing::scratch_path("hash");
  std::filesystem::create_directories(dir);
  const std::string p = (dir / "hello.txt").string();
  { std::ofstream(p) << "hello"; }
  CHECK(hash_file(p) == hash_bytes("hello"));
  std::filesystem::remove_all(dir);
  CHECK(hash_combine("a", "bc") != hash_combine("ab", "c"));
}

TEST_CASE("progress formats durations and is silent off a terminal", "[progress]") {
  CHECK(Progress::format_duration(12.34) == "12.3s");
  CHECK(Progress::format_duration(185) == "3m05s");
  CHECK(Progress::format_duration(3720) == "1h02m");
  Progress p("x", 10, 0);
  CHECK_FALSE(p.enabled());
  p.advance(5);
}
