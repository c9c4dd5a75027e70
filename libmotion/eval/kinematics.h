#pragma once
// Kinematic statistics of motion (docs/metrics.md; GENEA 2020's numerical evaluation): velocity,
// acceleration and jerk by forward finite differences, their magnitudes per joint, their
// histograms, and the Hellinger distance between reference and predicted histograms.
//
// For x [T, D] at `fps` frames/s (h = 1/fps):
//   v_t = (x_{t+1} − x_t)·fps                           [T−1, D]   (units/s)
//   a_t = (x_{t+2} − 2x_{t+1} + x_t)·fps²               [T−2, D]   (units/s²)
//   j_t = (x_{t+3} − 3x_{t+2} + 3x_{t+1} − x_t)·fps³    [T−3, D]   (units/s³)
// (np.diff applied 1, 2, 3 times, scaled). The magnitude per joint is the Euclidean norm over
// the joint's `joint_dims` consecutive columns (3 for x,y,z positions or a rotation vector;
// 1 = every column its own joint, magnitude |·|). "Speed" is the velocity magnitude.
//
// Histograms: `bins` equal bins over [0, hi], hi the largest magnitude of reference and
// prediction together (both histograms share the edges); a value equal to hi falls in the
// last bin (as numpy.histogram). Each histogram is normalised to sum 1.
// Hellinger distance: H(P, Q) = sqrt(1 − Σ_b sqrt(P_b Q_b)), in [0, 1] (0 = identical).
#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace motion::eval {

struct KinematicsOptions {
  double fps = 100;        // frames per second of the streams
  int64_t joint_dims = 1;  // columns per joint
  int64_t bins = 50;       // histogram bins (ours; GENEA's scripts choose their own)
  void validate() const;   // UsageError unless fps > 0, joint_dims ≥ 1, bins ≥ 1
};

struct DerivativeStats {
  torch::Tensor magnitude;         // [T−n, J] float64 per-joint magnitude
  double mean = 0;                 // mean magnitude over frames and joints
  double max = 0;
  std::vector<double> per_joint;   // mean magnitude per joint
  std::vector<double> per_joint_max;  // largest magnitude per joint
};

struct Kinematics {
  DerivativeStats velocity, acceleration, jerk;
};

// ShapeError if T < 4 (jerk needs 4 frames) or D is not a multiple of joint_dims.
Kinematics kinematics(const torch::Tensor& x, const KinematicsOptions& options);

// Forward difference of order `order` along frames, scaled by fps^order: [T−order, D] float64.
torch::Tensor finite_difference(const torch::Tensor& x, int64_t order, double fps);

struct Histogram {
  std::vector<double> edges;  // bins + 1
  std::vector<double> p;      // bins, sums to 1 (all zero when there are no values)
  int64_t count = 0;
};

// Histogram of `values` (any shape) over [lo, hi] with `bins` equal bins, normalised.
// Values outside [lo, hi] are an error (ShapeError); hi > lo required unless all values equal.
Histogram histogram(const torch::Tensor& values, double lo, double hi, int64_t bins);

// Hellinger distance of two normalised histograms with the same number of bins.
double hellinger(const std::vector<double>& p, const std::vector<double>& q);

struct KinematicsComparison {
  Kinematics ref, pred;
  Histogram speed_ref, speed_pred, acceleration_ref, acceleration_pred, jerk_ref, jerk_pred;
  double hellinger_speed = 0, hellinger_acceleration = 0, hellinger_jerk = 0;
  std::vector<double> hellinger_speed_per_joint;  // speed histograms per joint (own edges each)
};

// Kinematics of both streams (same shape) and their histogram distances.
KinematicsComparison compare_kinematics(const torch::Tensor& ref, const torch::Tensor& pred,
                                        const KinematicsOptions& options);

// GENEA 2020's numerical evaluations (the scripts of genea_numerical_evaluations,
// calk_jerk_or_acceleration.py and hellinger_distance.py), on joint positions in their units
// (cm for the Trinity BVH) with `joint_dims` (3) columns per joint:
//   average acceleration / jerk of joint j: mean over frames of ‖np.diff(x, n)_tj‖ · fps^n
//     (n = 2, 3); AA and AJ are the means over joints;
//   speed histogram: the per-frame displacement ‖x_{t+1,j} − x_{t,j}‖ (units per frame, not
//     scaled by fps) of every joint pooled, counted in the bins of
//     numpy.arange(0, range + bin_width, bin_width) (defaults 0.05 and 1: 1 cm/s bins up to
//     20 cm/s at 20 fps); values beyond the last edge are not counted (numpy.histogram); each
//     histogram is normalised by its own count and H(P, Q) = sqrt(1 − Σ_b sqrt(P_b Q_b)).
struct GeneaKinematicsOptions {
  double fps = 20;          // GENEA 2020 evaluates at 20 fps
  int64_t joint_dims = 3;
  double bin_width = 0.05;  // speed bin, units per frame
  double range = 1.0;       // stop of the bin edges, units per frame
  void validate() const;    // UsageError naming the field
};

struct GeneaKinematics {
  std::vector<double> acceleration_ref, acceleration_pred, jerk_ref, jerk_pred;  // per joint
  double mean_acceleration_ref = 0, mean_acceleration_pred = 0, mean_jerk_ref = 0, mean_jerk_pred = 0;
  std::vector<double> edges;                                // speed bin edges
  std::vector<int64_t> speed_counts_ref, speed_counts_pred;  // per bin
  int64_t speed_beyond_ref = 0, speed_beyond_pred = 0;        // speeds past the last edge
  double hellinger_speed = 0;
};

// numpy.arange(start, stop, step) for step > 0: ceil((stop − start)/step) values start + i·step.
std::vector<double> numpy_arange(double start, double stop, double step);

// ref and pred [T, D] positions (same D; T may differ, ≥ 4 each). ShapeError otherwise, and
// when either histogram counts nothing (every speed beyond the range).
GeneaKinematics genea_kinematics(const torch::Tensor& ref, const torch::Tensor& pred,
                                 const GeneaKinematicsOptions& options);

}  // namespace motion::eval
