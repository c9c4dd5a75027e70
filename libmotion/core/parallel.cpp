#include "libmotion/core/parallel.h"

#include <ATen/Parallel.h>

#if defined(__SANITIZE_THREAD__)
#ifdef _OPENMP
#include <omp.h>
#endif

#include <algorithm>
#include <exception>
#include <mutex>
#include <thread>
#include <vector>
#endif

namespace motion::core {

#if defined(__SANITIZE_THREAD__)
namespace {
thread_local bool in_region = false;
}  // namespace

// Under ThreadSanitizer (scripts/sanitize.sh tsan) the chunks run on std::threads instead of
// OpenMP's: libgomp is not instrumented, so TSan cannot see the synchronisation of its fork and
// join and reports every value handed into the region as a race (40 reports for one FusedAdam
// test, among which a real race drowns; docs/fuzzing.md, "What TSan does not see"). Threads it
// creates and joins itself it can follow, so a race between two chunks is reported. The split
// is at::parallel_for's: min(threads, ceil(n / grain)) chunks of ceil(n / chunks) indices, and
// so is what a chunk sees: at::get_thread_num() is its index, and LibTorch's operators inside it
// run on one thread (OpenMP's team size for the chunk's thread set to 1), as they do inside an
// OpenMP region, where at::in_parallel_region() holds.
void parallel_for(int64_t begin, int64_t end, int64_t grain, const std::function<void(int64_t, int64_t)>& body) {
  if (begin >= end) return;
  const int64_t n = end - begin, threads = at::get_num_threads();
  if (n <= grain || n == 1 || threads <= 1 || in_region) {
    body(begin, end);
    return;
  }
  const int64_t g = std::max<int64_t>(grain, 1);
  const int64_t chunks = std::min<int64_t>(threads, (n + g - 1) / g);
  const int64_t size = (n + chunks - 1) / chunks;
  std::exception_ptr error;
  std::mutex m;
  auto run = [&](int64_t b, int64_t e) {
    in_region = true;
    at::internal::ThreadIdGuard id(static_cast<int>((b - begin) / size));
#ifdef _OPENMP
    at::internal::lazy_init_num_threads();  // a new thread's first LibTorch call would reset the team
    const int team = omp_get_max_threads();
    omp_set_num_threads(1);
#endif
    try {
      body(b, e);
    } catch (...) {
      std::lock_guard<std::mutex> lock(m);
      if (!error) error = std::current_exception();
    }
#ifdef _OPENMP
    omp_set_num_threads(team);
#endif
    in_region = false;
  };
  std::vector<std::thread> workers;
  auto join = [&] {
    for (auto& w : workers) w.join();
  };
  try {
    for (int64_t b = begin + size; b < end; b += size) workers.emplace_back(run, b, std::min(end, b + size));
  } catch (...) {  // a thread that cannot be started: the started ones end first
    join();
    throw;
  }
  run(begin, std::min(end, begin + size));
  join();
  if (error) std::rethrow_exception(error);
}
#else
void parallel_for(int64_t begin, int64_t end, int64_t grain, const std::function<void(int64_t, int64_t)>& body) {
  at::parallel_for(begin, end, grain, [&body](int64_t b, int64_t e) { body(b, e); });
}
#endif

bool parallel_loops_enabled() {
#if defined(_OPENMP) || defined(__SANITIZE_THREAD__)
  return true;
#else
  return false;
#endif
}

}  // namespace motion::core
