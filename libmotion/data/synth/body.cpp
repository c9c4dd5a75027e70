#include "libmotion/data/synth/body.h"

#include "libmotion/data/synth/fixed.h"

#include <torch/torch.h>

#include <charconv>
#include <cmath>
#include <functional>
#include <map>

#include "libmotion/core/error.h"
#include "libmotion/data/synth/fixed.h"
#include "libmotion/data/synth/processes.h"
#include "libmotion/data/synth/rng.h"

namespace motion::data::synth {
namespace {

constexpr double kDeg = 57.29577951308232;

std::vector<SkeletonJoint> build_skeleton() {
  std::vector<SkeletonJoint> j;
  std::map<std::string, int64_t> index;
  auto add = [&](const std::string& name, const std::string& parent, std::array<double, 3> off,
                 bool end = false, std::array<double, 3> end_off = {}) {
    SkeletonJoint s;
    s.name = name;
    s.parent = parent.empty() ? -1 : index.at(parent);
    s.offset = off;
    s.end_site = end;
    s.end_offset = end_off;
    index[name] = static_cast<int64_t>(j.size());
    j.push_back(s);
  };
  add("Hips", "", {0, 0, 0});
  add("Spine", "Hips", {0, 8, 0});
  add("Spine1", "Spine", {0, 10, 0});
  add("Spine2", "Spine1", {0, 10, 0});
  add("Spine3", "Spine2", {0, 10, 0});
  add("Neck", "Spine3", {0, 12, 0});
  add("Neck1", "Neck", {0, 5, 0});
  add("Head", "Neck1", {0, 6, 0}, true, {0, 18, 0});
  for (int side = 0; side < 2; ++side) {
    const std::string S = side == 0 ? "Right" : "Left";
    const double sx = side == 0 ? -1.0 : 1.0;  // the character's left is +x
    add(S + "Shoulder", "Spine3", {sx * 3, 9, 0});
    add(S + "Arm", S + "Shoulder", {sx * 14, 0, 0});
    add(S + "ForeArm", S + "Arm", {sx * 28, 0, 0});
    add(S + "Hand", S + "ForeArm", {sx * 25, 0, 0});
    add(S + "HandThumb1", S + "Hand", {sx * 2, -1, 3});
    add(S + "HandThumb2", S + "HandThumb1", {sx * 3, 0, 1.5});
    add(S + "HandThumb3", S + "HandThumb2", {sx * 2.5, 0, 1}, true, {sx * 2, 0, 0.5});
    struct Finger { const char* name; double z, l1, l2, l3; };
    const Finger fingers[4] = {{"Index", 2, 6, 3.5, 2.5}, {"Middle", 0.5, 6.5, 4, 2.5},
                               {"Ring", -1, 6, 3.5, 2.5}, {"Pinky", -2.5, 5, 2.5, 2}};
    for (const auto& f : fingers) {
      const std::string n = f.name;
      add(S + "InHand" + n, S + "Hand", {sx * 3, 0, f.z});
      add(S + "Hand" + n + "1", S + "InHand" + n, {sx * f.l1, 0, 0});
      add(S + "Hand" + n + "2", S + "Hand" + n + "1", {sx * f.l2, 0, 0});
      add(S + "Hand" + n + "3", S + "Hand" + n + "2", {sx * f.l3, 0, 0}, true, {sx * 2, 0, 0});
    }
  }
  for (int side = 0; side < 2; ++side) {
    const std::string S = side == 0 ? "Right" : "Left";
    const double sx = side == 0 ? -1.0 : 1.0;
    add(S + "UpLeg", "Hips", {sx * 9, -4, 0});
    add(S + "Leg", S + "UpLeg", {0, -43, 0});
    add(S + "Foot", S + "Leg", {0, -42, 0});
    add(S + "ForeFoot", S + "Foot", {0, -6, 12});
    add(S + "ToeBase", S + "ForeFoot", {0, -2, 5}, true, {0, 0, 4});
  }
  return j;
}

}  // namespace

const std::vector<SkeletonJoint>& genea_like_skeleton() {
  static const std::vector<SkeletonJoint> skeleton = build_skeleton();
  return skeleton;
}

std::vector<std::string> upper_body_joint_names() {
  return {"Spine",        "Spine1",   "Spine2",       "Spine3",        "Neck",
          "Neck1",        "Head",     "RightShoulder", "RightArm",     "RightForeArm",
          "RightHand",    "LeftShoulder", "LeftArm",   "LeftForeArm",  "LeftHand"};
}

BodyMotion generate_body(const Conversation& c, const HeadMotion& head, uint64_t seed) {
  const auto& sk = genea_like_skeleton();
  const int64_t J = static_cast<int64_t>(sk.size());
  const double fps = head.fps;
  const int64_t T = head.rotvec.size(0);
  if (T != static_cast<int64_t>(std::floor(c.duration_s * fps)))
    throw ShapeError("generate_body: head motion does not cover the conversation");
  std::map<std::string, int64_t> idx;
  for (int64_t j = 0; j < J; ++j) idx[sk[j].name] = j;
  BodyMotion b;
  b.fps = fps;
  const int64_t C = 6 + 3 * (J - 1);
  b.channels = torch::zeros({T, C}, torch::kFloat64);
  double* ch = b.channels.data_ptr<double>();
  // Column of joint j's rotation channel a (0 = Z, 1 = X, 2 = Y).
  auto col = [&](const std::string& joint, int a) {
    const int64_t j = idx.at(joint);
    return j == 0 ? 3 + a : 6 + 3 * (j - 1) + a;
  };
  auto add = [&](const std::string& joint, int a, const std::vector<double>& v) {
    const int64_t k = col(joint, a);
    for (int64_t t = 0; t < T; ++t) ch[t * C + k] += v[t];
  };
  Rng rng(derive_seed(seed, {9}));
  const SubjectStyle& s = c.target;

  // Speaking activity (arms in gesture space) and energy, at fps.
  std::vector<double> speaking(T, 0.0), energy(T, 0.0);
  for (const auto& turn : c.turns) {
    if (turn.speaker != 0) continue;
    const int64_t a = std::max<int64_t>(0, static_cast<int64_t>(std::ceil(turn.start * fps)));
    const int64_t e = std::min<int64_t>(T, static_cast<int64_t>(std::ceil(turn.end * fps)));
    for (int64_t t = a; t < e; ++t) speaking[t] = 1.0;
  }
  zero_phase_lowpass(speaking, 0.6, fps);
  {
    auto drv = prosody_drivers(c.prosody[0], fps, T);
    const float* d = drv.data_ptr<float>();
    for (int64_t t = 0; t < T; ++t) energy[t] = d[2 * t];
    zero_phase_lowpass(energy, 1.0, fps);
  }

  // Root: seated-standing sway; the hips carry a slow weight shift that the legs follow.
  {
    auto x = ornstein_uhlenbeck(rng, T, fps, 2.0, 4.0), y = ornstein_uhlenbeck(rng, T, fps, 0.5, 3.0), z = ornstein_uhlenbeck(rng, T, fps, 1.5, 4.0);
    for (int64_t t = 0; t < T; ++t) {
      ch[t * C + 0] = x[t];
      ch[t * C + 1] = 95.0 + y[t];
      ch[t * C + 2] = z[t];
    }
    add("Hips", 2, ornstein_uhlenbeck(rng, T, fps, 3.0, 5.0));
    add("Hips", 0, ornstein_uhlenbeck(rng, T, fps, 1.0, 4.0));
    add("Hips", 1, ornstein_uhlenbeck(rng, T, fps, 1.0, 4.0));
    for (int64_t t = 0; t < T; ++t) ch[t * C + col("Hips", 0)] += 0.8 * x[t];  // lean with sway
  }
  // Legs: weight shift and knee flexion.
  {
    auto w = ornstein_uhlenbeck(rng, T, fps, 2.0, 6.0);
    for (const char* S : {"Right", "Left"}) {
      const std::string side = S;
      add(side + "UpLeg", 0, w);
      add(side + "UpLeg", 1, ornstein_uhlenbeck(rng, T, fps, 2.0, 5.0));
      auto knee = ornstein_uhlenbeck(rng, T, fps, 1.0, 5.0);
      for (auto& v : knee) v += 3.0;
      add(side + "Leg", 1, knee);
      std::vector<double> foot(T);
      for (int64_t t = 0; t < T; ++t) foot[t] = -w[t];
      add(side + "Foot", 0, foot);
      add(side + "Foot", 1, ornstein_uhlenbeck(rng, T, fps, 1.0, 5.0));
    }
  }
  // Spine: forward lean with speaking energy, slow twist.
  {
    auto twist = ornstein_uhlenbeck(rng, T, fps, 2.0, 4.0), bend = ornstein_uhlenbeck(rng, T, fps, 1.0, 4.0),
         lean = ornstein_uhlenbeck(rng, T, fps, 1.0, 4.0);
    std::vector<double> x(T), y(T), z(T);
    for (int64_t t = 0; t < T; ++t) {
      x[t] = (lean[t] + 4.0 * energy[t]) / 4.0;
      y[t] = twist[t] / 4.0;
      z[t] = bend[t] / 4.0;
    }
    for (const char* j : {"Spine", "Spine1", "Spine2", "Spine3"}) {
      add(j, 1, x);
      add(j, 2, y);
      add(j, 0, z);
    }
  }
  // Neck and head: the head model's rotation split over three joints (exact: the parts share
  // the axis, so their product is the head rotation).
  {
    const double* r = head.rotvec.data_ptr<double>();
    const std::pair<const char*, double> parts[3] = {{"Neck", 0.3}, {"Neck1", 0.2}, {"Head", 0.5}};
    for (const auto& [name, w] : parts) {
      const int64_t kz = col(name, 0), kx = col(name, 1), ky = col(name, 2);
      for (int64_t t = 0; t < T; ++t) {
        const auto e = matrix_to_euler_zxy(
            rotvec_to_matrix({w * r[3 * t], w * r[3 * t + 1], w * r[3 * t + 2]}));
        ch[t * C + kz] += e[0] * kDeg;
        ch[t * C + kx] += e[1] * kDeg;
        ch[t * C + ky] += e[2] * kDeg;
      }
    }
  }
  // Beats: one stroke per pitch accent of the target's speech.
  std::vector<double> beat[2] = {std::vector<double>(T, 0.0), std::vector<double>(T, 0.0)};
  for (double ta : c.prosody[0].accents) {
    const bool right = rng.bernoulli(s.right_handed);
    const bool both = rng.bernoulli(0.15);
    const double amp = rng.lognormal(18.0, 0.3);
    b.beats.push_back(ta);
    const double w = 0.1;
    const int64_t a = std::max<int64_t>(0, static_cast<int64_t>(std::ceil((ta - 3 * w) * fps)));
    const int64_t e = std::min<int64_t>(T, static_cast<int64_t>(std::ceil((ta + 3 * w) * fps)));
    for (int64_t t = a; t < e; ++t) {
      const double z = (static_cast<double>(t) / fps - ta) / w;
      const double v = amp * std::exp(-0.5 * z * z);
      if (right || both) beat[0][t] += v;
      if (!right || both) beat[1][t] += v;
    }
  }
  // Arms: rest alongside the body (T-pose arm lowered ~75 deg), rising into gesture space while
  // speaking; elbow flexion and wrist strokes carry the beats. side 0 = right (mirror sign -1).
  for (int side = 0; side < 2; ++side) {
    const std::string S = side == 0 ? "Right" : "Left";
    const double m = side == 0 ? 1.0 : -1.0;  // mirror: right-arm angles are negated on the left
    const double handed = side == 0 ? s.right_handed : 1.0 - s.right_handed;
    auto ab = ornstein_uhlenbeck(rng, T, fps, 3.0, 3.0), fw = ornstein_uhlenbeck(rng, T, fps, 4.0, 3.0),
         tw = ornstein_uhlenbeck(rng, T, fps, 5.0, 3.0), el = ornstein_uhlenbeck(rng, T, fps, 5.0, 2.0),
         wr = ornstein_uhlenbeck(rng, T, fps, 5.0, 2.0), sh = ornstein_uhlenbeck(rng, T, fps, 1.5, 3.0);
    std::vector<double> arm_z(T), arm_y(T), arm_x(T), fore_y(T), hand_z(T), hand_x(T), sh_z(T);
    for (int64_t t = 0; t < T; ++t) {
      const double g = speaking[t] * (0.5 + handed);
      arm_z[t] = m * (75.0 - 15.0 * g + ab[t]);
      arm_y[t] = m * (10.0 + 20.0 * g + fw[t]);
      arm_x[t] = tw[t];
      fore_y[t] = m * (20.0 + 40.0 * g + beat[side][t] + el[t]);
      hand_z[t] = m * (0.4 * beat[side][t] + wr[t]);
      hand_x[t] = 0.5 * wr[t];
      sh_z[t] = m * (0.1 * beat[side][t]) + sh[t];
    }
    add(S + "Shoulder", 0, sh_z);
    add(S + "Arm", 0, arm_z);
    add(S + "Arm", 2, arm_y);
    add(S + "Arm", 1, arm_x);
    add(S + "ForeArm", 2, fore_y);
    add(S + "Hand", 0, hand_z);
    add(S + "Hand", 1, hand_x);
    // Fingers: a slow shared curl plus per-finger variation, spread over the phalanges.
    auto curl = ornstein_uhlenbeck(rng, T, fps, 8.0, 2.0);
    for (const char* f : {"Index", "Middle", "Ring", "Pinky"}) {
      auto own = ornstein_uhlenbeck(rng, T, fps, 4.0, 1.5);
      for (int k = 1; k <= 3; ++k) {
        std::vector<double> v(T);
        for (int64_t t = 0; t < T; ++t) v[t] = m * (15.0 + curl[t] + own[t]) * (k == 1 ? 1.0 : 0.8);
        add(S + "Hand" + f + std::to_string(k), 0, v);
      }
    }
    auto thumb = ornstein_uhlenbeck(rng, T, fps, 5.0, 2.0);
    for (int k = 1; k <= 3; ++k) {
      std::vector<double> v(T);
      for (int64_t t = 0; t < T; ++t) v[t] = m * (10.0 + thumb[t]) * 0.7;
      add(S + "HandThumb" + std::to_string(k), 2, v);
    }
  }
  return b;
}

}  // namespace motion::data::synth

namespace motion::data::synth {

motion::Bvh to_bvh(const BodyMotion& body) {
  using motion::BvhChannel;
  const auto& sk = genea_like_skeleton();
  motion::Bvh b;
  int64_t column = 0;
  for (const auto& j : sk) {
    motion::BvhJoint bj;
    bj.name = j.name;
    bj.parent = j.parent;
    bj.offset = j.offset;
    if (j.parent < 0)
      bj.channels = {BvhChannel::kXposition, BvhChannel::kYposition, BvhChannel::kZposition};
    for (auto c : {BvhChannel::kZrotation, BvhChannel::kXrotation, BvhChannel::kYrotation})
      bj.channels.push_back(c);
    bj.first_channel = column;
    column += static_cast<int64_t>(bj.channels.size());
    bj.has_end_site = j.end_site;
    bj.end_site = j.end_offset;
    b.joints.push_back(bj);
  }
  b.motion = body.channels;
  b.frame_time = 1.0 / body.fps;
  b.validate();
  return b;
}

std::string format_body_bvh(const BodyMotion& body, int decimals) {
  const auto& sk = genea_like_skeleton();
  const int64_t J = static_cast<int64_t>(sk.size());
  std::vector<std::vector<int64_t>> children(J);
  for (int64_t j = 1; j < J; ++j) children[sk[j].parent].push_back(j);
  std::string t;
  auto num = [&](double v, int prec) { append_fixed(t, v, prec); };
  t += "HIERARCHY\n";
  std::function<void(int64_t, int)> emit = [&](int64_t j, int depth) {
    const std::string ind(depth, '\t');
    t += ind + (j == 0 ? "ROOT " : "JOINT ") + sk[j].name + "\n" + ind + "{\n" + ind + "\tOFFSET ";
    for (int a = 0; a < 3; ++a) {
      num(sk[j].offset[a], 6);
      t += a < 2 ? ' ' : '\n';
    }
    t += ind + (j == 0 ? "\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n"
                       : "\tCHANNELS 3 Zrotation Xrotation Yrotation\n");
    for (int64_t c : children[j]) emit(c, depth + 1);
    if (sk[j].end_site) {
      t += ind + "\tEnd Site\n" + ind + "\t{\n" + ind + "\t\tOFFSET ";
      for (int a = 0; a < 3; ++a) {
        num(sk[j].end_offset[a], 6);
        t += a < 2 ? ' ' : '\n';
      }
      t += ind + "\t}\n";
    }
    t += ind + "}\n";
  };
  emit(0, 0);
  const auto ch = body.channels.contiguous();
  const int64_t T = ch.size(0), C = ch.size(1);
  t += "MOTION\nFrames: " + std::to_string(T) + "\nFrame Time: ";
  num(1.0 / body.fps, 7);
  t += '\n';
  const double* v = ch.data_ptr<double>();
  t.reserve(t.size() + static_cast<size_t>(T * C * 9));
  for (int64_t f = 0; f < T; ++f) {
    for (int64_t c = 0; c < C; ++c) {
      if (c) t += ' ';
      num(v[f * C + c], decimals);
    }
    t += '\n';
  }
  return t;
}

}  // namespace motion::data::synth
