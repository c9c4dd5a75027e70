#include <catch2/catch.hpp>
#include <sys/resource.h>
#include <torch/torch.h>

#include <cstdlib>
#include <thread>

#include "libmotion/core/allocator.h"
#include "libmotion/core/error.h"

using namespace motion;

namespace {
long minor_faults() {
  rusage u{};
  getrusage(RUSAGE_SELF, &u);
  return u.ru_minflt;
}

// Minor page faults of 10 rounds of allocating, filling and freeing 40 MB.
long faults_of_rounds() {
  const int64_t n = 10 * 1024 * 1024;
  { auto warm = torch::ones({n}); }
  const long before = minor_faults();
  double sum = 0;
  for (int round = 0; round < 10; ++round) {
    auto t = torch::ones({n});
    sum += t[n - 1].item<double>();
  }
  REQUIRE(sum == 10.0);
  return minor_faults() - before;
}
}  // namespace

TEST_CASE("allocator: a large tensor allocated again reuses its block, without new pages", "[core][allocator]") {
  core::install_caching_allocator({false, 0, 256});
  const long plain = faults_of_rounds();
  CHECK(core::install_caching_allocator({true, 256, 256}) == "caching (blocks >= 256 KB, up to 256 MB kept)");
  const auto s0 = core::allocator_stats();
  const long cached = faults_of_rounds();
  const auto s1 = core::allocator_stats();
  // 40 MB is above glibc's largest mmap threshold (32 MB): each round maps and clears 10 240
  // fresh 4 KB pages unless the block is reused.
  INFO("minor page faults in 10 rounds of 40 MB: LibTorch's allocator " << plain << ", caching " << cached);
  CHECK(plain > 50000);
  CHECK(cached < 2000);
  CHECK(s1.reused - s0.reused >= 10);
  CHECK(s1.cached_bytes >= 40 * 1024 * 1024);
  core::release_cached_memory();
  CHECK(core::allocator_stats().cached_bytes == 0);
  core::install_caching_allocator({false, 0, 256});
}

TEST_CASE("allocator: contents, sizes and the cache limit under two threads", "[core][allocator]") {
  core::install_caching_allocator({true, 8, 64});  // at most 8 MB kept
  auto work = [](int seed, bool* ok) {
    for (int i = 0; i < 200; ++i) {
      const int64_t n = 16 * 1024 + ((i * 7919 + seed * 104729) % 700) * 1024;  // 64 KB .. 2.8 MB
      auto t = torch::full({n}, static_cast<float>(i + seed));
      auto u = t * 2;  // another block of the same class while t is alive
      if (t.sum().item<double>() != static_cast<double>(n) * (i + seed) ||
          u[n - 1].item<float>() != 2.0f * (i + seed) || t.data_ptr() == u.data_ptr())
        *ok = false;
    }
  };
  bool ok1 = true, ok2 = true;
  std::thread a(work, 1, &ok1), b(work, 2, &ok2);
  a.join();
  b.join();
  CHECK(ok1);
  CHECK(ok2);
  const auto s = core::allocator_stats();
  CHECK(s.reused > 0);
  CHECK(s.cached_bytes <= 8 * 1024 * 1024);
  CHECK(s.live_bytes == 0);
  core::install_caching_allocator({false, 0, 256});
}

TEST_CASE("allocator: environment settings", "[core][allocator]") {
  setenv("MOTION_MALLOC", "system", 1);
  setenv("MOTION_MALLOC_KEEP_MB", "64", 1);
  auto c = core::AllocatorConfig::from_env();
  CHECK_FALSE(c.caching);
  CHECK(c.max_cached_mb == 64);
  setenv("MOTION_MALLOC", "fast", 1);
  CHECK_THROWS_WITH(core::AllocatorConfig::from_env(), Catch::Contains("MOTION_MALLOC: expected 'caching' or 'system'"));
  setenv("MOTION_MALLOC", "caching", 1);
  setenv("MOTION_MALLOC_KEEP_MB", "12x", 1);
  CHECK_THROWS_WITH(core::AllocatorConfig::from_env(), Catch::Contains("MOTION_MALLOC_KEEP_MB"));
  unsetenv("MOTION_MALLOC");
  unsetenv("MOTION_MALLOC_KEEP_MB");
  CHECK(core::AllocatorConfig::from_env().caching);
  CHECK_THROWS_AS(core::install_caching_allocator({true, -1, 256}), UsageError);
}
