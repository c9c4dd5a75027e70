#include "libmotion/train/train_or_reuse.h"

#include <spdlog/spdlog.h>
#include <torch/torch.h>

#include <unistd.h>

#include <cstring>
#include <filesystem>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/hash.h"
#include "libmotion/dist/process_group.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/weights.h"
#include "libmotion/train/data_parallel.h"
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

std::shared_ptr<dist::ProcessGroup> g_group;

// A file of this process alone (rank R > 0 of a group): the bytes rank 0 sent, removed when it
// goes out of scope.
class PrivateFile {
 public:
  PrivateFile(const std::string& bytes, const dist::ProcessGroup& g)
      : path_((fs::temp_directory_path() / ("motion_rank" + std::to_string(g.rank()) + "_" +
                                            std::to_string(::getpid()) + ".pt"))
                  .string()) {
    core::write_file_atomic(path_, [&](std::ostream& o) { o << bytes; });
  }
  ~PrivateFile() {
    std::error_code ec;
    fs::remove(path_, ec);
  }
  PrivateFile(const PrivateFile&) = delete;
  PrivateFile& operator=(const PrivateFile&) = delete;
  const std::string& path() const { return path_; }

 private:
  std::string path_;
};

// Every rank's training key; a rank whose key is not rank 0's is refused on every rank.
void check_same_key(dist::ProcessGroup& g, const std::string& key, const std::string& label) {
  auto mine = torch::empty({1, static_cast<int64_t>(key.size())}, torch::kUInt8);
  std::memcpy(mine.data_ptr(), key.data(), key.size());
  const auto all = g.all_gather_rows(mine).contiguous();
  const auto* p = all.data_ptr<uint8_t>();
  std::string refused;
  for (int r = 1; r < g.world_size(); ++r)
    if (std::memcmp(p + r * key.size(), p, key.size()) != 0)
      refused += (refused.empty() ? "" : ", ") + std::to_string(r);
  if (!refused.empty())
    throw dist::Error("rank " + std::to_string(g.rank()) + " of " + std::to_string(g.world_size()) +
                      ": " + label + ": rank " + refused +
                      " refused: its training data or settings differ from rank 0's (training key " +
                      key.substr(0, 8) + "); start every rank with the same configuration and corpus");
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

void set_process_group(std::shared_ptr<dist::ProcessGroup> group) { g_group = std::move(group); }
std::shared_ptr<dist::ProcessGroup> process_group() { return g_group; }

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
  const auto group = g_group && g_group->world_size() > 1 ? g_group : nullptr;
  const bool rank0 = !group || group->rank() == 0;
  const std::string final_weights = dir + "/model.pt";
  // Rank 0's decision, sent to the others: "M" + the finished weights, "C" + the checkpoint to
  // resume, "N" (train afresh) or "E" (no weights to reuse).
  std::string decision;
  const auto finish_loaded = [&] {
    if (rank0) {
      nn::load_weights(*net, final_weights);
    } else if (reuse == Reuse::load_only) {
      PrivateFile f(decision.substr(1), *group);
      nn::load_weights(*net, f.path());
    } else {  // rank R > 0 keeps a copy in its own `dir`, for stages that read the folder back
      fs::create_directories(dir);
      core::write_file_atomic(final_weights, [&](std::ostream& o) { o << decision.substr(1); });
      nn::load_weights(*net, final_weights);
    }
    net->eval();
    return net;
  };
  if (reuse == Reuse::load_only) {
    if (rank0)
      decision = !fs::exists(final_weights) ? "E" : group ? "M" + core::read_file(final_weights) : "M";
    if (group) group->broadcast_bytes(decision);
    if (decision == "E")
      throw IoError(final_weights, label + ": no trained weights to reuse" + (rank0 ? "" : " (on rank 0)"));
    return finish_loaded();
  }
  const std::string key = training_key(model, train, train_set, valid_set, extra_key);
  if (group) check_same_key(*group, key, label);
  const std::string checkpoint = dir + "/checkpoint.pt";
  if (rank0) {
    std::error_code ec;
    fs::create_directories(dir, ec);
    if (ec) throw IoError(dir, "cannot create folder: " + ec.message());
    const std::string key_file = dir + "/key.txt";
    std::string old_key;
    if (fs::exists(key_file)) {
      old_key = core::read_file(key_file);
      while (!old_key.empty() && (old_key.back() == '\n' || old_key.back() == '\r')) old_key.pop_back();
    }
    const bool has_output = fs::exists(final_weights) || fs::exists(checkpoint);
    if (old_key != key) {
      if (has_output)
        spdlog::info("{}: {} was trained with other settings or data (key {} -> {}): training again", label,
                     dir, old_key.empty() ? "none" : old_key.substr(0, 8), key.substr(0, 8));
      clear_training(dir);
      core::write_file_atomic(key_file, [&](std::ostream& o) { o << key << "\n"; });
    } else if (fs::exists(final_weights)) {
      decision = group ? "M" + core::read_file(final_weights) : "M";
    }
    if (decision.empty()) decision = group && fs::exists(checkpoint) ? "C" + core::read_file(checkpoint) : "N";
  }
  if (group) group->broadcast_bytes(decision);
  if (decision[0] == 'M') return finish_loaded();
  if (init) init(*net);
  auto train_data = sequence_dataset(train_set, net->layout());
  net->set_target_variance(train_data.target_variance());
  std::unique_ptr<LayoutDataset> valid_data;
  if (!valid_set.empty())
    valid_data = std::make_unique<LayoutDataset>(sequence_dataset(valid_set, net->layout()));
  spdlog::info("{}: {} training items, {} validation items, {} epochs", label, train_data.size(),
               valid_data ? valid_data->size() : 0, options.epochs);
  // Rank R > 0 trains in a folder of its own, which the trainer does not write to.
  const std::string run_dir =
      rank0 ? dir : (fs::temp_directory_path() / ("motion_rank" + std::to_string(group->rank()) + "_" +
                                                   std::to_string(::getpid()) + "_run"))
                        .string();
  if (!rank0) fs::create_directories(run_dir);
  struct RemoveRunDir {
    std::string d;
    ~RemoveRunDir() {
      std::error_code ec;
      if (!d.empty()) fs::remove_all(d, ec);
    }
  } remove_run_dir{rank0 ? std::string() : run_dir};
  Trainer trainer(net, options, run_dir);
  trainer.set_config_text(model.dump() + "\n---\n" + train.dump());
  if (group) trainer.set_data_parallel(std::make_shared<DataParallel>(group));
  if (rank0) {
    trainer.resume();
  } else if (decision[0] == 'C') {
    PrivateFile f(decision.substr(1), *group);
    trainer.resume(f.path());
  }
  InterruptGuard guard;
  const auto result = trainer.fit(train_data, valid_data.get());
  if (result.interrupted) throw Error(label + ": interrupted; rerun to resume");
  if (!rank0) fs::create_directories(dir);
  if (!rank0 || !fs::exists(final_weights)) nn::save_weights(*net, final_weights);
  spdlog::info("{}: train loss {:.4f}, valid loss {:.4f}", label, result.last.train_loss,
               result.last.valid_loss);
  net->eval();
  return net;
}

}  // namespace motion::train
