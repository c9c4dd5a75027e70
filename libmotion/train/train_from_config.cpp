#include "libmotion/train/train_from_config.h"

#include <torch/torch.h>

#include <filesystem>

#include <spdlog/sinks/basic_file_sink.h>

#include <algorithm>
#include <chrono>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/config.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/error.h"
#include "libmotion/core/logging.h"
#include "libmotion/core/normalizer.h"
#include "libmotion/core/threads.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/prepare.h"
#include "libmotion/data/windows.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/layers.h"
#include "libmotion/nn/run_sequence.h"
#include "libmotion/nn/weights.h"
#include "libmotion/train/data_parallel.h"
#include "libmotion/train/train_or_reuse.h"

namespace motion::train {
namespace fs = std::filesystem;

namespace {

std::string resolve(const std::string& base_dir, const std::string& p) {
  fs::path path(p);
  return path.is_absolute() ? p : (fs::path(base_dir) / path).lexically_normal().string();
}

std::string absolute(const std::string& base_dir, const std::string& p) {
  return fs::absolute(resolve(base_dir, p)).lexically_normal().string();
}

torch::Tensor read_frames(const std::string& path) {
  auto t = core::read_table(path);
  if (t.data.dim() != 2 || t.rows() == 0) throw IoError(path, "expected a non-empty 2-D table");
  if (!torch::isfinite(t.data).all().item<bool>())
    throw IoError(path, "contains NaN or infinite values");
  return t.data;
}

// The feature kind's name in the prepared data: one kind per run, whatever the corpus computed.
const char* const kFeatures = "features";

// One sequence made of NPY/CSV arrays: features (optional), motion, mask (optional: the frames
// that may train, as the speaking mask). Every frame is valid; arrays carry no frame rate.
data::Sequence read_arrays(const core::ConfigNode& e, const std::string& base, size_t index,
                           bool need_features) {
  e.check_keys({"features", "motion", "mask"});
  data::Sequence q;
  q.subject = "arrays";
  q.id = std::to_string(index);
  const auto motion = resolve(base, e.required<std::string>("motion"));
  q.y = read_frames(motion).to(torch::kFloat);
  const int64_t t = q.y.size(0);
  std::string f;
  if (e.get("features", f)) {
    f = resolve(base, f);
    q.x = read_frames(f).to(torch::kFloat);
    if (q.x.size(0) != t)
      e.fail("features", f + " has " + std::to_string(q.x.size(0)) + " frames, " + motion +
                             " has " + std::to_string(t));
  } else if (need_features) {
    e.fail("features", "required key is missing");
  } else {
    q.x = torch::zeros({t, 0});
  }
  q.speaking = torch::ones({t}, torch::kBool);
  std::string m;
  if (e.get("mask", m)) {
    m = resolve(base, m);
    auto k = read_frames(m);
    if (k.size(1) != 1 || k.size(0) != t)
      e.fail("mask", m + " must be one column with one row per motion frame");
    q.speaking = k.reshape(-1) != 0;
  }
  q.valid = torch::ones({t}, torch::kBool);
  return q;
}

// data.train / data.valid: lists of arrays; each list is one part (not yet standardised).
data::PreparedData read_array_lists(const core::ConfigNode& data, const std::string& base,
                                    bool need_features) {
  data::PreparedData out;
  out.name = "arrays";
  size_t index = 0;
  for (const char* part : {"train", "valid"}) {
    auto list = data.child(part);
    if (!list.defined()) continue;
    if (!list.is_sequence() || list.elements().empty())
      list.fail("", "expected a non-empty list of {features, motion, mask} entries");
    for (const auto& e : list.elements())
      out.parts[part][kFeatures].push_back(read_arrays(e, base, index++, need_features));
  }
  if (out.parts["train"][kFeatures].empty()) data.fail("train", "required key is missing");
  return out;
}

struct CorpusData {
  std::vector<data::Recording> recordings;
  data::Split split;
  std::string summary;
};

// data.corpus {layout, root, load, skip_incomplete} and data.split (a map or a YAML path).
CorpusData read_corpus(const core::ConfigNode& data) {
  auto c = data.child("corpus");
  c.check_keys({"layout", "root", "load", "skip_incomplete"});
  data::Layout layout;
  try {
    layout = data::layout_from_string(c.required<std::string>("layout"));
  } catch (const UsageError& e) {
    c.fail("layout", e.what());
  }
  const auto root = c.required<std::string>("root");
  data::LoadConfig load;
  if (c.child("load").defined()) load = data::LoadConfig::from_config(c.child("load"));
  data::ScanOptions scan;
  c.get("skip_incomplete", scan.skip_incomplete);
  auto sp = data.child("split");
  if (!sp.defined()) data.fail("split", "required key is missing (a split of the corpus)");
  const data::SplitConfig split_config = sp.is_map() ? data::SplitConfig::from_config(sp)
                                                     : data::SplitConfig::load(sp.as<std::string>());
  spdlog::info("train: loading the {} corpus {}", data::to_string(layout), root);
  auto corpus = data::load_corpus(layout, root, load, scan);
  CorpusData out;
  out.split = data::make_split(corpus.keys(), split_config);
  out.recordings = std::move(corpus.recordings);
  for (const auto& [file, why] : corpus.scan.skipped)
    spdlog::warn("train: skipped {}: {}", file, why);
  out.summary = std::to_string(out.recordings.size()) + " recordings of " +
                std::to_string(corpus.scan.subjects.size()) + " subjects (" +
                data::to_string(layout) + " " + root + ")";
  return out;
}

// data.embedding_run: a finished cccae or double_dcccae run (config.yaml, model.pt, optionally
// feature_normalizer.json). Every recording's features (`features`: name -> its [T, F]) are
// replaced by the run's encoder output (the CCCAE bottleneck, the double DCCCAE's wave
// embedding) of the features
// standardised with the run's statistics and stacked ±context frames as the run trained on
// (clamped edges). Returns the trained network (its motion decoder can seed a
// frame-to-sequence model).
std::shared_ptr<nn::NetworkImpl> embed_with_run(
    const core::ConfigNode& data, const std::string& dir,
    const std::vector<std::pair<std::string, torch::Tensor*>>& features) {
  const std::string cfg_file = dir + "/config.yaml", weights = dir + "/model.pt";
  for (const auto& f : {cfg_file, weights})
    if (!fs::exists(f))
      data.fail("embedding_run", dir + " is not a finished training run (" + f + " is missing)");
  auto run_cfg = core::ConfigNode::load_file(cfg_file);
  if (!run_cfg.child("model").defined())
    data.fail("embedding_run", cfg_file + " has no model: not a training run configuration");
  auto net = nn::build_network(run_cfg.child("model"));
  if (net->kind() != "cccae" && net->kind() != "double_dcccae")
    data.fail("embedding_run", dir + " is a " + net->kind() +
                                   " run, not an embedding run (cccae or double_dcccae)");
  nn::load_weights(*net, weights);
  net->eval();
  core::Normalizer norm;
  if (fs::exists(dir + "/feature_normalizer.json"))
    norm = core::Normalizer::load(dir + "/feature_normalizer.json");
  torch::NoGradGuard ng;
  for (const auto& [name, f] : features) {
    auto x = f->to(torch::kFloat);
    if (norm.fitted()) {
      if (x.size(1) != norm.dims())
        data.fail("embedding_run", "features of " + name + " have " +
                                       std::to_string(x.size(1)) + " values per frame, " + dir +
                                       " was trained on " + std::to_string(norm.dims()));
      x = norm.apply(x);
    }
    if (x.size(0) == 0) {
      *f = torch::zeros({0, 0});
      continue;
    }
    try {
      *f = nn::run_sequence(*net, x, 2048);
    } catch (const Error& e) {
      data.fail("embedding_run", "features of " + name +
                                     " do not fit the encoder of " + dir + " (" + e.what() + ")");
    }
  }
  return net;
}

// A file sink on the default logger while it lives: the run's log.
class LogFile {
 public:
  explicit LogFile(const std::string& path)
      : sink_(std::make_shared<spdlog::sinks::basic_file_sink_mt>(path, /*truncate=*/false)) {
    spdlog::default_logger()->sinks().push_back(sink_);
  }
  ~LogFile() {
    auto& sinks = spdlog::default_logger()->sinks();
    sinks.erase(std::remove(sinks.begin(), sinks.end(), sink_), sinks.end());
  }
  LogFile(const LogFile&) = delete;
  LogFile& operator=(const LogFile&) = delete;

 private:
  spdlog::sink_ptr sink_;
};

// What every rank of a data-parallel run must agree on: the resolved configuration without
// its file paths (they may differ between machines) and the data as loaded (item counts,
// normaliser statistics, target variance).
std::string run_fingerprint(const core::ConfigNode& cfg, int world_size,
                            const std::vector<torch::Tensor>& data, const std::string& counts) {
  YAML::Node root = YAML::Clone(cfg.raw());
  if (YAML::Node d = root["data"]; d.IsMap()) {
    for (const char* k : {"split", "embedding_run", "train", "valid"})
      if (d[k].IsDefined() && !d[k].IsMap()) d.remove(k);
    if (YAML::Node c = d["corpus"]; c.IsMap()) {
      c.remove("root");
      if (c["load"].IsMap()) c["load"].remove("cache_dir");
    }
  }
  YAML::Emitter e;
  e << root;
  std::string h = core::hash_bytes(std::string(e.c_str()) + "\nworld_size " +
                                   std::to_string(world_size) + "\n" + counts);
  for (const auto& t : data) {
    if (!t.defined()) continue;
    auto c = t.to(torch::kFloat).contiguous();
    h = core::hash_combine(h, core::hash_bytes(std::string(static_cast<const char*>(c.data_ptr()),
                                                           c.nbytes())));
  }
  return h;
}

}  // namespace

RunSummary run_training(const RunOptions& ro) {
  auto cfg = core::ConfigNode::load_file(ro.config);
  const std::string base = fs::path(ro.config).parent_path().string();
  cfg.check_keys({"model", "data", "train"});
  // Inline a model file so that the resolved config is self-contained.
  {
    auto m = cfg.child("model");
    if (!m.defined()) cfg.fail("model", "required key is missing");
    if (!m.is_map()) {
      auto file = resolve(base, m.as<std::string>());
      auto loaded = core::ConfigNode::load_file(file);
      YAML::Node root = cfg.raw();
      root["model"] = loaded.raw();
    }
  }
  for (const auto& o : ro.overrides) cfg.apply_override(o);
  // Corpus paths become absolute, so config.yaml works from anywhere.
  {
    YAML::Node root = cfg.raw();
    YAML::Node d = root["data"];
    if (d.IsMap() && d["corpus"].IsMap()) {
      YAML::Node c = d["corpus"];
      if (c["root"].IsScalar()) c["root"] = absolute(base, c["root"].as<std::string>());
      if (c["load"].IsMap() && c["load"]["cache_dir"].IsScalar() &&
          !c["load"]["cache_dir"].as<std::string>().empty())
        c["load"]["cache_dir"] = absolute(base, c["load"]["cache_dir"].as<std::string>());
    }
    if (d.IsMap() && d["split"].IsScalar()) d["split"] = absolute(base, d["split"].as<std::string>());
    if (d.IsMap() && d["embedding_run"].IsScalar())
      d["embedding_run"] = absolute(base, d["embedding_run"].as<std::string>());
  }
  cfg = core::ConfigNode::load_string(cfg.dump(), ro.config);  // re-read: consistent lines
  cfg.check_keys({"model", "data", "train"});
  const std::string resolved = cfg.dump();

  TrainerOptions topt;
  if (cfg.child("train").defined()) topt = TrainerOptions::from_config(cfg.child("train"));
  if (ro.progress >= 0) topt.progress = ro.progress;

  auto data = cfg.child("data");
  if (!data.defined()) cfg.fail("data", "required key is missing");
  data.check_keys({"corpus", "split", "train", "valid", "windows", "normalize_features",
                   "normalize_motion", "embedding_run"});
  const bool from_corpus = data.child("corpus").defined();
  if (from_corpus && (data.child("train").defined() || data.child("valid").defined()))
    data.fail("corpus", "give either a corpus (with a split) or train/valid array lists, not both");
  if (!from_corpus && data.child("split").defined())
    data.fail("split", "a split needs a corpus (data.corpus)");
  LayoutOptions wopt;
  if (auto w = data.child("windows"); w.defined()) {
    w.check_keys({"edge", "hop", "speaking_only", "speaking_reach", "valid_only", "min_length"});
    std::string edge = data::to_string(wopt.edge);
    w.get("edge", edge);
    try {
      wopt.edge = data::edge_rule_from_string(edge);
    } catch (const UsageError& e) {
      w.fail("edge", e.what());
    }
    w.get("hop", wopt.hop);
    w.get("speaking_only", wopt.speaking_only);
    w.get("speaking_reach", wopt.speaking_reach);
    if (wopt.speaking_reach < 0) w.fail("speaking_reach", "must be >= 0");
    w.get("valid_only", wopt.valid_only);
    w.get("min_length", wopt.min_length);
    if (wopt.hop < 1) w.fail("hop", "must be >= 1");
    if (wopt.min_length < 1) w.fail("min_length", "must be >= 1");
  }
  bool norm_x = true, norm_y = true;
  data.get("normalize_features", norm_x);
  data.get("normalize_motion", norm_y);

  // Output folder and the resume rules.
  fs::create_directories(ro.out);
  const bool rank0 = ro.dist.rank == 0;
  LogFile log_file(ro.out + (rank0 ? std::string("/train.log")
                                   : "/train.rank" + std::to_string(ro.dist.rank) + ".log"));
  if (!rank0) topt.progress = 0;
  const std::string ckpt = ro.out + "/checkpoint.pt";
  const bool has_ckpt = rank0 && fs::exists(ckpt);  // rank 0's folder decides
  if (has_ckpt && !ro.resume)
    throw UsageError(ro.out + " already holds a run (checkpoint.pt): pass --resume to continue "
                              "it or choose another --out");
  if (has_ckpt) {
    const auto previous = Trainer::checkpoint_config(ckpt);
    if (previous != resolved)
      throw UsageError(ckpt + ": the resolved configuration differs from the one the run was "
                              "started with (see " + ro.out + "/config.yaml)");
  }

  torch::manual_seed(topt.seed);  // weight initialisation
  auto model = nn::build_network(cfg.child("model"));
  if (ro.network_threads) {
    const int threads = core::network_intra_op_default(model->kind());
    torch::set_num_threads(threads);
    spdlog::info("train: {} intra-op thread(s), the measured default for a {} (core/threads.h)", threads, model->kind());
  }
  const auto layout = model->layout();
  const bool need_x = !layout.target_is_input;

  // Standardisation with training-set statistics only (thesis ch. 3), by data::standardise.
  data::PrepareOptions popt;
  popt.kinds = {kFeatures};
  popt.parts = {"train", "valid"};
  popt.normalize_features = norm_x && need_x;
  popt.normalize_motion = norm_y;
  data::PreparedData prepared;
  CorpusData corpus;
  std::string summary;
  std::vector<std::pair<std::string, torch::Tensor*>> features;  // what an embedding replaces
  if (from_corpus) {
    corpus = read_corpus(data);
    if (corpus.split.train.empty()) data.fail("split", "leaves no training recording");
    summary = corpus.summary;
    for (auto& r : corpus.recordings) features.emplace_back(r.subject + "/" + r.id, &r.features);
  } else {
    prepared = read_array_lists(data, base, need_x);
    size_t n = 0;
    for (auto& [part, kinds] : prepared.parts)
      for (auto& q : kinds[kFeatures]) {
        features.emplace_back(q.subject + "/" + q.id, &q.x);
        ++n;
      }
    summary = std::to_string(n) + " array recordings";
  }
  if (std::string emb_dir; data.get("embedding_run", emb_dir)) {
    if (!need_x) data.fail("embedding_run", "the model trains on motion alone (no features)");
    spdlog::info("train: features = the encoder output of {}", emb_dir);
    auto emb = embed_with_run(data, emb_dir, features);
    auto* f2s = dynamic_cast<nn::FrameToSequenceImpl*>(model.get());
    auto* dd = dynamic_cast<nn::DoubleDcccaeImpl*>(emb.get());
    if (f2s && dd) {  // thesis ch. 5: the decoder starts from the double DCCCAE's motion decoder
      try {
        f2s->load_decoder(*dd);
      } catch (const Error& e) {
        data.fail("embedding_run", std::string("the model's motion decoder does not match the "
                                               "double DCCCAE's (") + e.what() + ")");
      }
      spdlog::info("train: motion decoder seeded from {}", emb_dir);
    }
  }
  if (from_corpus)
    prepared = data::prepare_recordings(corpus.recordings, corpus.split, popt, corpus.summary);
  else
    data::standardise(prepared, kFeatures, popt);
  const auto norm = prepared.feature_norm.find(kFeatures);
  const core::Normalizer nx =
      norm == prepared.feature_norm.end() ? core::Normalizer() : norm->second;
  const core::Normalizer& ny = prepared.motion_norm;
  const auto make_set = [&](const std::string& part, const std::string& what) {
    try {
      return std::make_unique<LayoutDataset>(
          sequence_dataset(prepared.parts[part][kFeatures], layout, wopt));
    } catch (const ShapeError& e) {
      throw ShapeError(ro.config + ": " + what + " data: " + e.what());
    }
  };
  auto train_ptr = make_set("train", "training");
  LayoutDataset& train_set = *train_ptr;
  std::unique_ptr<LayoutDataset> valid_set;
  if (!prepared.parts["valid"][kFeatures].empty()) valid_set = make_set("valid", "validation");
  // Check the data against the network before training (a clear error, not a torch one).
  {
    torch::NoGradGuard g;
    auto b = train_set.get(torch::arange(std::min<int64_t>(2, train_set.size()), torch::kLong));
    try {
      model->predict(b.input);
    } catch (const Error& e) {
      throw ShapeError(ro.config + ": data items of " + std::to_string(train_set.input_dim()) +
                       " values do not fit the model (" + e.what() + ")");
    }
  }
  model->set_target_variance(train_set.target_variance());

  std::shared_ptr<DataParallel> dp;
  if (ro.dist.distributed()) {
    const auto fp = run_fingerprint(
        cfg, ro.dist.world_size,
        {nx.fitted() ? nx.mean() : torch::Tensor(), nx.fitted() ? nx.std() : torch::Tensor(),
         ny.fitted() ? ny.mean() : torch::Tensor(), ny.fitted() ? ny.std() : torch::Tensor(),
         train_set.target_variance()},
        std::to_string(train_set.size()) + " " + std::to_string(valid_set ? valid_set->size() : 0));
    dp = std::make_shared<DataParallel>(
        std::make_shared<dist::ProcessGroup>(ro.dist, fp, "configuration and data"));
  }
  if (rank0) {
    core::write_file_atomic(ro.out + "/config.yaml", [&](std::ostream& o) { o << resolved << "\n"; });
    if (nx.fitted()) nx.save(ro.out + "/feature_normalizer.json");
    if (ny.fitted()) ny.save(ro.out + "/motion_normalizer.json");
  }
  Trainer trainer(model, topt, ro.out);
  if (dp) trainer.set_data_parallel(dp);
  trainer.set_config_text(resolved);
  if (ro.step_hook) trainer.set_step_hook(ro.step_hook);
  if (nx.fitted()) {
    trainer.set_extra("feature_mean", nx.mean());
    trainer.set_extra("feature_std", nx.std());
  }
  if (ny.fitted()) {
    trainer.set_extra("motion_mean", ny.mean());
    trainer.set_extra("motion_std", ny.std());
  }
  if (dp) {
    // Rank 0's checkpoint (or none) on every rank.
    std::string bytes = has_ckpt ? core::read_file(ckpt) : std::string();
    dp->group().broadcast_bytes(bytes);
    if (!bytes.empty() && !rank0) {
      const std::string mine = ro.out + "/.checkpoint.rank" + std::to_string(ro.dist.rank) + ".pt";
      core::write_file_atomic(mine, [&](std::ostream& o) { o << bytes; });
      struct Remove {
        std::string f;
        ~Remove() { fs::remove(f); }
      } remove{mine};
      trainer.resume(mine);
      spdlog::info("train: resumed from rank 0's {}", ckpt);
    }
  }
  if (has_ckpt) {
    trainer.resume(ckpt);
    spdlog::info("train: resumed from {}", ckpt);
  }
  spdlog::info("train: {}; {} ({} parameters), {} training {}{}; {}", summary,
               model->kind(), nn::parameter_count(*model), train_set.size(),
               train_set.sequences() ? "sequences" : "items",
               valid_set ? ", " + std::to_string(valid_set->size()) + " validation " +
                               (valid_set->sequences() ? "sequences" : "items")
                         : "",
               topt.to_string());

  RunSummary out;
  const auto fit_start = std::chrono::steady_clock::now();
  {
    InterruptGuard guard;
    out.fit = trainer.fit(train_set, valid_set.get());
  }
  const double fit_seconds =
      std::chrono::duration<double>(std::chrono::steady_clock::now() - fit_start).count();
  const bool sigint = interrupt_requested();
  clear_interrupt();
  nlohmann::json j;
  j["model"] = model->kind();
  j["data"] = summary;
  j["parameters"] = nn::parameter_count(*model);
  j["train_items"] = train_set.size();
  if (valid_set) j["valid_items"] = valid_set->size();
  j["steps"] = out.fit.steps;
  j["world_size"] = ro.dist.world_size;
  j["rank_steps"] = dp ? dp->gather(out.fit.steps) : std::vector<int64_t>{out.fit.steps};
  // Wall time of the training loop (this run's steps, validation and checkpoints) and, with
  // several ranks, rank 0's time in the gradient all-reduce (bench/dist_bench.sh).
  j["fit_seconds"] = fit_seconds;
  if (dp) {
    j["allreduce_seconds"] = dp->reduce_seconds();
    j["allreduce_bytes"] = dp->reduce_bytes();
  }
  j["interrupted"] = out.fit.interrupted || sigint;
  j["early_stopped"] = out.fit.early_stopped;
  if (valid_set) {
    j["best_valid_loss"] = out.fit.best_valid;
    j["best_epoch"] = out.fit.best_epoch;
  }
  if (!out.fit.last.stage.empty()) j["last_epoch"] = nlohmann::json::parse(out.fit.last.to_json());
  out.metrics = j;
  if (!j["interrupted"].get<bool>() && rank0)
    core::write_file_atomic(ro.out + "/final_metrics.json",
                            [&](std::ostream& o) { o << j.dump(2) << "\n"; });
  return out;
}

}  // namespace motion::train
