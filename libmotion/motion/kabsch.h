#pragma once
// Rigid-body fit of a marker set (head markers) to a reference pose, per frame, by SVD:
// the least-squares rotation and translation of Kabsch (1976) / Söderkvist & Wedin (1994),
// thesis ch. 3. Robust to lost markers: a frame uses the markers present in it (coordinates NaN
// where a marker is lost), needs at least 3 of them, not collinear, and is flagged otherwise.
//
// For frame t with present markers i, reference points p_i and observed x_i:
//   (R_t, d_t) = argmin sum_i |R p_i + d - x_i|^2,  R a proper rotation (det +1).
//   With centroids p̄, x̄ of the present markers and H = sum_i (p_i - p̄)(x_i - x̄)^T = U S V^T:
//   R_t = V diag(1, 1, sign det(V U^T)) U^T,  d_t = x̄ - R_t p̄.
// The head rotation is the rotation vector of R_t (radians), i.e. the rotation that takes
// the reference pose to frame t. Reference pose (documented rule, docs/motion.md): the first
// frame in which every marker is present.
#include <torch/types.h>

#include <cstdint>

#include "libmotion/motion/clip.h"

namespace motion::motion {

struct RigidFitOptions {
  int64_t min_markers = 3;            // fewer present markers: frame flagged (>= 3)
  double collinear_tolerance = 1e-3;  // flagged when the present reference markers' second
                                      // principal spread is below this fraction of the first
  void validate() const;              // UsageError for min_markers < 3 or tolerance < 0
};

struct RigidFit {
  torch::Tensor rotation;     // [T, 3, 3] float64, NaN in flagged frames
  torch::Tensor translation;  // [T, 3], NaN in flagged frames
  torch::Tensor valid;        // [T] bool: false = too few or collinear markers
  torch::Tensor markers_used; // [T] int64, markers present in the frame
  torch::Tensor rms_error;    // [T] RMS residual |R p + d - x| over present markers, NaN if flagged
};

// markers [T, M, 3] (NaN where lost), reference [M, 3] (all finite) -> per-frame fit.
// ShapeError for bad shapes or a non-finite reference.
RigidFit rigid_fit(const torch::Tensor& markers, const torch::Tensor& reference,
                   const RigidFitOptions& options = {});

// Index of the first frame with every marker present; ShapeError if there is none.
int64_t reference_frame(const torch::Tensor& markers);

// [T, M, 3] view of a kPosition clip with 3 columns per marker.
torch::Tensor marker_tensor(const Clip& markers);

// How head_motion fills flagged frames.
enum class InvalidFrames {
  kNan,          // NaN rows (callers mask them with `valid`)
  kInterpolate,  // slerp between the nearest valid frames (held before the first / after the
                 // last); ShapeError if no frame is valid
};

struct HeadMotion {
  Clip rotation;          // [T, 3] kRotvec, radians, channels rx, ry, rz
  Clip translation;       // [T, 3] kPosition (marker units), channels tx, ty, tz
  torch::Tensor valid;    // [T] bool
  int64_t reference = 0;  // the reference frame used
};

// Head rotation vectors from a marker clip (as read by read_uoe_markers): reference pose =
// reference_frame(markers), then rigid_fit of every frame; flagged frames per `fill`.
HeadMotion head_motion(const Clip& markers, const RigidFitOptions& options = {},
                       InvalidFrames fill = InvalidFrames::kNan);

}  // namespace motion::motion
