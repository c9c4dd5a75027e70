#include "libmotion/core/parallel.h"

#include <pthread.h>
#include <sched.h>
#include <unistd.h>
#include <immintrin.h>

#include <algorithm>
#include <atomic>
#include <condition_variable>
#include <mutex>
#include <system_error>
#include <thread>
#include <vector>

namespace motion::core {

namespace {

// The CPUs this thread may run on, minus the one it runs on now; false if that leaves none.
bool others_than_current(cpu_set_t& set) {
  CPU_ZERO(&set);
  if (pthread_getaffinity_np(pthread_self(), sizeof(set), &set) != 0) return false;
  const int here = sched_getcpu();
  if (here < 0) return false;
  CPU_CLR(here, &set);
  return CPU_COUNT(&set) > 0;
}

// Helper threads that wait on a condition variable between calls. Starting and pinning a
// thread for every call cost ~150 µs on the reference machine (moving a new thread to another
// CPU is the expensive part), handing work to a waiting one 30–40 µs (BM_HelperCall): the
// dense layers make a dozen calls of 0.2–2 ms per training step. Never destroyed: the helpers wait until the process exits.
class Pool {
 public:
  // Runs work() on the caller and on `helpers` helpers; false if the pool is in use by another
  // thread (the caller then runs everything itself).
  bool run(int helpers, const std::function<void()>& work) {
    std::unique_lock<std::mutex> call(call_mu_, std::try_to_lock);
    if (!call.owns_lock()) return false;
    if (pid_ != getpid()) reset();  // a forked child has none of the parent's threads
    grow(helpers);
    helpers = std::min<int>(helpers, static_cast<int>(threads_));
    keep_off_caller();
    {
      std::lock_guard<std::mutex> lock(mu_);
      job_ = &work;
      wanted_ = helpers;
      pending_ = helpers;
      ++generation_;
    }
    if (helpers > 0) start_.notify_all();
    work();
    // The shares are balanced, so the helpers finish about when the caller does: wait for them
    // spinning first (a bounded number of pause instructions). A caller that slept here would often wake up on another
    // CPU, and the helpers would have to be moved (keep_off_caller).
    for (int i = 0; i < 20000 && pending_.load(std::memory_order_acquire) > 0; ++i) _mm_pause();
    std::unique_lock<std::mutex> lock(mu_);
    done_.wait(lock, [this] { return pending_.load(std::memory_order_acquire) == 0; });
    job_ = nullptr;
    return true;
  }

 private:
  void reset() {
    pid_ = getpid();
    threads_ = 0;
    generation_ = 0;
    handles_.clear();
    pinned_off_ = -1;
  }

  // The helpers run on CPUs other than the caller's: left to itself the scheduler may place a
  // woken thread beside the one that woke it when the other cores look busy (OpenBLAS's idle
  // threads spin). Moving a thread costs ~150 µs, so it is done again only when the caller
  // itself has moved to another CPU.
  void keep_off_caller() {
    const int here = sched_getcpu();
    if (here < 0 || here == pinned_off_) return;
    cpu_set_t others;
    if (!others_than_current(others)) return;
    for (pthread_t h : handles_) pthread_setaffinity_np(h, sizeof(others), &others);
    pinned_off_ = here;
  }

  void grow(int helpers) {
    if (static_cast<int>(threads_) >= helpers) return;
    pinned_off_ = -1;  // the new helpers are pinned by keep_off_caller()
    while (static_cast<int>(threads_) < helpers) {
      const int index = static_cast<int>(threads_);
      uint64_t seen = 0;  // the calls before this one are not the helper's
      {
        std::lock_guard<std::mutex> lock(mu_);
        seen = generation_;
      }
      try {
        std::thread t([this, index, seen] { loop(index, seen); });
        handles_.push_back(t.native_handle());
        t.detach();
      } catch (const std::system_error&) {
        return;  // fewer helpers: the callers' work is shared among those that run
      }
      ++threads_;
    }
  }

  void loop(int index, uint64_t seen) {
    for (;;) {
      const std::function<void()>* job = nullptr;
      {
        std::unique_lock<std::mutex> lock(mu_);
        start_.wait(lock, [&] { return generation_ != seen; });
        seen = generation_;
        if (index < wanted_) job = job_;
      }
      if (!job) continue;
      (*job)();
      if (pending_.fetch_sub(1, std::memory_order_acq_rel) == 1) {
        std::lock_guard<std::mutex> lock(mu_);  // so the notification cannot fall between the
        done_.notify_one();                     // caller's check and its wait
      }
    }
  }

  std::mutex call_mu_;  // one call at a time
  std::mutex mu_;
  std::condition_variable start_, done_;
  const std::function<void()>* job_ = nullptr;
  uint64_t generation_ = 0;
  int wanted_ = 0;
  std::atomic<int> pending_{0};
  size_t threads_ = 0;
  std::vector<pthread_t> handles_;
  int pinned_off_ = -1;  // the caller's CPU the helpers were last kept off
  pid_t pid_ = getpid();
};

Pool& pool() {
  static Pool* p = new Pool();  // never destroyed (see Pool)
  return *p;
}

}  // namespace

void parallel_chunks(int64_t chunks, int threads, const std::function<void(int64_t)>& chunk) {
  const int n = static_cast<int>(std::clamp<int64_t>(threads, 1, std::max<int64_t>(chunks, 1)));
  if (n == 1) {
    for (int64_t c = 0; c < chunks; ++c) chunk(c);
    return;
  }
  std::atomic<int64_t> next{0};
  const std::function<void()> work = [&chunk, &next, chunks] {
    for (int64_t c = next.fetch_add(1); c < chunks; c = next.fetch_add(1)) chunk(c);
  };
  if (!pool().run(n - 1, work)) work();
}

}  // namespace motion::core
