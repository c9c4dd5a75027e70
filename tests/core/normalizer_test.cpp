// core::Normalizer against closed forms (hand-computed means and standard deviations), and its
// files, including ones laid down byte by byte in the format earlier versions wrote.
#include <torch/torch.h>

#include <catch2/catch.hpp>
#include <filesystem>
#include <fstream>

#include "common/scratch_dir.h"
#include "libmotion/core/error.h"
#include "libmotion/core/normalizer.h"
#include "common/npy_literal.h"

using namespace motion;
namespace fs = std::filesystem;

TEST_CASE("normaliser statistics, apply and invert", "[core][normalizer]") {
  torch::manual_seed(5);
  torch::Tensor x = torch::randn({1000, 4}, torch::kFloat64) * torch::tensor({1.0, 3.0, 0.5, 2.0}, torch::kFloat64) +
                    torch::tensor({10.0, -2.0, 0.0, 5.0}, torch::kFloat64);
  x.select(1, 2).fill_(7.0);  // a constant dimension
  // Accumulated in uneven pieces = fitted at once = the population closed form.
  core::Normalizer a;
  a.accumulate(x.slice(0, 0, 1));
  a.accumulate(x.slice(0, 1, 333));
  a.accumulate(x.slice(0, 333, 1000));
  a.finalize();
  core::Normalizer b = core::Normalizer::fit(x);
  torch::Tensor mean = x.mean(0), std = x.std(0, /*unbiased=*/false);
  CHECK(torch::allclose(a.mean(), mean, 1e-12, 1e-12));
  CHECK(torch::allclose(a.std().slice(0, 0, 2), std.slice(0, 0, 2), 1e-10, 1e-12));
  CHECK(a.std()[2].item<double>() == 1.0);  // constant: centred, not scaled
  CHECK(torch::allclose(b.mean(), a.mean()));
  CHECK(a.count() == 1000);
  torch::Tensor y = a.apply(x.to(torch::kFloat32));
  CHECK(y.scalar_type() == torch::kFloat32);
  CHECK(y.mean(0).abs().max().item<double>() < 1e-4);
  CHECK((y.std(0, false).slice(0, 0, 2) - 1).abs().max().item<double>() < 1e-4);
  CHECK(torch::allclose(a.invert(a.apply(x)), x, 1e-10, 1e-10));
  // [B, T, D] input works on the last dimension.
  CHECK(a.apply(x.reshape({10, 100, 4})).sizes() == std::vector<int64_t>{10, 100, 4});
  CHECK_THROWS_AS(a.apply(torch::zeros({3, 5})), ShapeError);
  CHECK_THROWS_AS(core::Normalizer().apply(x), ShapeError);
  core::Normalizer c;
  CHECK_THROWS_AS(c.finalize(), ShapeError);
  CHECK_THROWS_AS(c.accumulate(torch::full({2, 2}, NAN)), ShapeError);
}

TEST_CASE("normaliser files: JSON and NPY round trips, bad files", "[core][normalizer]") {
  const fs::path dir = ::motion::testing::scratch_path("norm");
  fs::create_directories(dir);
  torch::Tensor x = torch::randn({50, 3}, torch::kFloat64);
  auto n = core::Normalizer::fit(x);
  for (const char* name : {"n.json", "n.npy"}) {
    const std::string p = (dir / name).string();
    n.save(p);
    auto m = core::Normalizer::load(p);
    CHECK(torch::equal(m.mean(), n.mean()));
    CHECK(torch::equal(m.std(), n.std()));
  }
  auto bad = [&](const std::string& name, const std::string& text) {
    const std::string p = (dir / name).string();
    std::ofstream(p) << text;
    try {
      core::Normalizer::load(p);
      FAIL("accepted " << text);
    } catch (const ParseError& e) {
      CHECK(std::string(e.what()).find(p) != std::string::npos);
    }
  };
  bad("a.json", "{\"mean\": [1, 2]}");
  bad("b.json", "{\"mean\": [1, 2], \"std\": [1]}");
  bad("c.json", "{\"mean\": [1], \"std\": [0]}");
  bad("d.json", "{\"mean\": [1], \"std\": [1], \"sdt\": 3}");
  bad("e.json", "{\"mean\": [1], \"std\": [1");
  bad("f.json", "{\"mean\": [\"x\"], \"std\": [1]}");
  bad("g.json", "{\"mean\": [1e999], \"std\": [1]}");  // past double: JSON's out_of_range, not a parse error
  CHECK_THROWS_AS(n.save((dir / "x.txt").string()), IoError);
  fs::remove_all(dir);
}

TEST_CASE("normaliser fits masked frames of several sequences: hand-computed statistics", "[core][normalizer]") {
  // Kept rows, column 0: 1, 3, 5, 7 -> mean 4, population variance (9 + 1 + 1 + 9) / 4 = 5.
  // Column 1 is 10 on every kept row (constant: std 1); the masked-out rows would change both.
  const auto a = torch::tensor({{1.0, 10.0}, {3.0, 10.0}, {100.0, -4.0}}, torch::kFloat64);
  const auto b = torch::tensor({{5.0f, 10.0f}, {7.0f, 10.0f}});  // float32, no mask
  const auto c = torch::tensor({{-50.0, 0.0}}, torch::kFloat64);
  const auto ma = torch::tensor({true, true, false}), mc = torch::tensor({0}, torch::kLong);
  const auto check = [](const core::Normalizer& n) {
    REQUIRE(n.fitted());
    CHECK(n.count() == 4);
    CHECK(n.mean()[0].item<double>() == 4.0);
    CHECK(n.mean()[1].item<double>() == 10.0);
    CHECK(n.std()[0].item<double>() == Approx(std::sqrt(5.0)).epsilon(1e-15));
    CHECK(n.std()[1].item<double>() == 1.0);  // constant: centred, not scaled
  };
  // One batch: the masked rows of every sequence concatenated (masks[1] undefined: all rows).
  const auto n = core::Normalizer::fit({a, b, c}, {ma, torch::Tensor(), mc});
  check(n);
  // The same statistics accumulated sequence by sequence with masks.
  core::Normalizer m;
  m.accumulate(a, ma);
  m.accumulate(b);
  m.accumulate(c, mc);
  m.finalize();
  check(m);
  // A mask over leading dims [2, 2] of x [2, 2, D].
  core::Normalizer k;
  k.accumulate(torch::stack({a.slice(0, 0, 2), c.repeat({2, 1})}), torch::tensor({{true, true}, {false, false}}));
  k.accumulate(b.reshape({1, 2, 2}), torch::ones({1, 2}));
  k.finalize();
  check(k);

  // apply/invert: float32 on request, else the input's dtype.
  const auto y = n.apply(a, torch::kFloat32);
  CHECK(y.scalar_type() == torch::kFloat32);
  CHECK(n.apply(a).scalar_type() == torch::kFloat64);
  CHECK(n.apply(b).scalar_type() == torch::kFloat32);
  CHECK(y[1][0].item<float>() == Approx((3.0 - 4.0) / std::sqrt(5.0)));
  CHECK(y[2][1].item<float>() == -14.0f);
  CHECK(n.invert(y, torch::kFloat64).scalar_type() == torch::kFloat64);
  CHECK(torch::allclose(n.invert(n.apply(a)), a, 1e-12, 1e-12));

  // Bad input: one clear ShapeError each.
  CHECK_THROWS_AS(core::Normalizer::fit(std::vector<torch::Tensor>{}), ShapeError);
  CHECK_THROWS_AS(core::Normalizer::fit({a}, {torch::tensor({true, false, false})}), ShapeError);  // 1 frame
  CHECK_THROWS_AS(core::Normalizer::fit({a, torch::zeros({4, 3})}), ShapeError);                   // D differs
  CHECK_THROWS_AS(core::Normalizer::fit(std::vector<torch::Tensor>{a.reshape({1, 3, 2})}), ShapeError);  // not [T, D]
  CHECK_THROWS_AS(core::Normalizer::fit({a}, {torch::tensor({true, true})}), ShapeError);         // mask length
  CHECK_THROWS_AS(m.accumulate(a, torch::ones({3, 2})), ShapeError);
  CHECK_THROWS_AS(core::Normalizer::fit(std::vector<torch::Tensor>{torch::full({3, 2}, NAN)}), ShapeError);
}

TEST_CASE("normaliser fits masked training frames", "[core][normalizer]") {
  auto f = torch::tensor({{1.0, 5.0}, {3.0, 5.0}, {100.0, 5.0}}, torch::kDouble);
  auto s = core::Normalizer::fit({f}, {torch::tensor({true, true, false})});
  CHECK(s.mean()[0].item<double>() == Approx(2.0));
  CHECK(s.std()[0].item<double>() == Approx(1.0));
  CHECK(s.std()[1].item<double>() == 1.0);  // constant dim left unscaled
  CHECK(torch::allclose(s.invert(s.apply(f, torch::kFloat32), torch::kFloat32).to(torch::kDouble), f, 1e-5));
}

TEST_CASE("normaliser std floor: below min_std is constant, at or above it is kept", "[core][normalizer]") {
  // Columns: std 5e-9 (0, 1e-8), std 2e-8 (0, 4e-8), std 0.5 (0, 1).
  const auto x = torch::tensor({{0.0, 0.0, 0.0}, {1e-8, 4e-8, 1.0}}, torch::kFloat64);
  CHECK(core::Normalizer::kMinStd == 1e-8);
  const auto d = core::Normalizer::fit(x);
  CHECK(d.std()[0].item<double>() == 1.0);
  CHECK(d.std()[1].item<double>() == Approx(2e-8).epsilon(1e-12));
  CHECK(d.std()[2].item<double>() == 0.5);
  const auto loose = core::Normalizer::fit(x, 1e-9);  // a caller's own floor
  CHECK(loose.std()[0].item<double>() == Approx(5e-9).epsilon(1e-12));
  const auto strict = core::Normalizer::fit({x}, {}, 0.6);
  CHECK(strict.std()[2].item<double>() == 1.0);
}

TEST_CASE("normaliser files written by earlier versions load", "[core][normalizer]") {
  const fs::path dir = ::motion::testing::scratch_path("norm_old");
  fs::create_directories(dir);
  // feature_normalizer.json / motion_normalizer.json of a training run folder, as written
  // (nlohmann dump(1): keys sorted, one space indent).
  const std::string json = (dir / "motion_normalizer.json").string();
  std::ofstream(json) << "{\n \"count\": 4,\n \"mean\": [\n  4.0,\n  10.0,\n  -0.125\n ],\n"
                         " \"std\": [\n  2.23606797749979,\n  1.0,\n  0.5\n ]\n}\n";
  const auto j = core::Normalizer::load(json);
  CHECK(j.count() == 4);
  CHECK(torch::equal(j.mean(), torch::tensor({4.0, 10.0, -0.125}, torch::kFloat64)));
  CHECK(torch::equal(j.std(), torch::tensor({2.23606797749979, 1.0, 0.5}, torch::kFloat64)));
  CHECK(j.apply(torch::tensor({{6.0f, 10.0f, 0.375f}}), torch::kFloat32)[0][2].item<float>() == 1.0f);
  // .npy: [2, D] float64, row 0 mean, row 1 std.
  const std::string npy = (dir / "n.npy").string();
  test::write_npy_f8_literal(npy, "(2, 3)", {4.0, 10.0, -0.125, 2.23606797749979, 1.0, 0.5});
  const auto n = core::Normalizer::load(npy);
  CHECK(torch::equal(n.mean(), j.mean()));
  CHECK(torch::equal(n.std(), j.std()));
  fs::remove_all(dir);
}
