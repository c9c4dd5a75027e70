#include "recipes/common/experiment.h"

#include <torch/torch.h>

#include <cmath>
#include <spdlog/spdlog.h>

#include <filesystem>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/hash.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/regressor.h"

namespace motion::recipes {
namespace fs = std::filesystem;

namespace {
data::Recording to_recording(const std::string& subject, const std::string& id,
                             const torch::Tensor& x, const torch::Tensor& y,
                             const torch::Tensor& speaking, const torch::Tensor& valid) {
  data::Recording r;
  r.subject = subject;
  r.id = id;
  r.fps = 100;  // not used by the datasets
  r.motion = y.to(torch::kFloat);
  r.features = x.defined() ? x.to(torch::kFloat) : torch::zeros({y.size(0), 0});
  r.speaking = speaking.to(torch::kBool).reshape(-1);
  r.valid = valid.to(torch::kBool).reshape(-1);
  r.motion_channels.assign(static_cast<size_t>(y.size(1)), "m");
  return r;
}

// Items centred on speaking & valid frames, as in training.
train::LayoutDataset to_dataset(const std::vector<Sequence>& seqs, const nn::DataLayout& layout) {
  auto recs = std::make_shared<std::vector<data::Recording>>();
  std::vector<data::Segment> segments;
  for (const auto& s : seqs) {
    recs->push_back(to_recording(s.subject, s.id, s.x, s.y, s.speaking, s.valid));
    segments.push_back({recs->size() - 1, 0, recs->back().frames()});
  }
  return train::LayoutDataset(recs, segments, layout);
}
}  // namespace

namespace {
// Hash of a tensor's dtype, shape and bytes (contiguous CPU copy).
std::string tensor_hash(const torch::Tensor& t) {
  if (!t.defined()) return "undefined";
  auto c = t.contiguous().cpu();
  std::string head = std::string(c10::toString(c.scalar_type())) + c10::str(c.sizes());
  const auto* p = static_cast<const char*>(c.data_ptr());
  return core::hash_combine(head, core::hash_bytes(std::string(p, p + c.nbytes())));
}

std::string sequences_hash(const std::vector<Sequence>& seqs) {
  std::string acc = std::to_string(seqs.size());
  for (const auto& q : seqs) {
    acc = core::hash_combine(acc, q.subject + "/" + q.id + "@" + std::to_string(q.begin));
    for (const auto* t : {&q.x, &q.y, &q.speaking, &q.valid}) acc = core::hash_combine(acc, tensor_hash(*t));
  }
  return acc;
}

// Removes what a training leaves in its folder (trainer.h: run directory layout).
void clear_training(const std::string& dir) {
  for (const char* f : {"model.pt", "checkpoint.pt", "best.pt", "metrics.jsonl", "key.txt"}) {
    std::error_code ec;
    fs::remove(dir + "/" + f, ec);
    if (ec) throw IoError(dir + "/" + f, "cannot remove stale training output: " + ec.message());
  }
}
}  // namespace

std::string training_key(const core::ConfigNode& model, const core::ConfigNode& train,
                         const std::vector<Sequence>& train_set, const std::vector<Sequence>& valid_set,
                         const std::string& extra_key) {
  std::string acc = core::hash_combine(model.dump(), train.dump());
  acc = core::hash_combine(acc, extra_key);
  acc = core::hash_combine(acc, sequences_hash(train_set));
  acc = core::hash_combine(acc, sequences_hash(valid_set));
  return core::hash_bytes(acc);
}

std::shared_ptr<nn::NetworkImpl> train_network(
    const core::ConfigNode& model, const core::ConfigNode& train,
    const std::vector<Sequence>& train_set, const std::vector<Sequence>& valid_set,
    const std::string& dir, const std::string& label,
    const std::function<void(nn::NetworkImpl&)>& init, Reuse reuse, const std::string& extra_key) {
  auto options = train::TrainerOptions::from_config(train);
  // Initial weights from the run's seed alone, whatever ran before in this process.
  torch::manual_seed(options.seed);
  auto net = nn::build_network(model);
  const std::string final_weights = dir + "/model.pt";
  if (reuse == Reuse::load_only) {
    if (!fs::exists(final_weights))
      throw IoError(final_weights, label + ": no trained weights to reuse");
    train::load_weights(*net, final_weights);
    net->eval();
    return net;
  }
  std::error_code ec;
  fs::create_directories(dir, ec);
  if (ec) throw IoError(dir, "cannot create folder: " + ec.message());
  const std::string key = training_key(model, train, train_set, valid_set, extra_key);
  const std::string key_file = dir + "/key.txt";
  std::string old_key;
  if (fs::exists(key_file)) {
    old_key = core::read_file(key_file);
    while (!old_key.empty() && (old_key.back() == '\n' || old_key.back() == '\r')) old_key.pop_back();
  }
  const bool has_output = fs::exists(final_weights) || fs::exists(dir + "/checkpoint.pt");
  if (old_key != key) {
    if (has_output)
      spdlog::info("{}: {} was trained with other settings or data (key {} -> {}): training again", label,
                   dir, old_key.empty() ? "none" : old_key.substr(0, 8), key.substr(0, 8));
    clear_training(dir);
    core::write_file_atomic(key_file, [&](std::ostream& o) { o << key << "\n"; });
  } else if (fs::exists(final_weights)) {
    train::load_weights(*net, final_weights);
    net->eval();
    return net;
  }
  if (init) init(*net);
  auto train_data = to_dataset(train_set, net->layout());
  net->set_target_variance(train_data.target_variance());
  std::unique_ptr<train::LayoutDataset> valid_data;
  if (!valid_set.empty())
    valid_data = std::make_unique<train::LayoutDataset>(to_dataset(valid_set, net->layout()));
  spdlog::info("{}: {} training items, {} validation items, {} epochs", label, train_data.size(),
               valid_data ? valid_data->size() : 0, options.epochs);
  train::Trainer trainer(net, options, dir);
  trainer.set_config_text(model.dump() + "\n---\n" + train.dump());
  trainer.resume();
  train::InterruptGuard guard;
  const auto result = trainer.fit(train_data, valid_data.get());
  if (result.interrupted) throw Error(label + ": interrupted; rerun the recipe to resume");
  if (!fs::exists(final_weights)) train::save_weights(*net, final_weights);
  spdlog::info("{}: train loss {:.4f}, valid loss {:.4f}", label, result.last.train_loss,
               result.last.valid_loss);
  net->eval();
  return net;
}

torch::Tensor run_frames(nn::NetworkImpl& net, const torch::Tensor& x, int64_t batch) {
  torch::NoGradGuard no_grad;
  const int64_t t = x.size(0);
  const auto layout = net.layout();
  // A recording with every frame selected; targets are unused by predict().
  auto all_frames = torch::ones({t}, torch::kBool);
  auto recs = std::make_shared<std::vector<data::Recording>>();
  recs->push_back(to_recording("run", "frames", x, torch::zeros({t, 1}), all_frames, all_frames));
  nn::DataLayout input_only = layout;
  input_only.target_before = input_only.target_after = 0;
  input_only.target_is_input = false;
  input_only.sequence_length = 0;  // one item per frame; recurrent networks get them in order
  train::LayoutOptions every;
  every.speaking_only = every.valid_only = false;
  train::LayoutDataset all(recs, {{0, 0, t}}, input_only, every);
  if (all.size() != t)
    throw ShapeError("run_frames: expected " + std::to_string(t) + " items, got " +
                     std::to_string(all.size()));
  std::vector<torch::Tensor> out;
  if (layout.sequence_length > 0) {
    auto* reg = dynamic_cast<nn::RegressorImpl*>(&net);
    if (!reg)
      throw ShapeError("run_frames: sequence network of kind '" + net.kind() +
                       "' (only recurrent regressors run over whole sequences)");
    nn::RecurrentState state;
    for (int64_t b = 0; b < t; b += batch) {
      auto idx = torch::arange(b, std::min(t, b + batch), torch::kLong);
      auto r = reg->forward_with_state(all.get(idx).input.unsqueeze(0), state);
      out.push_back(r.first.squeeze(0));
      state = std::move(r.second);
    }
    return torch::cat(out, 0);
  }
  for (int64_t b = 0; b < t; b += batch) {
    auto idx = torch::arange(b, std::min(t, b + batch), torch::kLong);
    out.push_back(net.predict(all.get(idx).input));
  }
  return torch::cat(out, 0);
}

torch::Tensor concat_x(const std::vector<Sequence>& seqs) {
  std::vector<torch::Tensor> v;
  for (const auto& s : seqs) v.push_back(s.x);
  return torch::cat(v, 0);
}

torch::Tensor concat_y(const std::vector<Sequence>& seqs) {
  std::vector<torch::Tensor> v;
  for (const auto& s : seqs) v.push_back(s.y);
  return torch::cat(v, 0);
}

double mean_of(const std::vector<double>& v) {
  if (v.empty()) return std::nan("");
  double s = 0;
  for (double x : v) s += x;
  return s / static_cast<double>(v.size());
}

}  // namespace motion::recipes
