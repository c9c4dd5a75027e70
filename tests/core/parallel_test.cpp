// core::parallel_for (core/parallel.h): libmotion's loops on LibTorch's intra-op threads.
#include <torch/torch.h>

#include <ATen/Parallel.h>
#include <catch2/catch.hpp>

#include <atomic>
#include <chrono>
#include <mutex>
#include <set>
#include <thread>
#include <vector>

#include "libmotion/core/error.h"
#include "libmotion/core/parallel.h"

using motion::core::parallel_for;

namespace {

struct ThreadCount {
  explicit ThreadCount(int n) : saved(torch::get_num_threads()) { torch::set_num_threads(n); }
  ~ThreadCount() { torch::set_num_threads(saved); }
  int saved;
};

}  // namespace

TEST_CASE("parallel_for runs its chunks on as many threads as LibTorch has", "[threads]") {
#if !defined(__GNUC__) || defined(__clang__)
  if (!motion::core::parallel_loops_enabled()) {
    WARN("built without OpenMP (libmotion/CMakeLists.txt: GCC only): parallel_for is serial");
    return;
  }
#endif
  REQUIRE(motion::core::parallel_loops_enabled());  // GCC builds it with OpenMP
  ThreadCount two(2);
  // Two chunks that each wait (at most 5 s) until both have started: only two threads at once
  // see both arrive; chunks run one after the other see one.
  std::atomic<int> arrived{0};
  std::mutex m;
  std::set<std::thread::id> ids;
  std::vector<int> saw(2, 0);
  parallel_for(0, 2, 1, [&](int64_t b, int64_t e) {
    for (int64_t i = b; i < e; ++i) {
      {
        std::lock_guard<std::mutex> lock(m);
        ids.insert(std::this_thread::get_id());
      }
      ++arrived;
      const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(5);
      while (arrived.load() < 2 && std::chrono::steady_clock::now() < until) std::this_thread::yield();
      saw[static_cast<size_t>(i)] = arrived.load();
    }
  });
  CHECK(ids.size() == 2);
  CHECK(saw == std::vector<int>{2, 2});
  // The region is LibTorch's own: inside a chunk its operators would run inline (a parallel
  // region, or a team of one under TSan's threads) and the chunk has its thread number; a
  // second OpenMP runtime, or none, would show neither.
  std::vector<int> inline_ops(2, 0), number(2, -1);
  parallel_for(0, 2, 1, [&](int64_t b, int64_t) {
    inline_ops[static_cast<size_t>(b)] = at::in_parallel_region() || at::get_num_threads() == 1;
    number[static_cast<size_t>(b)] = at::get_thread_num();
  });
  CHECK(inline_ops == std::vector<int>{1, 1});
  CHECK(number == std::vector<int>{0, 1});
}

TEST_CASE("parallel_for visits every index once; grain and nesting", "[threads]") {
  ThreadCount two(2);
  for (int64_t grain : {1, 10, 1000, 5000}) {
    INFO("grain " << grain);
    std::vector<std::atomic<int>> hits(1003);
    std::atomic<int64_t> chunks{0}, smallest{1 << 30};
    parallel_for(3, 1003, grain, [&](int64_t b, int64_t e) {
      ++chunks;
      int64_t s = smallest.load();
      while (e - b < s && !smallest.compare_exchange_weak(s, e - b)) {
      }
      for (int64_t i = b; i < e; ++i) ++hits[static_cast<size_t>(i)];
    });
    for (int64_t i = 0; i < 1003; ++i) CHECK(hits[static_cast<size_t>(i)].load() == (i >= 3 ? 1 : 0));
    // At most one chunk per thread, and none below the grain unless it is all the work.
    CHECK(chunks.load() <= 2);
    CHECK(smallest.load() >= std::min<int64_t>(grain, 1000));
  }
  // Inside a parallel region a nested loop runs inline, on the calling thread.
  std::atomic<int> foreign{0};
  parallel_for(0, 2, 1, [&](int64_t, int64_t) {
    const auto me = std::this_thread::get_id();
    parallel_for(0, 100, 1, [&](int64_t, int64_t) {
      if (std::this_thread::get_id() != me) ++foreign;
    });
  });
  CHECK(foreign.load() == 0);
  // Empty and reversed ranges call nothing.
  int calls = 0;
  parallel_for(5, 5, 1, [&](int64_t, int64_t) { ++calls; });
  parallel_for(7, 2, 1, [&](int64_t, int64_t) { ++calls; });
  CHECK(calls == 0);
}

TEST_CASE("parallel_for rethrows a chunk's exception after the loop", "[threads]") {
  ThreadCount two(2);
  std::atomic<int> done{0};
  CHECK_THROWS_AS(parallel_for(0, 2, 1,
                               [&](int64_t b, int64_t) {
                                 if (b == 0) throw motion::ParseError("x.csv", 3, "bad");
                                 std::this_thread::sleep_for(std::chrono::milliseconds(100));
                                 ++done;
                               }),
                  motion::ParseError);
  CHECK(done.load() == 1);  // the other chunk ended before the exception came back
}
