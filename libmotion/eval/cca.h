#pragma once
// Linear CCA and local CCA, the thesis's main correlation metric (thesis eq. 3.7; docs/cca.md;
// after Haag & Shimodaira 2016).
//
// Linear CCA: for sequences X [T, dx], Y [T, dy] (rows = frames), centred, with
//   Σxx = X̄ᵀX̄/(T−1) + reg·I, Σyy likewise, Σxy = X̄ᵀȲ/(T−1),
//   T = Σxx^{-1/2} Σxy Σyy^{-1/2} = U S Vᵀ,  A = Σxx^{-1/2} U_k,  B = Σyy^{-1/2} V_k,
// the canonical correlations are S_k (descending). With reg = 0 the projections X̄A, ȲB have
// unit variance. Computed in float64 (linalg::cca_decompose); eigenvalues of Σ below 1e-12·λmax
// are treated as zero, so constant or duplicated columns carry no correlation.
//
// Local CCA: A, B fitted once on the whole pair; windows of `window` frames starting at
// frame 0 and every `hop` frames, full windows only (starts 0, hop, 2·hop, ... while
// start + window ≤ T); in each window the Pearson correlation of every projected pair
// (X̄A_i, ȲB_i), i = 1..k; the score is the mean over all windows and all k pairs.
// A pair whose projection is constant inside a window (no variance, Pearson undefined)
// counts as correlation 0 there.
#include <torch/types.h>

#include <cstdint>
#include <utility>

namespace motion::eval {

class LinearCca {
 public:
  // Fits on X [T, dx] and Y [T, dy] (same T > max(dx, dy); ShapeError otherwise).
  // k = 0 → min(dx, dy); reg ≥ 0 is added to both auto-covariances (0 for analysis).
  LinearCca& fit(const torch::Tensor& x, const torch::Tensor& y, int64_t k = 0, double reg = 0);

  bool fitted() const { return a_.defined(); }
  int64_t k() const;
  const torch::Tensor& a() const { return a_; }                        // [dx, k] float64
  const torch::Tensor& b() const { return b_; }                        // [dy, k] float64
  const torch::Tensor& mean_x() const { return mean_x_; }              // [dx]
  const torch::Tensor& mean_y() const { return mean_y_; }              // [dy]
  const torch::Tensor& correlations() const { return correlations_; }  // [k], descending

  // Canonical variates (X − mean_x)·A [T', k] and (Y − mean_y)·B, float64. Any number of
  // rows; the column count must match the fit (ShapeError otherwise).
  torch::Tensor transform_x(const torch::Tensor& x) const;
  torch::Tensor transform_y(const torch::Tensor& y) const;
  std::pair<torch::Tensor, torch::Tensor> transform(const torch::Tensor& x,
                                                    const torch::Tensor& y) const;

 private:
  torch::Tensor a_, b_, mean_x_, mean_y_, correlations_;
};

struct LocalCcaOptions {
  int64_t window = 300;  // frames per window (thesis: 300 = 3 s at 100 fps)
  int64_t hop = 150;     // frames between window starts (50 % overlap)
  int64_t k = 0;         // canonical pairs; 0 = min(dx, dy)
  double reg = 0;        // covariance regulariser of the global fit
  void validate() const;  // UsageError unless window ≥ 2, hop ≥ 1, k ≥ 0, reg ≥ 0
};

struct LocalCcaResult {
  double score = 0;          // mean Pearson correlation over windows and pairs (eq. 3.7)
  int64_t windows = 0;       // number of full windows
  torch::Tensor per_window;  // [windows, k] float64 Pearson correlation per window and pair
  torch::Tensor correlations;  // [k] global canonical correlations of the fit
};

// Local CCA of X [T, dx] and Y [T, dy] with A, B fitted on this pair. ShapeError when the
// rows differ or T < window (no full window).
LocalCcaResult local_cca(const torch::Tensor& x, const torch::Tensor& y,
                         const LocalCcaOptions& options = {});

// Local CCA with projections fitted elsewhere (options.k and options.reg are ignored).
LocalCcaResult local_cca(const LinearCca& fitted, const torch::Tensor& x, const torch::Tensor& y,
                         const LocalCcaOptions& options = {});

}  // namespace motion::eval
