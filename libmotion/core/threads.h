#pragma once
// Thread settings of LibTorch, as configuration. Defaults measured on the 2-core reference
// machine with OpenBLAS-pthread (docs/performance.md): one intra-op thread was fastest for
// LSTM training steps (two made them 3.5x slower), so 1 is the default; element-wise heavy
// work may gain from 2.
#include <string>

#include "libmotion/core/config.h"

namespace motion::core {

struct ThreadConfig {
  int intra_op = 1;  // torch::set_num_threads
  int inter_op = 1;  // torch::set_num_interop_threads (only before any parallel work)
  // Threads of the fused Adam update (train/optim.h; set_optimizer_threads below): a
  // memory-bound loop that runs between backward and the next forward, when LibTorch and
  // OpenBLAS compute nothing, so its threads do not contend with theirs as a second intra-op
  // thread does. Default: 2, or 1 on a one-CPU machine (docs/performance.md).
  int optimizer = default_optimizer_threads();
  static int default_optimizer_threads();
  // Threads of the dense layers' fused element-wise passes (bias rows, tanh, tanh's gradient
  // with the bias gradient; nn/layers.h dense()), which run between the matrix products for
  // the same reason. Default: as optimizer.
  int elementwise = default_optimizer_threads();

  // keys: intra_op, inter_op, optimizer, elementwise
  static ThreadConfig from_config(const ConfigNode& node);
  // Environment overrides: MOTION_INTRA_OP_THREADS, MOTION_INTER_OP_THREADS,
  // MOTION_OPTIMIZER_THREADS, MOTION_ELEMENTWISE_THREADS.
  static ThreadConfig from_env(ThreadConfig base);
  static ThreadConfig from_env() { return from_env(ThreadConfig()); }
  void validate() const;
  // Sets the thread counts; the first call also applies the allocator settings from the
  // environment (core/allocator.h: the caching CPU allocator unless MOTION_MALLOC=system).
  void apply() const;
  std::string to_string() const;
};

// Threads of the fused Adam update for optimisers not given their own count (process-wide;
// ThreadConfig::default_optimizer_threads() unless set; apply() sets it). Values < 1 mean 1.
void set_optimizer_threads(int threads);
int optimizer_threads();
// Threads of the dense layers' element-wise passes (process-wide; as above).
void set_elementwise_threads(int threads);
int elementwise_threads();

// The BLAS library actually mapped into this process (from /proc/self/maps), as a path,
// or "unknown".
std::string loaded_blas_path();
// A short name for it: "openblas-pthread", "openblas", "reference", "mkl", or "unknown".
std::string loaded_blas_name();

}  // namespace motion::core
