#pragma once
// A caching CPU allocator for LibTorch tensors (docs/performance.md, "Memory allocator").
//
// LibTorch's CPU tensors come straight from the C library's malloc. glibc serves requests
// above its mmap threshold (dynamic, at most 32 MB) with fresh mmap(2) pages and unmaps them on
// free, so a training step that allocates and frees the same large buffers every step (a
// 4096 x 2048 float weight gradient is 33.5 MB) pays a page fault and a kernel page clear for
// every 4 KB of them, every step; below the threshold, aligned allocations fragment the heap
// and have the same effect. install_caching_allocator() puts an allocator in front of
// LibTorch's own (c10::SetAllocator for the CPU device): blocks of at least `min_block_kb` are
// kept on free, by size class, and handed out again for a request of the same class; smaller
// requests go to LibTorch's allocator unchanged. At most `max_cached_mb` of free blocks are kept;
// beyond it freed blocks go back to the system. Size classes: multiples of 64 KB up to 16 MB,
// then multiples of 2 MB (at most 1/4 of a block unused at 256 KB, 1/8 above 16 MB).
//
// Environment: MOTION_MALLOC=system leaves LibTorch's allocator alone; MOTION_MALLOC_KEEP_MB=N
// sets max_cached_mb.
#include <cstddef>
#include <cstdint>
#include <string>

namespace motion::core {

struct AllocatorConfig {
  bool caching = true;           // false: LibTorch's own allocator only
  int64_t max_cached_mb = 1024;  // free blocks kept for reuse, at most
  int64_t min_block_kb = 256;    // smaller requests are not cached

  static AllocatorConfig from_env(AllocatorConfig base);
  static AllocatorConfig from_env() { return from_env(AllocatorConfig()); }
};

// Installs (or reconfigures) the caching allocator as the CPU allocator of LibTorch; with
// caching = false restores LibTorch's. Tensors allocated before keep their own deleters, so it
// may be called at any time. Returns a one-line description for logs and `motion info`.
std::string install_caching_allocator(const AllocatorConfig& config = AllocatorConfig::from_env());

// The description of the allocator in use ("LibTorch default" before any install).
std::string allocator_summary();

struct AllocatorStats {
  int64_t allocations = 0;   // cached-size requests served
  int64_t reused = 0;        // of them, served from the cache
  int64_t cached_bytes = 0;  // free blocks held now
  int64_t live_bytes = 0;    // cached-size blocks in use now
};
AllocatorStats allocator_stats();
// Returns every cached free block to the system.
void release_cached_memory();

}  // namespace motion::core
