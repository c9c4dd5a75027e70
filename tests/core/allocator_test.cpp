#include <catch2/catch.hpp>
#include <sys/mman.h>
#include <sys/resource.h>
#include <torch/torch.h>

#include <cstdlib>
#include <cstring>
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

// Minor page faults of writing every byte of one fresh anonymous 40 MB mapping: what a block of
// fresh pages costs on this machine (10 240 with 4 KB pages, far fewer with transparent huge
// pages), measured rather than assumed.
long fresh_block_faults() {
  const size_t bytes = 40u * 1024 * 1024;
  void* p = mmap(nullptr, bytes, PROT_READ | PROT_WRITE, MAP_PRIVATE | MAP_ANONYMOUS, -1, 0);
  REQUIRE(p != MAP_FAILED);
  const long before = minor_faults();
  std::memset(p, 1, bytes);
  const long faults = minor_faults() - before;
  munmap(p, bytes);
  return faults;
}
}  // namespace

TEST_CASE("allocator: a large tensor allocated again reuses its block, without new pages", "[core][allocator]") {
  core::install_caching_allocator({false, 0, 256});
  const long plain = faults_of_rounds();
  CHECK(core::install_caching_allocator({true, 256, 256}) == "caching (blocks >= 256 KB, up to 256 MB kept)");
  const auto s0 = core::allocator_stats();
  const long cached = faults_of_rounds();
  const auto s1 = core::allocator_stats();
  // 40 MB is above glibc's largest mmap threshold (32 MB): without reuse each round maps and
  // touches a fresh block (about 10 fresh blocks in all); the cache reuses one block, so its
  // faults are a small fraction of that whatever the page size.
  const long fresh = fresh_block_faults();
  INFO("minor page faults in 10 rounds of 40 MB: LibTorch's allocator " << plain << ", caching " << cached
       << "; one fresh 40 MB block " << fresh);
  REQUIRE(fresh > 0);
  CHECK(plain >= 5 * fresh);
  CHECK(cached * 5 < plain);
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

TEST_CASE("allocator: raw_allocate and raw_deallocate, as oneDNN's kernels call them", "[core][allocator]") {
  core::install_caching_allocator({true, 64, 256});
  c10::Allocator* a = c10::GetAllocator(c10::DeviceType::CPU);
  const auto s0 = core::allocator_stats();
  // One block the cache serves (1 MB) and one it passes to LibTorch's allocator (1 KB).
  for (size_t bytes : {size_t{1} << 20, size_t{1} << 10}) {
    INFO("bytes " << bytes);
    void* p = a->raw_allocate(bytes);
    REQUIRE(p != nullptr);
    REQUIRE(reinterpret_cast<uintptr_t>(p) % 64 == 0);
    std::memset(p, 7, bytes);
    REQUIRE(static_cast<unsigned char*>(p)[bytes - 1] == 7);
    a->raw_deallocate(p);
  }
  const auto s1 = core::allocator_stats();
  CHECK(s1.allocations - s0.allocations == 1);
  CHECK(s1.live_bytes == s0.live_bytes);
  // The freed 1 MB block is handed out again.
  void* q = a->raw_allocate(size_t{1} << 20);
  CHECK(core::allocator_stats().reused - s1.reused == 1);
  a->raw_deallocate(q);
  core::install_caching_allocator({false, 0, 256});
}
