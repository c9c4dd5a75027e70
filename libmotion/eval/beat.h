#pragma once
// Beat alignment between speech and motion (docs/metrics.md): audio onsets (spectral flux,
// audio/onsets.h) against kinematic beats, the local minima of joint speed, scored by the
// beat-alignment formula of Li et al. 2021 (AI Choreographer, ICCV), as recent co-speech gesture
// papers report it:
//   BA = (1/|B_x|) Σ_{t ∈ B_x} exp(−min_{s ∈ B_y} (t − s)² / (2σ²))
// with B_x the kinematic beats and B_y the onsets (kPerMotionBeat, Li et al.'s form) or the
// other way round (kPerOnset, the form of Bailando and BEAT's scripts). Times in seconds.
//
// Kinematic beats of x [T, D] at `fps`: per-joint speed v_tj = ‖x_{t+1,j} − x_{t,j}‖·fps (the
// joint's `joint_dims` columns), mean over joints s_t, optionally smoothed by a Gaussian of
// `smooth_seconds` (nearest-frame padding), then every t with s_t < s_{t−1} and s_t < s_{t+1}
// (scipy.signal.argrelextrema with np.less), at time (t + ½)/fps (the middle of its frame step).
#include <torch/types.h>

#include <optional>
#include <vector>

namespace motion::eval {

enum class BeatDirection { kPerMotionBeat, kPerOnset };

struct BeatOptions {
  double sigma = 0.1;           // s, tolerance σ (ours)
  double smooth_seconds = 0;    // Gaussian σ of the speed smoothing, s (0 = none)
  int64_t joint_dims = 3;       // columns per joint
  BeatDirection direction = BeatDirection::kPerMotionBeat;
  void validate() const;        // UsageError naming the field
};

// Speed curve s_t [T−1] float64 (mean joint speed, units/s, smoothed as the options say).
torch::Tensor mean_joint_speed(const torch::Tensor& x, double fps, const BeatOptions& options);

// Times (s) of the kinematic beats of x [T, D] (T ≥ 3; D a multiple of joint_dims).
std::vector<double> kinematic_beats(const torch::Tensor& x, double fps, const BeatOptions& options);

struct BeatAlignment {
  std::optional<double> score;  // empty when the side averaged over has no beat
  int64_t motion_beats = 0, onsets = 0;
};

// BA of the beat lists (seconds, any order). With beats on the averaged side but none on the
// other, every term is exp(−∞) = 0.
BeatAlignment beat_alignment(const std::vector<double>& motion_beats, const std::vector<double>& onsets,
                             const BeatOptions& options);

}  // namespace motion::eval
