#pragma once
// The orientation head rotations are measured from (docs/fidelity.md, item 0).
//
// A rigid-body fit measures each frame's rotation from a reference pose: the recording's first
// complete frame (motion/kabsch.h), and UoE-style head files start at 0, 0, 0. Every recording
// then carries its own constant offset, which no regressor can predict from speech and which
// dominates NMSE (thesis §3.5 does not say which reference it used). The choices:
//   kFirstFrame      R'_t = R_t · R_f⁻¹, f the first valid frame of the recording (the fit's
//                    own reference: for fitted or UoE head files R'_t = R_t);
//   kRecordingMean   R'_t = R_t · M⁻¹, M the mean orientation of the recording's valid frames
//                    (default: NMSE, local CCA and the ‖r‖ peaks then measure motion about the
//                    recording's own neutral pose);
//   kSubjectNeutral  R'_t = R_t · N⁻¹, N the mean orientation of the valid frames of the
//                    subject's training segments, one constant per subject (meaningful when a
//                    subject's recordings share one reference pose; otherwise their offsets
//                    remain, as with kFirstFrame).
// R'_t = R_t · R⁻¹ is the rotation from the reference pose to frame t in the fit's fixed axes
// (a fit P_t = R_t·P_0 re-referenced to P_ref = R·P_0 gives P_t = R_t·R⁻¹·P_ref).
// The mean orientation is the unit quaternion q maximising Σ_t (q·q_t)² (the principal
// eigenvector of Σ_t q_t q_tᵀ; Markley et al. 2007, "Averaging quaternions"), which does not
// depend on the quaternions' signs. The reference is applied once to the recordings, before
// the motion normaliser is fitted, so training targets, predictions and metrics all use it.
#include <torch/types.h>

#include <string>
#include <vector>

#include "libmotion/data/recording.h"
#include "libmotion/data/splits.h"

namespace motion::data {

enum class HeadReference { kFirstFrame, kRecordingMean, kSubjectNeutral };
std::string to_string(HeadReference reference);  // "first_frame", "recording_mean", "subject_neutral"
HeadReference head_reference_from_string(const std::string& s);  // UsageError listing the three

// Mean orientation of rotation vectors [T, 3] (rad) over the frames where `valid` ([T] bool,
// optional) is true: a rotation vector [3] float64. ShapeError without any such frame.
torch::Tensor mean_orientation(const torch::Tensor& rotvecs, const torch::Tensor& valid = {});

// R'_t = R_t · R_ref⁻¹ for rotation vectors [T, 3] and a reference rotation vector [3]:
// [T, 3] in the input's dtype.
torch::Tensor relative_to(const torch::Tensor& rotvecs, const torch::Tensor& reference);

// The reference rotation of every recording under `reference` ([3] float64 each, in order).
// `training`: the training segments (kSubjectNeutral only; a subject with no valid training
// frame is a ShapeError naming it). Every recording's motion must be [T, 3] rotation vectors
// (ShapeError naming the recording otherwise).
std::vector<torch::Tensor> head_references(const std::vector<Recording>& recordings,
                                           HeadReference reference,
                                           const std::vector<Segment>& training = {});

// Re-expresses every recording's head rotation relative to its reference (in place).
void apply_head_reference(std::vector<Recording>& recordings, HeadReference reference,
                          const std::vector<Segment>& training = {});

}  // namespace motion::data
