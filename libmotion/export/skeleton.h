#pragma once
// The skeleton a body model's file records (meta.json "skeleton", model.h; docs/export.md,
// "Skeleton"): the BVH hierarchy that the model's channels <joint>_rx, _ry, _rz drive, with one
// frame for the joints it does not drive. `motion export` records it (from a run's
// export.yaml or --skeleton); `motion synth` writes BVH with it and `motion serve` hands it to
// the live page (docs/serve.md).
#include <string>
#include <vector>

#include "libmotion/export/model.h"
#include "libmotion/motion/bvh.h"

namespace motion::exporting {

// The joints a rotation-vector model drives: its channels in triplets <joint>_rx, _ry, _rz.
// UsageError naming `where` for channels of another form.
std::vector<std::string> rotvec_joints(const std::vector<std::string>& channels, const std::string& where);

// IoError naming `where` and listing every joint of `joints` that `skeleton` lacks ("the model
// [model_name] drives N joints").
void require_joints(const motion::Bvh& skeleton, const std::vector<std::string>& joints, const std::string& where,
                    const std::string& model_name = "");

// IoError naming `where` when a joint of `joints` is not in `skeleton` or has not 3 rotation
// channels (what a rotation vector sets).
void check_skeleton_joints(const motion::Bvh& skeleton, const std::vector<std::string>& joints,
                           const std::string& where);

// The text a body model's file records: the hierarchy of `skeleton` and one frame (its first,
// or zeros when it has none, as motion::bvh_from_rotvec_clip poses it) with frame time 1 / fps,
// written by motion::format_bvh (no path in it). The joints `channels` drive are checked
// (rotvec_joints, check_skeleton_joints).
std::string skeleton_text(const motion::Bvh& skeleton, const std::vector<std::string>& channels, double fps,
                          const std::string& where);

// The skeleton `model`'s file records, parsed (UsageError when it records none).
motion::Bvh model_skeleton(const Model& model);

}  // namespace motion::exporting
