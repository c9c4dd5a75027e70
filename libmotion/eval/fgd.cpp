#include "libmotion/eval/fgd.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/eval/metrics.h"

namespace motion::eval {

torch::Tensor motion_chunks(const torch::Tensor& x_in, int64_t length, int64_t hop) {
  if (length < 1) throw UsageError("chunks: length must be >= 1");
  if (hop < 1) throw UsageError("chunks: hop must be >= 1");
  auto x = as_frames(x_in, "chunks").contiguous();
  const int64_t T = x.size(0), D = x.size(1);
  if (T < length) return torch::empty({0, length * D}, torch::kFloat64);
  // unfold: [N, D, length] → frame-major [N, length, D] → [N, length·D].
  return x.unfold(0, length, hop).transpose(1, 2).reshape({-1, length * D}).contiguous();
}

GaussianStats gaussian_stats(const torch::Tensor& f_in) {
  if (!f_in.defined() || f_in.dim() != 2)
    throw ShapeError("gaussian_stats: features must be [N, D]");
  auto f = f_in.to(torch::kFloat64);
  if (f.size(0) < 2)
    throw ShapeError("gaussian_stats: need at least 2 feature rows for a covariance, got " +
                     std::to_string(f.size(0)));
  if (!torch::isfinite(f).all().item<bool>()) throw ShapeError("gaussian_stats: features are not finite");
  GaussianStats s;
  s.count = f.size(0);
  s.mean = f.mean(0);
  auto c = f - s.mean;
  s.cov = torch::matmul(c.t(), c) / static_cast<double>(s.count - 1);
  return s;
}

double frechet_distance(const GaussianStats& a, const GaussianStats& b) {
  if (!a.mean.defined() || !b.mean.defined() || a.mean.sizes() != b.mean.sizes())
    throw ShapeError("frechet_distance: the Gaussians differ in dimension");
  const auto diff = a.mean - b.mean;
  double d2 = diff.dot(diff).item<double>();
  const auto sym = [](const torch::Tensor& m) { return 0.5 * (m + m.t()); };
  auto [la, va] = torch::linalg_eigh(sym(a.cov));
  const auto sa = torch::matmul(va * la.clamp_min(0).sqrt().unsqueeze(0), va.t());  // Σ1^{1/2}
  const auto m = sym(torch::matmul(torch::matmul(sa, b.cov), sa));
  const auto lm = torch::linalg_eigvalsh(m);
  const double tr_sqrt = lm.clamp_min(0).sqrt().sum().item<double>();
  d2 += a.cov.trace().item<double>() + b.cov.trace().item<double>() - 2 * tr_sqrt;
  return std::max(0.0, d2);
}

double frechet_distance(const torch::Tensor& fa, const torch::Tensor& fb) {
  return frechet_distance(gaussian_stats(fa), gaussian_stats(fb));
}

double mean_pairwise_distance(const torch::Tensor& items_in) {
  if (!items_in.defined() || items_in.dim() != 2 || items_in.size(0) < 2)
    throw ShapeError("diversity: need at least 2 items [N, F]");
  auto x = items_in.to(torch::kFloat64).contiguous();
  const int64_t n = x.size(0);
  // Exact differences (compute mode 2: no ‖a‖² + ‖b‖² − 2ab cancellation for close items).
  const auto d = torch::cdist(x, x, 2.0, /*compute_mode=*/2);
  const double total = d.sum().item<double>();  // each pair twice, diagonal 0
  return total / static_cast<double>(n * (n - 1));
}

FgdExtractor::FgdExtractor(core::ChunkEncoder encoder, core::Normalizer norm)
    : encoder_(std::move(encoder)), norm_(std::move(norm)) {
  if (!encoder_.encode || encoder_.window < 1 || encoder_.dims < 1 || encoder_.codes < 1)
    throw UsageError("fgd: no chunk encoder");
  if (norm_.fitted() && norm_.dims() != encoder_.dims)
    throw ShapeError("fgd: the motion normaliser has " + std::to_string(norm_.dims()) +
                     " dims, the chunk encoder " + std::to_string(encoder_.dims));
}

torch::Tensor FgdExtractor::features(const torch::Tensor& x_in, int64_t hop) const {
  auto x = as_frames(x_in, "fgd");
  const std::string from = encoder_.source.empty() ? std::string() : " " + encoder_.source;
  if (x.size(1) != dims())
    throw ShapeError("fgd: the stream has " + std::to_string(x.size(1)) + " columns, the feature extractor" +
                     from + " was trained on " + std::to_string(dims()));
  if (norm_.fitted()) x = norm_.apply(x);
  const auto chunks = motion_chunks(x, chunk_length(), hop);
  if (chunks.size(0) == 0) return torch::empty({0, feature_dims()}, torch::kFloat64);
  auto codes = encoder_.encode(chunks);
  if (codes.dim() != 2 || codes.size(0) != chunks.size(0) || codes.size(1) != feature_dims())
    throw ShapeError("fgd: the chunk encoder" + from + " returned " + c10::str(codes.sizes()) + " for " +
                     std::to_string(chunks.size(0)) + " chunks, expected [" + std::to_string(chunks.size(0)) +
                     ", " + std::to_string(feature_dims()) + "]");
  return codes.to(torch::kFloat64);
}

FgdResult compare_features(const torch::Tensor& ref, const torch::Tensor& pred) {
  FgdResult r;
  r.fgd = frechet_distance(ref, pred);
  r.ref_chunks = ref.size(0);
  r.pred_chunks = pred.size(0);
  r.feature_dims = ref.size(1);
  r.diversity_ref = mean_pairwise_distance(ref);
  r.diversity_pred = mean_pairwise_distance(pred);
  return r;
}

}  // namespace motion::eval
