#pragma once
// The BLAS library's own thread count. LibTorch's intra-op setting does not reach the BLAS
// that Debian's LibTorch loads (OpenBLAS-pthread, core/threads.h loaded_blas_name()): OpenBLAS
// runs its own threads, one per CPU unless OPENBLAS_NUM_THREADS says otherwise.

namespace motion::cpu {

// OpenBLAS's thread count now; 0 if the loaded BLAS is not OpenBLAS.
int blas_threads();

// Sets it (values < 1 mean 1); does nothing if the loaded BLAS is not OpenBLAS.
// Process-wide: products that other threads run meanwhile see the same count.
void set_blas_threads(int threads);

// Sets the BLAS thread count for a scope and restores it on exit.
class BlasThreadsGuard {
 public:
  explicit BlasThreadsGuard(int threads) : saved_(blas_threads()) {
    if (saved_ > 0 && saved_ != threads) set_blas_threads(threads);
  }
  ~BlasThreadsGuard() {
    if (saved_ > 0 && blas_threads() != saved_) set_blas_threads(saved_);
  }
  BlasThreadsGuard(const BlasThreadsGuard&) = delete;
  BlasThreadsGuard& operator=(const BlasThreadsGuard&) = delete;

 private:
  int saved_;
};

}  // namespace motion::cpu
