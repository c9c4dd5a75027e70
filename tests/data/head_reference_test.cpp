// Head-pose references (data/head_reference.h, docs/fidelity.md item 0) on hand-built rotations:
// R_t = Rz(θ_t)·R_off with θ_t cycling through −a, 0, a, whose mean orientation is R_off by
// symmetry, so every reference has a closed form.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/core/error.h"
#include "libmotion/data/head_reference.h"
#include "libmotion/motion/rotations.h"

using namespace motion::data;
namespace rot = motion::motion;

namespace {

constexpr double kA = 0.05;

torch::Tensor thetas(int64_t T) {
  auto t = torch::arange(T, torch::kFloat64).remainder(3) - 1;  // −1, 0, 1, −1, ...
  return t * kA;
}

// Rotation vectors of Rz(θ_t)·R_off, composed as matrices.
torch::Tensor head(const torch::Tensor& theta, const std::vector<double>& off) {
  auto roff = rot::rotvec_to_matrix(torch::tensor(off, torch::kFloat64));
  return rot::matrix_to_rotvec(torch::matmul(rot::axis_rotation(2, theta), roff));
}

Recording rec(const std::string& subject, const std::string& id, const std::vector<double>& off,
              int64_t T = 30) {
  Recording r;
  r.subject = subject;
  r.id = id;
  r.fps = 100;
  r.motion = head(thetas(T), off).to(torch::kFloat32);
  r.features = torch::zeros({T, 1});
  r.speaking = torch::ones({T}, torch::kBool);
  r.valid = torch::ones({T}, torch::kBool);
  r.motion_channels = {"rx", "ry", "rz"};
  return r;
}

torch::Tensor about_z(const torch::Tensor& theta) {
  auto z = torch::zeros({theta.size(0), 3}, torch::kFloat64);
  z.select(1, 2).copy_(theta);
  return z;
}

}  // namespace

TEST_CASE("mean orientation and relative rotations: closed forms", "[head_reference]") {
  const std::vector<double> off{0.13, -0.08, 0.02};
  auto r = head(thetas(30), off);
  auto m = mean_orientation(r);
  CHECK(torch::allclose(m, torch::tensor(off, torch::kFloat64), 0, 1e-9));
  // Quaternion signs do not matter: the mean of a set and of its negated-quaternion twin agree.
  CHECK(torch::allclose(relative_to(r, m), about_z(thetas(30)), 0, 1e-9));
  // A mask selects the frames: frames with θ = a only give Rz(a)·R_off.
  auto sel = thetas(30).gt(0);
  auto ma = mean_orientation(r, sel);
  auto expect = rot::matrix_to_rotvec(torch::matmul(rot::axis_rotation(2, torch::tensor(kA, torch::kFloat64)),
                                                    rot::rotvec_to_matrix(torch::tensor(off, torch::kFloat64))));
  CHECK(torch::allclose(ma, expect, 0, 1e-9));
  CHECK_THROWS_AS(mean_orientation(r, torch::zeros({30}, torch::kBool)), motion::ShapeError);
  CHECK_THROWS_AS(mean_orientation(torch::zeros({5, 4})), motion::ShapeError);
}

TEST_CASE("head references: first frame, recording mean, subject neutral", "[head_reference]") {
  const std::vector<double> off1{0.13, 0.0, 0.0}, off2{-0.05, 0.04, 0.0}, off3{0.02, 0.1, -0.03};
  SECTION("first_frame: the first valid frame becomes the identity") {
    std::vector<Recording> v{rec("A", "1", off1)};
    v[0].valid[0] = false;  // frame 0 lost: frame 1 (θ = 0, R_off) is the first complete frame
    apply_head_reference(v, HeadReference::kFirstFrame);
    CHECK(torch::allclose(v[0].motion.to(torch::kFloat64), about_z(thetas(30)), 0, 1e-6));
  }
  SECTION("recording_mean: each recording's offset is removed") {
    std::vector<Recording> v{rec("A", "1", off1), rec("A", "2", off2)};
    auto refs = head_references(v, HeadReference::kRecordingMean);
    CHECK(torch::allclose(refs[0], torch::tensor(off1, torch::kFloat64), 0, 1e-6));
    CHECK(torch::allclose(refs[1], torch::tensor(off2, torch::kFloat64), 0, 1e-6));
    apply_head_reference(v, HeadReference::kRecordingMean);
    for (const auto& r : v) {
      CHECK(torch::allclose(r.motion.to(torch::kFloat64), about_z(thetas(30)), 0, 1e-6));
      CHECK(r.motion.scalar_type() == torch::kFloat32);
    }
  }
  SECTION("subject_neutral: one constant per subject, from its training segments") {
    // Subject A: training recordings 0 and 1 share R_off1; recording 2 (test) has R_off3.
    // Subject B: only the first 15 frames of recording 3 train.
    std::vector<Recording> v{rec("A", "1", off1), rec("A", "2", off1), rec("A", "3", off3), rec("B", "1", off2)};
    std::vector<Segment> train{{0, 0, 30}, {1, 0, 30}, {3, 0, 15}};
    auto refs = head_references(v, HeadReference::kSubjectNeutral, train);
    for (int i : {0, 1, 2}) CHECK(torch::allclose(refs[i], torch::tensor(off1, torch::kFloat64), 0, 1e-6));
    CHECK(torch::allclose(refs[3], torch::tensor(off2, torch::kFloat64), 0, 1e-6));
    apply_head_reference(v, HeadReference::kSubjectNeutral, train);
    CHECK(torch::allclose(v[0].motion.to(torch::kFloat64), about_z(thetas(30)), 0, 1e-6));
    // The test recording keeps its own offset relative to the neutral: Rz(θ)·R_off3·R_off1⁻¹.
    auto m3 = torch::matmul(torch::matmul(rot::axis_rotation(2, thetas(30)),
                                          rot::rotvec_to_matrix(torch::tensor(off3, torch::kFloat64))),
                            rot::rotvec_to_matrix(torch::tensor(off1, torch::kFloat64)).t());
    CHECK(torch::allclose(v[2].motion.to(torch::kFloat64), rot::matrix_to_rotvec(m3), 0, 1e-6));
    // A subject without training frames has no neutral.
    std::vector<Recording> w{rec("A", "1", off1), rec("C", "1", off2)};
    CHECK_THROWS_WITH(head_references(w, HeadReference::kSubjectNeutral, {{0, 0, 30}}),
                      Catch::Contains("subject C"));
  }
  CHECK(head_reference_from_string("recording_mean") == HeadReference::kRecordingMean);
  CHECK(to_string(HeadReference::kSubjectNeutral) == "subject_neutral");
  CHECK_THROWS_AS(head_reference_from_string("mean"), motion::UsageError);
  std::vector<Recording> body{rec("A", "1", off1)};
  body[0].motion = torch::zeros({30, 45});
  CHECK_THROWS_WITH(apply_head_reference(body, HeadReference::kRecordingMean), Catch::Contains("A/1"));
}
