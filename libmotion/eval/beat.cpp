#include "libmotion/eval/beat.h"

#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <iterator>
#include <limits>

#include "libmotion/core/error.h"
#include "libmotion/eval/metrics.h"
#include "libmotion/motion/smoothing.h"

namespace motion::eval {

void BeatOptions::validate() const {
  if (!(sigma > 0) || !std::isfinite(sigma)) throw UsageError("beat alignment: sigma must be > 0 (seconds)");
  if (!(smooth_seconds >= 0) || !std::isfinite(smooth_seconds))
    throw UsageError("beat alignment: smooth_seconds must be >= 0");
  if (joint_dims < 1) throw UsageError("beat alignment: joint_dims must be >= 1");
}

torch::Tensor mean_joint_speed(const torch::Tensor& x_in, double fps, const BeatOptions& o) {
  o.validate();
  if (!(fps > 0) || !std::isfinite(fps)) throw UsageError("beat alignment: fps must be > 0");
  auto x = as_frames(x_in, "kinematic beats");
  const int64_t T = x.size(0), D = x.size(1);
  if (T < 3) throw ShapeError("kinematic beats: need at least 3 frames, got " + std::to_string(T));
  if (D == 0 || D % o.joint_dims != 0)
    throw ShapeError("kinematic beats: " + std::to_string(D) + " columns are not a positive multiple of " +
                     std::to_string(o.joint_dims) + " per joint");
  auto v = (x.slice(0, 1) - x.slice(0, 0, T - 1)) * fps;                // [T−1, D]
  auto s = v.reshape({T - 1, D / o.joint_dims, o.joint_dims}).norm(2, 2).mean(1);  // [T−1]
  if (o.smooth_seconds > 0) {
    auto g = motion::gaussian_filter(o.smooth_seconds * fps);
    s = g->apply(s.unsqueeze(1)).squeeze(1);
  }
  return s.contiguous();
}

std::vector<double> kinematic_beats(const torch::Tensor& x, double fps, const BeatOptions& o) {
  const auto s = mean_joint_speed(x, fps, o);
  const double* p = s.data_ptr<double>();
  std::vector<double> beats;
  for (int64_t t = 1; t + 1 < s.size(0); ++t)
    if (p[t] < p[t - 1] && p[t] < p[t + 1]) beats.push_back((static_cast<double>(t) + 0.5) / fps);
  return beats;
}

BeatAlignment beat_alignment(const std::vector<double>& motion_beats, const std::vector<double>& onsets,
                             const BeatOptions& o) {
  o.validate();
  BeatAlignment r;
  r.motion_beats = static_cast<int64_t>(motion_beats.size());
  r.onsets = static_cast<int64_t>(onsets.size());
  const bool per_motion = o.direction == BeatDirection::kPerMotionBeat;
  const auto& from = per_motion ? motion_beats : onsets;
  auto to = per_motion ? onsets : motion_beats;
  for (double t : from)
    if (!std::isfinite(t)) throw ShapeError("beat alignment: beat times must be finite");
  if (from.empty()) return r;
  std::sort(to.begin(), to.end());
  double sum = 0;
  for (double t : from) {
    double best = std::numeric_limits<double>::infinity();
    auto it = std::lower_bound(to.begin(), to.end(), t);
    if (it != to.end()) best = std::min(best, std::abs(*it - t));
    if (it != to.begin()) best = std::min(best, std::abs(*std::prev(it) - t));
    sum += std::exp(-best * best / (2 * o.sigma * o.sigma));
  }
  r.score = sum / static_cast<double>(from.size());
  return r;
}

}  // namespace motion::eval
