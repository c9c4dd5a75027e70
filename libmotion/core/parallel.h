#pragma once
// libmotion's own parallel loops (the corpus generator's jobs, the AMPD scale rows, the fused
// Adam update, the fused loss's row loops) run through here: LibTorch's at::parallel_for on
// its intra-op threads (core/threads.h), so torch::set_num_threads governs them as it governs
// LibTorch's operators. at::parallel_for is a header-only template whose parallel region
// exists only where the including file is compiled with OpenMP; parallel.cpp is (libmotion/
// CMakeLists.txt), so no other file needs OpenMP and no public header needs LibTorch.
#include <cstdint>
#include <functional>

namespace motion::core {

// Splits [begin, end) into chunks of at least `grain` indices (fewer threads for less work)
// and calls body(chunk_begin, chunk_end) for each, on up to at::get_num_threads() threads.
// Runs inline, on the calling thread, when called from inside another parallel region. The
// first exception a chunk throws is rethrown here once every chunk has ended.
void parallel_for(int64_t begin, int64_t end, int64_t grain, const std::function<void(int64_t, int64_t)>& body);

// True when libmotion was compiled with OpenMP, i.e. parallel_for can use more than one thread.
bool parallel_loops_enabled();

}  // namespace motion::core
