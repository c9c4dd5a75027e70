#include "libmotion/data/head_reference.h"

#include <torch/torch.h>

#include <map>

#include "libmotion/core/error.h"
#include "libmotion/motion/rotations.h"

namespace motion::data {

namespace rot = ::motion::motion;

std::string to_string(HeadReference reference) {
  switch (reference) {
    case HeadReference::kFirstFrame: return "first_frame";
    case HeadReference::kRecordingMean: return "recording_mean";
    case HeadReference::kSubjectNeutral: return "subject_neutral";
  }
  return "?";
}

HeadReference head_reference_from_string(const std::string& s) {
  if (s == "first_frame") return HeadReference::kFirstFrame;
  if (s == "recording_mean") return HeadReference::kRecordingMean;
  if (s == "subject_neutral") return HeadReference::kSubjectNeutral;
  throw UsageError("head reference '" + s + "': expected first_frame, recording_mean or subject_neutral");
}

namespace {

void check_rotvecs(const torch::Tensor& r, const std::string& what) {
  if (!r.defined() || r.dim() != 2 || r.size(1) != 3)
    throw ShapeError(what + ": head rotations must be [T, 3] rotation vectors, got " +
                     (r.defined() ? c10::str(r.sizes()) : std::string("none")));
}

// Σ_t q_t q_tᵀ over the selected frames: [4, 4] float64.
torch::Tensor scatter(const torch::Tensor& rotvecs, const torch::Tensor& valid) {
  auto r = rotvecs.to(torch::kFloat64);
  if (valid.defined()) r = r.index({valid.to(torch::kBool)});
  auto q = rot::rotvec_to_quat(r);  // [n, 4]
  return q.t().mm(q);
}

torch::Tensor principal_rotation(const torch::Tensor& m, int64_t frames, const std::string& what) {
  if (frames == 0) throw ShapeError(what + ": no valid frame to take a mean orientation from");
  auto [values, vectors] = torch::linalg_eigh(m);  // ascending eigenvalues
  return rot::quat_to_rotvec(vectors.select(1, 3));
}

}  // namespace

torch::Tensor mean_orientation(const torch::Tensor& rotvecs, const torch::Tensor& valid) {
  check_rotvecs(rotvecs, "mean_orientation");
  if (valid.defined() && (valid.dim() != 1 || valid.size(0) != rotvecs.size(0)))
    throw ShapeError("mean_orientation: the valid mask must be [" + std::to_string(rotvecs.size(0)) + "]");
  const int64_t n = valid.defined() ? valid.to(torch::kBool).sum().item<int64_t>() : rotvecs.size(0);
  return principal_rotation(scatter(rotvecs, valid), n, "mean_orientation");
}

torch::Tensor relative_to(const torch::Tensor& rotvecs, const torch::Tensor& reference) {
  check_rotvecs(rotvecs, "relative_to");
  if (!reference.defined() || reference.numel() != 3)
    throw ShapeError("relative_to: the reference must be one rotation vector [3]");
  auto q = rot::rotvec_to_quat(rotvecs.to(torch::kFloat64));
  auto qr = rot::rotvec_to_quat(reference.to(torch::kFloat64).reshape({1, 3}));
  return rot::quat_to_rotvec(rot::quat_multiply(q, rot::quat_conjugate(qr))).to(rotvecs.scalar_type());
}

std::vector<torch::Tensor> head_references(const std::vector<Recording>& recordings,
                                           HeadReference reference,
                                           const std::vector<Segment>& training) {
  for (const auto& r : recordings) check_rotvecs(r.motion, "recording " + r.subject + "/" + r.id);
  std::vector<torch::Tensor> out;
  switch (reference) {
    case HeadReference::kFirstFrame:
      for (const auto& r : recordings) {
        auto idx = r.valid.to(torch::kBool).nonzero();
        if (idx.size(0) == 0)
          throw ShapeError("recording " + r.subject + "/" + r.id + ": no valid frame to refer the head rotation to");
        out.push_back(r.motion[idx[0][0].item<int64_t>()].to(torch::kFloat64));
      }
      return out;
    case HeadReference::kRecordingMean:
      for (const auto& r : recordings)
        out.push_back(principal_rotation(scatter(r.motion, r.valid),
                                         r.valid.to(torch::kBool).sum().item<int64_t>(),
                                         "recording " + r.subject + "/" + r.id));
      return out;
    case HeadReference::kSubjectNeutral: {
      std::map<std::string, torch::Tensor> m;
      std::map<std::string, int64_t> n;
      for (const auto& s : training) {
        if (s.recording >= recordings.size())
          throw ShapeError("head_references: a training segment names recording " +
                           std::to_string(s.recording) + " of " + std::to_string(recordings.size()));
        const auto& r = recordings[s.recording];
        auto motion = r.motion.slice(0, s.begin, s.end);
        auto valid = r.valid.slice(0, s.begin, s.end);
        auto add = scatter(motion, valid);
        m[r.subject] = m.count(r.subject) ? m[r.subject] + add : add;
        n[r.subject] += valid.to(torch::kBool).sum().item<int64_t>();
      }
      std::map<std::string, torch::Tensor> neutral;
      for (const auto& r : recordings) {
        if (!neutral.count(r.subject)) {
          if (!m.count(r.subject) || n[r.subject] == 0)
            throw ShapeError("subject " + r.subject + ": no valid training frame for a neutral head orientation");
          neutral[r.subject] = principal_rotation(m[r.subject], n[r.subject], "subject " + r.subject);
        }
        out.push_back(neutral[r.subject]);
      }
      return out;
    }
  }
  return out;
}

void apply_head_reference(std::vector<Recording>& recordings, HeadReference reference,
                          const std::vector<Segment>& training) {
  const auto refs = head_references(recordings, reference, training);
  for (size_t i = 0; i < recordings.size(); ++i)
    recordings[i].motion = relative_to(recordings[i].motion, refs[i]);
}

}  // namespace motion::data
