// Chapter 5 recipe (thesis ch. 5, Lu et al., ICASSP 2021 "Double-DCCCAE"): upper-body
// gesture from the speech waveform on a Trinity-style corpus (or the embedded synthetic one).
//   stacking   table 5.2, raw rows: local CCA of stacked waveform / MFCC frames with body motion
//   dcccae     single CCCAEs over 1 and 7 stacked waveform frames (table 5.2 DCCCAE rows)
//   ddcccae    the double DCCCAE, without and with the cross-embedding CCA term (table 5.2)
//   regression M_MFCC, M_DCCCAE, M_D-DCCCAE "7to7" (and the cross-embedding variant)
//   evaluation the body post-filter; MSE, local CCA, kinematics per system (table 5.3)
//   report     results.json / results.md / figures
//   synthesis  held-out audio to BVH in the corpus skeleton (rotation-vector systems)
#include <CLI/CLI.hpp>
#include <torch/torch.h>

#include <filesystem>
#include <iostream>
#include <map>
#include <set>

#include "libmotion/audio/io.h"
#include "libmotion/core/atomic_file.h"
#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/exit_status.h"
#include "libmotion/core/hash.h"
#include "libmotion/core/logging.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/core/threads.h"
#include "libmotion/data/corpus.h"
#include "libmotion/data/splits.h"
#include "libmotion/data/windows.h"
#include "libmotion/eval/cca.h"
#include "libmotion/eval/evaluate.h"
#include "libmotion/eval/report.h"
#include "libmotion/export/from_run.h"
#include "libmotion/motion/bvh.h"
#include "libmotion/nn/dcccae.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/postfilter.h"
#include "recipes/common/cli.h"
#include "recipes/common/corpus.h"
#include "recipes/common/experiment.h"
#include "recipes/common/stages.h"
#include "recipes/common/subjects.h"

namespace fs = std::filesystem;
using motion::core::ConfigNode;
using nlohmann::json;
namespace mr = motion::recipes;

namespace {

const std::vector<std::string> kKinds = {"wave", "mfcc"};
const std::vector<std::string> kParts = {"train", "valid"};

std::string default_config() {
  return mr::data_root() + "/recipes/ch5_body_ddcccae/ch5.yaml";
}

// The model named by `section.model` (mr::model_node) with the section's `set` entries and then
// `fixed` (sizes that follow from the data) applied on top.
ConfigNode model_node(const ConfigNode& section,
                      const std::vector<std::pair<std::string, std::string>>& fixed = {}) {
  auto m = mr::model_node(section);
  const auto set = section.child("set");
  if (set.defined()) {
    if (!set.is_map()) section.fail("set", "expected a map of model keys");
    for (const auto& k : set.keys()) m.apply_override(k + "=" + set.child(k).dump());
  }
  for (const auto& [k, v] : fixed) m.apply_override(k + "=" + v);
  return m;
}

// The corpus split and standardised, one representation of the motion.
struct BodyData {
  std::string representation;
  // part -> feature kind -> sequences (features and motion standardised with training stats)
  std::map<std::string, std::map<std::string, std::vector<mr::Sequence>>> parts;
  std::map<std::string, motion::core::Normalizer> feature_norm;
  motion::core::Normalizer motion_norm;
  std::vector<std::string> channels;  // modelled motion columns
  // Every motion column of the corpus, and which of them are modelled: columns constant over
  // the training frames (e.g. a joint the actor never rotates) are left out of the networks
  // (their normalised MSE would divide by a zero variance) and keep their training value.
  std::vector<std::string> all_channels;
  torch::Tensor kept;       // [D] int64 indices into all_channels
  torch::Tensor all_mean;   // [D_all] float64 training means
  std::map<std::string, std::vector<torch::Tensor>> full_motion;  // part -> [T, D_all] motion units
  // Standardised predictions of the modelled columns -> every column in motion units.
  torch::Tensor to_full(const torch::Tensor& z) const {
    auto full = all_mean.unsqueeze(0).repeat({z.size(0), 1});
    full.index_copy_(1, kept, motion_norm.invert(z, torch::kFloat32).to(torch::kFloat64));
    return full.to(torch::kFloat32);
  }
  std::vector<std::string> held_out_audio;  // audio of the test takes and of audio-only takes
  std::string skeleton_bvh;                 // BVH of the first training take
  int64_t dims(const std::string& kind) const { return parts.at("train").at(kind).front().x.size(1); }
  int64_t motion_dims() const { return static_cast<int64_t>(channels.size()); }
  int64_t joints() const { return static_cast<int64_t>(all_channels.size()) / 3; }
};

BodyData load_body(const mr::CorpusSpec& spec, const std::string& root,
                   motion::data::LoadConfig lc, const ConfigNode& split_node,
                   const std::string& representation, const std::string& cache) {
  BodyData d;
  d.representation = representation;
  lc.body_representation = representation;
  lc.cache_dir = cache;
  motion::data::ScanOptions so;
  so.skip_incomplete = true;  // GENEA's test takes have audio only: synthesised, not scored
  std::map<std::string, motion::data::Corpus> by_kind;
  for (const auto& kind : kKinds) {
    lc.features.kind = motion::audio::parse_feature_kind(kind);
    by_kind[kind] = motion::data::load_corpus(motion::data::Layout::kTrinity, root, lc, so);
    spdlog::info("{} features ({}): {} takes (cache: {} hits, {} computed)", kind, representation,
                 by_kind[kind].recordings.size(), by_kind[kind].cache_hits,
                 by_kind[kind].cache_misses);
  }
  const auto& ref = by_kind["wave"];
  if (ref.recordings.empty()) throw motion::IoError(root, "no take with both audio and motion");
  auto split = motion::data::make_split(ref.keys(), motion::data::SplitConfig::from_config(split_node));
  for (const auto& p : kParts) {
    for (const auto& seg : split.part(motion::data::split_part_from_string(p))) {
      for (const auto& kind : kKinds) {
        const auto& r = by_kind[kind].recordings.at(seg.recording);
        const auto& b = ref.recordings.at(seg.recording);
        if (r.id != b.id || r.frames() != b.frames())
          throw motion::ShapeError("take " + b.id + ": feature kinds disagree on frames");
        mr::Sequence q;
        q.subject = r.subject;
        q.id = r.id + (p == "valid" ? "_valid" : "_train") + std::to_string(seg.begin);
        q.x = r.features.slice(0, seg.begin, seg.end);
        q.y = r.motion.slice(0, seg.begin, seg.end);
        q.speaking = r.speaking.slice(0, seg.begin, seg.end);
        q.valid = r.valid.slice(0, seg.begin, seg.end);
        d.parts[p][kind].push_back(q);
      }
    }
  }
  if (d.parts["train"]["wave"].empty() || d.parts["valid"]["wave"].empty())
    throw motion::ConfigError(split_node.file(), split_node.line(), split_node.path(),
                              "the split leaves no training or no validation frames");
  d.all_channels = ref.recordings.front().motion_channels;
  const size_t first_train = split.train.front().recording;
  d.skeleton_bvh = ref.scan.recordings.at(first_train).motion;
  for (const auto& seg : split.test) d.held_out_audio.push_back(ref.scan.recordings.at(seg.recording).audio);
  // Audio-only takes (the scan skipped them for their missing motion file).
  const auto scan = motion::data::scan_corpus(motion::data::Layout::kTrinity, root, so);
  for (const auto& [file, reason] : scan.skipped) {
    const auto audio = fs::path(root) / "Audio" / (fs::path(file).stem().string() + ".wav");
    if (fs::exists(audio)) d.held_out_audio.push_back(audio.string());
  }
  for (const auto& kind : kKinds) {
    std::vector<torch::Tensor> xs;
    for (const auto& q : d.parts["train"][kind]) xs.push_back(q.x);
    d.feature_norm[kind] = motion::core::Normalizer::fit(xs);
  }
  {
    std::vector<torch::Tensor> rows;
    for (const auto& q : d.parts["train"]["wave"]) rows.push_back(q.y.index({q.valid}).to(torch::kFloat64));
    const auto all = torch::cat(rows, 0);
    d.all_mean = all.mean(0);
    const auto std = all.std(0, /*unbiased=*/false);
    std::vector<int64_t> keep;
    // The normalisers' floor: a column below it is constant. The motion normaliser below is
    // fitted on the same frames of the kept columns, so its floor never applies.
    for (int64_t k = 0; k < std.size(0); ++k)
      if (std[k].item<double>() >= motion::core::Normalizer::kMinStd) keep.push_back(k);
      else spdlog::info("motion column {} is constant in the training frames: not modelled", d.all_channels[k]);
    if (keep.empty()) throw motion::ShapeError(root + ": the training motion is constant");
    d.kept = torch::tensor(keep, torch::kLong);
    for (auto k : keep) d.channels.push_back(d.all_channels[k]);
    for (auto& [part, kinds] : d.parts)
      for (auto& [kind, seqs] : kinds)
        for (auto& q : seqs) {
          if (kind == "wave") d.full_motion[part].push_back(q.y);
          q.y = q.y.index_select(1, d.kept);
        }
  }
  std::vector<torch::Tensor> ys, vs;
  for (const auto& q : d.parts["train"]["wave"]) {
    ys.push_back(q.y);
    vs.push_back(q.valid);
  }
  d.motion_norm = motion::core::Normalizer::fit(ys, vs);
  for (auto& [part, kinds] : d.parts)
    for (auto& [kind, seqs] : kinds)
      for (auto& q : seqs) {
        q.x = d.feature_norm[kind].apply(q.x, torch::kFloat32);
        q.y = d.motion_norm.apply(q.y, torch::kFloat32);
      }
  return d;
}

// x [T, D] -> [T, (2c+1)·D]: frames t−c .. t+c, frame-major, clamped at the ends (the stacking
// of the networks' input layouts).
torch::Tensor stack_frames(const torch::Tensor& x, int64_t c) {
  if (c == 0) return x;
  const auto anchors = torch::arange(x.size(0), torch::kLong);
  return motion::data::gather_windows(x, anchors, motion::data::WindowSpec::context(c))
      .reshape({x.size(0), -1});
}

struct CcaOptions {
  int64_t window = 60, hop = 30, fit_frames = 20000;
  double reg = 1e-3;
};

// Linear CCA of features against motion fitted on the training frames (at most fit_frames,
// evenly spaced), then local CCA (eq. 3.7) of each training and validation sequence with that
// projection, averaged per part.
json fitted_local_cca(const std::vector<torch::Tensor>& train_x, const std::vector<torch::Tensor>& train_y,
                      const std::map<std::string, std::vector<std::pair<torch::Tensor, torch::Tensor>>>& parts,
                      const CcaOptions& o) {
  auto x = torch::cat(train_x, 0).to(torch::kFloat64), y = torch::cat(train_y, 0).to(torch::kFloat64);
  if (x.size(0) > o.fit_frames) {
    auto idx = torch::linspace(0, x.size(0) - 1, o.fit_frames, torch::kFloat64).round().to(torch::kLong);
    x = x.index_select(0, idx);
    y = y.index_select(0, idx);
  }
  if (x.size(0) <= std::max(x.size(1), y.size(1)))
    return json{{"note", "fewer training frames (" + std::to_string(x.size(0)) + ") than dims (" +
                             std::to_string(x.size(1)) + ")"}};
  motion::eval::LinearCca cca;
  cca.fit(x, y, 0, o.reg);
  motion::eval::LocalCcaOptions lo;
  lo.window = o.window;
  lo.hop = o.hop;
  json j;
  for (const auto& [part, pairs] : parts) {
    std::vector<double> v;
    for (const auto& [px, py] : pairs)
      if (px.size(0) >= o.window)
        v.push_back(motion::eval::local_cca(cca, px.to(torch::kFloat64), py.to(torch::kFloat64), lo).score);
    j[part] = mr::mean_of(v);
  }
  return j;
}

// Local CCA of per-sequence features (already computed) with the motion of the same sequences.
json fitted_feature_cca(const std::map<std::string, std::vector<torch::Tensor>>& feats, const BodyData& d,
                 const CcaOptions& o) {
  std::vector<torch::Tensor> tx, ty;
  std::map<std::string, std::vector<std::pair<torch::Tensor, torch::Tensor>>> parts;
  for (const auto& p : kParts) {
    const auto& seqs = d.parts.at(p).at("wave");
    for (size_t i = 0; i < seqs.size(); ++i) {
      parts[p].push_back({feats.at(p)[i], seqs[i].y});
      if (p == "train") {
        tx.push_back(feats.at(p)[i]);
        ty.push_back(seqs[i].y);
      }
    }
  }
  return fitted_local_cca(tx, ty, parts, o);
}

// Everything that depends on one configuration section, hashed into the model folder names so
// that a changed configuration never reuses stale weights.
std::string short_hash(const std::string& s) { return motion::core::hash_bytes(s).substr(0, 10); }

struct Context {
  std::string out;
  ConfigNode cfg, dc, dd, rg, fs_, pf;
  std::string data_key;
};

std::string model_dir(const Context& c, const BodyData& d, const std::string& name,
                      const std::string& section_dump) {
  return c.out + "/models/" + d.representation + "/" + name + "-" +
         short_hash(c.data_key + "\n" + section_dump);
}

// Single CCCAE over 2c+1 stacked waveform frames (DCCCAE, table 5.2), CCA towards motion at t.
std::shared_ptr<motion::nn::NetworkImpl> train_dcccae(const Context& c, BodyData& d, int64_t width) {
  const int64_t ctx = (width - 1) / 2;
  // input_dim is the size of the whole stack (models/cccae.yaml).
  auto m = model_node(c.dc, {{"input_dim", std::to_string(d.dims("wave") * width)},
                             {"context", std::to_string(ctx)},
                             {"target_context", "0"},
                             {"alpha", "1.0"}});
  const std::string name = "dcccae" + std::to_string(width);
  return mr::train_network(m, c.dc.child("train"), d.parts["train"]["wave"], d.parts["valid"]["wave"],
                           model_dir(c, d, name, c.dc.dump()), d.representation + "/" + name);
}

ConfigNode ddcccae_model(const Context& c, const BodyData& d, double beta) {
  return model_node(c.dd, {{"wave_frame_dim", std::to_string(d.dims("wave"))},
                           {"motion_dim", std::to_string(d.motion_dims())},
                           {"beta_embedding", std::to_string(beta)}});
}

std::string ddcccae_dir(const Context& c, const BodyData& d, double beta, const std::string& name) {
  return model_dir(c, d, name, c.dd.dump() + std::to_string(beta));
}

std::shared_ptr<motion::nn::NetworkImpl> train_ddcccae(const Context& c, BodyData& d, double beta,
                                                       const std::string& name) {
  return mr::train_network(ddcccae_model(c, d, beta), c.dd.child("train"), d.parts["train"]["wave"],
                           d.parts["valid"]["wave"], ddcccae_dir(c, d, beta, name),
                           d.representation + "/" + name);
}

// Embeddings of every sequence of both parts by an encoder network (run over wave features).
std::map<std::string, std::vector<torch::Tensor>> embed_all(motion::nn::NetworkImpl& net, const BodyData& d) {
  std::map<std::string, std::vector<torch::Tensor>> out;
  for (const auto& p : kParts)
    for (const auto& q : d.parts.at(p).at("wave")) out[p].push_back(mr::run_frames(net, q.x));
  return out;
}

// Sequences whose features are the given (standardised) embeddings.
std::map<std::string, std::vector<mr::Sequence>> with_features(
    const BodyData& d, const std::map<std::string, std::vector<torch::Tensor>>& emb,
    motion::core::Normalizer& norm) {
  std::vector<torch::Tensor> xs = emb.at("train");
  norm = motion::core::Normalizer::fit(xs);
  std::map<std::string, std::vector<mr::Sequence>> out;
  for (const auto& p : kParts) {
    const auto& seqs = d.parts.at(p).at("wave");
    for (size_t i = 0; i < seqs.size(); ++i) {
      mr::Sequence q = seqs[i];
      q.x = norm.apply(emb.at(p)[i], torch::kFloat32);
      out[p].push_back(q);
    }
  }
  return out;
}

// The D-DCCCAE system: double DCCCAE encoder, embedding normaliser, frame-to-sequence
// regressor (decoder seeded from the double DCCCAE's motion decoder).
struct DdSystem {
  std::shared_ptr<motion::nn::NetworkImpl> encoder, regressor;
  motion::core::Normalizer embedding_norm;
  int64_t frames = 0, before = 0;
  // Where the networks live and their architectures (for the export manifest).
  std::string encoder_dir, regressor_dir;
  ConfigNode encoder_model, regressor_model;
};

DdSystem train_dd_system(const Context& c, BodyData& d, double beta, const std::string& name) {
  DdSystem s;
  s.encoder = train_ddcccae(c, d, beta, name);
  s.encoder_dir = ddcccae_dir(c, d, beta, name);
  s.encoder_model = ddcccae_model(c, d, beta);
  auto& dd = dynamic_cast<motion::nn::DoubleDcccaeImpl&>(*s.encoder);
  const auto& o = dd.options();
  auto seqs = with_features(d, embed_all(*s.encoder, d), s.embedding_norm);
  auto m = model_node(c.fs_, {{"wave_embedding", std::to_string(o.wave_embedding())},
                              {"motion_embedding", std::to_string(o.motion_embedding())},
                              {"decoder_hidden", mr::list_text(o.motion_hidden())},
                              {"motion_dim", std::to_string(o.motion_dim())},
                              {"motion_frames", std::to_string(o.motion_frames())}});
  const std::string rname = "M_" + name;
  s.regressor_dir = model_dir(c, d, rname, c.dd.dump() + std::to_string(beta) + c.fs_.dump());
  s.regressor_model = m;
  s.regressor = mr::train_network(
      m, c.fs_.child("train"), seqs["train"], seqs["valid"], s.regressor_dir, d.representation + "/" + rname,
      [&](motion::nn::NetworkImpl& net) {
        dynamic_cast<motion::nn::FrameToSequenceImpl&>(net).load_decoder(dd);
      });
  s.frames = o.motion_frames();
  s.before = s.regressor->layout().target_before;
  return s;
}

// Standardised wave features [T, W] -> standardised motion [T, D] through a D-DCCCAE system.
torch::Tensor dd_predict(DdSystem& s, const torch::Tensor& wave, int64_t dim) {
  auto emb = s.embedding_norm.apply(mr::run_frames(*s.encoder, wave), torch::kFloat32);
  return motion::nn::overlap_blocks(mr::run_frames(*s.regressor, emb), s.frames, dim, s.before);
}

ConfigNode postfilter_model(const Context& c, const BodyData& d) {
  return model_node(c.pf, {{"dim", std::to_string(d.motion_dims())}});
}
std::string postfilter_dir(const Context& c, const BodyData& d) { return model_dir(c, d, "postfilter", c.pf.dump()); }

std::shared_ptr<motion::nn::NetworkImpl> train_postfilter(const Context& c, BodyData& d) {
  return mr::train_network(postfilter_model(c, d), c.pf.child("train"), d.parts["train"]["wave"],
                           d.parts["valid"]["wave"], postfilter_dir(c, d), d.representation + "/postfilter");
}

// The run directory `motion export --run` turns into one model file (docs/export.md, system
// body_ddcccae): export.yaml naming the networks' folders and architectures, and the
// normalisers — waveform frames at `sample_rate` Hz, `fps` motion frames per second, the
// modelled columns and the training value of the others. Returns the folder.
std::string write_export_dir(const Context& c, const BodyData& d, const DdSystem& s, const std::string& system,
                             double sample_rate, double fps, const std::string& dir) {
  if (!(sample_rate > 0))
    throw motion::ConfigError(c.cfg.file(), c.cfg.line(), "data.features.wave.sample_rate",
                              "an exported system needs a fixed waveform rate (> 0)");
  fs::create_directories(dir);
  auto rel = [&](const std::string& p) { return fs::relative(p, dir).generic_string(); };
  motion::exporting::BodyRunManifest m;
  m.encoder_dir = rel(s.encoder_dir);
  m.regressor_dir = rel(s.regressor_dir);
  m.postfilter_dir = rel(postfilter_dir(c, d));
  m.encoder_model = s.encoder_model;
  m.regressor_model = s.regressor_model;
  m.postfilter_model = postfilter_model(c, d);
  m.sample_rate = sample_rate;
  m.fps = fps;
  m.channels = d.all_channels;
  m.modelled = d.channels;
  m.representation = d.representation;
  m.info = {{"recipe", "ch5_body_ddcccae"}, {"system", system + " + post-filter"},
            {"joints", d.joints()}, {"modelled_columns", d.motion_dims()}};
  motion::exporting::write_body_run_manifest(dir, m, d.feature_norm.at("wave"), s.embedding_norm, d.motion_norm,
                                             d.all_mean);
  return dir;
}

// Metrics of a system over sequences (means over sequences).
json aggregate(const std::vector<motion::eval::Evaluation>& evals, const std::vector<double>& mse) {
  std::vector<double> nmse, cca, speed, acc, jerk, h_speed, h_acc, h_jerk, mae;
  std::vector<double> r_speed, r_acc, r_jerk;
  for (const auto& e : evals) {
    nmse.push_back(e.nmse.nmse);
    if (e.local_cca) cca.push_back(e.local_cca->score);
    speed.push_back(e.kinematics.pred.velocity.mean);
    acc.push_back(e.kinematics.pred.acceleration.mean);
    jerk.push_back(e.kinematics.pred.jerk.mean);
    r_speed.push_back(e.kinematics.ref.velocity.mean);
    r_acc.push_back(e.kinematics.ref.acceleration.mean);
    r_jerk.push_back(e.kinematics.ref.jerk.mean);
    h_speed.push_back(e.kinematics.hellinger_speed);
    h_acc.push_back(e.kinematics.hellinger_acceleration);
    h_jerk.push_back(e.kinematics.hellinger_jerk);
    if (e.position_error) mae.push_back(e.position_error->mae);
  }
  return {{"mse", mr::mean_of(mse)},          {"nmse", mr::mean_of(nmse)},
          {"local_cca", mr::mean_of(cca)},    {"sequences", evals.size()},
          {"speed", mr::mean_of(speed)},      {"acceleration", mr::mean_of(acc)},
          {"jerk", mr::mean_of(jerk)},        {"speed_ref", mr::mean_of(r_speed)},
          {"acceleration_ref", mr::mean_of(r_acc)}, {"jerk_ref", mr::mean_of(r_jerk)},
          {"hellinger_speed", mr::mean_of(h_speed)}, {"hellinger_acceleration", mr::mean_of(h_acc)},
          {"hellinger_jerk", mr::mean_of(h_jerk)}, {"mae", mr::mean_of(mae)}};
}

std::optional<double> opt(const json& j) {
  if (j.is_number() && !std::isnan(j.get<double>())) return j.get<double>();
  return std::nullopt;
}

}  // namespace

int main(int argc, char** argv) {
  CLI::App app{"Chapter 5: upper-body gesture from the speech waveform (double DCCCAE)"};
  mr::RecipeCommandLine cl;
  cl.config_path = default_config();
  cl.out = "runs/ch5";
  std::string root;
  cl.add_to(app, "ch5.yaml",
            "Run only these stages (corpus, stacking, dcccae, ddcccae, regression, "
            "evaluation, report, synthesis); the others must be done already");
  app.add_option("--root", root, "Trinity corpus root (overrides corpus.root; empty: synthetic)");
  if (auto status = cl.parse(app, argc, argv)) return *status;
  const std::string& out = cl.out;
  const std::vector<std::string>& stages = cl.stages;
  const bool force = cl.force;
  try {
    auto cfg = cl.load_config();
    if (!root.empty()) cfg.apply_override("corpus.root=" + root);
    cfg.check_keys({"corpus", "split", "data", "analysis", "dcccae", "ddcccae", "regressor",
                    "frame_to_sequence", "postfilter", "synthesis", "eval", "threads"});
    auto threads = motion::core::ThreadConfig::from_config(cfg.child("threads"));
    threads.apply();
    Context c;
    c.out = out;
    c.cfg = cfg;
    c.dc = cfg.child("dcccae");
    c.dc.check_keys({"model", "set", "widths", "train"});
    c.dd = cfg.child("ddcccae");
    c.dd.check_keys({"model", "set", "beta_variant", "train"});
    c.rg = cfg.child("regressor");
    c.rg.check_keys({"model", "set", "mfcc_context", "train"});
    c.fs_ = cfg.child("frame_to_sequence");
    c.fs_.check_keys({"model", "set", "train"});
    c.pf = cfg.child("postfilter");
    c.pf.check_keys({"model", "set", "train"});
    auto an = cfg.child("analysis");
    an.check_keys({"widths", "fit_frames", "reg"});
    auto ev = cfg.child("eval");
    ev.check_keys({"cca_window", "cca_hop"});
    auto sy = cfg.child("synthesis");
    sy.check_keys({"representation", "audio"});
    CcaOptions co;
    co.window = ev.required<int64_t>("cca_window");
    co.hop = ev.required<int64_t>("cca_hop");
    co.fit_frames = an.required<int64_t>("fit_frames");
    co.reg = an.required<double>("reg");
    const auto stack_widths = an.required<std::vector<int64_t>>("widths");
    for (auto w : stack_widths)
      if (w < 1 || w % 2 == 0) an.fail("widths", "stacking widths must be odd and >= 1");
    const auto dc_widths = c.dc.required<std::vector<int64_t>>("widths");
    for (auto w : dc_widths)
      if (w < 1 || w % 2 == 0) c.dc.fail("widths", "stacking widths must be odd and >= 1");
    const double beta_variant = c.dd.required<double>("beta_variant");
    if (!(beta_variant > 0)) c.dd.fail("beta_variant", "must be > 0 (the variant's cross-embedding CCA weight)");
    const int64_t mfcc_context = c.rg.required<int64_t>("mfcc_context");
    const std::string synth_rep = sy.required<std::string>("representation");
    if (synth_rep != "rotvec")
      sy.fail("representation", "BVH output needs joint rotations: expected rotvec");
    std::vector<std::string> extra_audio;
    sy.get("audio", extra_audio);
    for (const auto& a : extra_audio)
      if (!fs::exists(a)) sy.fail("audio", "audio file '" + a + "' does not exist");
    auto lc = motion::data::LoadConfig::from_config(cfg.child("data"));
    lc.validate();
    const double fps = lc.fps_for(motion::data::Layout::kTrinity);
    const auto spec = mr::CorpusSpec::from_config(cfg.child("corpus"));
    if (spec.layout != "trinity")
      cfg.child("corpus").fail("layout", "the chapter-5 recipe needs a Trinity-style corpus (layout: trinity)");
    motion::data::SplitConfig::from_config(cfg.child("split"));  // errors before any work

    fs::create_directories(out);
    motion::core::write_file_atomic(out + "/config.yaml",
                                    [&](std::ostream& o) { o << cfg.dump() << "\n"; });
    mr::StageRunner runner(out, std::set<std::string>(stages.begin(), stages.end()), force);

    json corpus = runner.run("corpus", mr::stage_key({"corpus", spec.key()}), [&] {
      return json{{"root", mr::prepare_corpus(spec, out)}};
    });
    const std::string corpus_root = corpus["root"];
    c.data_key = mr::stage_key({spec.key(), cfg.child("split").dump(), cfg.child("data").dump()});
    const std::string rep = lc.body_representation;
    BodyData data = load_body(spec, corpus_root, lc, cfg.child("split"), rep, out + "/cache");
    spdlog::info("{} training and {} validation segments; motion {} ({} dims) at {} fps",
                 data.parts["train"]["wave"].size(), data.parts["valid"]["wave"].size(), rep,
                 data.motion_dims(), fps);

    // Stage stacking: local CCA of 1/3/5/7 stacked waveform or MFCC frames with body motion
    // (linear CCA fitted on training frames; table 5.2's raw rows).
    json stacking = runner.run("stacking", mr::stage_key({"stacking", c.data_key, an.dump(), ev.dump()}), [&] {
      json j;
      for (const auto& kind : kKinds)
        for (auto w : stack_widths) {
          std::map<std::string, std::vector<torch::Tensor>> feats;
          for (const auto& p : kParts)
            for (const auto& q : data.parts[p][kind]) feats[p].push_back(stack_frames(q.x, (w - 1) / 2));
          j[kind][std::to_string(w)] = fitted_feature_cca(feats, data, co);
          spdlog::info("stacking {} x{}: valid local CCA {}", kind, w,
                       j[kind][std::to_string(w)].value("valid", std::nan("")));
        }
      return j;
    });

    // Stage dcccae: single CCCAEs over stacked waveform frames (table 5.2 DCCCAE rows).
    json dcccae = runner.run("dcccae", mr::stage_key({"dcccae", c.data_key, c.dc.dump(), an.dump(), ev.dump()}), [&] {
      json j;
      for (auto w : dc_widths) {
        auto net = train_dcccae(c, data, w);
        j[std::to_string(w)] = fitted_feature_cca(embed_all(*net, data), data, co);
      }
      return j;
    });

    // Stage ddcccae: the double DCCCAE (beta = 0, the thesis's) and the cross-embedding variant.
    const std::vector<std::pair<std::string, double>> dd_variants = {{"D-DCCCAE", 0.0},
                                                                       {"D-DCCCAE+emb", beta_variant}};
    json ddcccae = runner.run("ddcccae", mr::stage_key({"ddcccae", c.data_key, c.dd.dump(), an.dump(), ev.dump()}), [&] {
      json j;
      for (const auto& [name, beta] : dd_variants) {
        auto net = train_ddcccae(c, data, beta, name);
        j[name] = fitted_feature_cca(embed_all(*net, data), data, co);
        j[name]["width"] = 2 * dynamic_cast<motion::nn::DoubleDcccaeImpl&>(*net).options().wave_context() + 1;
      }
      return j;
    });

    // Stage regression: the systems of table 5.3; predictions (standardised motion) of every
    // training and validation segment.
    const std::vector<std::string> systems = {"M_MFCC", "M_DCCCAE", "M_D-DCCCAE", "M_D-DCCCAE+emb"};
    const int64_t dc_width = dc_widths.back();
    const std::string reg_key = mr::stage_key({"regression", c.data_key, c.dc.dump(), c.dd.dump(),
                                               c.rg.dump(), c.fs_.dump()});
    auto prediction_path = [&](const std::string& sys, const std::string& part, const mr::Sequence& q) {
      return runner.path("predictions/" + sys + "/" + part + "/" + q.id + ".npy");
    };
    runner.run("regression", reg_key, [&] {
      json j;
      // The standardised reference motion of table 5.3's MSE, beside the predictions (the tests
      // recompute the table from these files).
      for (const auto& p : kParts)
        for (const auto& q : data.parts[p]["wave"]) motion::core::write_npy(prediction_path("reference", p, q), q.y);
      // M_MFCC and M_DCCCAE: the FNN regressor of one motion frame from a context of features.
      auto fnn = [&](const std::string& sys, std::map<std::string, std::vector<mr::Sequence>> seqs, int64_t ctx) {
        auto m = model_node(c.rg, {{"feature_dim", std::to_string(seqs["train"].front().x.size(1))},
                                   {"context", std::to_string(ctx)},
                                   {"output_dim", std::to_string(data.motion_dims())}});
        auto net = mr::train_network(m, c.rg.child("train"), seqs["train"], seqs["valid"],
                                     model_dir(c, data, sys, c.rg.dump() + c.dc.dump()), rep + "/" + sys);
        for (const auto& p : kParts)
          for (const auto& q : seqs[p])
            motion::core::write_npy(prediction_path(sys, p, q), mr::run_frames(*net, q.x));
        j[sys] = {{"input_dim", seqs["train"].front().x.size(1)}, {"context", ctx}};
      };
      {
        std::map<std::string, std::vector<mr::Sequence>> mfcc;
        for (const auto& p : kParts) mfcc[p] = data.parts[p]["mfcc"];
        fnn("M_MFCC", mfcc, mfcc_context);
      }
      {
        auto net = train_dcccae(c, data, dc_width);
        motion::core::Normalizer norm;
        fnn("M_DCCCAE", with_features(data, embed_all(*net, data), norm), 0);
        j["M_DCCCAE"]["dcccae_width"] = dc_width;
      }
      for (const auto& [name, beta] : dd_variants) {
        auto s = train_dd_system(c, data, beta, name);
        for (const auto& p : kParts)
          for (const auto& q : data.parts[p]["wave"])
            motion::core::write_npy(prediction_path("M_" + name, p, q), dd_predict(s, q.x, data.motion_dims()));
        j["M_" + name] = {{"block_frames", s.frames}, {"beta_embedding", beta}};
      }
      return j;
    });

    // Stage evaluation: the body post-filter (trained on clean motion), then MSE (standardised
    // motion), NMSE, local CCA and kinematics of every system with and without it (table 5.3).
    motion::eval::EvalOptions eo;
    eo.fps = fps;
    eo.local_cca.window = co.window;
    eo.local_cca.hop = co.hop;
    eo.joint_dims = 3;
    eo.positions = rep == "position";
    json results = runner.run("evaluation", mr::stage_key({"evaluation", reg_key, c.pf.dump(), ev.dump()}), [&] {
      auto pf_net = train_postfilter(c, data);
      motion::nn::AutoencoderFilter filter(std::dynamic_pointer_cast<motion::nn::PostFilterAeImpl>(pf_net));
      json j;
      for (const auto& sys : systems)
        for (const auto& p : kParts) {
          std::map<std::string, std::vector<motion::eval::Evaluation>> evals;
          std::map<std::string, std::vector<double>> mse;
          for (size_t i = 0; i < data.parts[p]["wave"].size(); ++i) {
            const auto& q = data.parts[p]["wave"][i];
            const auto pred = motion::core::read_npy(prediction_path(sys, p, q));
            torch::Tensor filtered;
            {
              torch::NoGradGuard ng;
              filtered = filter.apply(pred);
            }
            const auto& ref = data.full_motion[p][i];
            for (const auto& [fname, z] : std::vector<std::pair<std::string, torch::Tensor>>{{"none", pred}, {"postfilter", filtered}}) {
              mse[fname].push_back((z.to(torch::kFloat64) - q.y.to(torch::kFloat64)).pow(2).mean().item<double>());
              evals[fname].push_back(motion::eval::evaluate(ref, data.to_full(z), data.all_channels, {}, eo));
            }
          }
          for (const auto& [fname, v] : evals) j[sys][fname][p] = aggregate(v, mse[fname]);
        }
      return j;
    });

    // Stage report: tables 5.2 and 5.3 of the thesis, kinematics, figures.
    const std::string cfg_key = motion::core::hash_bytes(cfg.dump());
    runner.run("report", mr::stage_key({"report", cfg_key}), [&] {
      namespace ev_ = motion::eval;
      ev_::Report r("Chapter 5: upper-body gesture from the speech waveform (double DCCCAE)");
      r.add_text("Corpus: `" + corpus_root + "` (trinity), " + std::to_string(data.parts["train"]["wave"].size()) +
                 " training and " + std::to_string(data.parts["valid"]["wave"].size()) +
                 " validation segments; motion: " + std::to_string(data.joints()) + " upper-body joints as " +
                 rep + " (" + std::to_string(data.motion_dims()) + " modelled columns) at " + ev_::format_value(fps, 0) + " fps. Local CCA: linear CCA fitted on the training "
                 "frames, windows of " + std::to_string(co.window) + " frames, hop " + std::to_string(co.hop) + ".");
      for (const std::string part : {"valid", "train"}) {
        std::vector<ev_::StackedRow> rows;
        for (const auto& [label, kind] : std::vector<std::pair<std::string, std::string>>{{"Waveform", "wave"}, {"MFCC", "mfcc"}}) {
          ev_::StackedRow row{label, {}};
          for (auto w : stack_widths)
            if (auto v = opt(stacking[kind][std::to_string(w)][part])) row.by_width[w] = *v;
          rows.push_back(row);
        }
        ev_::StackedRow drow{"DCCCAE", {}};
        for (auto w : dc_widths)
          if (auto v = opt(dcccae[std::to_string(w)][part])) drow.by_width[w] = *v;
        rows.push_back(drow);
        for (const auto& [name, beta] : dd_variants) {
          ev_::StackedRow row{name, {}};
          if (auto v = opt(ddcccae[name][part])) row.by_width[ddcccae[name]["width"].get<int64_t>()] = *v;
          rows.push_back(row);
        }
        r.add_table("table_5_2_" + part, ev_::thesis_table_5_2(rows, stack_widths,
            "Table 5.2 (" + part + "): local CCA of stacked features with body motion, by stacking width"));
        if (part == "valid") {
          std::vector<std::pair<std::string, std::vector<double>>> series;
          std::vector<std::string> cats;
          for (auto w : stack_widths) cats.push_back("width " + std::to_string(w));
          for (const auto& row : rows) {
            std::vector<double> v;
            for (auto w : stack_widths) v.push_back(row.by_width.count(w) ? row.by_width.at(w) : std::nan(""));
            series.push_back({row.feature, v});
          }
          r.add_figure("fig_table_5_2", ev_::bar_figure("Local CCA of stacked features with body motion (valid)",
                                                        "local CCA", cats, series),
                       "Table 5.2 as bars (validation)");
        }
      }
      for (const std::string f : {"none", "postfilter"}) {
        std::vector<ev_::SystemRow> rows;
        for (const auto& sys : systems) {
          const auto& m = results[sys][f];
          const std::string label = sys.rfind("M_D-DCCCAE", 0) == 0 ? sys + " (7to7)" : sys;
          rows.push_back({label, {opt(m["train"]["mse"]), opt(m["valid"]["mse"]), std::nullopt},
                          {opt(m["train"]["local_cca"]), opt(m["valid"]["local_cca"]), std::nullopt}});
        }
        r.add_table(f == "none" ? "table_5_3" : "table_5_3_postfilter",
                    ev_::thesis_table_5_3(rows, f == "none" ? "Table 5.3: MSE (standardised motion) and local CCA of the regressors"
                                                           : "Table 5.3, after the body post-filter"));
      }
      {
        ev_::MarkdownTable kt;
        kt.caption = "Kinematics (validation, GENEA-style): mean speed, acceleration and jerk over joints "
                     "(units/s, /s², /s³), Hellinger distances of their histograms to the ground truth, NMSE" +
                     std::string(eo.positions ? ", mean absolute position error" : "");
        kt.header = {"System", "Filter", "Speed", "Accel.", "Jerk", "H speed", "H accel.", "H jerk", "NMSE", "MAE"};
        const auto& g = results[systems.front()]["none"]["valid"];
        kt.rows.push_back({"Ground truth", "–", ev_::format_value(opt(g["speed_ref"])), ev_::format_value(opt(g["acceleration_ref"])),
                           ev_::format_value(opt(g["jerk_ref"])), "0", "0", "0", "0", "0"});
        for (const auto& sys : systems)
          for (const std::string f : {"none", "postfilter"}) {
            const auto& m = results[sys][f]["valid"];
            kt.rows.push_back({sys, f, ev_::format_value(opt(m["speed"])), ev_::format_value(opt(m["acceleration"])),
                               ev_::format_value(opt(m["jerk"])), ev_::format_value(opt(m["hellinger_speed"])),
                               ev_::format_value(opt(m["hellinger_acceleration"])), ev_::format_value(opt(m["hellinger_jerk"])),
                               ev_::format_value(opt(m["nmse"])), ev_::format_value(opt(m["mae"]))});
          }
        r.add_table("kinematics", kt);
      }
      for (const std::string metric : {"mse", "local_cca"}) {
        std::vector<std::pair<std::string, std::vector<double>>> bars;
        for (const std::string f : {"none", "postfilter"}) {
          std::vector<double> v;
          for (const auto& sys : systems) v.push_back(results[sys][f]["valid"][metric].get<double>());
          bars.push_back({f == "none" ? "regressor" : "post-filtered", v});
        }
        r.add_figure("table_5_3_" + metric, ev_::bar_figure("Validation " + metric, metric, systems, bars),
                     "Table 5.3 as bars: validation " + metric + " of each system");
      }
      {
        const auto& q = data.parts["valid"]["wave"].front();
        const auto& ref = data.full_motion["valid"].front();
        auto pf_net = train_postfilter(c, data);
        motion::nn::AutoencoderFilter filter(std::dynamic_pointer_cast<motion::nn::PostFilterAeImpl>(pf_net));
        torch::Tensor pred;
        {
          torch::NoGradGuard ng;
          pred = data.to_full(filter.apply(motion::core::read_npy(prediction_path("M_D-DCCCAE", "valid", q))));
        }
        const auto e = ev_::evaluate(ref, pred, data.all_channels, {}, eo);
        r.add_text("Validation segment " + q.id + ", M_D-DCCCAE with the post-filter:");
        ev_::add_evaluation(r, e, ref, pred, {}, data.all_channels, "example");
      }
      r.results() = {{"stacking", stacking}, {"dcccae", dcccae}, {"ddcccae", ddcccae}, {"results", results}};
      r.write(out);
      return json{{"markdown", out + "/results.md"}, {"json", out + "/results.json"}};
    });

    // Stage synthesis: the D-DCCCAE system trained on joint rotations (rotation vectors), run
    // on held-out audio; BVH in the corpus skeleton at the recipe's frame rate, the joints
    // outside the 15 kept the reference pose.
    json synth = runner.run("synthesis", mr::stage_key({"synthesis", reg_key, c.pf.dump(), sy.dump()}), [&] {
      BodyData rot = rep == synth_rep ? data : load_body(spec, corpus_root, lc, cfg.child("split"), synth_rep, out + "/cache");
      auto s = train_dd_system(c, rot, 0.0, "D-DCCCAE");
      auto pf_net = train_postfilter(c, rot);
      motion::nn::AutoencoderFilter filter(std::dynamic_pointer_cast<motion::nn::PostFilterAeImpl>(pf_net));
      auto skeleton = motion::motion::resample(motion::motion::read_bvh(rot.skeleton_bvh), fps);
      std::vector<std::string> audio = rot.held_out_audio;
      audio.insert(audio.end(), extra_audio.begin(), extra_audio.end());
      if (audio.empty()) throw motion::ConfigError(sy.file(), sy.line(), sy.key_path("audio"),
                                                   "no held-out audio: name test takes in split.test or files here");
      auto fc = lc.features;
      fc.kind = motion::audio::FeatureKind::kWave;
      fc.fps = fps;
      // The exportable run directory of this system (`motion export --run RUN/export/M_D-DCCCAE`),
      // and, when the tables' systems are on rotations too, of the cross-embedding variant.
      json exports = json::object();
      exports["M_D-DCCCAE"] = write_export_dir(c, rot, s, "M_D-DCCCAE", fc.wave.sample_rate, fps,
                                               runner.path("export/M_D-DCCCAE"));
      if (rep == synth_rep) {
        auto v = train_dd_system(c, rot, beta_variant, "D-DCCCAE+emb");
        exports["M_D-DCCCAE+emb"] = write_export_dir(c, rot, v, "M_D-DCCCAE+emb", fc.wave.sample_rate, fps,
                                                     runner.path("export/M_D-DCCCAE+emb"));
      }
      json files = json::array();
      for (const auto& wav : audio) {
        const auto a = motion::audio::read_audio(wav);
        const auto wave = rot.feature_norm["wave"].apply(motion::audio::compute_features(fc, motion::audio::mix_down(a), a.sample_rate), torch::kFloat32);
        torch::Tensor z;
        {
          torch::NoGradGuard ng;
          z = filter.apply(dd_predict(s, wave, rot.motion_dims()));
        }
        const torch::Tensor full = rot.to_full(z);
        // The motion itself ([T, D] rotation vectors, radians, columns as channels in export.yaml).
        motion::core::write_npy(runner.path("synth/" + fs::path(wav).stem().string() + ".npy"), full);
        motion::motion::Clip clip;
        clip.data = full.to(torch::kFloat64);
        clip.fps = fps;
        clip.channels = rot.all_channels;
        clip.representation = motion::motion::Representation::kRotvec;
        const auto bvh = motion::motion::bvh_from_rotvec_clip(skeleton, clip);
        const std::string path = runner.path("synth/" + fs::path(wav).stem().string() + ".bvh");
        motion::motion::write_bvh(path, bvh);
        // Read back: the written file parses and holds what was meant.
        const auto back = motion::motion::read_bvh(path);
        if (back.frames() != clip.frames() || back.joints.size() != skeleton.joints.size())
          throw motion::ShapeError(path + ": read back " + std::to_string(back.frames()) + " frames of " +
                                   std::to_string(back.joints.size()) + " joints");
        const double secs = a.duration();
        files.push_back({{"audio", wav}, {"bvh", path}, {"frames", back.frames()}, {"fps", back.fps()},
                         {"joints", back.joints.size()}, {"seconds", secs}});
        spdlog::info("synthesised {} ({:.1f} s) -> {}", wav, secs, path);
      }
      return json{{"files", files}, {"skeleton", rot.skeleton_bvh}, {"export", exports}};
    });

    std::cout << motion::core::read_file(out + "/results.md") << "\n";
    std::cout << "report:  " << out << "/results.md (and results.json, figures/)\n";
    for (const auto& f : synth["files"]) std::cout << "motion:  " << f["bvh"].get<std::string>() << "\n";
    if (synth.contains("export"))
      for (const auto& [name, dir] : synth["export"].items())
        std::cout << "export:  motion export --run " << dir.get<std::string>() << " --out " << name << ".pt\n";
    return 0;
  } catch (...) {
    return motion::core::report_current_exception();
  }
}
