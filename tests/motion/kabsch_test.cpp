// Rigid-body fit: known rotations recovered under noise and lost markers.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <cmath>

#include "libmotion/core/error.h"
#include "libmotion/motion/kabsch.h"
#include "libmotion/motion/rotations.h"

using namespace motion::motion;
using torch::indexing::Slice;

namespace {

double max_abs(const torch::Tensor& x) { return x.abs().max().item<double>(); }

// Reference head markers (mm): five points around a head, not coplanar.
torch::Tensor head_markers() {
  return torch::tensor({{80.0, 0.0, 20.0}, {-80.0, 5.0, 15.0}, {0.0, 90.0, 40.0}, {10.0, -20.0, 110.0},
                        {-30.0, 60.0, 95.0}},
                       torch::kFloat64);
}

// Markers of T frames: x = R_t p + d_t.
torch::Tensor move(const torch::Tensor& ref, const torch::Tensor& rotvec, const torch::Tensor& d) {
  auto R = rotvec_to_matrix(rotvec);  // [T,3,3]
  return R.matmul(ref.transpose(0, 1)).transpose(1, 2) + d.unsqueeze(1);
}

}  // namespace

TEST_CASE("rigid fit recovers exact rotations and translations", "[kabsch]") {
  torch::manual_seed(11);
  const int64_t T = 200;
  auto ref = head_markers();
  auto rv = torch::randn({T, 3}, torch::kFloat64) * 0.8;
  rv[0] = torch::tensor({0.0, 0.0, 0.0}, torch::kFloat64);
  rv[1] = torch::tensor({M_PI - 1e-7, 0.0, 0.0}, torch::kFloat64);  // near pi
  rv[2] = torch::tensor({1e-9, -2e-9, 0.0}, torch::kFloat64);       // near 0
  auto d = torch::randn({T, 3}, torch::kFloat64) * 100;
  auto X = move(ref, rv, d);
  auto fit = rigid_fit(X, ref);
  CHECK(fit.valid.all().item<bool>());
  CHECK(max_abs(fit.rotation - rotvec_to_matrix(rv)) < 1e-10);
  CHECK(max_abs(fit.translation - d) < 1e-8);
  CHECK(fit.rms_error.max().item<double>() < 1e-8);
  CHECK((torch::linalg_det(fit.rotation) - 1).abs().max().item<double>() < 1e-12);
  // Three markers (the minimum) suffice.
  auto fit3 = rigid_fit(X.index({Slice(), Slice(0, 3)}), ref.index({Slice(0, 3)}));
  CHECK(fit3.valid.all().item<bool>());
  CHECK(max_abs(fit3.rotation - rotvec_to_matrix(rv)) < 1e-9);
}

TEST_CASE("rigid fit under noise and lost markers, flagged frames", "[kabsch]") {
  torch::manual_seed(12);
  const int64_t T = 500;
  auto ref = head_markers();
  auto rv = torch::randn({T, 3}, torch::kFloat64) * 0.4;
  auto d = torch::randn({T, 3}, torch::kFloat64) * 50;
  const double sigma = 0.2;  // mm
  auto X = move(ref, rv, d) + torch::randn({T, 5, 3}, torch::kFloat64) * sigma;
  // Lose each marker with probability 0.25; frames 10..19 keep only 2 markers, frames 20..29
  // keep 3 collinear ones (markers 0, 1 and their midpoint replaced into marker 2).
  auto lost = torch::rand({T, 5}) < 0.25;
  lost.index_put_({Slice(10, 20)}, torch::tensor({false, false, true, true, true}));
  auto ref_c = ref.clone();
  ref_c[2] = (ref[0] + ref[1]) / 2;
  auto Xc = move(ref_c, rv, d);
  X.index_put_({Slice(20, 30)}, Xc.index({Slice(20, 30)}));
  lost.index_put_({Slice(20, 30)}, torch::tensor({false, false, false, true, true}));
  auto Xn = torch::where(lost.unsqueeze(2), torch::full_like(X, std::nan("")), X);
  // The collinear frames are judged against the reference actually seen there.
  auto ref_used = ref.clone();
  auto fit_main = rigid_fit(Xn, ref_used);
  auto fit_col = rigid_fit(Xn.index({Slice(20, 30)}), ref_c);
  CHECK_FALSE(fit_col.valid.any().item<bool>());
  auto used = fit_main.markers_used;
  auto expect_valid = used >= 3;
  expect_valid.index_put_({Slice(10, 20)}, false);
  CHECK(fit_main.valid.index({Slice(0, 20)}).equal(expect_valid.index({Slice(0, 20)})));
  CHECK(fit_main.valid.index({Slice(30, T)}).equal(expect_valid.index({Slice(30, T)})));
  CHECK(fit_main.rotation.index({Slice(10, 20)}).isnan().all().item<bool>());
  CHECK(fit_main.rms_error.index({Slice(10, 20)}).isnan().all().item<bool>());
  // Accuracy on the valid frames outside the altered block: sigma / marker spread ~ 3e-3 rad.
  auto ok = fit_main.valid.clone();
  ok.index_put_({Slice(20, 30)}, false);
  REQUIRE(ok.sum().item<int64_t>() > 350);
  auto est = matrix_to_rotvec(fit_main.rotation.index({ok}));
  auto err_angle = matrix_to_rotvec(rotvec_to_matrix(est).transpose(1, 2).matmul(rotvec_to_matrix(rv.index({ok}))))
                       .norm(2, -1);
  INFO("max angle error " << err_angle.max().item<double>() << " rad, mean " << err_angle.mean().item<double>());
  CHECK(err_angle.max().item<double>() < 0.02);
  CHECK(err_angle.mean().item<double>() < 0.006);
  // The residual measures the noise. To first order (σ is tiny against the marker spread) the
  // residual sum of squares of a frame with n markers is σ²·χ²(k), k = 3n − 6 (6 parameters
  // fitted), so rms = sqrt(RSS/n) has E = σ·E[√χ²_k]/√n, E[√χ²_k] = √2·Γ((k+1)/2)/Γ(k/2), and
  // Var = σ²·k/n − E². The mean over the frames must lie within 4 standard errors of that.
  auto n_used = fit_main.markers_used.index({ok}).to(torch::kFloat64).contiguous();
  const double observed = fit_main.rms_error.index({ok}).mean().item<double>();
  const int64_t frames = n_used.size(0);
  auto na = n_used.accessor<double, 1>();
  double expect = 0, variance = 0;
  for (int64_t i = 0; i < frames; ++i) {
    const double n = na[i], k = 3 * n - 6;
    const double e = sigma * std::sqrt(2.0) * std::exp(std::lgamma((k + 1) / 2) - std::lgamma(k / 2)) / std::sqrt(n);
    expect += e;
    variance += sigma * sigma * k / n - e * e;
  }
  expect /= frames;
  const double standard_error = std::sqrt(variance) / frames;
  INFO("mean rms " << observed << " mm, expected " << expect << " ± " << standard_error);
  CHECK(std::abs(observed - expect) < 4 * standard_error);
}

TEST_CASE("head motion from markers: reference pose rule and filling", "[kabsch]") {
  torch::manual_seed(13);
  const int64_t T = 60;
  auto ref = head_markers();
  // Constant-axis rotation at 0.02 rad/frame from frame 0.
  auto axis = torch::tensor({0.0, 0.6, 0.8}, torch::kFloat64);
  auto angle = torch::arange(T, torch::kFloat64) * 0.02;
  auto rv = angle.unsqueeze(1) * axis;
  auto X = move(ref, rv, torch::zeros({T, 3}, torch::kFloat64));
  // Frame 0 misses a marker: the reference pose is frame 1. Frames 30..33 keep 2 markers.
  X[0][4] = torch::full({3}, std::nan(""), torch::kFloat64);
  X.index_put_({Slice(30, 34), Slice(2, 5)}, std::nan(""));
  Clip c;
  c.data = X.reshape({T, 15});
  c.fps = 100;
  for (const char* m : {"a", "b", "c", "d", "e"})
    for (const char* s : {"_x", "_y", "_z"}) c.channels.push_back(std::string(m) + s);
  c.representation = Representation::kPosition;
  CHECK(reference_frame(marker_tensor(c)) == 1);
  auto h = head_motion(c);
  CHECK(h.reference == 1);
  CHECK(h.rotation.fps == 100);
  CHECK(h.rotation.representation == Representation::kRotvec);
  auto expect = (angle - 0.02).unsqueeze(1) * axis;  // relative to frame 1
  auto valid = h.valid;
  CHECK_FALSE(valid.index({Slice(30, 34)}).any().item<bool>());
  CHECK(valid.sum().item<int64_t>() == T - 4);
  CHECK(max_abs((h.rotation.data - expect).index({valid})) < 1e-10);
  CHECK(h.rotation.data.index({Slice(30, 34)}).isnan().all().item<bool>());
  // Interpolated fill: constant angular velocity is reproduced exactly by slerp.
  auto hi = head_motion(c, {}, InvalidFrames::kInterpolate);
  CHECK(max_abs(hi.rotation.data - expect) < 1e-10);
  CHECK_FALSE(hi.rotation.data.isnan().any().item<bool>());
  // No complete frame: no reference pose.
  auto none = c;
  none.data = c.data.clone();
  none.data.index_put_({Slice(), 0}, std::nan(""));
  CHECK_THROWS_AS(head_motion(none), motion::ShapeError);
  RigidFitOptions bad;
  bad.min_markers = 2;
  CHECK_THROWS_AS(rigid_fit(X, ref, bad), motion::UsageError);
  CHECK_THROWS_AS(rigid_fit(X, ref.index({Slice(0, 3)})), motion::ShapeError);
}
