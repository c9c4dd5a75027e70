#pragma once
// Reference canonical correlations (no regulariser), independent of libmotion's CCA: the
// singular values of Q1ᵀQ2, where Q1, Q2 are orthonormal bases (QR) of the centred views
// (Björck & Golub 1973). Descending; computed in float64.
#include <torch/torch.h>

namespace motion::test {

inline torch::Tensor qr_canonical_correlations(const torch::Tensor& x, const torch::Tensor& y) {
  const torch::Tensor a = x.to(torch::kFloat64), b = y.to(torch::kFloat64);
  const torch::Tensor cx = a - a.mean(0, true), cy = b - b.mean(0, true);
  const torch::Tensor q1 = std::get<0>(torch::linalg_qr(cx));
  const torch::Tensor q2 = std::get<0>(torch::linalg_qr(cy));
  return torch::linalg_svdvals(q1.t().mm(q2));
}

// Local CCA (thesis eq. 3.7) from the same QR route: the global projections A = R1⁻¹U,
// B = R2⁻¹V (cx = Q1R1, cy = Q2R2, Q1ᵀQ2 = USVᵀ, no regulariser), then the Pearson correlation
// of every projected pair in windows of `window` frames every `hop` frames, averaged over
// windows and pairs. Assumes T ≥ window.
inline double qr_local_cca(const torch::Tensor& x, const torch::Tensor& y, int64_t window = 300,
                           int64_t hop = 150) {
  const torch::Tensor a = x.to(torch::kFloat64), b = y.to(torch::kFloat64);
  const torch::Tensor cx = a - a.mean(0, true), cy = b - b.mean(0, true);
  auto [q1, r1] = torch::linalg_qr(cx);
  auto [q2, r2] = torch::linalg_qr(cy);
  auto [u, s, vh] = torch::linalg_svd(q1.t().mm(q2), false);
  const int64_t k = s.size(0);
  const torch::Tensor A = torch::linalg_solve(r1, u.narrow(1, 0, k));
  const torch::Tensor B = torch::linalg_solve(r2, vh.t().narrow(1, 0, k));
  const torch::Tensor px = cx.mm(A), py = cy.mm(B);
  double sum = 0;
  int64_t n = 0;
  for (int64_t start = 0; start + window <= x.size(0); start += hop) {
    const torch::Tensor wx = px.narrow(0, start, window), wy = py.narrow(0, start, window);
    const torch::Tensor dx = wx - wx.mean(0, true), dy = wy - wy.mean(0, true);
    const torch::Tensor r = (dx * dy).sum(0) / (dx.pow(2).sum(0) * dy.pow(2).sum(0)).sqrt();
    sum += r.sum().item<double>();
    n += k;
  }
  return n > 0 ? sum / static_cast<double>(n) : 0.0;
}

}  // namespace motion::test
