#include "libmotion/eval/divergence.h"

#include <torch/torch.h>

#include <cmath>

#include "libmotion/core/error.h"

namespace motion::eval {

void SymmetricKlOptions::validate() const {
  if (bins < 1) throw UsageError("symmetric_kl: bins must be >= 1");
  if (!(smoothing > 0)) throw UsageError("symmetric_kl: smoothing must be > 0");
}

namespace {
std::vector<double> smoothed_hist(const double* x, int64_t n, int64_t stride, double lo, double width,
                                  int64_t bins, double alpha) {
  std::vector<double> h(static_cast<size_t>(bins), alpha);
  for (int64_t i = 0; i < n; ++i) {
    int64_t b = static_cast<int64_t>((x[i * stride] - lo) / width);
    b = std::max<int64_t>(0, std::min(b, bins - 1));
    h[static_cast<size_t>(b)] += 1;
  }
  const double total = static_cast<double>(n) + alpha * static_cast<double>(bins);
  for (auto& v : h) v /= total;
  return h;
}
}  // namespace

SymmetricKlResult symmetric_kl(const torch::Tensor& p_in, const torch::Tensor& q_in,
                               const SymmetricKlOptions& options) {
  options.validate();
  if (p_in.dim() != 2 || q_in.dim() != 2 || p_in.size(1) != q_in.size(1) || p_in.size(0) < 1 ||
      q_in.size(0) < 1)
    throw ShapeError("symmetric_kl: expected [n1, D] and [n2, D] with n1, n2 >= 1, got " +
                     c10::str(p_in.sizes()) + " and " + c10::str(q_in.sizes()));
  auto p = p_in.to(torch::kFloat64).contiguous();
  auto q = q_in.to(torch::kFloat64).contiguous();
  if (p.isnan().any().item<bool>() || q.isnan().any().item<bool>())
    throw ShapeError("symmetric_kl: the feature sets contain NaN");
  const int64_t D = p.size(1);
  SymmetricKlResult r;
  auto lo_t = torch::minimum(p.amin(0), q.amin(0)).contiguous();
  auto hi_t = torch::maximum(p.amax(0), q.amax(0)).contiguous();
  for (int64_t d = 0; d < D; ++d) {
    const double lo = lo_t[d].item<double>(), hi = hi_t[d].item<double>();
    double skl = 0;
    if (hi > lo) {
      const double width = (hi - lo) / static_cast<double>(options.bins);
      auto hp = smoothed_hist(p.data_ptr<double>() + d, p.size(0), D, lo, width, options.bins, options.smoothing);
      auto hq = smoothed_hist(q.data_ptr<double>() + d, q.size(0), D, lo, width, options.bins, options.smoothing);
      for (size_t b = 0; b < hp.size(); ++b) skl += (hp[b] - hq[b]) * std::log(hp[b] / hq[b]);
    }
    r.per_dim.push_back(skl);
    r.mean += skl;
  }
  r.mean /= static_cast<double>(D);
  return r;
}

double mean_symmetric_kl(const std::vector<torch::Tensor>& sets, const SymmetricKlOptions& options) {
  if (sets.size() < 2) throw ShapeError("mean_symmetric_kl: need at least 2 feature sets");
  double sum = 0;
  int64_t pairs = 0;
  for (size_t i = 0; i < sets.size(); ++i)
    for (size_t j = i + 1; j < sets.size(); ++j, ++pairs) sum += symmetric_kl(sets[i], sets[j], options).mean;
  return sum / static_cast<double>(pairs);
}

std::string to_string(SubjectScaling s) {
  switch (s) {
    case SubjectScaling::kPooled: return "pooled";
    case SubjectScaling::kNone: return "none";
    case SubjectScaling::kPerSubject: return "per_subject";
  }
  return "?";
}

SubjectScaling subject_scaling_from_string(const std::string& s) {
  if (s == "pooled") return SubjectScaling::kPooled;
  if (s == "none") return SubjectScaling::kNone;
  if (s == "per_subject") return SubjectScaling::kPerSubject;
  throw UsageError("subject scaling '" + s + "': expected pooled, none or per_subject");
}

std::vector<torch::Tensor> scale_subject_sets(const std::vector<torch::Tensor>& sets, SubjectScaling scaling) {
  std::vector<torch::Tensor> out;
  for (const auto& x : sets) {
    if (!x.defined() || x.dim() != 2 || x.size(0) < 1 || (!out.empty() && x.size(1) != out.front().size(1)))
      throw ShapeError("scale_subject_sets: every set must be [n, D] with n >= 1 and the same D");
    out.push_back(x.to(torch::kFloat64));
  }
  auto zscore = [](const torch::Tensor& x, const torch::Tensor& mean, const torch::Tensor& std) {
    return (x - mean) / torch::where(std > 0, std, torch::ones_like(std));
  };
  if (scaling == SubjectScaling::kPerSubject) {
    for (auto& x : out) x = zscore(x, x.mean(0), x.std(0, /*unbiased=*/false));
  } else if (scaling == SubjectScaling::kPooled && !out.empty()) {
    auto all = torch::cat(out, 0);
    auto mean = all.mean(0), std = all.std(0, /*unbiased=*/false);
    for (auto& x : out) x = zscore(x, mean, std);
  }
  return out;
}

}  // namespace motion::eval
