#pragma once
// Canonical correlation analysis of two views in closed form (docs/cca.md), the linear algebra
// shared by the CCA term of the CCCAE objective (thesis eq. 3.1 / 5.6, nn/cca_loss.h) and the
// local-CCA metric (thesis eq. 3.7, eval/cca.h), so that neither depends on the other's module.
//
// For views H1 [m, o1], H2 [m, o2] (m rows = frames), centred as H̄1, H̄2:
//   Σ11 = H̄1ᵀH̄1/(m−1) + r1·I,  Σ22 = H̄2ᵀH̄2/(m−1) + r2·I,  Σ12 = H̄1ᵀH̄2/(m−1),
//   T = Σ11^{-1/2} Σ12 Σ22^{-1/2} = U·S·Vᵀ;  correlations = S (descending),
//   A = Σ11^{-1/2}·U_k, B = Σ22^{-1/2}·V_k (projections of the centred views).
// Computed in float64 whatever the input dtype. Inverse square roots come from eigh of the
// regularised covariances; eigenvalues below kCcaEigenFloor·λmax are treated as zero
// (pseudo-inverse), so a constant or duplicated column adds no correlation and no NaN even
// with r = 0.
#include <torch/types.h>

#include <cstdint>

namespace motion::linalg {

// Relative eigenvalue floor of the covariance inverse square roots (see above).
constexpr double kCcaEigenFloor = 1e-12;

// The closed-form CCA of two views, float64, without autograd.
struct CcaDecomposition {
  torch::Tensor mean1;         // [o1] column means of H1
  torch::Tensor mean2;         // [o2]
  torch::Tensor a;             // [o1, k] A = Σ11^{-1/2} U_k (projections of the centred H1)
  torch::Tensor b;             // [o2, k] B = Σ22^{-1/2} V_k
  torch::Tensor correlations;  // [k] canonical correlations, descending
};

// Resolves k (0 → min(o1, o2)) and checks shapes: both 2-D, same number of rows m,
// m > max(o1, o2) (a smaller batch makes the centred covariance singular: ShapeError naming
// m, o1 and o2), 0 ≤ k ≤ min(o1, o2), r1, r2 ≥ 0 and finite. `what` prefixes the messages.
int64_t cca_check(const torch::Tensor& h1, const torch::Tensor& h2, int64_t k, double r1,
                  double r2, const char* what = "cca");

// CCA of H1 [m, o1] and H2 [m, o2] (any floating dtype; computed in float64). k = 0 → min.
// Note m ≤ o1 + o2 lets the two column spans meet, which makes some correlations trivially 1.
CcaDecomposition cca_decompose(const torch::Tensor& h1, const torch::Tensor& h2, int64_t k = 0,
                               double r1 = 0, double r2 = 0);

// The solution for views already centred (float64 [m, o1], [m, o2]; k resolved by cca_check).
// ShapeError (prefixed `what`) when a view holds NaN or Inf. fast: a view wider than 128
// columns whose ridge keeps every eigenvalue above the floor is whitened through its Cholesky
// factor instead of eigh — the same correlations, and A, B up to a rotation the SVD absorbs;
// what the loss needs, which uses A and B only through the correlations and their gradient.
struct CentredCca {
  torch::Tensor a, b, rho;  // [o1, k], [o2, k], [k]
};
CentredCca cca_of_centred(const torch::Tensor& c1, const torch::Tensor& c2, int64_t k, double r1,
                          double r2, const char* what, bool fast = false);

// Σ^{-1/2} of a symmetric positive semi-definite float64 matrix by eigh; eigenvalues at or
// below kCcaEigenFloor·λmax are dropped (their directions map to 0).
torch::Tensor inv_sqrt_psd(const torch::Tensor& s);

}  // namespace motion::linalg
