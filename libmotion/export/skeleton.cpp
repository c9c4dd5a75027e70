#include "libmotion/export/skeleton.h"

#include <torch/torch.h>

#include <algorithm>

#include "libmotion/core/error.h"

namespace motion::exporting {

std::vector<std::string> rotvec_joints(const std::vector<std::string>& channels, const std::string& where) {
  if (channels.empty() || channels.size() % 3 != 0)
    throw UsageError(where + ": " + std::to_string(channels.size()) +
                     " channels are not rotation vectors of joints (3 per joint)");
  std::vector<std::string> joints;
  for (size_t k = 0; k < channels.size(); k += 3) {
    const std::string& ch = channels[k];
    const std::string joint = ch.size() > 3 ? ch.substr(0, ch.size() - 3) : "";
    if (joint.empty() || ch != joint + "_rx" || channels[k + 1] != joint + "_ry" || channels[k + 2] != joint + "_rz")
      throw UsageError(where + ": channels " + ch + ", " + channels[k + 1] + ", " + channels[k + 2] +
                       " are not <joint>_rx, _ry, _rz");
    joints.push_back(joint);
  }
  return joints;
}

void check_skeleton_joints(const motion::Bvh& bvh, const std::vector<std::string>& joints,
                           const std::string& where) {
  for (const auto& name : joints) {
    const auto it = std::find_if(bvh.joints.begin(), bvh.joints.end(), [&](const auto& j) { return j.name == name; });
    if (it != bvh.joints.end() && it->rotation_order().size() != 3)
      throw IoError(where, "joint " + name + " has " + std::to_string(it->rotation_order().size()) +
                               " rotation channels; a rotation vector needs 3");
  }
  require_joints(bvh, joints, where);
}

void require_joints(const motion::Bvh& bvh, const std::vector<std::string>& joints, const std::string& where,
                    const std::string& model_name) {
  const auto have = bvh.joint_names();
  std::string list;
  for (const auto& j : joints)
    if (std::find(have.begin(), have.end(), j) == have.end()) list += (list.empty() ? "" : ", ") + j;
  if (!list.empty())
    throw IoError(where, "has no joint " + list + " (the model " + (model_name.empty() ? "" : model_name + " ") +
                             "drives " + std::to_string(joints.size()) + " joints)");
}

std::string skeleton_text(const motion::Bvh& skeleton, const std::vector<std::string>& channels, double fps,
                          const std::string& where) {
  check_skeleton_joints(skeleton, rotvec_joints(channels, where), where);
  motion::Bvh one = skeleton;
  one.motion = skeleton.frames() > 0 ? skeleton.motion.slice(0, 0, 1).clone()
                                     : torch::zeros({1, skeleton.channel_count()}, torch::kFloat64);
  one.frame_time = 1.0 / fps;
  one.validate();
  return motion::format_bvh(one);
}

motion::Bvh model_skeleton(const Model& model) {
  if (!model.has_skeleton()) throw UsageError(model.path() + ": the model file records no skeleton");
  return motion::parse_bvh(model.skeleton_bvh(), model.path() + " (meta.json skeleton)");
}

}  // namespace motion::exporting
