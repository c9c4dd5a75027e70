// Shapes and parameter counts of the thesis's networks (counts from the closed forms
// Linear(i, o) = i·o + o, LSTM(i, h) = 4h(i + h) + 8h), recurrent state carrying, the
// factory's strictness.
#include <catch2/catch.hpp>
#include <torch/torch.h>

#include <cmath>

#include "common/cca_reference.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/nn/cccae.h"
#include "libmotion/nn/double_dcccae.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/regressor.h"

using namespace motion;
using namespace ::motion::nn;

namespace {
int64_t lin(int64_t i, int64_t o) { return i * o + o; }
int64_t lstm(int64_t i, int64_t h) { return 4 * h * (i + h) + 8 * h; }
int64_t mlp(const std::vector<int64_t>& s) {
  int64_t n = 0;
  for (size_t i = 0; i + 1 < s.size(); ++i) n += lin(s[i], s[i + 1]);
  return n;
}
// Parameters of a regressor without its layer-wise pre-training heads.
int64_t inference_params(torch::nn::Module& m) {
  int64_t n = 0;
  for (auto& p : m.named_parameters())
    if (p.key().rfind("pretrain_head", 0) != 0) n += p.value().numel();
  return n;
}
}  // namespace

TEST_CASE("CCCAE: shapes and parameter count", "[nn][cccae]") {
  torch::manual_seed(1);
  Cccae m(CccaeOptions(100));
  auto x = torch::randn({64, 100});
  CHECK(m->encode(x).sizes() == std::vector<int64_t>{64, 30});
  CHECK(m->forward(x).sizes() == std::vector<int64_t>{64, 100});
  CHECK(parameter_count(*m) == mlp({100, 512, 256, 30}) + mlp({30, 256, 512, 100}));
  CHECK(m->pretrain_stages() == 2);
  // The loss against independent values (α = 0.7, ridge 0): the reconstruction error computed
  // here from the network's output, the CCA term against the QR/SVD canonical correlations of
  // the bottleneck and the view; total = Σ (p(f(x)) − x)² − α·Σρ (eq. 3.1's sum, nn/cccae.h).
  CcaLossOptions plain;
  plain.r1 = 0;
  plain.r2 = 0;
  Cccae mw(CccaeOptions(100).alpha(0.7).cca(plain));
  auto y = torch::randn({64, 3});
  torch::Tensor rho, recon;
  {
    torch::NoGradGuard g;
    y.narrow(1, 0, 2).add_(mw->encode(x).narrow(1, 0, 2));  // correlations well inside (0, 1)
    rho = ::motion::test::qr_canonical_correlations(mw->encode(x), y);
    recon = (mw->forward(x) - x).to(torch::kFloat64).pow(2).sum();
  }
  REQUIRE(rho.size(0) == 3);
  const double sum_rho = rho.sum().item<double>();
  CHECK(sum_rho > 0.5);
  auto l = mw->loss(x, y);
  REQUIRE(l.terms.size() == 2);
  CHECK(l.terms[0].first == "recon");
  CHECK(l.terms[1].first == "cca");
  CHECK(l.terms[0].second.item<double>() == Approx(recon.item<double>()).epsilon(1e-4));
  CHECK(l.terms[1].second.item<double>() == Approx(sum_rho).epsilon(1e-4));
  CHECK(l.total.item<double>() == Approx(recon.item<double>() - 0.7 * sum_rho).epsilon(1e-4));
  l.total.backward();
  for (auto& p : mw->parameters()) {
    REQUIRE(p.grad().defined());
    CHECK(torch::isfinite(p.grad()).all().item<bool>());
  }
  // α = 0: the plain AE has no CCA term.
  Cccae ae(CccaeOptions(100).alpha(0));
  CHECK(ae->loss(x, y).terms.size() == 1);
  CHECK_THROWS_AS(m->encode(torch::randn({4, 99})), ShapeError);
}

TEST_CASE("CCCAE: pre-training stages are shallower autoencoders", "[nn][cccae]") {
  torch::manual_seed(2);
  Cccae m(CccaeOptions(20).hidden({16, 8}).bottleneck(4).alpha(1));
  auto x = torch::randn({32, 20});
  m->set_pretrain_stage(0);
  auto l0 = m->loss(x, torch::Tensor());  // no view needed: no CCA term while pre-training
  CHECK(l0.terms.size() == 1);
  l0.total.backward();
  // Stage 0 = encoder layer 0 and decoder's last layer only.
  CHECK(m->encoder()->layer(0)->weight.grad().defined());
  CHECK(!m->encoder()->layer(1)->weight.grad().defined());
  CHECK(m->decoder()->layer(2)->weight.grad().defined());
  CHECK(!m->decoder()->layer(0)->weight.grad().defined());
  // Manual stage-0 reconstruction equals the loss.
  auto h = torch::tanh(m->encoder()->layer(0)->forward(x));
  auto r = m->decoder()->layer(2)->forward(h);
  CHECK(l0.total.item<double>() == Approx((r - x).pow(2).sum().item<double>()).epsilon(1e-4));
}

TEST_CASE("Double DCCCAE: shapes, terms and parameter count", "[nn][dcccae]") {
  DoubleDcccaeOptions o;
  CHECK(o.wave_input_dim() == 3500);
  CHECK(o.motion_input_dim() == 315);  // the 7-frame reading (eq. 5.6, Table 5.3 "7to7")
  DoubleDcccae full(o);
  CHECK(parameter_count(*full) == mlp({3500, 1024, 512, 256}) + mlp({256, 512, 1024, 3500}) +
                                      mlp({315, 512, 256, 90}) + mlp({90, 256, 512, 315}));
  auto l = full->layout();
  CHECK(l.input_frames() == 7);
  CHECK(l.target_frames() == 7);
  // A small one, run: every CCA term appears with its weight.
  torch::manual_seed(3);
  DoubleDcccae m(DoubleDcccaeOptions()
                     .wave_frame_dim(4)
                     .wave_context(1)
                     .wave_hidden({16})
                     .wave_embedding(5)
                     .motion_dim(2)
                     .motion_frames(3)
                     .motion_hidden({8})
                     .motion_embedding(4)
                     .beta_embedding(0.5));
  auto x = torch::randn({40, 12});
  auto y = torch::randn({40, 6});
  auto lt = m->loss(x, y);
  std::vector<std::string> names;
  for (auto& t : lt.terms) names.push_back(t.first);
  CHECK(names == std::vector<std::string>{"recon_wave", "recon_motion", "cca_wave", "cca_motion",
                                          "cca_embedding"});
  double expect = lt.terms[0].second.item<double>() + lt.terms[1].second.item<double>() -
                  lt.terms[2].second.item<double>() - lt.terms[3].second.item<double>() -
                  0.5 * lt.terms[4].second.item<double>();
  CHECK(lt.total.item<double>() == Approx(expect).epsilon(1e-5));
  // The terms against values computed here: each AE's summed reconstruction error (eq. 5.6)
  // from its own output, and the embedding CCA against the QR/SVD canonical correlations of the two
  // embeddings (the default ridge 1e-4 moves them by less than 1e-2 here).
  {
    torch::NoGradGuard g;
    auto zw = m->wave()->encode(x), zm = m->motion()->encode(y);
    const double rw = (m->wave()->decode(zw) - x).to(torch::kFloat64).pow(2).sum().item<double>();
    const double rm = (m->motion()->decode(zm) - y).to(torch::kFloat64).pow(2).sum().item<double>();
    CHECK(lt.terms[0].second.item<double>() == Approx(rw).epsilon(1e-4));
    CHECK(lt.terms[1].second.item<double>() == Approx(rm).epsilon(1e-4));
    const double rho = ::motion::test::qr_canonical_correlations(zw, zm).sum().item<double>();
    CHECK(lt.terms[4].second.item<double>() == Approx(rho).margin(1e-2));
  }
  CHECK(m->predict(x).sizes() == std::vector<int64_t>{40, 5});
  CHECK_THROWS_AS(m->loss(x, torch::randn({40, 7})), ShapeError);
}

TEST_CASE("Double DCCCAE: the 7-frame and 30-frame readings of chapter 5", "[nn][dcccae]") {
  // Eq. 5.6 / Table 5.3 "7to7": blocks of t±3 = 7 frames × 45 = 315 values; §5.4.2.2: 30
  // frames = 1350 values. The wave AE's CCA view is Y_{t±3} (315 values) in both readings.
  torch::NoGradGuard g;
  for (int64_t frames : {7, 30}) {
    auto o = DoubleDcccaeOptions().motion_frames(frames);
    DoubleDcccae m(o);
    const int64_t values = frames == 7 ? 315 : 1350;
    CHECK(o.motion_input_dim() == values);
    CHECK(m->motion()->options().input_dim() == values);
    CHECK(m->layout().target_frames() == frames);
    CHECK(o.wave_view_dim() == 315);
    // Block frame j holds the value j in all 45 dims: the view is frames before−3 .. before+3,
    // i.e. the block's frames t−3 .. t+3.
    auto block = torch::arange(frames, torch::kFloat32).repeat_interleave(45).unsqueeze(0);
    auto view = m->wave_view(block);
    REQUIRE(view.sizes() == std::vector<int64_t>{1, 315});
    const int64_t before = frames / 2;
    CHECK(view[0][0].item<float>() == static_cast<float>(before - 3));
    CHECK(view[0][314].item<float>() == static_cast<float>(before + 3));
    // The whole block instead (the earlier 30-frame code's view).
    DoubleDcccae b(DoubleDcccaeOptions(o).wave_view(WaveView::kBlock));
    CHECK(b->wave_view(block).size(1) == values);
  }
  // The "7to7" FNN baselines (M_MFCC, M_DCCCAE): t±3 input frames to t±3 motion frames.
  Regressor r7(RegressorOptions(39).context(3).output_dim(45).output_context(3).hidden({LayerSpec::linear(8)}));
  CHECK(r7->forward(torch::randn({2, 7 * 39})).size(1) == 315);
  CHECK(r7->layout().target_frames() == 7);
  CHECK(r7->layout().input_frames() == 7);
  CHECK_THROWS_AS(Regressor(RegressorOptions(4).output_context(1).hidden({LayerSpec::lstm(4)})), ::motion::UsageError);
  FrameToSequence f7(FrameToSequenceOptions{}), f30(FrameToSequenceOptions().motion_frames(30));
  CHECK(f7->forward(torch::randn({2, 256})).size(1) == 315);
  CHECK(f30->forward(torch::randn({2, 256})).size(1) == 1350);
  // A block shorter than the stack has no t±3 view.
  CHECK_THROWS_AS(DoubleDcccae(DoubleDcccaeOptions().motion_frames(5)), ::motion::UsageError);
  CHECK(wave_view_from_string("block") == WaveView::kBlock);
  CHECK_THROWS_AS(wave_view_from_string("stacked"), ::motion::UsageError);
}

TEST_CASE("CCCAE loss: eq. 3.1's sum of squared errors, or the per-element mean", "[nn][cccae]") {
  torch::manual_seed(4);
  const int64_t B = 64, dx = 10;
  auto x = torch::randn({B, dx});
  auto y = torch::randn({B, 3});
  Cccae sum(CccaeOptions(dx).hidden({8}).bottleneck(4));
  REQUIRE(sum->options().reconstruction() == Reconstruction::kSum);  // the thesis's default
  Cccae mean(CccaeOptions(dx).hidden({8}).bottleneck(4).reconstruction(Reconstruction::kMean));
  torch::NoGradGuard g;
  for (size_t i = 0; i < sum->parameters().size(); ++i) mean->parameters()[i].copy_(sum->parameters()[i]);
  // By hand: Σ_t Σ_j (x̂_tj − x_tj)² − α·Σρ, with Σρ the CCA term of the same code.
  auto xh = sum->forward(x);
  double sse = 0;
  auto xa = x.accessor<float, 2>();
  auto ha = xh.accessor<float, 2>();
  for (int64_t t = 0; t < B; ++t)
    for (int64_t j = 0; j < dx; ++j) sse += std::pow(double(ha[t][j]) - double(xa[t][j]), 2);
  const double rho = -cca_loss(sum->encode(x), y, CcaLossOptions{}).item<double>();
  auto ls = sum->loss(x, y);
  CHECK(ls.terms[0].second.item<double>() == Approx(sse).epsilon(1e-5));
  CHECK(ls.total.item<double>() == Approx(sse - rho).epsilon(1e-5));
  auto lm = mean->loss(x, y);
  CHECK(lm.terms[0].second.item<double>() == Approx(sse / double(B * dx)).epsilon(1e-5));
  CHECK(lm.total.item<double>() == Approx(sse / double(B * dx) - rho).epsilon(1e-5));
  CHECK(reconstruction_from_string("mean") == Reconstruction::kMean);
  CHECK_THROWS_AS(reconstruction_from_string("avg"), ::motion::UsageError);
}

TEST_CASE("CCCAE loss: the sum with alpha = B*dx is the mean's objective times B*dx (same gradients up to scale)",
          "[nn][cccae]") {
  // Eq. 3.1 sums the squared error; the per-element mean divides it by B·dx. So
  //   sum(α = B·dx·a) = Σe² − B·dx·a·Σρ = B·dx · (Σe²/(B·dx) − a·Σρ) = B·dx · mean(α = a),
  // and every gradient of the first is B·dx times the second's (the optimiser sees one objective
  // up to scale). Checked on the gradients autograd gives for a batch with a real CCA term.
  torch::manual_seed(6);
  const int64_t B = 48, dx = 12;
  const double a = 1.0, scale = double(B * dx);
  auto x = torch::randn({B, dx});
  auto y = torch::randn({B, 3});
  Cccae mean(CccaeOptions(dx).hidden({10}).bottleneck(4).alpha(a).reconstruction(Reconstruction::kMean));
  Cccae sum(CccaeOptions(dx).hidden({10}).bottleneck(4).alpha(a * scale).reconstruction(Reconstruction::kSum));
  {
    torch::NoGradGuard g;
    for (size_t i = 0; i < sum->parameters().size(); ++i) sum->parameters()[i].copy_(mean->parameters()[i]);
    y.narrow(1, 0, 2).add_(mean->encode(x).narrow(1, 0, 2));  // a CCA term well inside (0, k)
  }
  auto lm = mean->loss(x, y);
  auto ls = sum->loss(x, y);
  REQUIRE(lm.terms.size() == 2);
  // The CCA term is not negligible in the mean's objective: its gradient matters.
  CHECK(lm.terms[1].second.item<double>() > 0.5);
  CHECK(ls.total.item<double>() == Approx(scale * lm.total.item<double>()).epsilon(1e-4));
  lm.total.backward();
  ls.total.backward();
  double worst = 0, norm = 0;
  for (size_t i = 0; i < sum->parameters().size(); ++i) {
    auto gm = mean->parameters()[i].grad().to(torch::kFloat64) * scale;
    auto gs = sum->parameters()[i].grad().to(torch::kFloat64);
    worst = std::max(worst, (gs - gm).abs().max().item<double>());
    norm = std::max(norm, gm.abs().max().item<double>());
  }
  INFO("largest |grad_sum - B*dx*grad_mean| " << worst << " of largest |grad| " << norm);
  CHECK(norm > 0);
  CHECK(worst <= 1e-4 * norm);
  // At the same alpha the two differ: the CCA term's share of the gradient is B·dx times smaller
  // under the sum, which is why a test of the CCA term's effect has to say which weighting it uses.
  Cccae sum1(CccaeOptions(dx).hidden({10}).bottleneck(4).alpha(a));
  {
    torch::NoGradGuard g;
    for (size_t i = 0; i < sum1->parameters().size(); ++i) sum1->parameters()[i].copy_(mean->parameters()[i]);
  }
  sum1->loss(x, y).total.backward();
  double differ = 0;
  for (size_t i = 0; i < sum1->parameters().size(); ++i)
    differ = std::max(differ, (sum1->parameters()[i].grad().to(torch::kFloat64) -
                               mean->parameters()[i].grad().to(torch::kFloat64) * scale).abs().max().item<double>());
  CHECK(differ > 1e-2 * norm);
}

TEST_CASE("Defaults are the thesis's readings, in the options and in models/*.yaml: summed reconstruction "
          "(eqs. 3.1, 5.6), 7-frame double-DCCCAE blocks (eq. 5.6, Table 5.3)",
          "[nn][cccae][dcccae]") {
  CHECK(CccaeOptions().reconstruction() == Reconstruction::kSum);
  CHECK(DoubleDcccaeOptions().reconstruction() == Reconstruction::kSum);
  const std::string dir = std::string(MOTION_TEST_FIXTURES_DIR) + "/../../models/";
  for (const char* f : {"cccae.yaml", "ae.yaml"}) {
    INFO(f);
    auto net = std::dynamic_pointer_cast<CccaeImpl>(build_network_file(dir + f));
    REQUIRE(net);
    CHECK(net->options().reconstruction() == Reconstruction::kSum);
  }
  auto dd = std::dynamic_pointer_cast<DoubleDcccaeImpl>(build_network_file(dir + "double_dcccae.yaml"));
  REQUIRE(dd);
  CHECK(dd->options().reconstruction() == Reconstruction::kSum);
  CHECK(DoubleDcccaeOptions().motion_frames() == 7);
  CHECK(dd->options().motion_frames() == 7);
  CHECK(dd->options().motion_input_dim() == 315);
  CHECK(dd->options().wave_view() == WaveView::kStack);
  auto f2s = std::dynamic_pointer_cast<FrameToSequenceImpl>(build_network_file(dir + "frame_to_sequence.yaml"));
  REQUIRE(f2s);
  CHECK(f2s->options().motion_frames() == 7);
  CHECK(f2s->forward(torch::randn({1, f2s->options().wave_embedding()})).size(1) == 315);
  // A model file can ask for the mean.
  auto m = std::dynamic_pointer_cast<CccaeImpl>(build_network(core::ConfigNode::load_string(
      "type: cccae\ninput_dim: 10\nreconstruction: mean\n")));
  REQUIRE(m);
  CHECK(m->options().reconstruction() == Reconstruction::kMean);
}

TEST_CASE("Regressors M, MR, MR2: shapes and parameter counts", "[nn][regressor]") {
  const int64_t d = 30, in = 51 * 30;
  Regressor m(RegressorOptions::m(d));
  CHECK(m->options().input_dim() == in);
  CHECK(inference_params(*m) == mlp({in, 4096, 2048, 1024, 512, 256, 64, 3}));
  CHECK(m->pretrain_stages() == 5);
  CHECK(m->layout().input_frames() == 51);
  CHECK(m->layout().sequence_length == 0);
  torch::NoGradGuard g;
  CHECK(m->forward(torch::randn({8, in})).sizes() == std::vector<int64_t>{8, 3});

  Regressor mr(RegressorOptions::mr(d));
  CHECK(parameter_count(*mr) ==
        lstm(in, 256) + mlp({256, 2048, 1024, 512, 256, 64, 3}));
  CHECK(mr->pretrain_stages() == 0);
  CHECK(mr->layout().sequence_length == 100);
  CHECK(mr->forward(torch::randn({2, 10, in})).sizes() == std::vector<int64_t>{2, 10, 3});
  CHECK_THROWS_AS(mr->forward(torch::randn({2, in})), ShapeError);

  Regressor mr2(RegressorOptions::mr2(d));
  CHECK(parameter_count(*mr2) ==
        lstm(in, 256) + mlp({256, 2048, 1024, 512, 256}) + lstm(256, 64) + lin(64, 3));
  CHECK(mr2->forward(torch::randn({2, 10, in})).sizes() == std::vector<int64_t>{2, 10, 3});
}

TEST_CASE("LSTM regressor: chunks with carried state equal the whole sequence",
          "[nn][regressor][lstm]") {
  torch::manual_seed(4);
  Regressor r(RegressorOptions(4).context(0).output_dim(2).hidden(
      {LayerSpec::lstm(8), LayerSpec::linear(16), LayerSpec::lstm(5)}));
  r->eval();
  torch::NoGradGuard g;
  auto x = torch::randn({3, 40, 4});
  auto whole = r->forward(x);
  RecurrentState state;
  std::vector<torch::Tensor> parts;
  int64_t t = 0;
  for (int64_t len : {7, 13, 1, 19}) {
    auto out = r->forward_with_state(x.slice(1, t, t + len), state);
    parts.push_back(out.first);
    state = out.second;
    t += len;
  }
  REQUIRE(t == 40);
  auto chunked = torch::cat(parts, 1);
  CHECK(torch::allclose(chunked, whole, 1e-5, 1e-6));
  CHECK(state.size() == 2);
  // Unidirectional: changing future frames leaves earlier outputs unchanged.
  auto x2 = x.clone();
  x2.slice(1, 20) += 1.0;
  auto y2 = r->forward(x2);
  CHECK(torch::equal(y2.slice(1, 0, 20), whole.slice(1, 0, 20)));
  CHECK(!torch::allclose(y2.slice(1, 20), whole.slice(1, 20)));
}

TEST_CASE("Regressor: normalised MSE uses the target variance", "[nn][regressor]") {
  Regressor r(RegressorOptions(2).context(1).output_dim(2).hidden({LayerSpec::linear(3)}));
  torch::NoGradGuard g;
  auto x = torch::randn({10, 6});
  auto y = torch::randn({10, 2});
  auto pred = r->forward(x);
  auto var = torch::tensor({4.0f, 0.5f});
  r->set_target_variance(var);
  auto expect = (((pred - y).pow(2).select(1, 0) / 4.0).mean() +
                 ((pred - y).pow(2).select(1, 1) / 0.5).mean()) /
                2.0;
  CHECK(r->loss(x, y).total.item<double>() == Approx(expect.item<double>()).epsilon(1e-5));
}

TEST_CASE("Masked normalised MSE: hand-computed values", "[nn][regressor]") {
  // One run of 3 frames, D = 1, target 0: frames 0 and 2 count -> (1² + 3²) / 2 = 5.
  auto p1 = torch::tensor({1.0, 2.0, 3.0}).view({1, 3, 1});
  auto m1 = torch::tensor({true, false, true}).view({1, 3});
  CHECK(normalized_mse(p1, torch::zeros_like(p1), torch::ones({1}), m1).item<double>() ==
        Approx(5.0));
  // D = 2, variances 1 and 4, only frame 1 counts: mean(3²/1, 4²/4) = 6.5.
  auto p2 = torch::tensor({1.0, 2.0, 3.0, 4.0}).view({1, 2, 2});
  auto m2 = torch::tensor({false, true}).view({1, 2});
  CHECK(normalized_mse(p2, torch::zeros_like(p2), torch::tensor({1.0, 4.0}), m2).item<double>() ==
        Approx(6.5));
  // Nothing masked in: 0.
  CHECK(normalized_mse(p2, torch::zeros_like(p2), {}, torch::zeros({1, 2}, torch::kBool))
            .item<double>() == 0.0);
  CHECK_THROWS_AS(normalized_mse(p2, torch::zeros_like(p2), {}, torch::ones({2}, torch::kBool)),
                  ::motion::ShapeError);
}

TEST_CASE("LSTM regressor: the sequence loss uses speaking frames, the state runs through all",
          "[nn][regressor][lstm]") {
  torch::manual_seed(12);
  Regressor r(RegressorOptions(3).context(0).output_dim(2).hidden(
      {LayerSpec::lstm(6), LayerSpec::linear(5)}));
  r->set_target_variance(torch::tensor({2.0f, 0.5f}));
  auto x = torch::randn({2, 8, 3}, torch::requires_grad());
  auto y = torch::randn({2, 8, 2});
  // Speaking frames: run 0 frames 2..4, run 1 frames 0, 6; the rest listen.
  auto mask = torch::zeros({2, 8}, torch::kBool);
  mask[0].slice(0, 2, 5).fill_(true);
  mask[1][0] = true;
  mask[1][6] = true;
  auto loss = r->masked_loss(x, y, mask).total;
  // Reference by explicit loops over the whole-sequence output.
  double ref = 0;
  int count = 0;
  {
    torch::NoGradGuard g;
    auto pred = r->forward(x);
    const double var[2] = {2.0, 0.5};
    for (int b = 0; b < 2; ++b)
      for (int t = 0; t < 8; ++t) {
        if (!mask[b][t].item<bool>()) continue;
        double e = 0;
        for (int d = 0; d < 2; ++d) {
          const double diff = pred[b][t][d].item<double>() - y[b][t][d].item<double>();
          e += diff * diff / var[d];
        }
        ref += e / 2;
        ++count;
      }
  }
  REQUIRE(count == 5);
  CHECK(loss.item<double>() == Approx(ref / count).epsilon(1e-5));
  // Targets of listening frames do not matter.
  auto y2 = y.clone();
  y2.masked_fill_(mask.logical_not().unsqueeze(-1), 1e3);
  CHECK(r->masked_loss(x, y2, mask).total.item<double>() == Approx(loss.item<double>()));
  // The state is carried through listening frames: input of the listening frames 0, 1 of run
  // 0 reaches the loss through the state; inputs after the last speaking frame do not.
  loss.backward();
  auto gx = x.grad().abs().sum(-1);  // [2, 8]
  CHECK(gx[0][0].item<double>() > 0);
  CHECK(gx[0][1].item<double>() > 0);
  CHECK(gx[0].slice(0, 5).sum().item<double>() == 0.0);
  CHECK(gx[1][3].item<double>() > 0);  // listening, before the speaking frame 6
  CHECK(gx[1][7].item<double>() == 0.0);
  // Frame networks take no mask.
  Cccae c(CccaeOptions(6).hidden({4}).bottleneck(2));
  CHECK_THROWS_AS(c->masked_loss(torch::randn({2, 6}), torch::randn({2, 1}),
                                 torch::ones({2, 1}, torch::kBool)),
                  ::motion::ShapeError);
}

TEST_CASE("Frame-to-sequence regressor: shapes and decoder seeding", "[nn][f2s]") {
  FrameToSequence f(FrameToSequenceOptions{});
  CHECK(parameter_count(*f) == mlp({256, 512, 512, 90}) + mlp({90, 256, 512, 315}));
  torch::NoGradGuard g;
  CHECK(f->forward(torch::randn({4, 256})).sizes() == std::vector<int64_t>{4, 315});
  CHECK(f->layout().target_frames() == 7);
  DoubleDcccae d(DoubleDcccaeOptions{});
  f->load_decoder(*d);
  auto z = torch::randn({3, 90});
  CHECK(torch::equal(f->decoder()->forward(z), d->motion()->decode(z)));
  FrameToSequence frozen(FrameToSequenceOptions().train_decoder(false));
  CHECK(static_cast<int64_t>(frozen->stage_parameters().size()) ==
        2 * frozen->regressor()->num_layers());
}

TEST_CASE("Post-filter AE: 150-256-64-256-150 over 50-frame windows", "[nn][postfilter]") {
  PostFilterAe p(PostFilterOptions{});
  CHECK(parameter_count(*p) == mlp({150, 256, 64, 256, 150}));
  auto l = p->layout();
  CHECK(l.target_is_input);
  CHECK(l.input_frames() == 50);
  torch::NoGradGuard g;
  auto s = torch::randn({237, 3});
  CHECK(p->filter(s).sizes() == s.sizes());
  CHECK_THROWS_AS(p->filter(torch::randn({10, 4})), ShapeError);
}

TEST_CASE("Factory: every models/*.yaml builds, unknown keys fail", "[nn][factory]") {
  const std::string dir = std::string(MOTION_TEST_FIXTURES_DIR) + "/../../models/";
  struct Expect {
    const char* file;
    const char* kind;
  };
  for (auto e : {Expect{"cccae.yaml", "cccae"}, Expect{"ae.yaml", "cccae"},
                 Expect{"m.yaml", "regressor"}, Expect{"mr.yaml", "regressor"},
                 Expect{"mr2.yaml", "regressor"}, Expect{"double_dcccae.yaml", "double_dcccae"},
                 Expect{"frame_to_sequence.yaml", "frame_to_sequence"},
                 Expect{"postfilter.yaml", "postfilter"},
                 Expect{"postfilter_body.yaml", "postfilter"}}) {
    INFO(e.file);
    auto net = build_network_file(dir + e.file);
    CHECK(net->kind() == e.kind);
  }
  auto mr2 = std::dynamic_pointer_cast<RegressorImpl>(build_network_file(dir + "mr2.yaml"));
  REQUIRE(mr2);
  CHECK(mr2->options().hidden()[0].to_string() == "lstm256");
  CHECK(mr2->options().hidden()[5].to_string() == "lstm64");
  auto bad = core::ConfigNode::load_string("type: cccae\ninput_dim: 100\nbotleneck: 30\n", "m.yaml");
  try {
    build_network(bad);
    FAIL("no error");
  } catch (const ConfigError& err) {
    CHECK(std::string(err.what()).find("botleneck") != std::string::npos);
  }
  CHECK_THROWS_AS(build_network(core::ConfigNode::load_string("type: cccae\ninput_dim: 10\n"
                                                              "activation: swish\n")),
                  ConfigError);
  CHECK_THROWS_AS(build_network(core::ConfigNode::load_string(
                      "type: regressor\nfeature_dim: 3\nhidden: [64, lstmx]\n")),
                  ConfigError);
  CHECK_THROWS_AS(build_network(core::ConfigNode::load_string("type: gan\n")), ConfigError);
}
