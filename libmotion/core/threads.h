#pragma once
// Thread settings of LibTorch, as configuration. LibTorch's intra-op threads (core::parallel_for,
// which libmotion's own loops use too) are the one threading mechanism of the library; OpenBLAS
// runs threads of its own beside them (cpu/blas_threads.h). Defaults: the fastest measured on
// the 2-core reference machine for each thesis network (network_thread_defaults()), printed
// by `motion info`.
#include <string>
#include <utility>
#include <vector>

#include "libmotion/core/config.h"

namespace motion::core {

struct ThreadConfig {
  int intra_op = 1;  // torch::set_num_threads
  int inter_op = 1;  // torch::set_num_interop_threads (only before any parallel work)

  // keys: intra_op, inter_op
  static ThreadConfig from_config(const ConfigNode& node);
  // Environment overrides: MOTION_INTRA_OP_THREADS, MOTION_INTER_OP_THREADS.
  static ThreadConfig from_env(ThreadConfig base);
  static ThreadConfig from_env() { return from_env(ThreadConfig()); }
  void validate() const;
  // Sets the thread counts.
  void apply() const;
  std::string to_string() const;
};

// (network, intra-op threads): the default intra-op thread count of each thesis network's
// training step, as measured (docs/performance.md, "Threads").
const std::vector<std::pair<std::string, int>>& network_thread_defaults();
// The default for a network of kind `kind` (nn::Network::kind(): "regressor" stands for all
// regressor_* rows, which agree); 1 for a kind the table does not list.
int network_intra_op_default(const std::string& kind);

// The BLAS library actually mapped into this process (from /proc/self/maps), as a path,
// or "unknown".
std::string loaded_blas_path();
// A short name for it: "openblas-pthread", "openblas", "reference", "mkl", or "unknown".
std::string loaded_blas_name();

}  // namespace motion::core
