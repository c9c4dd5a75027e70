#include "libmotion/train/trainer.h"

#include <ATen/CPUGeneratorImpl.h>
#include <nlohmann/json.hpp>
#include <torch/torch.h>

#include <unistd.h>

#include <chrono>
#include <cmath>
#include <csignal>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/progress.h"
#include "libmotion/nn/weights.h"
#include "libmotion/train/data_parallel.h"
#include "libmotion/train/optim.h"

namespace motion::train {

// ---------------------------------------------------------------------------- options

TrainerOptions TrainerOptions::from_config(const core::ConfigNode& n) {
  n.check_keys({"epochs", "batch_size", "learning_rate", "weight_decay", "clip_grad_norm",
                "pretrain_epochs", "patience", "min_delta", "restore_best", "shuffle",
                "drop_last", "seed", "deterministic", "checkpoint_every", "progress"});
  TrainerOptions o;
  n.get("epochs", o.epochs);
  n.get("batch_size", o.batch_size);
  n.get("learning_rate", o.learning_rate);
  n.get("weight_decay", o.weight_decay);
  n.get("clip_grad_norm", o.clip_grad_norm);
  n.get("pretrain_epochs", o.pretrain_epochs);
  n.get("patience", o.patience);
  n.get("min_delta", o.min_delta);
  n.get("restore_best", o.restore_best);
  n.get("shuffle", o.shuffle);
  n.get("drop_last", o.drop_last);
  int64_t seed = static_cast<int64_t>(o.seed);
  n.get("seed", seed);
  if (seed < 0) n.fail("seed", "must be >= 0");
  o.seed = static_cast<uint64_t>(seed);
  n.get("deterministic", o.deterministic);
  n.get("checkpoint_every", o.checkpoint_every);
  n.get("progress", o.progress);
  try {
    o.validate();
  } catch (const UsageError& e) {
    n.fail("", e.what());
  }
  return o;
}

void TrainerOptions::validate() const {
  auto bad = [](const std::string& m) { throw UsageError("train." + m); };
  if (epochs < 0) bad("epochs: must be >= 0");
  if (batch_size < 1) bad("batch_size: must be >= 1");
  if (!(learning_rate > 0) || !std::isfinite(learning_rate)) bad("learning_rate: must be > 0");
  if (weight_decay < 0) bad("weight_decay: must be >= 0");
  if (clip_grad_norm < 0) bad("clip_grad_norm: must be >= 0");
  if (pretrain_epochs < 0) bad("pretrain_epochs: must be >= 0");
  if (patience < 0) bad("patience: must be >= 0");
  if (min_delta < 0) bad("min_delta: must be >= 0");
  if (checkpoint_every < 0) bad("checkpoint_every: must be >= 0");
  if (progress < -1 || progress > 1) bad("progress: must be -1, 0 or 1");
}

std::string TrainerOptions::to_string() const {
  std::ostringstream s;
  s << "epochs=" << epochs << " batch_size=" << batch_size << " lr=" << learning_rate
    << " weight_decay=" << weight_decay << " clip=" << clip_grad_norm
    << " pretrain_epochs=" << pretrain_epochs << " patience=" << patience
    << " seed=" << seed << " deterministic=" << (deterministic ? "true" : "false")
    << " checkpoint_every=" << checkpoint_every;
  return s.str();
}

std::string EpochMetrics::to_json() const {
  nlohmann::json j;
  j["stage"] = stage;
  j["epoch"] = epoch;
  j["step"] = step;
  j["train_loss"] = train_loss;
  j["train"] = train_terms;
  if (std::isfinite(valid_loss)) {
    j["valid_loss"] = valid_loss;
    j["valid"] = valid_terms;
  }
  j["seconds"] = seconds;
  return j.dump();
}

// ---------------------------------------------------------------------------- interrupts

namespace {
std::atomic<bool> g_interrupt{false};
struct sigaction g_old_int, g_old_term;
int g_guards = 0;
extern "C" void on_interrupt(int) { g_interrupt.store(true); }
}  // namespace

InterruptGuard::InterruptGuard() {
  if (g_guards++ > 0) return;
  struct sigaction sa {};
  sa.sa_handler = on_interrupt;
  sigemptyset(&sa.sa_mask);
  sigaction(SIGINT, &sa, &g_old_int);
  sigaction(SIGTERM, &sa, &g_old_term);
}

InterruptGuard::~InterruptGuard() {
  if (--g_guards > 0) return;
  sigaction(SIGINT, &g_old_int, nullptr);
  sigaction(SIGTERM, &g_old_term, nullptr);
}

bool interrupt_requested() { return g_interrupt.load(); }
void clear_interrupt() { g_interrupt.store(false); }

// ---------------------------------------------------------------------------- trainer

struct Trainer::Position {
  int64_t phase = 0;      // index into the stage list
  int64_t epoch = 0;      // finished epochs in this phase
  int64_t batch = 0;      // finished batches in this epoch
  int64_t step = 0;       // optimiser steps overall
  int64_t logged = 0;     // metrics lines written
  double loss_sum = 0;    // running sums of this epoch (weighted by rows)
  double rows = 0;
  std::map<std::string, double> term_sums;
  double best = std::numeric_limits<double>::infinity();
  int64_t best_epoch = 0;
  int64_t bad_epochs = 0;
  bool early_stopped = false;
  double seconds = 0;     // time spent in this epoch before an interruption
  std::unique_ptr<FusedAdam> optimizer;
  int64_t optimizer_phase = -1;
};

Trainer::Trainer(std::shared_ptr<nn::NetworkImpl> model, TrainerOptions options,
                 std::string run_dir)
    : model_(std::move(model)),
      options_(options),
      run_dir_(std::move(run_dir)),
      pos_(std::make_shared<Position>()) {
  options_.validate();
  if (!model_) throw UsageError("Trainer: no model");
  if (!std::filesystem::is_directory(run_dir_)) throw IoError(run_dir_, "run folder does not exist");
}

namespace {

// Stage list: pre-training stages 0..P-1 (when pretrain_epochs > 0), then the full network (-1).
std::vector<int64_t> stages(nn::NetworkImpl& m, const TrainerOptions& o) {
  std::vector<int64_t> s;
  if (o.pretrain_epochs > 0)
    for (int64_t i = 0; i < m.pretrain_stages(); ++i) s.push_back(i);
  s.push_back(-1);
  return s;
}

std::string stage_name(int64_t stage) {
  return stage < 0 ? std::string("full") : "pretrain" + std::to_string(stage);
}

torch::Tensor epoch_order(int64_t n, const TrainerOptions& o, int64_t phase, int64_t epoch) {
  if (!o.shuffle) return torch::arange(n, torch::kLong);
  // splitmix-style mixing of (seed, phase, epoch) into one generator seed.
  uint64_t z = o.seed + 0x9E3779B97F4A7C15ull * static_cast<uint64_t>(phase * 1000003 + epoch + 1);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  z ^= z >> 31;
  auto gen = at::make_generator<at::CPUGeneratorImpl>(z);
  return torch::randperm(n, gen, torch::kLong);
}

}  // namespace

uint64_t noise_seed(uint64_t seed, int64_t rank) {
  if (rank == 0) return seed;
  // splitmix64 of (seed, rank), with another constant than the epoch orders'.
  uint64_t z = seed + 0xD1B54A32D192ED03ull * static_cast<uint64_t>(rank);
  z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ull;
  z = (z ^ (z >> 27)) * 0x94D049BB133111EBull;
  return z ^ (z >> 31);
}

namespace {

void check_finite(const torch::Tensor& loss, int64_t step) {
  if (!std::isfinite(loss.item<double>()))
    throw Error("training diverged: the loss is " + std::to_string(loss.item<double>()) +
                " at step " + std::to_string(step + 1) +
                " (lower train.learning_rate or set train.clip_grad_norm)");
}

// The optimiser of one training phase over `params`: FusedAdam with the run's learning rate and
// weight decay (train/optim.h).
std::unique_ptr<FusedAdam> make_optimizer(std::vector<torch::Tensor> params,
                                          const TrainerOptions& o) {
  auto opt = std::make_unique<FusedAdam>(
      std::move(params), torch::optim::AdamOptions(o.learning_rate).weight_decay(o.weight_decay));
  return opt;
}

std::vector<std::string> split_lines(const std::string& s) {
  std::vector<std::string> out;
  std::istringstream in(s);
  std::string line;
  while (std::getline(in, line))
    if (!line.empty()) out.push_back(line);
  return out;
}

// Rank 0's weights on every rank (rank 0 serialises them, the others load them).
void share_weights(nn::NetworkImpl& model, DataParallel& dp) {
  std::string bytes;
  if (dp.rank() == 0) {
    torch::serialize::OutputArchive ar;
    model.save(ar);
    std::ostringstream out;
    ar.save_to(out);
    bytes = out.str();
  }
  dp.group().broadcast_bytes(bytes);
  if (dp.rank() != 0) {
    std::istringstream in(bytes);
    torch::serialize::InputArchive ar;
    ar.load_from(in);
    model.load(ar);
  }
}

}  // namespace

bool Trainer::writer() const { return !dp_ || dp_->rank() == 0; }

void Trainer::save_checkpoint() {
  torch::Tensor rng;
  {
    auto gen = at::detail::getDefaultCPUGenerator();
    std::lock_guard<std::mutex> lock(gen.mutex());
    rng = gen.get_state();
  }
  // Every rank's generator (dropout and noise draw a stream per rank): a collective, so every
  // rank comes here at the same steps; rank 0 writes them all.
  torch::Tensor rng_ranks;
  if (dp_) rng_ranks = dp_->group().all_gather_rows(rng.reshape({1, -1}));
  if (!writer()) return;
  auto& p = *pos_;
  torch::serialize::OutputArchive ar;
  torch::serialize::OutputArchive m;
  model_->save(m);
  ar.write("model", m);
  if (p.optimizer) {
    torch::serialize::OutputArchive o;
    p.optimizer->save(o);
    ar.write("optimizer", o);
  }
  ar.write("position", torch::tensor({p.phase, p.epoch, p.batch, p.step, p.logged, p.best_epoch,
                                      p.bad_epochs, static_cast<int64_t>(p.early_stopped),
                                      p.optimizer_phase},
                                     torch::kLong));
  std::vector<double> sums{p.loss_sum, p.rows, p.best, p.seconds};
  std::string names;
  for (auto& [k, v] : p.term_sums) {
    names += k + "\n";
    sums.push_back(v);
  }
  ar.write("sums", torch::tensor(sums, torch::kDouble));
  ar.write("term_names", c10::IValue(names));
  ar.write("rng", rng);
  if (rng_ranks.defined()) ar.write("rng_ranks", rng_ranks);
  std::string extra_names;
  for (auto& [k, v] : extra_) {
    extra_names += k + "\n";
    ar.write("extra." + k, v);
  }
  ar.write("extra_names", c10::IValue(extra_names));
  ar.write("config", c10::IValue(config_text_));
  ar.write("world_size", c10::IValue(static_cast<int64_t>(dp_ ? dp_->world_size() : 1)));
  core::AtomicOutput out(checkpoint_path());
  ar.save_to(out.temp_path());
  out.commit();
}

std::string Trainer::checkpoint_config(const std::string& path) {
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path);
    c10::IValue v;
    if (!ar.try_read("config", v)) return "";
    return v.toStringRef();
  } catch (const c10::Error& e) {
    throw IoError(path, std::string("not a checkpoint: ") + e.what_without_backtrace());
  }
}

bool Trainer::resume(const std::string& path_in) {
  const std::string path = path_in.empty() ? checkpoint_path() : path_in;
  if (!std::filesystem::exists(path)) return false;
  auto& p = *pos_;
  torch::serialize::InputArchive ar;
  try {
    ar.load_from(path);
    torch::serialize::InputArchive m;
    ar.read("model", m);
    model_->load(m);
    torch::Tensor position, sums, rng;
    ar.read("position", position);
    ar.read("sums", sums);
    ar.read("rng", rng);
    auto pv = position.contiguous();
    const auto* pp = pv.data_ptr<int64_t>();
    p.phase = pp[0];
    p.epoch = pp[1];
    p.batch = pp[2];
    p.step = pp[3];
    p.logged = pp[4];
    p.best_epoch = pp[5];
    p.bad_epochs = pp[6];
    p.early_stopped = pp[7] != 0;
    p.optimizer_phase = pp[8];
    auto sv = sums.contiguous();
    const auto* sp = sv.data_ptr<double>();
    p.loss_sum = sp[0];
    p.rows = sp[1];
    p.best = sp[2];
    p.seconds = sp[3];
    c10::IValue names;
    ar.read("term_names", names);
    p.term_sums.clear();
    int64_t i = 4;
    for (auto& k : split_lines(names.toStringRef())) p.term_sums[k] = sp[i++];
    if (dp_) {  // this rank's own generator when the checkpoint holds every rank's
      torch::Tensor all;
      if (ar.try_read("rng_ranks", all) && all.dim() == 2 && all.size(0) == dp_->world_size())
        rng = all[dp_->rank()].contiguous();
    }
    {
      auto gen = at::detail::getDefaultCPUGenerator();
      std::lock_guard<std::mutex> lock(gen.mutex());
      gen.set_state(rng);
    }
    c10::IValue extra_names;
    ar.read("extra_names", extra_names);
    for (auto& k : split_lines(extra_names.toStringRef())) {
      torch::Tensor t;
      ar.read("extra." + k, t);
      extra_[k] = t;
    }
    c10::IValue cfg;
    if (ar.try_read("config", cfg)) config_text_ = cfg.toStringRef();
    c10::IValue ws;
    const int64_t saved_ws = ar.try_read("world_size", ws) ? ws.toInt() : 1;
    const int64_t world = dp_ ? dp_->world_size() : 1;
    if (saved_ws != world)
      throw UsageError(path + ": the checkpoint was written by " + std::to_string(saved_ws) +
                       " process(es); resume it with the same world size, not " +
                       std::to_string(world) + " (docs/distributed.md)");
    p.optimizer.reset();
    if (p.optimizer_phase >= 0) {
      auto st = stages(*model_, options_);
      if (p.optimizer_phase >= static_cast<int64_t>(st.size()))
        throw IoError(path, "checkpoint stage does not match the configuration");
      model_->set_pretrain_stage(st[static_cast<size_t>(p.optimizer_phase)]);
      p.optimizer = make_optimizer(model_->stage_parameters(), options_);
      torch::serialize::InputArchive o;
      ar.read("optimizer", o);
      p.optimizer->load(o);
    }
  } catch (const c10::Error& e) {
    throw IoError(path, std::string("cannot resume from this checkpoint: ") +
                            e.what_without_backtrace());
  }
  if (!writer()) return true;
  // Keep exactly the metrics lines of the epochs the checkpoint has finished.
  const std::string log = run_dir_ + "/metrics.jsonl";
  std::vector<std::string> lines;
  if (std::filesystem::exists(log)) lines = split_lines(core::read_file(log));
  if (static_cast<int64_t>(lines.size()) < p.logged)
    throw IoError(log, "has fewer lines than the checkpoint's finished epochs");
  lines.resize(static_cast<size_t>(p.logged));
  core::write_file_atomic(log, [&](std::ostream& o) {
    for (auto& l : lines) o << l << "\n";
  });
  return true;
}

FitResult Trainer::fit(const Dataset& train, const Dataset* valid) {
  auto& p = *pos_;
  const auto st = stages(*model_, options_);
  const bool fresh = p.step == 0 && p.phase == 0 && p.epoch == 0 && p.batch == 0;
  if (options_.deterministic) at::globalContext().setDeterministicAlgorithms(true, false);
  if (fresh) torch::manual_seed(noise_seed(options_.seed, dp_ ? dp_->rank() : 0));
  const int64_t n = dp_ ? dp_->shard_size(train.size()) : train.size();
  if (n < 1) throw ShapeError("training set is empty" + std::string(dp_ ? " (or smaller than the world size)" : ""));
  const int64_t bs = options_.batch_size;
  const int64_t nb = options_.drop_last ? std::max<int64_t>(1, n / bs) : (n + bs - 1) / bs;
  const std::string log = run_dir_ + "/metrics.jsonl";
  FitResult result;

  auto evaluate = [&](const Dataset& d, std::map<std::string, double>& terms) {
    torch::NoGradGuard g;
    model_->eval();
    const int64_t nv = d.size();
    // Validation batches of the whole minibatch (all ranks), as one process at W·b cuts them.
    const int64_t chunks = std::max<int64_t>(1, nv / (dp_ ? bs * dp_->world_size() : bs));
    double sum = 0, rows = 0;
    std::map<std::string, double> tsum;
    const auto parts = torch::arange(nv, torch::kLong).chunk(chunks);
    for (size_t i = 0; i < parts.size(); ++i) {
      // Sharded by whole batches; a rank without one runs batch 0 at weight 0 (same term keys).
      const bool mine = !dp_ || static_cast<int64_t>(i) % dp_->world_size() == dp_->rank();
      const bool stand_in = !mine && i == 0 && dp_->rank() >= static_cast<int64_t>(parts.size());
      if (!mine && !stand_in) continue;
      auto b = d.get(parts[i]);
      auto l = batch_loss(*model_, b);
      const double r = stand_in ? 0.0 : batch_weight(b);
      sum += l.total.item<double>() * r;
      for (auto& [k, v] : l.terms) tsum[k] += v.item<double>() * r;
      rows += r;
    }
    if (dp_) dp_->reduce_sums(sum, rows, tsum);
    rows = std::max(rows, 1.0);
    for (auto& [k, v] : tsum) terms[k] = v / rows;
    model_->train();
    return sum / rows;
  };

  while (p.phase < static_cast<int64_t>(st.size())) {
    const int64_t stage = st[static_cast<size_t>(p.phase)];
    const bool full = stage < 0;
    const int64_t epochs = full ? options_.epochs : options_.pretrain_epochs;
    model_->set_pretrain_stage(stage);
    if (!p.optimizer || p.optimizer_phase != p.phase) {
      p.optimizer = make_optimizer(model_->stage_parameters(), options_);
      p.optimizer_phase = p.phase;
    }
    auto params = model_->stage_parameters();
    while (p.epoch < epochs && !p.early_stopped) {
      const auto t0 = std::chrono::steady_clock::now();
      auto order = epoch_order(train.size(), options_, p.phase, p.epoch);
      if (dp_) order = dp_->shard(order);
      core::Progress bar(stage_name(stage) + " " + std::to_string(p.epoch + 1) + "/" +
                             std::to_string(epochs),
                         nb, options_.progress);
      bar.set(p.batch);
      model_->train();
      while (p.batch < nb) {
        auto idx = order.slice(0, p.batch * bs, std::min(n, (p.batch + 1) * bs));
        auto b = train.get(idx);
        p.optimizer->zero_grad_to_none();
        auto l = dp_ ? dp_->loss(*model_, b, interrupt_requested()) : batch_loss(*model_, b);
        check_finite(l.total, p.step);
        l.total.backward();
        if (dp_) dp_->reduce_gradients(params);
        if (options_.clip_grad_norm > 0)
          torch::nn::utils::clip_grad_norm_(params, options_.clip_grad_norm);
        p.optimizer->step();
        const double r = dp_ ? dp_->weight() : batch_weight(b);
        p.loss_sum += l.total.item<double>() * r;
        for (auto& [k, v] : l.terms) p.term_sums[k] += v.item<double>() * r;
        p.rows += r;
        ++p.batch;
        ++p.step;
        bar.set_postfix("loss " + std::to_string(p.loss_sum / std::max(p.rows, 1.0)));
        bar.advance();
        if (hook_ && !hook_(p.step)) {
          result.interrupted = true;
          result.steps = p.step;
          return result;
        }
        if (dp_ ? dp_->stop_requested() : interrupt_requested()) {
          p.seconds += std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
          save_checkpoint();
          result.interrupted = true;
          result.steps = p.step;
          return result;
        }
        if (options_.checkpoint_every > 0 && p.step % options_.checkpoint_every == 0 &&
            p.batch < nb)
          save_checkpoint();
      }
      bar.finish();
      // End of epoch: metrics, validation, early stopping, log line, checkpoint.
      EpochMetrics m;
      m.stage = stage_name(stage);
      m.epoch = p.epoch + 1;
      m.step = p.step;
      const double rows = std::max(p.rows, 1.0);
      m.train_loss = p.loss_sum / rows;
      for (auto& [k, v] : p.term_sums) m.train_terms[k] = v / rows;
      m.valid_loss = std::numeric_limits<double>::quiet_NaN();
      if (valid != nullptr) m.valid_loss = evaluate(*valid, m.valid_terms);
      if (full) {
        const double watched = valid != nullptr ? m.valid_loss : m.train_loss;
        if (watched < p.best - options_.min_delta) {
          p.best = watched;
          p.best_epoch = m.epoch;
          p.bad_epochs = 0;
          if (valid != nullptr && writer()) nn::save_weights(*model_, run_dir_ + "/best.pt");
        } else {
          ++p.bad_epochs;
          if (options_.patience > 0 && p.bad_epochs >= options_.patience) p.early_stopped = true;
        }
      }
      m.seconds = p.seconds +
                  std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
      if (writer()) {
        std::ofstream out(log, std::ios::app);
        out << m.to_json() << "\n";
        if (!out) throw IoError(log, "cannot append the metrics line");
      }
      ++p.logged;
      ++p.epoch;
      p.batch = 0;
      p.loss_sum = p.rows = p.seconds = 0;
      p.term_sums.clear();
      result.last = m;
      save_checkpoint();
    }
    result.early_stopped = p.early_stopped;
    if (!full) {
      ++p.phase;
      p.epoch = 0;
      save_checkpoint();
    } else {
      break;
    }
  }
  result.steps = p.step;
  result.best_valid = valid != nullptr ? p.best : std::numeric_limits<double>::quiet_NaN();
  result.best_epoch = p.best_epoch;
  result.early_stopped = p.early_stopped;
  if (options_.restore_best && valid != nullptr && p.best_epoch > 0) {
    if (writer() && std::filesystem::exists(run_dir_ + "/best.pt"))
      nn::load_weights(*model_, run_dir_ + "/best.pt");
    // Rank 0 alone holds best.pt: its weights are every rank's.
    if (dp_) share_weights(*model_, *dp_);
  }
  if (writer()) nn::save_weights(*model_, run_dir_ + "/model.pt");
  return result;
}

}  // namespace motion::train
