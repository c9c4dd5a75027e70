// Rotations against scipy.spatial.transform.Rotation (tests/fixtures/motion/make_rotations.py).
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/motion/rotations.h"

using namespace motion::motion;
using torch::indexing::Slice;

namespace {

struct Reference {
  motion::core::Table table;
  torch::Tensor cols(const std::string& first, int64_t n) const {
    int64_t c = table.column(first);
    return table.data.index({Slice(), Slice(c, c + n)});
  }
  torch::Tensor col(const std::string& name) const { return table.data.select(1, table.column(name)); }
};

const Reference& reference() {
  static Reference r{motion::core::read_csv(MOTION_TEST_FIXTURES_DIR "/motion/rotations_reference.csv")};
  return r;
}

double max_abs(const torch::Tensor& x) { return x.abs().max().item<double>(); }

// Angle difference wrapped to (-pi, pi].
torch::Tensor wrap(const torch::Tensor& d) { return torch::atan2(d.sin(), d.cos()); }

std::vector<std::string> sequences() {
  std::vector<std::string> out;
  for (char a : std::string("xyz"))
    for (char b : std::string("xyz"))
      for (char c : std::string("xyz"))
        if (a != b && b != c) out.push_back({a, b, c});
  const size_t n = out.size();
  for (size_t i = 0; i < n; ++i) {
    std::string u = out[i];
    for (auto& ch : u) ch = static_cast<char>(std::toupper(ch));
    out.push_back(u);
  }
  return out;
}

}  // namespace

TEST_CASE("rotation vector, quaternion and matrix agree with scipy", "[rotations]") {
  const auto& ref = reference();
  auto rv = ref.cols("rx", 3), q = ref.cols("qw", 4), m = ref.cols("m00", 9).reshape({-1, 3, 3});
  REQUIRE(rv.size(0) > 250);
  CHECK(max_abs(rotvec_to_matrix(rv) - m) < 1e-12);
  CHECK(max_abs(quat_to_matrix(q) - m) < 1e-12);
  // Quaternions are unique up to sign; with w >= 0 only w ~ 0 (angle ~ pi) remains ambiguous.
  auto q1 = rotvec_to_quat(rv);
  auto q2 = matrix_to_quat(m);
  auto sign_free = [&](const torch::Tensor& a) {
    return torch::minimum((a - q).abs().amax(-1), (a + q).abs().amax(-1)).max().item<double>();
  };
  CHECK(sign_free(q1) < 1e-12);
  CHECK(sign_free(q2) < 1e-12);
  CHECK((q2.select(-1, 0) >= 0).all().item<bool>());
  // Rotation vectors: unique except at exactly pi, where r and -r are the same rotation.
  auto angle = rv.norm(2, -1);
  auto not_pi = (angle < M_PI - 1e-12);
  auto r1 = matrix_to_rotvec(m), r2 = quat_to_rotvec(q);
  CHECK(max_abs((r1 - rv).index({not_pi})) < 1e-9);
  CHECK(max_abs((r2 - rv).index({not_pi})) < 1e-12);
  CHECK(max_abs(rotvec_to_matrix(r1) - m) < 1e-12);
  // Near zero: the smallest angles (1e-6) keep their relative accuracy.
  auto tiny = (angle < 1e-4) & (angle > 0);
  REQUIRE(tiny.sum().item<int64_t>() > 5);
  auto rel = ((r1 - rv).norm(2, -1) / angle).index({tiny});
  CHECK(rel.max().item<double>() < 1e-9);
  // Near pi (within 1e-9 .. 1e-3): angles in [0, pi], axis exact.
  auto near_pi = (angle > M_PI - 1e-3) & not_pi;
  REQUIRE(near_pi.sum().item<int64_t>() > 20);
  CHECK(max_abs((r1 - rv).index({near_pi})) < 1e-9);
  CHECK(r1.norm(2, -1).max().item<double>() <= M_PI + 1e-12);
}

TEST_CASE("float32 rotations stay accurate", "[rotations]") {
  const auto& ref = reference();
  auto rv = ref.cols("rx", 3), m = ref.cols("m00", 9).reshape({-1, 3, 3});
  auto mf = rotvec_to_matrix(rv.to(torch::kFloat32));
  CHECK(mf.scalar_type() == torch::kFloat32);
  CHECK(max_abs(mf.to(torch::kFloat64) - m) < 1e-6);
  auto back = rotvec_to_matrix(matrix_to_rotvec(m.to(torch::kFloat32))).to(torch::kFloat64);
  CHECK(max_abs(back - m) < 2e-6);
}

TEST_CASE("Euler angles in all 24 sequences agree with scipy", "[rotations]") {
  const auto& ref = reference();
  auto m = ref.cols("m00", 9).reshape({-1, 3, 3});
  for (const auto& s : sequences()) {
    INFO("sequence " << s);
    auto angles = ref.cols(s + "_0", 3);
    auto locked = ref.col(s + "_lock") > 0.5;
    // scipy's angles -> our matrix (scipy's own angles lose up to ~3e-8 at gimbal lock).
    CHECK(max_abs(euler_to_matrix(angles, s) - m) < 1e-7);
    // Our angles -> matrix reproduces the rotation everywhere, gimbal lock included.
    auto ours = matrix_to_euler(m, s);
    CHECK(max_abs(euler_to_matrix(ours, s) - m) < 1e-9);
    // Away from gimbal lock the angles themselves match scipy's.
    const bool proper = std::tolower(s[0]) == std::tolower(s[2]);
    auto mid = angles.select(1, 1);
    auto far = proper ? (mid.sin().abs() > 1e-4) : (mid.cos().abs() > 1e-4);
    far = far & ~locked;
    REQUIRE(far.sum().item<int64_t>() > 250);
    CHECK(max_abs(wrap(ours - angles).index({far})) < 1e-9);
    CHECK(max_abs((euler_to_matrix(angles, s) - m).index({far})) < 1e-12);
    // Ranges.
    if (proper) {
      CHECK(ours.select(1, 1).min().item<double>() >= 0);
      CHECK(ours.select(1, 1).max().item<double>() <= M_PI);
    } else {
      CHECK(ours.select(1, 1).abs().max().item<double>() <= M_PI / 2 + 1e-12);
    }
    // Degrees.
    auto deg = matrix_to_euler(m, s, true);
    CHECK(max_abs(deg * (M_PI / 180) - ours) < 1e-12);
    CHECK(max_abs(euler_to_matrix(deg, s, true) - m) < 1e-9);
  }
}

TEST_CASE("Euler conventions: intrinsic and extrinsic in closed form", "[rotations]") {
  auto a = torch::tensor({0.3, -0.7, 1.1}, torch::kFloat64);
  auto Rx = axis_rotation(0, a[0]), Ry = axis_rotation(1, a[1]), Rz = axis_rotation(2, a[2]);
  CHECK(max_abs(euler_to_matrix(a, "XYZ") - Rx.mm(Ry).mm(Rz)) < 1e-15);
  CHECK(max_abs(euler_to_matrix(a, "xyz") - Rz.mm(Ry).mm(Rx)) < 1e-15);
  // Rz(90 deg) maps x to y (active rotation of column vectors).
  auto r = axis_rotation(2, torch::tensor(M_PI / 2, torch::kFloat64));
  auto y = r.mv(torch::tensor({1.0, 0.0, 0.0}, torch::kFloat64));
  CHECK(max_abs(y - torch::tensor({0.0, 1.0, 0.0}, torch::kFloat64)) < 1e-15);
  CHECK_THROWS_AS(euler_to_matrix(a, "XXY"), motion::UsageError);
  CHECK_THROWS_AS(euler_to_matrix(a, "Xyz"), motion::UsageError);
  CHECK_THROWS_AS(matrix_to_euler(Rx, "abc"), motion::UsageError);
  CHECK_THROWS_AS(rotvec_to_matrix(torch::zeros({4, 2}, torch::kFloat64)), motion::ShapeError);
}

TEST_CASE("quaternion product and slerp", "[rotations]") {
  torch::manual_seed(3);
  auto r1 = torch::randn({50, 3}, torch::kFloat64), r2 = torch::randn({50, 3}, torch::kFloat64);
  auto q = quat_multiply(rotvec_to_quat(r1), rotvec_to_quat(r2));
  CHECK(max_abs(quat_to_matrix(q) - rotvec_to_matrix(r1).matmul(rotvec_to_matrix(r2))) < 1e-12);
  auto qi = quat_multiply(rotvec_to_quat(r1), quat_conjugate(rotvec_to_quat(r1)));
  CHECK(max_abs(qi - torch::tensor({1.0, 0.0, 0.0, 0.0}, torch::kFloat64)) < 1e-12);
  // Slerp from identity to exp(r) at t is exp(t r) for angles below pi.
  auto axis = r1 / r1.norm(2, -1, true);
  auto angle = torch::rand({50, 1}, torch::kFloat64) * 3.1;
  auto r = axis * angle;
  auto t = torch::rand({50}, torch::kFloat64);
  auto id = torch::tensor({1.0, 0.0, 0.0, 0.0}, torch::kFloat64).expand({50, 4});
  auto s = quat_slerp(id, rotvec_to_quat(r), t);
  CHECK(max_abs(quat_to_rotvec(s) - r * t.unsqueeze(1)) < 1e-12);
  // Between two rotations about one axis, including nearly equal ones.
  auto a0 = axis * 0.2, a1 = axis * (0.2 + 1e-9);
  auto s2 = quat_slerp(rotvec_to_quat(a0), rotvec_to_quat(a1), t);
  CHECK(max_abs(quat_to_rotvec(s2) - axis * (0.2 + 1e-9 * t.unsqueeze(1))) < 1e-12);
  // Shorter arc: the sign of the target quaternion does not matter.
  auto s3 = quat_slerp(id, -rotvec_to_quat(r), t);
  CHECK(max_abs(quat_to_matrix(s3) - quat_to_matrix(s)) < 1e-12);
}
