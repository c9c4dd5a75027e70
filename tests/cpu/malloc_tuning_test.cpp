// cpu::tune_malloc against glibc's own accounting (mallinfo2): after it, blocks of 31 MB come
// from the heap, not from mmap() of their own (glibc's default threshold is 128 kB, raised only
// by freeing larger mmap()ed blocks), and freeing three of them (93 MB, more than glibc's own
// trim threshold can reach, 64 MB) does not trim the heap.
#include <catch2/catch.hpp>
#include <malloc.h>

#include <cstdlib>
#include <cstring>

#include "libmotion/cpu/malloc_tuning.h"

TEST_CASE("tune_malloc keeps large blocks in the heap", "[cpu][malloc]") {
  const auto t = motion::cpu::tune_malloc();
  CHECK(motion::cpu::malloc_tuning().description == t.description);
  CHECK(motion::cpu::tune_malloc().description == t.description);  // once per process
  if (t.description == "sanitizer allocator" || std::getenv("MOTION_MALLOC") != nullptr ||
      std::getenv("GLIBC_TUNABLES") != nullptr) {
    WARN("malloc not tuned here (" << t.description << "): the heap checks are left out");
    return;
  }
  REQUIRE(t.applied);
  CHECK(t.description == "mmap_threshold=33554432 trim_threshold=1073741824 top_pad=268435456");

  constexpr size_t kBytes = 31u << 20;
  // Called through volatile pointers, so that the compiler cannot drop the unused blocks.
  void* (*volatile alloc)(size_t) = std::malloc;
  void (*volatile release)(void*) = std::free;
  const struct mallinfo2 before = mallinfo2();
  char* p[3];
  for (auto*& q : p) {
    q = static_cast<char*>(alloc(kBytes));
    REQUIRE(q != nullptr);
    std::memset(q, 1, kBytes);
  }
  const struct mallinfo2 held = mallinfo2();
  CHECK(held.hblks == before.hblks);                     // no mmap()ed block of their own
  CHECK(held.uordblks >= before.uordblks + 3 * kBytes);  // in the heap's use
  for (auto* q : p) release(q);
  const struct mallinfo2 after = mallinfo2();
  CHECK(after.arena >= held.arena);      // the heap was not trimmed
  CHECK(after.fordblks >= 3 * kBytes);   // the blocks are free for the next requests
}
