#include "libmotion/linalg/cca.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <limits>
#include <string>
#include <tuple>

#include "libmotion/core/error.h"

namespace motion::linalg {

using torch::Tensor;

Tensor inv_sqrt_psd(const Tensor& s) {
  Tensor evals, evecs;
  std::tie(evals, evecs) = torch::linalg_eigh(s);
  const double lmax = std::max(evals.max().item<double>(), 0.0);
  const double floor = kCcaEigenFloor * lmax;
  const Tensor keep = evals > floor;
  const Tensor inv =
      torch::where(keep, evals.clamp_min(std::numeric_limits<double>::min()).rsqrt(),
                   torch::zeros_like(evals));
  return (evecs * inv).mm(evecs.t());
}

namespace {

// Views wider than this are whitened through a Cholesky factor in the loss when the floor above
// cannot drop any eigenvalue (cholesky_whitening): eigh of a wide covariance dominated the
// double DCCCAE step (its stacked-frame views have 1 350 and 3 500 columns).
constexpr int64_t kCholeskyMinColumns = 128;

// A whitening W of Σ (Wᵀ·Σ·W = I) as L^{-T}, Σ = L·Lᵀ; undefined if it would differ from
// inv_sqrt_psd other than by a rotation. With a ridge r added, every eigenvalue of Σ is at
// least r, and none exceeds trace(Σ); so if r > kCcaEigenFloor·trace(Σ) the floor keeps every
// direction, and both give the same canonical correlations and directions (W = Σ^{-1/2}·Q for
// an orthogonal Q, which the SVD of T absorbs).
Tensor cholesky_whitening(const Tensor& s, double r) {
  if (s.size(0) < kCholeskyMinColumns || !(r > kCcaEigenFloor * s.trace().item<double>()))
    return {};
  Tensor l, info;
  std::tie(l, info) = torch::linalg_cholesky_ex(s);
  if (info.item<int64_t>() != 0) return {};
  const Tensor eye = torch::eye(s.size(0), s.options());
  return torch::linalg_solve_triangular(l.t(), eye, /*upper=*/true);  // L^{-T}
}

}  // namespace

CentredCca cca_of_centred(const Tensor& c1, const Tensor& c2, int64_t k, double r1, double r2,
                          const char* what, bool fast) {
  const int64_t m = c1.size(0);
  const double scale = 1.0 / static_cast<double>(m - 1);
  Tensor s11 = c1.t().mm(c1).mul_(scale);
  Tensor s22 = c2.t().mm(c2).mul_(scale);
  Tensor s12 = c1.t().mm(c2).mul_(scale);
  if (!torch::isfinite(s11).all().item<bool>())
    throw ShapeError(std::string(what) + ": the first view holds NaN or Inf values");
  if (!torch::isfinite(s22).all().item<bool>())
    throw ShapeError(std::string(what) + ": the second view holds NaN or Inf values");
  if (r1 != 0) s11.diagonal().add_(r1);
  if (r2 != 0) s22.diagonal().add_(r2);
  // Symmetrise against rounding so that eigh sees an exactly symmetric matrix.
  s11 = (s11 + s11.t()).mul_(0.5);
  s22 = (s22 + s22.t()).mul_(0.5);
  Tensor w1 = fast ? cholesky_whitening(s11, r1) : Tensor();
  Tensor w2 = fast ? cholesky_whitening(s22, r2) : Tensor();
  if (!w1.defined()) w1 = inv_sqrt_psd(s11);  // symmetric: w1ᵀ = w1
  if (!w2.defined()) w2 = inv_sqrt_psd(s22);
  const Tensor t = w1.t().mm(s12).mm(w2);  // [o1, o2]
  Tensor u, sv, vh;
  std::tie(u, sv, vh) = torch::linalg_svd(t, /*full_matrices=*/false);  // descending
  CentredCca out;
  out.a = w1.mm(u.narrow(1, 0, k));
  out.b = w2.mm(vh.narrow(0, 0, k).t());
  out.rho = sv.narrow(0, 0, k).clone();
  return out;
}

int64_t cca_check(const Tensor& h1, const Tensor& h2, int64_t k, double r1, double r2,
                  const char* what) {
  const std::string w(what);
  if (!h1.defined() || !h2.defined()) throw ShapeError(w + ": undefined input tensor");
  if (h1.dim() != 2 || h2.dim() != 2)
    throw ShapeError(w + ": views must be 2-D [m, o], got " + std::to_string(h1.dim()) +
                     "-D and " + std::to_string(h2.dim()) + "-D");
  if (!h1.is_floating_point() || !h2.is_floating_point())
    throw ShapeError(w + ": views must be floating point");
  const int64_t m = h1.size(0), o1 = h1.size(1), o2 = h2.size(1);
  if (h2.size(0) != m)
    throw ShapeError(w + ": views have different numbers of rows (" + std::to_string(m) +
                     " and " + std::to_string(h2.size(0)) + ")");
  if (o1 < 1 || o2 < 1) throw ShapeError(w + ": views need at least one column");
  if (m <= std::max(o1, o2))
    throw ShapeError(w + ": " + std::to_string(m) + " rows for views of " + std::to_string(o1) +
                     " and " + std::to_string(o2) + " columns; need more rows than columns (m > " +
                     std::to_string(std::max(o1, o2)) + "), e.g. a larger batch");
  const int64_t kmax = std::min(o1, o2);
  if (k < 0 || k > kmax)
    throw ShapeError(w + ": k = " + std::to_string(k) + " outside 0.." + std::to_string(kmax) +
                     " (min of " + std::to_string(o1) + " and " + std::to_string(o2) + " columns)");
  if (!(r1 >= 0) || !(r2 >= 0) || !std::isfinite(r1) || !std::isfinite(r2))
    throw ShapeError(w + ": regularisers must be finite and >= 0, got " + std::to_string(r1) +
                     ", " + std::to_string(r2));
  return k == 0 ? kmax : k;
}

CcaDecomposition cca_decompose(const Tensor& h1, const Tensor& h2, int64_t k, double r1,
                               double r2) {
  k = cca_check(h1, h2, k, r1, r2, "cca");
  torch::NoGradGuard no_grad;
  const Tensor x = h1.to(torch::kDouble), y = h2.to(torch::kDouble);
  CcaDecomposition d;
  d.mean1 = x.mean(0);
  d.mean2 = y.mean(0);
  CentredCca s = cca_of_centred(x - d.mean1, y - d.mean2, k, r1, r2, "cca");
  d.a = s.a;
  d.b = s.b;
  d.correlations = s.rho;
  return d;
}

}  // namespace motion::linalg
