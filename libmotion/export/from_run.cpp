#include "libmotion/export/from_run.h"

#include <torch/torch.h>
#include <yaml-cpp/yaml.h>

#include <algorithm>
#include <cmath>
#include <filesystem>
#include <system_error>
#include <map>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/export/model.h"
#include "libmotion/export/skeleton.h"
#include "libmotion/export/spec_io.h"
#include "libmotion/nn/cccae.h"
#include "libmotion/nn/double_dcccae.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/regressor.h"
#include "libmotion/nn/weights.h"

namespace motion::exporting {
namespace fs = std::filesystem;

namespace {

std::string act_name(nn::Activation a) {
  const std::string n = nn::activation_name(a);
  return n == "linear" ? "identity" : n;
}

torch::Tensor copy(const torch::Tensor& t) { return t.detach().to(torch::kFloat32).clone(); }

std::vector<Layer> mlp_layers(nn::MlpImpl& mlp) {
  std::vector<Layer> out;
  const auto& o = mlp.options();
  for (int64_t i = 0; i < mlp.num_layers(); ++i) {
    auto& l = mlp.layer(i);
    out.push_back(Layer::dense(copy(l->weight), copy(l->bias),
                               act_name(i + 1 < mlp.num_layers() ? o.activation() : o.output_activation())));
  }
  return out;
}

torch::Tensor stat32(const torch::Tensor& t) { return t.detach().to(torch::kFloat32).contiguous(); }

std::string join(const std::string& dir, const std::string& rel) { return (fs::path(dir) / rel).string(); }

// The three normalisers of a system ("waveform head system", "body system") must be fitted.
void check_normalizers(const std::string& system, const core::Normalizer& wave,
                       const core::Normalizer& embedding, const core::Normalizer& motion) {
  const std::pair<const core::Normalizer*, const char*> all[] = {
      {&wave, "wave"}, {&embedding, "embedding"}, {&motion, "motion"}};
  for (const auto& [n, what] : all)
    if (!n->fitted()) throw ShapeError(system + ": the " + what + " normaliser is not fitted");
}

// Whether a file named in export.yaml exists; a name the system refuses (too long, no access)
// counts as missing, so it gets the reader's IoError rather than std::filesystem's exception.
bool exists(const std::string& path) {
  std::error_code ec;
  return fs::exists(path, ec);
}

// <prefix>_mean.npy and <prefix>_std.npy: [D] each (any floating dtype, read as float64), std > 0.
core::Normalizer read_normalizer(const std::string& prefix) {
  for (const char* part : {"_mean.npy", "_std.npy"})
    if (!exists(prefix + part)) throw IoError(prefix + part, "missing (a normaliser of the run)");
  const auto mean = core::read_npy(prefix + "_mean.npy"), std = core::read_npy(prefix + "_std.npy");
  if (mean.dim() != 1 || std.sizes() != mean.sizes())
    throw IoError(prefix + "_std.npy", "normaliser mean and std must both be [D] of one size, got " +
                                           c10::str(mean.sizes()) + " and " + c10::str(std.sizes()));
  if (!(std.to(torch::kFloat64) > 0).all().item<bool>())
    throw IoError(prefix + "_std.npy", "normaliser std must be > 0");
  try {
    return core::Normalizer(mean, std);
  } catch (const ShapeError& e) {  // infinite or NaN values
    throw IoError(prefix + "_mean.npy", std::string(e.what()) + " (with " + prefix + "_std.npy)");
  }
}

void write_normalizer(const std::string& prefix, const core::Normalizer& n) {
  fs::create_directories(fs::path(prefix).parent_path());
  core::write_npy(prefix + "_mean.npy", n.mean());
  core::write_npy(prefix + "_std.npy", n.std());
}

// A network of the architecture `model` with the weights of dir/model.pt.
std::shared_ptr<nn::NetworkImpl> load_network(const core::ConfigNode& model, const std::string& dir,
                                              const std::string& want_kind, const std::string& key) {
  auto net = nn::build_network(model);
  if (net->kind() != want_kind)
    model.fail("type", key + " must be a " + want_kind + " network, got '" + net->kind() + "'");
  const std::string weights = join(dir, "model.pt");
  if (!exists(weights)) throw IoError(weights, "missing: the trained weights of the " + key);
  nn::load_weights(*net, weights);  // IoError naming the file and any tensor of another shape
  net->eval();
  return net;
}

// A YAML node as JSON (scalars: integer, number, bool, else string).
nlohmann::json yaml_to_json(const YAML::Node& n) {
  if (n.IsMap()) {
    nlohmann::json j = nlohmann::json::object();
    for (const auto& kv : n) j[kv.first.as<std::string>()] = yaml_to_json(kv.second);
    return j;
  }
  if (n.IsSequence()) {
    nlohmann::json j = nlohmann::json::array();
    for (const auto& e : n) j.push_back(yaml_to_json(e));
    return j;
  }
  if (!n.IsScalar()) return nullptr;
  if (n.Tag() != "!") {  // unquoted scalars: typed
    int64_t i;
    double d;
    bool b;
    if (YAML::convert<int64_t>::decode(n, i)) return i;
    if (YAML::convert<double>::decode(n, d)) return d;
    if (YAML::convert<bool>::decode(n, b)) return b;
  }
  return n.Scalar();
}

// export.yaml of a run directory with format, format_version and a known system checked.
core::ConfigNode open_manifest(const std::string& run_dir) {
  std::error_code ec;  // a name the system refuses (too long, no access): the same error
  if (!fs::is_directory(run_dir, ec)) throw IoError(run_dir, "not a directory");
  const std::string path = join(run_dir, kRunManifest);
  if (!exists(path))
    throw IoError(run_dir, std::string("no ") + kRunManifest +
                               ": not an exportable run directory (a recipe's export stage writes it "
                               "beside the trained networks; docs/export.md)");
  const auto cfg = core::ConfigNode::load_file(path);
  if (cfg.required<std::string>("format") != kRunFormatName)
    cfg.fail("format", std::string("expected '") + kRunFormatName + "'");
  const auto version = cfg.required<int64_t>("format_version");
  if (version != kRunFormatVersion)
    cfg.fail("format_version", "unknown version " + std::to_string(version) + " (this libmotion reads " +
                                   std::to_string(kRunFormatVersion) + ")");
  const auto system = cfg.required<std::string>("system");
  if (system != kHeadSystem && system != kBodySystem)
    cfg.fail("system", std::string("unknown system (this libmotion exports: ") + kHeadSystem + ", " + kBodySystem + ")");
  return cfg;
}

// encoder / regressor / postfilter: {dir, model}.
void read_network_entry(const core::ConfigNode& cfg, const char* key, std::string& dir, core::ConfigNode& model) {
  const auto n = cfg.child(key);
  if (!n.defined()) cfg.fail(key, "required key is missing");
  n.check_keys({"dir", "model"});
  dir = n.required<std::string>("dir");
  model = n.child("model");
  if (!model.defined()) n.fail("model", "required key is missing");
}

YAML::Node network_entry(const std::string& dir, const core::ConfigNode& model) {
  YAML::Node n(YAML::NodeType::Map);
  n["dir"] = dir;
  n["model"] = YAML::Clone(model.raw());
  return n;
}

// The weights of a manifest's three networks exist (run_dir/<dir>/model.pt).
template <class Manifest>
void check_weights(const std::string& run_dir, const Manifest& m) {
  for (const auto* d : {&m.encoder_dir, &m.regressor_dir, &m.postfilter_dir}) {
    const std::string weights = join(join(run_dir, *d), "model.pt");
    if (!exists(weights)) throw IoError(weights, "missing: train the network before writing the manifest");
  }
}

// The entries every manifest has: format, system, rates, channels and the three networks.
template <class Manifest>
YAML::Node manifest_root(const Manifest& m, const char* system) {
  YAML::Node root(YAML::NodeType::Map);
  root["format"] = kRunFormatName;
  root["format_version"] = kRunFormatVersion;
  root["system"] = system;
  root["sample_rate"] = m.sample_rate;
  root["fps"] = m.fps;
  root["channels"] = m.channels;
  root["representation"] = m.representation;
  root["encoder"] = network_entry(m.encoder_dir, m.encoder_model);
  root["regressor"] = network_entry(m.regressor_dir, m.regressor_model);
  root["postfilter"] = network_entry(m.postfilter_dir, m.postfilter_model);
  return root;
}

// run_dir/export.yaml with `info` (JSON text parsed by YAML: JSON is YAML), atomically.
void write_manifest(const std::string& run_dir, YAML::Node root, const nlohmann::json& info,
                    const std::string& what) {
  root["info"] = YAML::Load(info.dump());
  YAML::Emitter e;
  e << root;
  core::write_file_atomic(join(run_dir, kRunManifest), [&](std::ostream& o) {
    o << "# The trained " << what << " of this run directory for `motion export --run` (docs/export.md).\n"
      << e.c_str() << "\n";
  });
}

// The framing hop: sample_rate / fps, which must be a whole number of samples.
int64_t whole_hop(double sample_rate, double fps, const std::string& what) {
  const double hop = sample_rate / fps;
  if (!(fps > 0) || !(sample_rate > 0) || hop != std::floor(hop))
    throw ShapeError(what + ": sample_rate / fps must be a whole number of samples, got " +
                     std::to_string(sample_rate) + " / " + std::to_string(fps));
  return static_cast<int64_t>(hop);
}

}  // namespace

std::vector<Layer> network_layers(nn::NetworkImpl& net) {
  if (auto* c = dynamic_cast<nn::CccaeImpl*>(&net)) {
    if (c->options().context() != 0)
      throw ShapeError("network_layers: a CCCAE with input context " + std::to_string(c->options().context()) +
                       " is not a per-frame encoder");
    return mlp_layers(*c->encoder());
  }
  if (auto* p = dynamic_cast<nn::PostFilterAeImpl*>(&net)) return mlp_layers(*p->network());
  if (auto* dd = dynamic_cast<nn::DoubleDcccaeImpl*>(&net)) return network_layers(*dd->wave());
  if (auto* f = dynamic_cast<nn::FrameToSequenceImpl*>(&net)) {
    auto out = mlp_layers(*f->regressor());
    for (auto& l : mlp_layers(*f->decoder())) out.push_back(std::move(l));
    return out;
  }
  if (auto* r = dynamic_cast<nn::RegressorImpl*>(&net)) {
    // Registration order: hidden0..hiddenK-1 (Linear or LSTM), output, pre-training heads.
    std::vector<Layer> out;
    const std::string act = act_name(r->options().activation());
    bool have_output = false;
    for (const auto& item : r->named_children()) {
      const std::string& name = item.key();
      if (name.rfind("pretrain_head", 0) == 0) continue;
      if (auto lin = std::dynamic_pointer_cast<torch::nn::LinearImpl>(item.value())) {
        const bool output = name == "output";
        out.push_back(Layer::dense(copy(lin->weight), copy(lin->bias), output ? "identity" : act));
        have_output = have_output || output;
      } else if (auto lstm = std::dynamic_pointer_cast<torch::nn::LSTMImpl>(item.value())) {
        const auto& o = lstm->options;
        if (o.num_layers() != 1 || o.bidirectional() || o.proj_size() != 0 || !o.bias())
          throw ShapeError("network_layers: regressor layer " + name +
                           " is not a single unidirectional LSTM layer with biases");
        out.push_back(Layer::lstm(copy(lstm->named_parameters()["weight_ih_l0"]),
                                  copy(lstm->named_parameters()["weight_hh_l0"]),
                                  copy(lstm->named_parameters()["bias_ih_l0"]),
                                  copy(lstm->named_parameters()["bias_hh_l0"])));
      } else {
        throw ShapeError("network_layers: regressor submodule " + name + " is neither Linear nor LSTM");
      }
    }
    if (!have_output) throw ShapeError("network_layers: regressor has no output layer");
    return out;
  }
  throw ShapeError("network_layers: unsupported network kind '" + net.kind() + "'");
}

PipelineSpec waveform_head_pipeline(const WaveformHeadSystem& sys) {
  auto* cccae = dynamic_cast<nn::CccaeImpl*>(sys.encoder.get());
  auto* regressor = dynamic_cast<nn::RegressorImpl*>(sys.regressor.get());
  auto* post = dynamic_cast<nn::PostFilterAeImpl*>(sys.postfilter.get());
  if (!cccae) throw UsageError("waveform head system: the encoder must be a CCCAE (type: cccae)");
  if (!regressor) throw UsageError("waveform head system: the regressor must be type: regressor");
  if (!post) throw UsageError("waveform head system: the post-filter must be type: postfilter");
  check_normalizers("waveform head system", sys.wave_norm, sys.embedding_norm, sys.motion_norm);
  const int64_t hop = whole_hop(sys.sample_rate, sys.fps, "waveform head system");
  const auto& ro = regressor->options();
  const auto& po = post->options();
  if (cccae->options().bottleneck() != ro.feature_dim())
    throw ShapeError("waveform head system: encoder width " + std::to_string(cccae->options().bottleneck()) +
                     " != regressor feature_dim " + std::to_string(ro.feature_dim()));
  if (ro.output_dim() != po.dim())
    throw ShapeError("waveform head system: regressor output_dim " + std::to_string(ro.output_dim()) +
                     " != post-filter dim " + std::to_string(po.dim()));
  if (static_cast<int64_t>(sys.channels.size()) != po.dim())
    throw ShapeError("waveform head system: " + std::to_string(sys.channels.size()) + " channel names for " +
                     std::to_string(po.dim()) + " motion dims");

  PipelineSpec spec;
  spec.sample_rate = sys.sample_rate;
  spec.fps = sys.fps;
  spec.stages.push_back(Stage::framing(cccae->options().input_dim(), hop));
  spec.stages.push_back(Stage::normalize(stat32(sys.wave_norm.mean()), stat32(sys.wave_norm.std()), "wave_norm"));
  spec.stages.push_back(Stage::network(network_layers(*cccae), "encoder"));
  spec.stages.push_back(
      Stage::normalize(stat32(sys.embedding_norm.mean()), stat32(sys.embedding_norm.std()), "embedding_norm"));
  spec.stages.push_back(Stage::context(ro.context(), ro.context()));
  spec.stages.push_back(Stage::network(network_layers(*regressor), "regressor"));
  // motion::overlap_add's weights: w[n] = sin^2(pi (n + 1/2) / N).
  spec.stages.push_back(
      Stage::window_filter(po.window(), po.hop(), network_layers(*post), sine2_weights(po.window()), "postfilter"));
  spec.stages.push_back(
      Stage::denormalize(stat32(sys.motion_norm.mean()), stat32(sys.motion_norm.std()), "motion_denorm"));
  spec.channels = sys.channels;
  spec.representation = sys.representation;
  spec.info = sys.info;
  spec.validate();
  return spec;
}

void write_run_manifest(const std::string& run_dir, const RunManifest& m,
                        const core::Normalizer& wave_norm, const core::Normalizer& embedding_norm,
                        const core::Normalizer& motion_norm) {
  check_weights(run_dir, m);
  check_normalizers("run manifest", wave_norm, embedding_norm, motion_norm);
  write_normalizer(join(run_dir, m.wave_norm), wave_norm);
  write_normalizer(join(run_dir, m.embedding_norm), embedding_norm);
  write_normalizer(join(run_dir, m.motion_norm), motion_norm);

  YAML::Node root = manifest_root(m, kHeadSystem);
  YAML::Node norms(YAML::NodeType::Map);
  norms["wave"] = m.wave_norm;
  norms["embedding"] = m.embedding_norm;
  norms["motion"] = m.motion_norm;
  root["normalizers"] = norms;
  write_manifest(run_dir, root, m.info, "system");
}

std::string run_system(const std::string& run_dir) {
  return open_manifest(run_dir).required<std::string>("system");
}

RunManifest read_run_manifest(const std::string& run_dir) {
  const auto cfg = open_manifest(run_dir);
  if (cfg.required<std::string>("system") != kHeadSystem)
    cfg.fail("system", std::string("expected ") + kHeadSystem + " here (a " + kBodySystem +
                           " run directory loads with load_body_run)");
  cfg.check_keys({"format", "format_version", "system", "sample_rate", "fps", "channels", "representation",
                  "encoder", "regressor", "postfilter", "normalizers", "info"});
  RunManifest m;
  m.sample_rate = cfg.required<double>("sample_rate");
  m.fps = cfg.required<double>("fps");
  m.channels = cfg.required<std::vector<std::string>>("channels");
  m.representation = cfg.required<std::string>("representation");
  read_network_entry(cfg, "encoder", m.encoder_dir, m.encoder_model);
  read_network_entry(cfg, "regressor", m.regressor_dir, m.regressor_model);
  read_network_entry(cfg, "postfilter", m.postfilter_dir, m.postfilter_model);
  const auto norms = cfg.child("normalizers");
  if (!norms.defined()) cfg.fail("normalizers", "required key is missing");
  norms.check_keys({"wave", "embedding", "motion"});
  m.wave_norm = norms.required<std::string>("wave");
  m.embedding_norm = norms.required<std::string>("embedding");
  m.motion_norm = norms.required<std::string>("motion");
  if (cfg.has("info")) m.info = yaml_to_json(cfg.child("info").raw());
  return m;
}

WaveformHeadSystem load_run(const std::string& run_dir) {
  const RunManifest m = read_run_manifest(run_dir);
  WaveformHeadSystem s;
  s.encoder = load_network(m.encoder_model, join(run_dir, m.encoder_dir), "cccae", "encoder");
  s.regressor = load_network(m.regressor_model, join(run_dir, m.regressor_dir), "regressor", "regressor");
  s.postfilter = load_network(m.postfilter_model, join(run_dir, m.postfilter_dir), "postfilter", "postfilter");
  s.wave_norm = read_normalizer(join(run_dir, m.wave_norm));
  s.embedding_norm = read_normalizer(join(run_dir, m.embedding_norm));
  s.motion_norm = read_normalizer(join(run_dir, m.motion_norm));
  s.sample_rate = m.sample_rate;
  s.fps = m.fps;
  s.channels = m.channels;
  s.representation = m.representation;
  s.info = m.info;
  s.info["run_dir"] = fs::absolute(run_dir).lexically_normal().string();
  return s;
}

PipelineSpec body_pipeline(const BodySystem& sys) {
  auto* dd = dynamic_cast<nn::DoubleDcccaeImpl*>(sys.encoder.get());
  auto* f2s = dynamic_cast<nn::FrameToSequenceImpl*>(sys.regressor.get());
  auto* post = dynamic_cast<nn::PostFilterAeImpl*>(sys.postfilter.get());
  if (!dd) throw UsageError("body system: the encoder must be a double DCCCAE (type: double_dcccae)");
  if (!f2s) throw UsageError("body system: the regressor must be type: frame_to_sequence");
  if (!post) throw UsageError("body system: the post-filter must be type: postfilter");
  check_normalizers("body system", sys.wave_norm, sys.embedding_norm, sys.motion_norm);
  const int64_t hop = whole_hop(sys.sample_rate, sys.fps, "body system");
  const auto& d = dd->options();
  const auto& f = f2s->options();
  const auto& po = post->options();
  auto need = [](bool ok, const std::string& what) {
    if (!ok) throw ShapeError("body system: " + what);
  };
  const int64_t dm = sys.motion_norm.dims();
  const auto D = static_cast<int64_t>(sys.channels.size());
  need(sys.wave_norm.dims() == d.wave_frame_dim(),
       "wave normaliser of " + std::to_string(sys.wave_norm.dims()) + " dims for frames of " +
           std::to_string(d.wave_frame_dim()) + " samples");
  need(d.wave_embedding() == f.wave_embedding() && sys.embedding_norm.dims() == f.wave_embedding(),
       "wave embedding " + std::to_string(d.wave_embedding()) + ", embedding normaliser " +
           std::to_string(sys.embedding_norm.dims()) + ", frame-to-sequence input " +
           std::to_string(f.wave_embedding()) + " differ");
  need(f.motion_dim() == dm && po.dim() == dm,
       "frame-to-sequence motion_dim " + std::to_string(f.motion_dim()) + ", post-filter dim " +
           std::to_string(po.dim()) + " and motion normaliser " + std::to_string(dm) + " differ");
  need(sys.modelled.defined() && sys.modelled.dim() == 1 && sys.modelled.size(0) == dm,
       "the modelled column list must have " + std::to_string(dm) + " entries");
  need(sys.values.defined() && sys.values.dim() == 1 && sys.values.size(0) == D && D >= dm,
       "the column values must be one per channel (" + std::to_string(D) + ")");
  const auto layout = f2s->layout();
  PipelineSpec spec;
  spec.sample_rate = sys.sample_rate;
  spec.fps = sys.fps;
  spec.stages.push_back(Stage::framing(d.wave_frame_dim(), hop));
  spec.stages.push_back(Stage::normalize(stat32(sys.wave_norm.mean()), stat32(sys.wave_norm.std()), "wave_norm"));
  spec.stages.push_back(Stage::context(d.wave_context(), d.wave_context()));
  spec.stages.push_back(Stage::network(network_layers(*dd), "wave_encoder"));
  spec.stages.push_back(
      Stage::normalize(stat32(sys.embedding_norm.mean()), stat32(sys.embedding_norm.std()), "embedding_norm"));
  spec.stages.push_back(Stage::network(network_layers(*f2s), "frame_to_sequence"));
  spec.stages.push_back(Stage::block_overlap(layout.target_before, layout.target_after, "block_overlap"));
  spec.stages.push_back(
      Stage::window_filter(po.window(), po.hop(), network_layers(*post), sine2_weights(po.window()), "postfilter"));
  spec.stages.push_back(
      Stage::denormalize(stat32(sys.motion_norm.mean()), stat32(sys.motion_norm.std()), "motion_denorm"));
  spec.stages.push_back(Stage::fill_columns(sys.modelled.to(torch::kLong).contiguous(), stat32(sys.values), "columns"));
  spec.channels = sys.channels;
  spec.representation = sys.representation;
  spec.info = sys.info;
  spec.skeleton = sys.skeleton;
  spec.validate();
  return spec;
}

void write_body_run_manifest(const std::string& run_dir, const BodyRunManifest& m,
                             const core::Normalizer& wave_norm, const core::Normalizer& embedding_norm,
                             const core::Normalizer& motion_norm, const torch::Tensor& values) {
  check_weights(run_dir, m);
  check_normalizers("body manifest", wave_norm, embedding_norm, motion_norm);
  if (motion_norm.dims() != static_cast<int64_t>(m.modelled.size()))
    throw ShapeError("body manifest: motion normaliser of " + std::to_string(motion_norm.dims()) +
                     " dims for " + std::to_string(m.modelled.size()) + " modelled columns");
  for (const auto& c : m.modelled)
    if (std::find(m.channels.begin(), m.channels.end(), c) == m.channels.end())
      throw ShapeError("body manifest: modelled column '" + c + "' is not a channel");
  if (!values.defined() || values.dim() != 1 || values.size(0) != static_cast<int64_t>(m.channels.size()))
    throw ShapeError("body manifest: column values must be [" + std::to_string(m.channels.size()) + "]");
  write_normalizer(join(run_dir, "normalizers/wave"), wave_norm);
  write_normalizer(join(run_dir, "normalizers/embedding"), embedding_norm);
  write_normalizer(join(run_dir, "normalizers/motion"), motion_norm);
  core::write_npy(join(run_dir, "normalizers/columns.npy"), values.to(torch::kFloat64));

  YAML::Node root = manifest_root(m, kBodySystem);
  YAML::Node norms(YAML::NodeType::Map);
  norms["wave"] = "normalizers/wave";
  norms["embedding"] = "normalizers/embedding";
  norms["motion"] = "normalizers/motion";
  root["normalizers"] = norms;
  YAML::Node cols(YAML::NodeType::Map);
  cols["modelled"] = m.modelled;
  cols["values"] = "normalizers/columns.npy";
  root["columns"] = cols;
  if (!m.skeleton.empty()) {
    const std::string file = join(run_dir, m.skeleton);
    if (!exists(file)) throw IoError(file, "missing (the run's skeleton)");
    skeleton_text(motion::read_bvh(file), m.channels, m.fps, file);  // the joints are there
    root["skeleton"] = m.skeleton;
  }
  write_manifest(run_dir, root, m.info, "body system");
}

BodySystem load_body_run(const std::string& run_dir) {
  const auto cfg = open_manifest(run_dir);
  if (cfg.required<std::string>("system") != kBodySystem)
    cfg.fail("system", std::string("expected ") + kBodySystem + " here");
  cfg.check_keys({"format", "format_version", "system", "sample_rate", "fps", "channels", "representation",
                  "encoder", "regressor", "postfilter", "normalizers", "columns", "skeleton", "info"});
  BodySystem s;
  s.sample_rate = cfg.required<double>("sample_rate");
  s.fps = cfg.required<double>("fps");
  s.channels = cfg.required<std::vector<std::string>>("channels");
  s.representation = cfg.required<std::string>("representation");
  if (s.channels.empty()) cfg.fail("channels", "no channels");
  if (cfg.has("skeleton")) {
    const std::string file = join(run_dir, cfg.required<std::string>("skeleton"));
    if (!exists(file)) throw IoError(file, "missing (the skeleton export.yaml names)");
    s.skeleton = skeleton_text(motion::read_bvh(file), s.channels, s.fps, file);
  }
  std::string edir, rdir, pdir;
  core::ConfigNode emodel, rmodel, pmodel;
  read_network_entry(cfg, "encoder", edir, emodel);
  read_network_entry(cfg, "regressor", rdir, rmodel);
  read_network_entry(cfg, "postfilter", pdir, pmodel);
  const auto norms = cfg.child("normalizers");
  if (!norms.defined()) cfg.fail("normalizers", "required key is missing");
  norms.check_keys({"wave", "embedding", "motion"});
  const auto cols = cfg.child("columns");
  if (!cols.defined()) cfg.fail("columns", "required key is missing");
  cols.check_keys({"modelled", "values"});
  const auto modelled = cols.required<std::vector<std::string>>("modelled");
  std::vector<int64_t> idx;
  for (const auto& c : modelled) {
    const auto it = std::find(s.channels.begin(), s.channels.end(), c);
    if (it == s.channels.end()) cols.fail("modelled", "column '" + c + "' is not one of channels");
    idx.push_back(it - s.channels.begin());
  }
  s.modelled = torch::tensor(idx, torch::kLong);
  const std::string values = join(run_dir, cols.required<std::string>("values"));
  if (!exists(values)) throw IoError(values, "missing (the values of the unmodelled columns)");
  s.values = core::read_npy(values).to(torch::kFloat64);
  if (s.values.dim() != 1 || s.values.size(0) != static_cast<int64_t>(s.channels.size()))
    throw IoError(values, "expected [" + std::to_string(s.channels.size()) + "] values, got " + c10::str(s.values.sizes()));
  s.encoder = load_network(emodel, join(run_dir, edir), "double_dcccae", "encoder");
  s.regressor = load_network(rmodel, join(run_dir, rdir), "frame_to_sequence", "regressor");
  s.postfilter = load_network(pmodel, join(run_dir, pdir), "postfilter", "postfilter");
  s.wave_norm = read_normalizer(join(run_dir, norms.required<std::string>("wave")));
  s.embedding_norm = read_normalizer(join(run_dir, norms.required<std::string>("embedding")));
  s.motion_norm = read_normalizer(join(run_dir, norms.required<std::string>("motion")));
  if (cfg.has("info")) s.info = yaml_to_json(cfg.child("info").raw());
  s.info["run_dir"] = fs::absolute(run_dir).lexically_normal().string();
  return s;
}

PipelineSpec run_pipeline(const std::string& run_dir) {
  try {
    return run_system(run_dir) == kBodySystem ? body_pipeline(load_body_run(run_dir))
                                              : waveform_head_pipeline(load_run(run_dir));
  } catch (const ShapeError& e) {
    throw ShapeError(join(run_dir, kRunManifest) + ": " + e.what());
  }
}

nlohmann::json export_run(const std::string& run_dir, const std::string& out_path, const Int8Options* int8,
                          const std::string& skeleton_path) {
  PipelineSpec fp32 = run_pipeline(run_dir);
  if (!skeleton_path.empty())
    fp32.skeleton = skeleton_text(motion::read_bvh(skeleton_path), fp32.channels, fp32.fps, skeleton_path);
  const PipelineSpec spec = int8 ? quantize_int8(fp32, *int8) : fp32;
  export_model(spec, out_path);
  // The saved file against the C++ reference evaluation on 5 s of a test signal.
  auto gen = at::detail::createCPUGenerator(0);
  const auto n = static_cast<int64_t>(5 * spec.sample_rate);
  auto x = (torch::randn({n}, gen, torch::kFloat32) * 0.1).to(torch::kFloat32);
  auto ref = run_reference(spec, x);
  auto got = Model::load(out_path).forward(x);
  nlohmann::json j{{"model", out_path},
                   {"latency_s", spec.latency_seconds()},
                   {"frames_checked", ref.size(0)},
                   {"max_abs_diff_vs_reference", (got - ref).abs().max().item<double>()}};
  if (int8) j["int8_max_abs_diff_vs_fp32"] = (got - run_reference(fp32, x)).abs().max().item<double>();
  j["skeleton"] = !spec.skeleton.empty();
  return j;
}

}  // namespace motion::exporting
