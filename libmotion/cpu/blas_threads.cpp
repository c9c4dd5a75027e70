#include "libmotion/cpu/blas_threads.h"

#include <dlfcn.h>

#include <algorithm>

namespace motion::cpu {

namespace {

// OpenBLAS's thread functions, looked up in the process (LibTorch links the generic
// libblas.so.3, which Debian's alternatives point at OpenBLAS; scripts/setup.sh).
struct OpenBlas {
  int (*get)() = nullptr;
  void (*set)(int) = nullptr;
  OpenBlas() {
    get = reinterpret_cast<int (*)()>(dlsym(RTLD_DEFAULT, "openblas_get_num_threads"));
    set = reinterpret_cast<void (*)(int)>(dlsym(RTLD_DEFAULT, "openblas_set_num_threads"));
    if (!get || !set) get = nullptr, set = nullptr;
  }
};

const OpenBlas& openblas() {
  static const OpenBlas o;
  return o;
}

}  // namespace

int blas_threads() { return openblas().get ? openblas().get() : 0; }

void set_blas_threads(int threads) {
  if (openblas().set) openblas().set(std::max(1, threads));
}

}  // namespace motion::cpu
