#include "libmotion/core/parallel.h"

#include <ATen/Parallel.h>

namespace motion::core {

void parallel_for(int64_t begin, int64_t end, int64_t grain, const std::function<void(int64_t, int64_t)>& body) {
  at::parallel_for(begin, end, grain, [&body](int64_t b, int64_t e) { body(b, e); });
}

bool parallel_loops_enabled() {
#ifdef _OPENMP
  return true;
#else
  return false;
#endif
}

}  // namespace motion::core
