// FusedAdam against LibTorch's own torch::optim::Adam (the reference): same trajectory,
// compatible saved state.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/train/optim.h"

using motion::train::FusedAdam;

namespace {

// A few steps of a quadratic-plus-tanh loss on two parameters (a matrix and a vector).
template <class Opt>
std::vector<torch::Tensor> run(Opt& opt, std::vector<torch::Tensor> ps, int steps, int first = 0) {
  for (int s = first; s < first + steps; ++s) {
    for (auto& p : ps)
      if (p.grad().defined()) p.mutable_grad().zero_();
    auto l = (ps[0].tanh().sum() * (1 + s % 3) + ps[1].pow(2).sum() + ps[0].sum().pow(2)) / 10;
    l.backward();
    opt.step();
  }
  return ps;
}

std::vector<torch::Tensor> params(torch::Dtype dtype) {
  auto g = at::make_generator<at::CPUGeneratorImpl>(3);
  return {torch::randn({7, 5}, g, dtype).requires_grad_(), torch::randn({9}, g, dtype).requires_grad_()};
}

}  // namespace

TEST_CASE("FusedAdam follows torch::optim::Adam", "[train][optim]") {
  for (auto dtype : {torch::kFloat, torch::kDouble}) {
    for (double wd : {0.0, 0.1}) {
      INFO("dtype " << dtype << ", weight decay " << wd);
      auto o = torch::optim::AdamOptions(0.05).weight_decay(wd);
      auto a = params(dtype), b = params(dtype);
      torch::optim::Adam ref(a, o);
      FusedAdam fused(b, o);
      run(ref, a, 25);
      run(fused, b, 25);
      const double tol = dtype == torch::kFloat ? 1e-5 : 1e-12;
      for (size_t i = 0; i < a.size(); ++i) CHECK(torch::allclose(a[i], b[i], tol, tol));
      CHECK(!torch::allclose(a[0], params(dtype)[0], 1e-3, 1e-3));  // it moved
    }
  }
}

TEST_CASE("FusedAdam gives the same result on any number of threads", "[train][optim]") {
  // Large enough to be split (train/optim.cpp: 2^18 elements per share at least), with share
  // boundaries falling inside tensors; float32 and float64 parameters in one optimiser.
  auto make = [] {
    auto g = at::make_generator<at::CPUGeneratorImpl>(11);
    return std::vector<torch::Tensor>{torch::randn({1100, 1000}, g).requires_grad_(),
                                      torch::randn({333}, g).requires_grad_(),
                                      torch::randn({700, 800}, g, torch::kDouble).requires_grad_()};
  };
  auto steps = [](auto& opt, std::vector<torch::Tensor>& ps) {
    for (int s = 0; s < 3; ++s) {
      for (auto& p : ps)
        if (p.grad().defined()) p.mutable_grad().zero_();
      auto l = ps[0].sin().sum() + ps[1].pow(3).sum() + (ps[2] * ps[2].cos()).sum();
      l.backward();
      opt.step();
    }
  };
  const auto o = torch::optim::AdamOptions(0.01).weight_decay(0.05);
  auto ref = make();
  torch::optim::Adam plain(ref, o);
  steps(plain, ref);
  // The update is split by core::parallel_for over LibTorch's intra-op threads (two shares on
  // two threads here: tests/core/parallel_test.cpp checks that they run at once).
  const int saved = torch::get_num_threads();
  torch::set_num_threads(1);
  auto one = make();
  FusedAdam fused1(one, o);
  steps(fused1, one);
  for (int threads : {2, 3}) {
    INFO("threads " << threads);
    torch::set_num_threads(threads);
    auto ps = make();
    FusedAdam fused(ps, o);
    steps(fused, ps);
    for (size_t i = 0; i < ps.size(); ++i) {
      CHECK(torch::equal(ps[i], one[i]));  // bit for bit
      const double tol = ps[i].scalar_type() == torch::kFloat ? 1e-5 : 1e-12;
      CHECK(torch::allclose(ps[i], ref[i], tol, tol));
    }
  }
  torch::set_num_threads(saved);
}

TEST_CASE("FusedAdam state saves and loads like torch::optim::Adam's", "[train][optim]") {
  auto o = torch::optim::AdamOptions(0.05);
  auto a = params(torch::kFloat), b = params(torch::kFloat);
  FusedAdam fused(a, o);
  run(fused, a, 10);
  torch::serialize::OutputArchive out;
  fused.save(out);
  std::stringstream buf;
  out.save_to(buf);
  // Copy the parameters, load the state into both kinds and continue: same result.
  for (size_t i = 0; i < a.size(); ++i) b[i] = a[i].detach().clone().requires_grad_();
  auto c = std::vector<torch::Tensor>{a[0].detach().clone().requires_grad_(),
                                      a[1].detach().clone().requires_grad_()};
  torch::optim::Adam ref(b, o);
  FusedAdam again(c, o);
  {
    torch::serialize::InputArchive in;
    in.load_from(buf);
    ref.load(in);
  }
  {
    buf.seekg(0);
    torch::serialize::InputArchive in;
    in.load_from(buf);
    again.load(in);
  }
  run(ref, b, 5, 10);
  run(again, c, 5, 10);
  for (size_t i = 0; i < b.size(); ++i) CHECK(torch::allclose(b[i], c[i], 1e-5, 1e-5));
  // Without the loaded moments the trajectory would differ (the check can fail).
  auto d = std::vector<torch::Tensor>{a[0].detach().clone().requires_grad_(),
                                      a[1].detach().clone().requires_grad_()};
  FusedAdam fresh(d, o);
  run(fresh, d, 5, 10);
  CHECK(!torch::allclose(d[0], c[0], 1e-5, 1e-5));
}

TEST_CASE("FusedAdam::zero_grad_to_none drops gradients", "[train][optim]") {
  auto a = params(torch::kFloat);
  FusedAdam opt(a, torch::optim::AdamOptions(0.1));
  a[0].sum().backward();
  REQUIRE(a[0].grad().defined());
  opt.zero_grad_to_none();
  CHECK(!a[0].grad().defined());
  auto before = a[0].detach().clone();
  opt.step();  // no gradient: untouched
  CHECK(torch::equal(before, a[0]));
}
