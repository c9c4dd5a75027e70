#pragma once
// Error metrics between a reference and a predicted motion stream (docs/metrics.md).
// Inputs are [T, D] (frames × dimensions, any floating dtype; 1-D is taken as [T, 1]);
// computed in float64. Reference and prediction must have the same shape (ShapeError naming
// both shapes otherwise).
#include <torch/types.h>

#include <cstdint>
#include <vector>

namespace motion::eval {

struct NmseResult {
  double nmse = 0;                // mean over the non-constant dimensions of per_dim
  std::vector<double> per_dim;    // MSE_d / Var_d(ref); NaN for a constant reference dimension
  std::vector<double> mse;        // MSE_d
  std::vector<int64_t> constant_dims;  // reference dimensions with zero variance (left out)
};

// Normalised MSE: per dimension d, mean_t (ref − pred)² divided by the population variance
// (divide by T) of ref's column d, averaged over dimensions. A still prediction equal to the
// reference mean scores exactly 1 (which is why NMSE alone misleads). Reference dimensions
// with zero variance (e.g. a joint that never moves) have no NMSE; they are left out of the
// mean and listed in constant_dims. ShapeError when every dimension is constant.
NmseResult nmse(const torch::Tensor& ref, const torch::Tensor& pred);

// Plain MSE averaged over all entries (the body tables of thesis ch. 5 report MSE).
double mse(const torch::Tensor& ref, const torch::Tensor& pred);

struct PositionErrorResult {
  double mae = 0;                     // mean |ref − pred| over every entry (units of the data)
  double mean_distance = 0;           // mean Euclidean distance per joint and frame
  std::vector<double> per_joint;      // mean Euclidean distance per joint
};

// Mean absolute position error for joint positions laid out as `joint_dims` consecutive
// columns per joint (3 for x,y,z). D must be a multiple of joint_dims.
PositionErrorResult position_error(const torch::Tensor& ref, const torch::Tensor& pred,
                                   int64_t joint_dims = 3);

// [T, D] float64 view of a stream (1-D → [T, 1]); ShapeError unless 1-D or 2-D.
torch::Tensor as_frames(const torch::Tensor& x, const char* what = "stream");
// ShapeError naming both shapes unless ref and pred have the same shape.
void check_same_shape(const torch::Tensor& ref, const torch::Tensor& pred, const char* what);

}  // namespace motion::eval
