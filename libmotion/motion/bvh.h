#pragma once
// BVH (Biovision hierarchy) motion files: reading, writing, forward kinematics, joint
// selection and frame-rate conversion.
//
// Reading follows Blender's and PyMO's interpretation (docs/motion.md):
// - Each joint's rotation channels, in the order listed in its CHANNELS line, compose as an
//   intrinsic rotation: "Zrotation Xrotation Yrotation" with values (z, x, y) degrees gives
//   L = Rz(z) Rx(x) Ry(y) (Euler sequence "ZXY" of rotations.h).
// - Position channels replace the matching components of the joint's OFFSET (the translation
//   in the parent's frame). The root's parent frame is the world, so the root's position
//   channels are its world position (its OFFSET only applies when it has none).
// - Forward kinematics, joints in file order (a parent before its children):
//     G_root = L_root,          p_root = t_root
//     G_j    = G_parent(j) L_j,  p_j    = p_parent(j) + G_parent(j) t_j
//   with t_j the joint's offset (position channels substituted) and p_j its global position.
#include <torch/types.h>

#include <array>
#include <iosfwd>
#include <string>
#include <vector>

#include "libmotion/motion/clip.h"

namespace motion::motion {

// One channel of a BVH joint.
enum class BvhChannel { kXposition, kYposition, kZposition, kXrotation, kYrotation, kZrotation };
std::string to_string(BvhChannel c);  // "Xposition", ...
std::ostream& operator<<(std::ostream& os, BvhChannel c);
inline bool is_rotation(BvhChannel c) { return c >= BvhChannel::kXrotation; }
// 0, 1, 2 for X, Y, Z.
inline int64_t channel_axis(BvhChannel c) { return static_cast<int64_t>(c) % 3; }

struct BvhJoint {
  std::string name;
  int64_t parent = -1;                     // index into Bvh::joints; -1 for a ROOT
  std::array<double, 3> offset{};          // OFFSET in the parent's frame (file units)
  std::vector<BvhChannel> channels;        // CHANNELS in file order (0..6 of them)
  int64_t first_channel = 0;               // column of channels[0] in Bvh::motion
  bool has_end_site = false;               // an "End Site" child (not a joint)
  std::array<double, 3> end_site{};        // its OFFSET
  // The joint's rotation channels as an intrinsic Euler sequence ("ZXY"); "" if none.
  std::string rotation_order() const;
};

struct Bvh {
  std::vector<BvhJoint> joints;  // depth-first file order, End Sites excluded
  torch::Tensor motion;          // [T, C] float64, channel values as in the file (degrees)
  double frame_time = 0;         // seconds per frame ("Frame Time:")

  int64_t frames() const { return motion.defined() ? motion.size(0) : 0; }
  int64_t channel_count() const;  // C = sum of the joints' channel counts
  double fps() const { return 1.0 / frame_time; }
  // Index of a joint by name; ShapeError listing the joints if absent.
  int64_t joint_index(const std::string& name) const;
  std::vector<std::string> joint_names() const;
  // Column names "<joint>_<channel>" (e.g. "Hips_Xposition"), C of them.
  std::vector<std::string> channel_names() const;
  // The motion as a clip (representation kMixed: positions and Euler degrees).
  Clip to_clip() const;
  // Checks the structure (parents before children, channel columns contiguous and in order,
  // motion [T, C], frame_time > 0); ShapeError otherwise.
  void validate() const;
};

// Parses a BVH file. ParseError "<path>:<line>: ..." for a malformed hierarchy, unknown
// channels, a missing or bad "Frames:" / "Frame Time:", a frame line with the wrong number of
// values, non-numeric or non-finite values, fewer frame lines than "Frames:" declares
// (truncated file) or more. IoError if unreadable.
Bvh read_bvh(const std::string& path);
// Parses BVH text; `name` is used in error messages.
Bvh parse_bvh(const std::string& text, const std::string& name = "<bvh>");
// Writes a BVH file atomically (tab-indented, values with `precision` significant digits).
void write_bvh(const std::string& path, const Bvh& bvh, int precision = 10);
std::string format_bvh(const Bvh& bvh, int precision = 10);

// Local rotation matrices of every joint, [T, J, 3, 3] float64 (identity for joints without
// rotation channels).
torch::Tensor local_rotations(const Bvh& bvh);
// Local translations t_j of every joint (offset with position channels substituted),
// [T, J, 3].
torch::Tensor local_translations(const Bvh& bvh);
// Global joint positions by forward kinematics (formula above), [T, J, 3] float64, file units.
torch::Tensor forward_kinematics(const Bvh& bvh);
// Global rotations G_j, [T, J, 3, 3].
torch::Tensor global_rotations(const Bvh& bvh);

// Indices of the named joints, in the order given; ShapeError naming the first unknown one.
std::vector<int64_t> select_joints(const Bvh& bvh, const std::vector<std::string>& names);
// The 15 upper-body joints of the GENEA 2020 skeleton without fingers (thesis ch. 5): Spine,
// Spine1, Spine2, Spine3, Neck, Neck1, Head, RightShoulder, RightArm, RightForeArm, RightHand,
// LeftShoulder, LeftArm, LeftForeArm, LeftHand.
const std::vector<std::string>& genea_upper_body_joints();

// Global positions of the given joints (all joints when empty) as a clip: [T, 3 * J],
// channels "<joint>_X", "<joint>_Y", "<joint>_Z" in the order given, representation kPosition,
// fps = bvh.fps().
Clip positions_clip(const Bvh& bvh, const std::vector<std::string>& joints = {});
// Local rotations of the given joints (all with rotation channels when empty) as rotation
// vectors: [T, 3 * J], channels "<joint>_rx", "_ry", "_rz", representation kRotvec.
Clip rotvec_clip(const Bvh& bvh, const std::vector<std::string>& joints = {});

// A BVH with the skeleton (hierarchy, offsets, channel orders) of `skeleton` and new motion:
// `rotations` [T, J, 3, 3] local rotation matrices of every joint, converted to each joint's
// own channel order (3 rotation channels: exact; 1: the angle about that axis of a rotation
// about it; 2: ShapeError); `translations` [T, J, 3] local translations supplying the position
// channels (undefined: keep the skeleton's offsets, i.e. position channels = offsets);
// frame_time = 1 / fps.
Bvh bvh_from_rotations(const Bvh& skeleton, const torch::Tensor& rotations,
                       const torch::Tensor& translations, double fps);
// Replaces the rotations of the joints named in `clip` (a kRotvec clip as made by rotvec_clip)
// in a copy of `skeleton` whose motion has clip.frames() frames; other joints keep the
// skeleton's first frame (or rest pose when it has no frames). Root positions from
// `root_positions` [T, 3] when defined.
Bvh bvh_from_rotvec_clip(const Bvh& skeleton, const Clip& clip,
                         const torch::Tensor& root_positions = {});

// Frame-rate conversion (60 -> 20 fps, or any non-integer ratio): frame count and times as
// motion::resample (clip.h); each joint's rotation interpolated by quaternion slerp and
// written back in its own channel order (joints with 1 or 2 rotation channels: linear in the
// angles); position channels linearly.
Bvh resample(const Bvh& bvh, double fps);

}  // namespace motion::motion
