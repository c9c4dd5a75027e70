#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <filesystem>
#include <fstream>
#include <thread>

#include "common/scratch_dir.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/cache.h"

namespace fs = std::filesystem;
using motion::data::FeatureCache;

TEST_CASE("feature cache: reuse, keys follow content and config, concurrent writers", "[cache]") {
  fs::path d = ::motion::testing::scratch_path("corpora_cache");
  fs::remove_all(d);
  fs::create_directories(d);
  const std::string audio = (d / "a.wav").string();
  std::ofstream(audio) << "not really audio, the cache only hashes bytes";
  int computed = 0;
  auto compute = [&] {
    ++computed;
    return torch::arange(12, torch::kFloat32).reshape({4, 3});
  };
  {
    FeatureCache c((d / "cache").string());
    auto a = c.get_or_compute(audio, "wave sr=4000 win=25", compute);
    auto b = c.get_or_compute(audio, "wave sr=4000 win=25", compute);
    CHECK(torch::equal(a, b));
    CHECK(computed == 1);
    CHECK(c.hits() == 1);
    CHECK(c.misses() == 1);
  }
  {
    // A new run (new object) reuses the entry written by the first.
    FeatureCache c((d / "cache").string());
    c.get_or_compute(audio, "wave sr=4000 win=25", compute);
    CHECK(computed == 1);
    c.get_or_compute(audio, "wave sr=4000 win=125", compute);
    CHECK(computed == 2);
    // Same path, new content: a new key.
    const std::string k0 = FeatureCache::key(audio, "x");
    std::ofstream(audio, std::ios::app) << "!";
    CHECK(FeatureCache::key(audio, "x") != k0);
    c.get_or_compute(audio, "wave sr=4000 win=25", compute);
    CHECK(computed == 3);
    // A damaged entry is recomputed.
    const std::string p = c.entry_path(FeatureCache::key(audio, "wave sr=4000 win=25"));
    std::ofstream(p, std::ios::trunc) << "garbage";
    auto t = c.get_or_compute(audio, "wave sr=4000 win=25", compute);
    CHECK(computed == 4);
    CHECK(torch::equal(motion::core::read_npy(p), t));
  }
  // Four threads fill the same entries at once: every result is whole and equal, no temp left.
  FeatureCache shared_dir((d / "shared").string());
  std::vector<std::thread> th;
  std::vector<torch::Tensor> got(4);
  for (int i = 0; i < 4; ++i)
    th.emplace_back([&, i] {
      FeatureCache c((d / "shared").string());
      for (int k = 0; k < 20; ++k)
        got[i] = c.get_or_compute(audio, "cfg" + std::to_string(k % 5), [] {
          return torch::arange(20000, torch::kFloat64).reshape({1000, 20});
        });
    });
  for (auto& t : th) t.join();
  for (const auto& g : got) CHECK(torch::equal(g, torch::arange(20000, torch::kFloat64).reshape({1000, 20})));
  int files = 0;
  for (const auto& e : fs::directory_iterator(d / "shared")) {
    CHECK(e.path().filename().string().find(".tmp") == std::string::npos);
    ++files;
  }
  CHECK(files == 10);  // 5 entries + 5 json sidecars
  fs::remove_all(d);
}
