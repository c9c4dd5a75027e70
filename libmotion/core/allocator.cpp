#include "libmotion/core/allocator.h"

#include <c10/core/Allocator.h>
#include <c10/core/CPUAllocator.h>
#include <c10/core/impl/alloc_cpu.h>

#include <cstdlib>
#include <map>
#include <mutex>
#include <unordered_map>
#include <vector>

#include "libmotion/core/error.h"

namespace motion::core {
namespace {

constexpr size_t kAlignment = 64;  // as LibTorch's CPU allocator (gAlignment)
constexpr size_t kKb = 1024, kMb = 1024 * 1024;

size_t size_class(size_t n) {
  const size_t step = n <= 16 * kMb ? 64 * kKb : 2 * kMb;
  return (n + step - 1) / step * step;
}

class CachingAllocator final : public c10::Allocator {
 public:
  explicit CachingAllocator(c10::Allocator* fallback) : fallback_(fallback) {}

  void configure(size_t max_cached, size_t min_block) {
    std::vector<void*> drop;
    {
      std::lock_guard<std::mutex> lock(mu_);
      max_cached_ = max_cached;
      min_block_ = min_block;
      trim_locked(max_cached_, drop);
    }
    for (void* p : drop) std::free(p);
  }

  c10::DataPtr allocate(size_t n) const override {
    if (n < min_block_) return fallback_->allocate(n);
    const size_t bytes = size_class(n);
    void* ptr = nullptr;
    {
      std::lock_guard<std::mutex> lock(mu_);
      ++stats_.allocations;
      auto it = free_.find(bytes);
      if (it != free_.end() && !it->second.empty()) {
        ptr = it->second.back();
        it->second.pop_back();
        cached_ -= bytes;
        ++stats_.reused;
      }
      live_ += bytes;
    }
    if (!ptr) {
      if (posix_memalign(&ptr, kAlignment, bytes) != 0 || !ptr) {
        std::lock_guard<std::mutex> lock(mu_);
        live_ -= bytes;
        throw std::bad_alloc();
      }
    }
    {
      std::lock_guard<std::mutex> lock(mu_);
      sizes_[ptr] = bytes;
    }
    // The context is the pointer itself, as c10::Allocator::raw_allocate requires (oneDNN's
    // quantized kernels allocate their buffers through it); the size class is in sizes_.
    return {ptr, ptr, &CachingAllocator::release, c10::Device(c10::DeviceType::CPU)};
  }

  // Also the raw deleter: raw_deallocate hands it blocks of the fallback allocator too (those
  // under min_block_), which are not in sizes_ and go back to the fallback.
  c10::DeleterFnPtr raw_deleter() const override { return &CachingAllocator::release; }

  static void release(void* ptr) { instance()->give_back(ptr); }

  void give_back(void* ptr) {
    bool keep = false;
    size_t bytes = 0;
    {
      std::lock_guard<std::mutex> lock(mu_);
      const auto it = sizes_.find(ptr);
      if (it != sizes_.end()) {
        bytes = it->second;
        sizes_.erase(it);
        live_ -= bytes;
        if (cached_ + bytes <= max_cached_) {
          free_[bytes].push_back(ptr);
          cached_ += bytes;
          keep = true;
        }
      }
    }
    if (bytes == 0) {  // a block of the fallback allocator
      if (const c10::DeleterFnPtr d = fallback_->raw_deleter()) d(ptr);
      else c10::free_cpu(ptr);
      return;
    }
    if (!keep) std::free(ptr);
  }

  void release_all() {
    std::vector<void*> drop;
    {
      std::lock_guard<std::mutex> lock(mu_);
      trim_locked(0, drop);
    }
    for (void* p : drop) std::free(p);
  }

  AllocatorStats stats() const {
    std::lock_guard<std::mutex> lock(mu_);
    AllocatorStats s = stats_;
    s.cached_bytes = static_cast<int64_t>(cached_);
    s.live_bytes = static_cast<int64_t>(live_);
    return s;
  }

  c10::Allocator* fallback() const { return fallback_; }

  // The one instance (never destroyed: tensors may be freed during static destruction).
  static CachingAllocator*& instance() {
    static CachingAllocator* p = nullptr;
    return p;
  }

 private:
  void trim_locked(size_t limit, std::vector<void*>& drop) {  // largest classes first
    for (auto it = free_.rbegin(); it != free_.rend() && cached_ > limit; ++it) {
      while (!it->second.empty() && cached_ > limit) {
        drop.push_back(it->second.back());
        it->second.pop_back();
        cached_ -= it->first;
      }
    }
  }

  c10::Allocator* fallback_;
  mutable std::mutex mu_;
  mutable std::map<size_t, std::vector<void*>> free_;
  mutable std::unordered_map<void*, size_t> sizes_;  // blocks in use: their size class
  mutable size_t cached_ = 0, live_ = 0;
  mutable AllocatorStats stats_;
  size_t max_cached_ = 1024 * kMb, min_block_ = 256 * kKb;
};

std::mutex g_install;
std::string g_summary = "LibTorch default";

int64_t parse_env_int(const char* name, int64_t lo, int64_t hi) {
  const char* v = std::getenv(name);
  char* end = nullptr;
  const long long x = std::strtoll(v, &end, 10);
  if (end == v || *end != '\0' || x < lo || x > hi)
    throw UsageError(std::string(name) + ": expected a whole number from " + std::to_string(lo) + " to " +
                     std::to_string(hi) + ", got '" + v + "'");
  return x;
}

}  // namespace

AllocatorConfig AllocatorConfig::from_env(AllocatorConfig base) {
  if (const char* m = std::getenv("MOTION_MALLOC")) {
    const std::string v = m;
    if (v == "system") base.caching = false;
    else if (v == "caching" || v.empty()) base.caching = true;
    else throw UsageError("MOTION_MALLOC: expected 'caching' or 'system', got '" + v + "'");
  }
  if (std::getenv("MOTION_MALLOC_KEEP_MB")) base.max_cached_mb = parse_env_int("MOTION_MALLOC_KEEP_MB", 0, 1 << 20);
  return base;
}

std::string install_caching_allocator(const AllocatorConfig& config) {
  if (config.max_cached_mb < 0 || config.min_block_kb < 1)
    throw UsageError("allocator: max_cached_mb must be >= 0 and min_block_kb >= 1");
  std::lock_guard<std::mutex> lock(g_install);
  auto*& inst = CachingAllocator::instance();
  if (!config.caching) {
    if (inst) {
      c10::SetAllocator(c10::DeviceType::CPU, inst->fallback(), 2);
      // Blocks still in use come back to the instance later: keep none of them.
      inst->configure(0, static_cast<size_t>(config.min_block_kb) * kKb);
    }
    g_summary = "LibTorch default";
    return g_summary;
  }
  if (!inst) inst = new CachingAllocator(c10::GetAllocator(c10::DeviceType::CPU));
  inst->configure(static_cast<size_t>(config.max_cached_mb) * kMb, static_cast<size_t>(config.min_block_kb) * kKb);
  c10::SetAllocator(c10::DeviceType::CPU, inst, 2);
  g_summary = "caching (blocks >= " + std::to_string(config.min_block_kb) + " KB, up to " +
              std::to_string(config.max_cached_mb) + " MB kept)";
  return g_summary;
}

std::string allocator_summary() {
  std::lock_guard<std::mutex> lock(g_install);
  return g_summary;
}

AllocatorStats allocator_stats() {
  auto* inst = CachingAllocator::instance();
  return inst ? inst->stats() : AllocatorStats{};
}

void release_cached_memory() {
  if (auto* inst = CachingAllocator::instance()) inst->release_all();
}

}  // namespace motion::core
