// FusedAdam against LibTorch's own torch::optim::Adam (the reference): same trajectory,
// compatible saved state.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include "libmotion/nn/grad_buffers.h"
#include "libmotion/nn/layers.h"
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
  // Large enough to be split (train/adam_kernel.h: 2^18 elements per share at least), with share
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
  auto one = make();
  FusedAdam fused1(one, o);
  fused1.set_threads(1);
  steps(fused1, one);
  for (int threads : {2, 3}) {
    INFO("threads " << threads);
    auto ps = make();
    FusedAdam fused(ps, o);
    fused.set_threads(threads);
    CHECK(fused.threads() == threads);
    steps(fused, ps);
    for (size_t i = 0; i < ps.size(); ++i) {
      CHECK(torch::equal(ps[i], one[i]));  // bit for bit
      const double tol = ps[i].scalar_type() == torch::kFloat ? 1e-5 : 1e-12;
      CHECK(torch::allclose(ps[i], ref[i], tol, tol));
    }
  }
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

namespace {

// Two tanh dense layers, the first used twice (a shared weight: its two gradients add up).
struct DenseNet {
  std::vector<torch::Tensor> p;  // w1 [16, 8], b1 [16], w2 [4, 16], b2 [4]
  explicit DenseNet(uint64_t seed) {
    auto g = at::make_generator<at::CPUGeneratorImpl>(seed);
    for (auto sizes : std::vector<std::vector<int64_t>>{{16, 8}, {16}, {4, 16}, {4}})
      p.push_back((torch::randn(sizes, g) / 3).requires_grad_());
  }
  // plain: LibTorch's own expression, the reference; else nn::dense.
  torch::Tensor loss(const torch::Tensor& x, const torch::Tensor& x2, bool plain) const {
    auto layer = [plain](const torch::Tensor& in, const torch::Tensor& w, const torch::Tensor& b) {
      return plain ? torch::tanh(torch::nn::functional::linear(in, w, b))
                   : motion::nn::dense(in, w, b, motion::nn::Activation::kTanh);
    };
    auto h = layer(x, p[0], p[1]);
    return layer(h, p[2], p[3]).pow(2).mean() + layer(x2, p[0], p[1]).mean();
  }
};

}  // namespace

TEST_CASE("FusedAdam with recycled gradients follows the same trajectory", "[train][optim]") {
  motion::nn::grad_buffers::clear();
  auto gen = at::make_generator<at::CPUGeneratorImpl>(5);
  const auto x = torch::randn({6, 8}, gen), x2 = torch::randn({3, 8}, gen);
  DenseNet ref(9), fresh(9), recycled(9);
  const auto o = torch::optim::AdamOptions(0.05);
  torch::optim::Adam ref_opt(ref.p, o);
  FusedAdam fresh_opt(fresh.p, o), recycled_opt(recycled.p, o);
  recycled_opt.set_recycle_gradients(true);
  const void* last_w2 = nullptr;
  for (int s = 0; s < 8; ++s) {
    INFO("step " << s);
    ref_opt.zero_grad();
    fresh_opt.zero_grad_to_none();
    recycled_opt.zero_grad_to_none();
    ref.loss(x, x2, true).backward();
    fresh.loss(x, x2, false).backward();
    recycled.loss(x, x2, false).backward();
    // From the second step on, the weight gradients were added onto the buffers the optimiser
    // zeroed and gave back: the same memory as the step before (w2; w1 is used twice, and the
    // engine may add its two gradients into either). A buffer not zeroed would carry the
    // previous step's gradient over, and the gradients would differ from the references.
    CHECK(motion::nn::grad_buffers::kept() == 0);
    if (s > 0) CHECK(recycled.p[2].grad().data_ptr() == last_w2);
    last_w2 = recycled.p[2].grad().data_ptr();
    for (size_t i = 0; i < ref.p.size(); ++i) {
      INFO("parameter " << i << ", largest difference from the reference "
                        << (ref.p[i].grad() - recycled.p[i].grad()).abs().max().item<float>());
      CHECK(torch::allclose(ref.p[i].grad(), recycled.p[i].grad(), 1e-4, 1e-5));
      CHECK(torch::equal(fresh.p[i].grad(), recycled.p[i].grad()));
    }
    ref_opt.step();
    fresh_opt.step();
    recycled_opt.step();
    for (size_t i = 0; i < ref.p.size(); ++i) {
      CHECK(torch::allclose(ref.p[i], recycled.p[i], 1e-5, 1e-5));
      CHECK(torch::equal(fresh.p[i], recycled.p[i]));
    }
    CHECK(!recycled.p[0].grad().defined());  // the weights' gradients were handed back,
    CHECK(!recycled.p[2].grad().defined());
    CHECK(recycled.p[1].grad().defined());  // the biases' are not products: left alone
    CHECK(fresh.p[0].grad().defined());  // without recycling, step() leaves them as they are
    CHECK(motion::nn::grad_buffers::kept() == 2);
  }
  CHECK(!torch::allclose(ref.p[0], DenseNet(9).p[0], 1e-3, 1e-3));  // it moved
  motion::nn::grad_buffers::clear();
}

TEST_CASE("FusedAdam does not recycle a gradient that is held elsewhere", "[train][optim]") {
  motion::nn::grad_buffers::clear();
  auto gen = at::make_generator<at::CPUGeneratorImpl>(6);
  const auto x = torch::randn({6, 8}, gen), x2 = torch::randn({3, 8}, gen);
  DenseNet net(4);
  FusedAdam opt(net.p, torch::optim::AdamOptions(0.05));
  opt.set_recycle_gradients(true);
  net.loss(x, x2, false).backward();
  const torch::Tensor held = net.p[0].grad();
  const torch::Tensor copy = held.clone();
  opt.step();
  CHECK(net.p[0].grad().defined());  // still the parameter's
  CHECK(torch::equal(held, copy));   // and not zeroed
  CHECK(!net.p[2].grad().defined()); // the other weight's was free to recycle
  CHECK(motion::nn::grad_buffers::kept() == 1);
  // Nor one whose memory another tensor shares.
  net.loss(x, x2, false).backward();  // w2's gradient lands in the recycled buffer
  torch::Tensor alias = torch::empty({0});
  alias.set_(net.p[2].grad().storage(), 0, {4, 16});
  const torch::Tensor alias_copy = alias.clone();
  opt.step();
  CHECK(net.p[2].grad().defined());
  CHECK(torch::equal(alias, alias_copy));
  // Nor one that is part of a graph (a backward with create_graph).
  alias = torch::Tensor();
  for (auto& q : net.p) q.mutable_grad().reset();
  net.loss(x, x2, false).backward({}, true, true);
  REQUIRE(net.p[2].grad().requires_grad());
  opt.step();
  CHECK(net.p[2].grad().defined());
  CHECK(motion::nn::grad_buffers::kept() == 0);
  motion::nn::grad_buffers::clear();
}

TEST_CASE("grad_buffers keeps buffers only for live, marked weights of their shape", "[train][optim]") {
  namespace gb = motion::nn::grad_buffers;
  gb::clear();
  auto w = torch::randn({3, 2}).requires_grad_();
  gb::give(w, torch::zeros({3, 2}));  // not marked yet: ignored
  CHECK(gb::kept() == 0);
  CHECK(!gb::take(w).defined());      // marks it
  CHECK(gb::wanted(w));
  gb::give(w, torch::zeros({2, 3}));  // wrong shape: ignored
  CHECK(gb::kept() == 0);
  gb::give(w, torch::zeros({3, 2}));
  CHECK(gb::kept() == 1);
  CHECK(gb::take(w).sizes() == w.sizes());
  CHECK(gb::kept() == 0);
  CHECK(!gb::take(w * 2).defined());  // not a leaf: never marked
  gb::give(w, torch::zeros({3, 2}));
  auto other = torch::randn({3, 2}).requires_grad_();
  gb::take(other);
  w = torch::Tensor();  // freed: its buffer goes at the next call that stores one
  gb::give(other, torch::zeros({3, 2}));
  CHECK(gb::kept() == 1);
  gb::clear();
}
