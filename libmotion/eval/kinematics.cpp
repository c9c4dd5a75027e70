#include "libmotion/eval/kinematics.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <memory>

#include "libmotion/core/error.h"
#include "libmotion/eval/metrics.h"

namespace motion::eval {

void KinematicsOptions::validate() const {
  if (!(fps > 0) || !std::isfinite(fps)) throw UsageError("kinematics: fps must be > 0");
  if (joint_dims < 1) throw UsageError("kinematics: joint_dims must be >= 1");
  if (bins < 1) throw UsageError("kinematics: bins must be >= 1");
}

namespace {

// One np.diff along frames of a row-major [rows, D] block: [rows − 1, D] (left uninitialised
// before it is written: these buffers are large).
std::unique_ptr<double[]> diff_rows(const double* x, int64_t rows, int64_t D) {
  std::unique_ptr<double[]> d(new double[static_cast<size_t>(std::max<int64_t>(rows - 1, 0) * D)]);
  for (int64_t t = 0; t + 1 < rows; ++t) {
    const double* a = x + t * D;
    const double* b = a + D;
    double* o = d.get() + t * D;
    for (int64_t c = 0; c < D; ++c) o[c] = b[c] - a[c];
  }
  return d;
}

// Magnitudes per joint of the difference rows d [rows, D] scaled by `scale`, with their mean,
// max, and mean and max per joint, in one pass.
DerivativeStats stats(const double* d, int64_t rows, int64_t D, int64_t joint_dims, double scale) {
  const int64_t J = D / joint_dims;
  DerivativeStats s;
  s.magnitude = torch::empty({rows, J}, torch::kFloat64);
  double* m = s.magnitude.data_ptr<double>();
  std::vector<double> sum(static_cast<size_t>(J), 0.0);
  s.per_joint_max.assign(static_cast<size_t>(J), 0.0);
  for (int64_t t = 0; t < rows; ++t) {
    const double* row = d + t * D;
    for (int64_t j = 0; j < J; ++j) {
      double ss = 0;
      for (int64_t c = 0; c < joint_dims; ++c) {
        const double v = row[j * joint_dims + c] * scale;
        ss += v * v;
      }
      const double mag = std::sqrt(ss);
      m[t * J + j] = mag;
      sum[j] += mag;
      // NaN propagates into the maximum (and then fails the histogram range check).
      if (!(mag <= s.per_joint_max[j])) s.per_joint_max[j] = mag;
    }
  }
  double total = 0;
  for (int64_t j = 0; j < J; ++j) {
    s.per_joint.push_back(sum[j] / static_cast<double>(rows));
    total += sum[j];
    if (j == 0 || !(s.per_joint_max[j] <= s.max)) s.max = s.per_joint_max[j];
  }
  s.mean = total / static_cast<double>(rows * J);
  return s;
}

// Bin of x ≥ 0 among `bins` equal bins of `width` from 0; the upper edge goes to the last bin
// (numpy.histogram).
inline int64_t bin_of(double x, double width, int64_t bins) {
  const int64_t b = width > 0 ? static_cast<int64_t>(x / width) : 0;
  return std::min(b, bins - 1);
}

// Speed histograms of every joint of a and b [rows, J], joint j over [0, max of both streams'
// joint j], all joints in one pass per stream; the Hellinger distance per joint.
std::vector<double> per_joint_hellinger(const DerivativeStats& a, const DerivativeStats& b, int64_t bins) {
  const int64_t J = a.magnitude.size(1);
  std::vector<double> hi(static_cast<size_t>(J)), width(static_cast<size_t>(J));
  for (int64_t j = 0; j < J; ++j) {
    hi[j] = std::max(a.per_joint_max[j], b.per_joint_max[j]);
    width[j] = hi[j] / static_cast<double>(bins);
  }
  auto count = [&](const DerivativeStats& s) {
    std::vector<double> c(static_cast<size_t>(J * bins), 0.0);
    const double* m = s.magnitude.data_ptr<double>();
    const int64_t rows = s.magnitude.size(0);
    for (int64_t t = 0; t < rows; ++t)
      for (int64_t j = 0; j < J; ++j) {
        const double x = m[t * J + j];
        if (!(x >= 0 && x <= hi[j]))
          throw ShapeError("histogram: value " + std::to_string(x) + " outside [0, " + std::to_string(hi[j]) + "]");
        c[static_cast<size_t>(j * bins + bin_of(x, width[j], bins))] += 1;
      }
    for (auto& v : c) v /= static_cast<double>(rows);
    return c;
  };
  const auto ca = count(a), cb = count(b);
  std::vector<double> h;
  for (int64_t j = 0; j < J; ++j) {
    const std::vector<double> p(ca.begin() + j * bins, ca.begin() + (j + 1) * bins);
    const std::vector<double> q(cb.begin() + j * bins, cb.begin() + (j + 1) * bins);
    h.push_back(hellinger(p, q));
  }
  return h;
}

}  // namespace

torch::Tensor finite_difference(const torch::Tensor& x_in, int64_t order, double fps) {
  auto x = as_frames(x_in, "finite_difference").contiguous();
  if (order < 0) throw UsageError("finite_difference: order must be >= 0");
  const int64_t T = x.size(0), D = x.size(1);
  if (T <= order)
    throw ShapeError("finite_difference: order " + std::to_string(order) + " needs more than " +
                     std::to_string(order) + " frames, got " + std::to_string(T));
  std::unique_ptr<double[]> d;
  const double* prev = x.data_ptr<double>();
  for (int64_t i = 0; i < order; ++i) {
    d = diff_rows(prev, T - i, D);
    prev = d.get();
  }
  const double scale = std::pow(fps, static_cast<double>(order));
  auto out = torch::empty({T - order, D}, torch::kFloat64);
  double* o = out.data_ptr<double>();
  for (int64_t i = 0; i < (T - order) * D; ++i) o[i] = prev[i] * scale;
  return out;
}

Kinematics kinematics(const torch::Tensor& x_in, const KinematicsOptions& options) {
  options.validate();
  auto x = as_frames(x_in, "kinematics").contiguous();
  const int64_t T = x.size(0), D = x.size(1), jd = options.joint_dims;
  if (T < 4) throw ShapeError("kinematics: need at least 4 frames, got " + std::to_string(T));
  if (D % jd != 0)
    throw ShapeError("kinematics: " + std::to_string(D) + " columns are not a multiple of " + std::to_string(jd) +
                     " per joint");
  if (D == 0) throw ShapeError("kinematics: no columns");
  // np.diff 1, 2, 3 times, unscaled (each order as finite_difference), scaled by fps^order.
  const auto d1 = diff_rows(x.data_ptr<double>(), T, D);
  const auto d2 = diff_rows(d1.get(), T - 1, D);
  const auto d3 = diff_rows(d2.get(), T - 2, D);
  Kinematics k;
  k.velocity = stats(d1.get(), T - 1, D, jd, options.fps);
  k.acceleration = stats(d2.get(), T - 2, D, jd, std::pow(options.fps, 2.0));
  k.jerk = stats(d3.get(), T - 3, D, jd, std::pow(options.fps, 3.0));
  return k;
}

Histogram histogram(const torch::Tensor& values, double lo, double hi, int64_t bins) {
  if (bins < 1) throw UsageError("histogram: bins must be >= 1");
  if (!(hi >= lo)) throw ShapeError("histogram: empty range");
  auto v = values.to(torch::kFloat64).reshape({-1}).contiguous();
  Histogram h;
  h.count = v.numel();
  const double width = (hi - lo) / static_cast<double>(bins);
  for (int64_t b = 0; b <= bins; ++b) h.edges.push_back(lo + width * static_cast<double>(b));
  h.edges.back() = hi;
  std::vector<double> counts(static_cast<size_t>(bins), 0.0);
  const double* p = v.data_ptr<double>();
  for (int64_t i = 0; i < h.count; ++i) {
    const double x = p[i];
    if (!(x >= lo && x <= hi))
      throw ShapeError("histogram: value " + std::to_string(x) + " outside [" + std::to_string(lo) +
                       ", " + std::to_string(hi) + "]");
    counts[static_cast<size_t>(bin_of(x - lo, width, bins))] += 1;
  }
  h.p = counts;
  if (h.count > 0)
    for (auto& c : h.p) c /= static_cast<double>(h.count);
  return h;
}

double hellinger(const std::vector<double>& p, const std::vector<double>& q) {
  if (p.size() != q.size())
    throw ShapeError("hellinger: histograms have " + std::to_string(p.size()) + " and " +
                     std::to_string(q.size()) + " bins");
  double bc = 0;
  for (size_t i = 0; i < p.size(); ++i) bc += std::sqrt(p[i] * q[i]);
  return std::sqrt(std::max(0.0, 1.0 - bc));
}

KinematicsComparison compare_kinematics(const torch::Tensor& ref_in, const torch::Tensor& pred_in,
                                        const KinematicsOptions& options) {
  auto ref = as_frames(ref_in, "compare_kinematics");
  auto pred = as_frames(pred_in, "compare_kinematics");
  check_same_shape(ref, pred, "compare_kinematics");
  KinematicsComparison c;
  c.ref = kinematics(ref, options);
  c.pred = kinematics(pred, options);
  // Pooled over joints, one histogram per stream on edges shared by reference and prediction.
  auto shared = [&](const DerivativeStats& a, const DerivativeStats& b, Histogram& ha, Histogram& hb) {
    const double hi = std::max(a.max, b.max);
    ha = histogram(a.magnitude, 0.0, hi, options.bins);
    hb = histogram(b.magnitude, 0.0, hi, options.bins);
    return hellinger(ha.p, hb.p);
  };
  c.hellinger_speed = shared(c.ref.velocity, c.pred.velocity, c.speed_ref, c.speed_pred);
  c.hellinger_acceleration =
      shared(c.ref.acceleration, c.pred.acceleration, c.acceleration_ref, c.acceleration_pred);
  c.hellinger_jerk = shared(c.ref.jerk, c.pred.jerk, c.jerk_ref, c.jerk_pred);
  c.hellinger_speed_per_joint = per_joint_hellinger(c.ref.velocity, c.pred.velocity, options.bins);
  return c;
}

void GeneaKinematicsOptions::validate() const {
  if (!(fps > 0) || !std::isfinite(fps)) throw UsageError("genea kinematics: fps must be > 0");
  if (joint_dims < 1) throw UsageError("genea kinematics: joint_dims must be >= 1");
  if (!(bin_width > 0) || !std::isfinite(bin_width)) throw UsageError("genea kinematics: bin_width must be > 0");
  if (!(range > 0) || !std::isfinite(range)) throw UsageError("genea kinematics: range must be > 0");
  if (range / bin_width > 1e7) throw UsageError("genea kinematics: more than 10^7 bins (range / bin_width)");
}

std::vector<double> numpy_arange(double start, double stop, double step) {
  if (!(step > 0)) throw UsageError("arange: step must be > 0");
  const double n = std::ceil((stop - start) / step);
  std::vector<double> v;
  for (int64_t i = 0; i < static_cast<int64_t>(std::max(0.0, n)); ++i) v.push_back(start + static_cast<double>(i) * step);
  return v;
}

GeneaKinematics genea_kinematics(const torch::Tensor& ref_in, const torch::Tensor& pred_in,
                                 const GeneaKinematicsOptions& o) {
  o.validate();
  auto ref = as_frames(ref_in, "genea kinematics"), pred = as_frames(pred_in, "genea kinematics");
  if (ref.size(1) != pred.size(1))
    throw ShapeError("genea kinematics: reference has " + std::to_string(ref.size(1)) + " columns, prediction " +
                     std::to_string(pred.size(1)));
  KinematicsOptions ko;
  ko.fps = o.fps;
  ko.joint_dims = o.joint_dims;
  const auto kr = kinematics(ref, ko), kp = kinematics(pred, ko);  // ShapeError for T < 4, bad D
  GeneaKinematics g;
  auto mean = [](const std::vector<double>& v) {
    double s = 0;
    for (double x : v) s += x;
    return s / static_cast<double>(v.size());
  };
  g.acceleration_ref = kr.acceleration.per_joint;
  g.acceleration_pred = kp.acceleration.per_joint;
  g.jerk_ref = kr.jerk.per_joint;
  g.jerk_pred = kp.jerk.per_joint;
  g.mean_acceleration_ref = mean(g.acceleration_ref);
  g.mean_acceleration_pred = mean(g.acceleration_pred);
  g.mean_jerk_ref = mean(g.jerk_ref);
  g.mean_jerk_pred = mean(g.jerk_pred);
  g.edges = numpy_arange(0.0, o.range + o.bin_width, o.bin_width);
  if (g.edges.size() < 2) throw UsageError("genea kinematics: fewer than 2 bin edges");
  const int64_t bins = static_cast<int64_t>(g.edges.size()) - 1;
  // Speeds in units per frame, ‖x_{t+1,j} − x_{t,j}‖ as the scripts compute them (not scaled).
  // numpy.histogram on explicit edges: bin i holds edges[i] <= v < edges[i+1], the last bin
  // also v == edges.back().
  auto count = [&](const torch::Tensor& x, std::vector<int64_t>& counts, int64_t& beyond) {
    counts.assign(static_cast<size_t>(bins), 0);
    const int64_t T = x.size(0), J = x.size(1) / o.joint_dims;
    const auto speed = (x.slice(0, 1) - x.slice(0, 0, T - 1)).reshape({T - 1, J, o.joint_dims})
                           .pow(2).sum(2).sqrt().contiguous();
    const double* p = speed.data_ptr<double>();
    int64_t total = 0;
    for (int64_t i = 0; i < speed.numel(); ++i) {
      const double x = p[i];
      if (!(x >= g.edges.front() && x <= g.edges.back())) {
        ++beyond;
        continue;
      }
      int64_t b = static_cast<int64_t>(std::upper_bound(g.edges.begin(), g.edges.end(), x) - g.edges.begin()) - 1;
      counts[static_cast<size_t>(std::min(b, bins - 1))] += 1;
      ++total;
    }
    return total;
  };
  const int64_t nr = count(ref, g.speed_counts_ref, g.speed_beyond_ref);
  const int64_t np_ = count(pred, g.speed_counts_pred, g.speed_beyond_pred);
  if (nr == 0 || np_ == 0)
    throw ShapeError("genea kinematics: every speed of the " + std::string(nr == 0 ? "reference" : "prediction") +
                     " is beyond the histogram range " + std::to_string(o.range) + " (units per frame)");
  std::vector<double> p(static_cast<size_t>(bins)), q(static_cast<size_t>(bins));
  for (int64_t b = 0; b < bins; ++b) {
    p[b] = static_cast<double>(g.speed_counts_ref[b]) / static_cast<double>(nr);
    q[b] = static_cast<double>(g.speed_counts_pred[b]) / static_cast<double>(np_);
  }
  g.hellinger_speed = hellinger(p, q);
  return g;
}

}  // namespace motion::eval
