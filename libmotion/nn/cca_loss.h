#pragma once
// Deep-CCA loss (Andrew et al., ICML 2013; docs/cca.md), the CCA term of the CCCAE objective
// (thesis eq. 3.1 / 5.6): minus the sum of the top-k canonical correlations of two views.
//
// For views H1 [m, o1], H2 [m, o2] (m rows = frames), centred as H̄1, H̄2:
//   Σ11 = H̄1ᵀH̄1/(m−1) + r1·I,  Σ22 = H̄2ᵀH̄2/(m−1) + r2·I,  Σ12 = H̄1ᵀH̄2/(m−1),
//   T = Σ11^{-1/2} Σ12 Σ22^{-1/2};  correlations = singular values of T (descending).
// Everything is computed in float64 whatever the input dtype. The gradient is the closed form
// (no autograd through eigh or svd, hence no 1/(λi−λj) terms and no sqrt at 0), with
// A = Σ11^{-1/2}U_k, B = Σ22^{-1/2}V_k, D = diag(top-k correlations):
//   ∂(Σσ)/∂H1 = (H̄2·B − H̄1·A·D)·Aᵀ/(m−1),   ∂(Σσ)/∂H2 = (H̄1·A − H̄2·B·D)·Bᵀ/(m−1).
// The CCA itself is linalg::cca_of_centred (libmotion/linalg/cca.h): eigenvalues below
// 1e-12·λmax are treated as zero (pseudo-inverse), so a constant or duplicated column adds no
// correlation and no NaN even with r = 0. See docs/cca.md for the traps this avoids.
#include <torch/nn/module.h>
#include <torch/nn/pimpl.h>
#include <torch/types.h>

#include <cstdint>

namespace motion::nn {

struct CcaLossOptions {
  int64_t k = 0;     // number of canonical correlations summed; 0 = min(o1, o2)
  double r1 = 1e-4;  // ridge added to Σ11 (units of H1's variance)
  double r2 = 1e-4;  // ridge added to Σ22
};

// Loss = −Σ_{i≤k} ρ_i, a 0-dim tensor in h1's dtype; differentiable w.r.t. h1 and h2
// (first order). Needs m > max(o1, o2) rows (ShapeError otherwise).
torch::Tensor cca_loss(const torch::Tensor& h1, const torch::Tensor& h2,
                       const CcaLossOptions& options = {});

// Module form of cca_loss (no parameters): forward(h1 [m, o1], h2 [m, o2]) → 0-dim loss.
class CcaLossImpl : public torch::nn::Module {
 public:
  explicit CcaLossImpl(const CcaLossOptions& options = {});
  torch::Tensor forward(const torch::Tensor& h1, const torch::Tensor& h2);
  const CcaLossOptions& options() const { return options_; }

 private:
  CcaLossOptions options_;
};
TORCH_MODULE(CcaLoss);

}  // namespace motion::nn
