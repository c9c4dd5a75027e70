// A trainer of one's own on libmotion (docs/library.md walks through it): a regressor the
// thesis does not have — a 1-D convolution over ±C waveform frames — from 4 kHz waveform frames
// to head rotation, trained on a synthetic UoE-style corpus with libmotion's data preparation,
// trainer and metrics, and exported as one TorchScript file that `motion synth` runs.
//   own_trainer OUT   (writes OUT/corpus, OUT/run, OUT/conv_head.pt)
#include <torch/torch.h>

#include <filesystem>
#include <iostream>

#include "libmotion/core/config.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/data/prepare.h"
#include "libmotion/data/synth/corpus.h"
#include "libmotion/eval/summary.h"
#include "libmotion/export/model.h"
#include "libmotion/nn/run_sequence.h"
#include "libmotion/train/train_or_reuse.h"
#include "libmotion/train/trainer.h"

namespace m = motion;

// Conv1d(F -> H, kernel 2C+1) + tanh + Conv1d(H -> 3, kernel 1) over the window of frames
// t-C .. t+C: input [B, (2C+1)·F] (frame-major, the layout's items), output [B, 3].
class ConvHeadImpl : public m::nn::NetworkImpl {
 public:
  ConvHeadImpl(int64_t frame_dim, int64_t context, int64_t channels)
      : f_(frame_dim), c_(context),
        conv_(register_module("conv", torch::nn::Conv1d(torch::nn::Conv1dOptions(frame_dim, channels, 2 * context + 1)))),
        out_(register_module("out", torch::nn::Conv1d(torch::nn::Conv1dOptions(channels, 3, 1)))) {}
  std::string kind() const override { return "conv_head"; }
  m::nn::DataLayout layout() const override {
    m::nn::DataLayout l;
    l.input_before = l.input_after = c_;
    return l;
  }
  torch::Tensor predict(const torch::Tensor& in) override {
    const auto x = in.reshape({in.size(0), 2 * c_ + 1, f_}).transpose(1, 2);  // [B, F, 2C+1]
    return out_(torch::tanh(conv_(x))).squeeze(2);
  }
  m::nn::LossTerms loss(const torch::Tensor& in, const torch::Tensor& target) override {
    auto l = m::nn::normalized_mse(predict(in), target, variance_);  // thesis ch. 4's loss
    return {l, {{"nmse", l}}};
  }
  void set_target_variance(const torch::Tensor& v) override { variance_ = v; }
  // The same maps as dense layers on the context-stacked frames: w[h, f, k] -> W[h, k·F + f].
  std::vector<m::exporting::Layer> dense_layers() const {
    auto w1 = conv_->weight.detach().permute({0, 2, 1}).reshape({conv_->weight.size(0), -1});
    auto w2 = out_->weight.detach().squeeze(2);
    return {m::exporting::Layer::dense(w1.contiguous(), conv_->bias.detach().clone(), "tanh"),
            m::exporting::Layer::dense(w2.contiguous(), out_->bias.detach().clone(), "identity")};
  }

 private:
  int64_t f_, c_;
  torch::nn::Conv1d conv_, out_;
  torch::Tensor variance_;
};

int main(int argc, char** argv) try {
  if (argc != 2) {
    std::cerr << "usage: own_trainer OUT\n";
    return 2;
  }
  const std::string out = argv[1];
  // A small synthetic corpus: two speakers, three recordings of 9 s each.
  m::data::synth::CorpusOptions co;
  co.subjects = 2;
  co.recordings = 3;
  co.minutes = 0.15;
  co.seed = 7;
  m::data::synth::write_corpus(out + "/corpus", co);
  // Waveform frames at 100 fps, split per subject, standardised on the training segments.
  const auto split = m::core::ConfigNode::load_string("{mode: per_subject, train: 1, valid: 1, test: 1}");
  const auto subjects = m::data::prepare_head_corpus(m::data::Layout::kUoe, out + "/corpus", split, 100,
                                                     out + "/cache");
  const auto& s = subjects.front();
  const auto& train = s.parts.at("train").at("wave");

  // libmotion's trainer on the network's own items (frames where the target speaks).
  torch::manual_seed(1);
  auto net = std::make_shared<ConvHeadImpl>(s.dims("wave"), /*context=*/10, /*channels=*/32);
  auto items = m::train::sequence_dataset(train, net->layout());
  net->set_target_variance(items.target_variance());
  const auto valid = m::train::sequence_dataset(s.parts.at("valid").at("wave"), net->layout());
  m::train::TrainerOptions opt;
  opt.epochs = 8;
  opt.batch_size = 64;
  opt.learning_rate = 1e-3;
  opt.progress = 0;
  std::filesystem::create_directories(out + "/run");  // the trainer writes into an existing folder
  m::train::Trainer trainer(net, opt, out + "/run");
  const auto fit = trainer.fit(items, &valid);
  net->eval();
  std::cout << "train loss " << fit.last.train_loss << ", valid loss " << fit.last.valid_loss << "\n";

  // Metrics on the held-out recording, in radians: NMSE and local CCA (thesis eq. 3.7).
  std::vector<m::eval::Evaluation> evals;
  const auto& q = s.parts.at("test").at("wave").front();
  const auto pred = s.motion_norm.invert(m::nn::run_sequence(*net, q.x), torch::kFloat32);
  evals.push_back(m::eval::evaluate(s.motion_norm.invert(q.y, torch::kFloat32), pred, {"rx", "ry", "rz"}, q.speaking));
  const auto summary = m::eval::summarise(evals);
  std::cout << "test NMSE " << summary.nmse << ", local CCA " << summary.local_cca << "\n";

  // One TorchScript file: waveform -> frames -> normalise -> ±C context -> the two maps -> radians.
  namespace ex = m::exporting;
  ex::PipelineSpec spec;
  spec.sample_rate = 4000;
  spec.fps = 100;
  spec.channels = {"rx", "ry", "rz"};
  auto f32 = [](const torch::Tensor& t) { return t.to(torch::kFloat32).contiguous(); };
  spec.stages = {ex::Stage::framing(s.dims("wave"), 40),
                 ex::Stage::normalize(f32(s.feature_norm.at("wave").mean()), f32(s.feature_norm.at("wave").std())),
                 ex::Stage::context(10, 10), ex::Stage::network(net->dense_layers(), "conv_head"),
                 ex::Stage::denormalize(f32(s.motion_norm.mean()), f32(s.motion_norm.std()))};
  ex::export_model(spec, out + "/conv_head.pt");
  // What the exported file must reproduce, and the audio to give `motion synth`.
  m::core::write_csv(out + "/test_prediction.csv", pred, spec.channels);
  for (const auto& r : m::data::scan_corpus(m::data::Layout::kUoe, out + "/corpus").recordings)
    if (r.subject == s.name && r.id == q.id) std::cout << "audio " << r.audio << "\n";
  // The trainer's features came from the loader's target-speaker channel (UoE: channel 0 of the
  // 3-channel recording); `motion synth --channel` must read the same one, not the mix-down.
  std::cout << "channel " << m::data::LoadConfig{}.channel_for(m::data::Layout::kUoe) << "\n";
  std::cout << "model " << out << "/conv_head.pt\n";
  return 0;
} catch (const std::exception& e) {
  std::cerr << "own_trainer: " << e.what() << "\n";
  return 1;
}
