#pragma once
// Upper-body gesture of the synthetic Trinity-style corpus, on a GENEA-2020-like skeleton:
// 64 joints (Hips root; Spine..Spine3, Neck, Neck1, Head; both arms with five fingers of three
// phalanges and four in-hand joints; both legs down to the toes), offsets in cm, Y up, the
// character facing +z with its left towards +x, every joint with Euler channels
// "Zrotation Xrotation Yrotation" (R = Rz Rx Ry, degrees) and the root also with
// "Xposition Yposition Zposition" first. Legs and fingers move too (weight shifts, finger
// curl), so selecting the 15 upper-body joints of thesis ch. 5 matters.
#include <torch/types.h>

#include <array>
#include <cstdint>
#include <string>
#include <vector>

#include "libmotion/data/synth/model.h"
#include "libmotion/motion/bvh.h"

namespace motion::data::synth {

struct SkeletonJoint {
  std::string name;
  int64_t parent = -1;                   // index into the joint list (-1 for the root)
  std::array<double, 3> offset{};        // cm, from the parent
  bool end_site = false;                 // a leaf carrying an End Site
  std::array<double, 3> end_offset{};    // cm, the End Site's offset
};

// The joints in depth-first order (a parent precedes its children).
const std::vector<SkeletonJoint>& genea_like_skeleton();

// The 15 upper-body joints of thesis ch. 5 (motion/bvh.h), in that order.
std::vector<std::string> upper_body_joint_names();

struct BodyMotion {
  double fps = 60;
  // [T, 6 + 3 * (J - 1)] float64: the root's Xposition Yposition Zposition (cm) and
  // Zrotation Xrotation Yrotation (deg), then Zrotation Xrotation Yrotation of every other
  // joint in skeleton order.
  torch::Tensor channels;
  std::vector<double> beats;  // times (s) of the beat strokes' apex (= the pitch accents used)
};

// Body motion of the target of `conversation`; `head` must be at the same fps (it gives the
// neck and head rotations, split 0.3 / 0.2 / 0.5 over Neck, Neck1, Head). Beat gestures: an
// elbow-flexion and wrist stroke (Gaussian, sd 0.1 s) with its apex at each pitch accent of
// the target's own speech, made by the right arm with probability style.right_handed; arms
// rise into gesture space while the target speaks and rest while listening.
BodyMotion generate_body(const Conversation& conversation, const HeadMotion& head, uint64_t seed);

// The body motion as a motion::Bvh on genea_like_skeleton() (for forward kinematics, joint
// selection and motion::write_bvh).
motion::Bvh to_bvh(const BodyMotion& body);

// BVH text of `body` (the same hierarchy and channels as motion::format_bvh of to_bvh(body)),
// values in fixed notation with `decimals` decimals (std::to_chars; several times faster than
// motion::format_bvh's "%.*g", bench/datagen_bench.cpp). motion::read_bvh reads it back.
std::string format_body_bvh(const BodyMotion& body, int decimals = 4);

}  // namespace motion::data::synth
