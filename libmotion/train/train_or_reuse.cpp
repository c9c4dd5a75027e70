#include "libmotion/train/train_or_reuse.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <filesystem>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/hash.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/weights.h"
#include "libmotion/train/trainer.h"

namespace motion::train {
namespace fs = std::filesystem;

LayoutDataset sequence_dataset(const std::vector<data::Sequence>& seqs, const nn::DataLayout& layout,
                               const LayoutOptions& options) {
  auto recs = std::make_shared<std::vector<data::Recording>>();
  std::vector<data::Segment> segments;
  for (const auto& q : seqs) {
    data::Recording r;
    r.subject = q.subject;
    r.id = q.id;
    r.fps = q.fps;
    r.motion = q.y.to(torch::kFloat);
    r.features = q.x.defined() ? q.x.to(torch::kFloat) : torch::zeros({q.y.size(0), 0});
    r.speaking = q.speaking.to(torch::kBool).reshape(-1);
    r.valid = q.valid.to(torch::kBool).reshape(-1);
    r.motion_channels.assign(static_cast<size_t>(q.y.size(1)), "m");
    recs->push_back(std::move(r));
    segments.push_back({recs->size() - 1, 0, recs->back().frames()});
  }
  return LayoutDataset(recs, segments, layout, options);
}

namespace {
// Hash of a tensor's dtype, shape and bytes (contiguous CPU copy).
std::string tensor_hash(const torch::Tensor& t) {
  if (!t.defined()) return "undefined";
  auto c = t.contiguous().cpu();
  std::string head = std::string(c10::toString(c.scalar_type())) + c10::str(c.sizes());
  const auto* p = static_cast<const char*>(c.data_ptr());
  return core::hash_combine(head, core::hash_bytes(std::string(p, p + c.nbytes())));
}

std::string sequences_hash(const std::vector<data::Sequence>& seqs) {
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
                         const std::vector<data::Sequence>& train_set, const std::vector<data::Sequence>& valid_set,
                         const std::string& extra_key) {
  std::string acc = core::hash_combine(model.dump(), train.dump());
  acc = core::hash_combine(acc, extra_key);
  acc = core::hash_combine(acc, sequences_hash(train_set));
  acc = core::hash_combine(acc, sequences_hash(valid_set));
  return core::hash_bytes(acc);
}

std::shared_ptr<nn::NetworkImpl> train_or_reuse(
    const core::ConfigNode& model, const core::ConfigNode& train,
    const std::vector<data::Sequence>& train_set, const std::vector<data::Sequence>& valid_set,
    const std::string& dir, const std::string& label,
    const std::function<void(nn::NetworkImpl&)>& init, Reuse reuse, const std::string& extra_key) {
  auto options = TrainerOptions::from_config(train);
  // Initial weights from the run's seed alone, whatever ran before in this process.
  torch::manual_seed(options.seed);
  auto net = nn::build_network(model);
  const std::string final_weights = dir + "/model.pt";
  if (reuse == Reuse::load_only) {
    if (!fs::exists(final_weights))
      throw IoError(final_weights, label + ": no trained weights to reuse");
    nn::load_weights(*net, final_weights);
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
    nn::load_weights(*net, final_weights);
    net->eval();
    return net;
  }
  if (init) init(*net);
  auto train_data = sequence_dataset(train_set, net->layout());
  net->set_target_variance(train_data.target_variance());
  std::unique_ptr<LayoutDataset> valid_data;
  if (!valid_set.empty())
    valid_data = std::make_unique<LayoutDataset>(sequence_dataset(valid_set, net->layout()));
  spdlog::info("{}: {} training items, {} validation items, {} epochs", label, train_data.size(),
               valid_data ? valid_data->size() : 0, options.epochs);
  Trainer trainer(net, options, dir);
  trainer.set_config_text(model.dump() + "\n---\n" + train.dump());
  trainer.resume();
  InterruptGuard guard;
  const auto result = trainer.fit(train_data, valid_data.get());
  if (result.interrupted) throw Error(label + ": interrupted; rerun to resume");
  if (!fs::exists(final_weights)) nn::save_weights(*net, final_weights);
  spdlog::info("{}: train loss {:.4f}, valid loss {:.4f}", label, result.last.train_loss,
               result.last.valid_loss);
  net->eval();
  return net;
}

}  // namespace motion::train
