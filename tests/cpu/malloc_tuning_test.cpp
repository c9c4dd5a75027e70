// cpu::tune_malloc against glibc's own accounting (mallinfo2): after it, a 31 MB block comes
// from the heap, not from its own mmap() (glibc's default threshold is 128 kB, raised only by
// freeing larger mmap()ed blocks), and freeing it does not trim the heap.
#include <catch2/catch.hpp>
#include <malloc.h>

#include <cstdlib>
#include <cstring>

#include "libmotion/cpu/malloc_tuning.h"

TEST_CASE("tune_malloc keeps large blocks in the heap", "[cpu][malloc]") {
  REQUIRE(std::getenv("MOTION_MALLOC") == nullptr);
  const auto t = motion::cpu::tune_malloc();
  REQUIRE(t.applied);
  CHECK(t.description == "mmap_threshold=33554432 trim_threshold=1073741824 top_pad=268435456");
  CHECK(motion::cpu::malloc_tuning().description == t.description);
  CHECK(motion::cpu::tune_malloc().description == t.description);  // once per process

  constexpr size_t kBytes = 31u << 20;
  // Called through volatile pointers, so that the compiler cannot drop the unused block.
  void* (*volatile alloc)(size_t) = std::malloc;
  void (*volatile release)(void*) = std::free;
  const struct mallinfo2 before = mallinfo2();
  auto* p = static_cast<char*>(alloc(kBytes));
  REQUIRE(p != nullptr);
  std::memset(p, 1, kBytes);
  const struct mallinfo2 held = mallinfo2();
  CHECK(held.hblks == before.hblks);        // not an mmap()ed block of its own
  CHECK(held.uordblks >= before.uordblks + kBytes);  // in the heap's use
  release(p);
  const struct mallinfo2 after = mallinfo2();
  CHECK(after.arena >= held.arena);          // the heap was not trimmed
  CHECK(after.fordblks >= kBytes);           // the block is free for the next request
}
