#pragma once
// A few threads of our own for memory- and element-bound loops that run while LibTorch and
// OpenBLAS compute nothing: the Adam update (train/adam_kernel.h) and the dense layers' bias,
// activation and activation-gradient passes (nn/dense_kernel.h). LibTorch's second intra-op
// thread contends with OpenBLAS's spinning threads (docs/performance.md); these threads sleep
// on a condition variable between calls.
#include <cstdint>
#include <functional>

namespace motion::core {

// Calls chunk(c) once for every c in [0, chunks), on up to `threads` threads: the caller and
// threads − 1 helpers of a process-wide pool, started when first needed on CPUs other than the
// caller's; returns when every chunk is done.
// Chunks are taken one at a time from a shared counter, so a thread that shares its core with
// another busy thread simply takes fewer; which thread runs a chunk varies from call to call,
// so a chunk's result must not depend on it. threads < 2 or chunks < 2: all on the caller; the
// same while another thread's call holds the pool, or if no helper can be started. chunk must
// not throw.
void parallel_chunks(int64_t chunks, int threads, const std::function<void(int64_t)>& chunk);

}  // namespace motion::core
