#pragma once
// Fréchet Gesture Distance and diversity (docs/metrics.md; Yoon et al. 2020, "Speech gesture
// generation from the trimodal context", ACM TOG; GENEA 2022 reports FGD in a learned feature
// space and on raw motion).
//
// A stream x [T, D] is cut into chunks of L frames starting at 0, h, 2h, … (every chunk whole;
// L = 30, 60 or 90 in GENEA), each flattened frame-major to [L·D]. Features are the chunks
// themselves (raw FGD) or their codes in a learned space: any core::ChunkEncoder, in GENEA the
// bottleneck of a motion autoencoder over L-frame chunks (models/fgd_ae.yaml, trained by
// `motion train`, loaded by train::load_chunk_encoder), applied to the chunks standardised with
// the run's motion statistics.
//
// Fréchet distance between the Gaussians N(μ1, Σ1), N(μ2, Σ2) fitted to two feature sets
// (mean and covariance with N − 1, as numpy.cov):
//   d² = ‖μ1 − μ2‖² + tr Σ1 + tr Σ2 − 2 tr (Σ1 Σ2)^{1/2}
// with tr (Σ1 Σ2)^{1/2} = Σ_i sqrt(λ_i(S Σ2 S)), S = Σ1^{1/2} (symmetric eigendecompositions;
// Σ1 Σ2 = S (S Σ2 S) S⁻¹ has the same eigenvalues, all ≥ 0), which stays exact for singular or
// near-singular covariances (fewer chunks than dimensions). Negative eigenvalues of rounding
// size are taken as 0. FGD is d² (the convention of the FID/FGD papers).
//
// Diversity: the mean Euclidean distance over all pairs of chunks (in the same space), of the
// prediction and of the reference.
#include <torch/types.h>

#include <cstdint>
#include <memory>
#include <string>

#include "libmotion/core/normalizer.h"
#include "libmotion/core/chunk_encoder.h"

namespace motion::eval {

// Chunks of x [T, D]: [N, length·D] float64, N = ⌊(T − length)/hop⌋ + 1 (0 when T < length).
torch::Tensor motion_chunks(const torch::Tensor& x, int64_t length, int64_t hop);

struct GaussianStats {
  torch::Tensor mean;  // [D] float64
  torch::Tensor cov;   // [D, D] float64, divided by N − 1
  int64_t count = 0;
};

// features [N, D] with N ≥ 2 (ShapeError otherwise, and for non-finite values).
GaussianStats gaussian_stats(const torch::Tensor& features);

// d² between two Gaussians of the same dimension (ShapeError otherwise).
double frechet_distance(const GaussianStats& a, const GaussianStats& b);
double frechet_distance(const torch::Tensor& features_a, const torch::Tensor& features_b);

// Mean pairwise Euclidean distance of the rows of items [N, F], N ≥ 2 (ShapeError otherwise).
double mean_pairwise_distance(const torch::Tensor& items);

// The learned feature space: a chunk encoder applied to standardised chunks.
class FgdExtractor {
 public:
  // norm may be unfitted (no standardisation); fitted, it must have the encoder's dims
  // (ShapeError otherwise). UsageError for an encoder without a function or with a size < 1.
  FgdExtractor(core::ChunkEncoder encoder, core::Normalizer norm);

  int64_t chunk_length() const { return encoder_.window; }  // L
  int64_t dims() const { return encoder_.dims; }            // D per frame
  int64_t feature_dims() const { return encoder_.codes; }   // code size
  // Codes of the chunks of x [T, D] (D = dims(), ShapeError otherwise): [N, feature_dims()] float64.
  torch::Tensor features(const torch::Tensor& x, int64_t hop) const;

 private:
  core::ChunkEncoder encoder_;
  core::Normalizer norm_;
};

struct FgdResult {
  double fgd = 0;
  int64_t ref_chunks = 0, pred_chunks = 0, feature_dims = 0;
  double diversity_ref = 0, diversity_pred = 0;
};

// FGD and diversity of two feature sets (rows = chunks).
FgdResult compare_features(const torch::Tensor& ref_features, const torch::Tensor& pred_features);

}  // namespace motion::eval
