#include "libmotion/data/missing.h"

#include <torch/torch.h>

#include <cmath>
#include <sstream>

#include "libmotion/core/error.h"
#include "libmotion/motion/rotations.h"

namespace motion::data {

GapConfig GapConfig::from_config(const core::ConfigNode& node) {
  GapConfig c;
  if (!node.defined()) return c;
  node.check_keys({"max_gap_frames"});
  node.get("max_gap_frames", c.max_gap_frames);
  if (c.max_gap_frames < 0) node.fail("max_gap_frames", "must be >= 0");
  return c;
}

void GapConfig::validate() const {
  if (max_gap_frames < 0) throw ConfigError("", 0, "max_gap_frames", "must be >= 0");
}

std::string GapConfig::to_string() const {
  return "gaps{max_gap_frames=" + std::to_string(max_gap_frames) + "}";
}

GapStats& GapStats::operator+=(const GapStats& o) {
  frames += o.frames;
  missing_frames += o.missing_frames;
  gaps += o.gaps;
  filled_gaps += o.filled_gaps;
  filled_frames += o.filled_frames;
  masked_gaps += o.masked_gaps;
  masked_frames += o.masked_frames;
  before_start_frames += o.before_start_frames;
  return *this;
}

GapResult fill_gaps(const torch::Tensor& data, GapInterpolation interpolation,
                    const GapConfig& config) {
  config.validate();
  if (data.dim() != 2) throw ShapeError("fill_gaps: motion must be [T, D]");
  if (!data.is_floating_point()) throw ShapeError("fill_gaps: motion must be floating point");
  const int64_t T = data.size(0), D = data.size(1);
  if (interpolation == GapInterpolation::kRotvec && D % 3 != 0)
    throw ShapeError("fill_gaps: rotation-vector motion needs a multiple of 3 columns, got " +
                     std::to_string(D));
  torch::Tensor x = data.to(torch::kFloat64).contiguous().clone();
  torch::Tensor missing = torch::isnan(x).any(1).contiguous();
  torch::Tensor valid = torch::ones({T}, torch::kBool);
  auto X = x.accessor<double, 2>();
  auto M = missing.accessor<bool, 1>();
  auto V = valid.accessor<bool, 1>();
  GapStats st;
  st.frames = T;
  int64_t t = 0;
  while (t < T) {
    if (!M[t]) {
      ++t;
      continue;
    }
    int64_t e = t;
    while (e < T && M[e]) ++e;  // gap [t, e)
    const int64_t len = e - t;
    ++st.gaps;
    st.missing_frames += len;
    const bool bounded = t > 0 && e < T;
    if (bounded && len <= config.max_gap_frames) {
      const int64_t a = t - 1, b = e;  // present frames either side
      if (interpolation == GapInterpolation::kRotvec) {
        // All lost frames of the gap and all rotations of a frame at once: [len, D/3, 4].
        auto q0 = motion::rotvec_to_quat(x[a].reshape({D / 3, 3})).unsqueeze(0);
        auto q1 = motion::rotvec_to_quat(x[b].reshape({D / 3, 3})).unsqueeze(0);
        auto u = (torch::arange(1, len + 1, torch::kFloat64) / double(b - a)).reshape({len, 1});
        auto q = motion::quat_slerp(q0.expand({len, D / 3, 4}), q1.expand({len, D / 3, 4}),
                                    u.expand({len, D / 3}));
        x.slice(0, t, e).copy_(motion::quat_to_rotvec(q).reshape({len, D}));
      } else {
        for (int64_t k = t; k < e; ++k) {
          const double u = double(k - a) / double(b - a);
          for (int64_t c = 0; c < D; ++c) X[k][c] = X[a][c] + u * (X[b][c] - X[a][c]);
        }
      }
      ++st.filled_gaps;
      st.filled_frames += len;
    } else {
      for (int64_t k = t; k < e; ++k) {
        V[k] = false;
        for (int64_t c = 0; c < D; ++c) X[k][c] = 0;
      }
      ++st.masked_gaps;
      st.masked_frames += len;
    }
    t = e;
  }
  return {x.to(data.scalar_type()), valid, st};
}

}  // namespace motion::data
