#include "libmotion/export/from_run.h"

#include <torch/torch.h>
#include <yaml-cpp/yaml.h>

#include <cmath>
#include <filesystem>
#include <map>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"
#include "libmotion/export/model.h"
#include "libmotion/nn/cccae.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/regressor.h"
#include "libmotion/train/trainer.h"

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

void check_standardizer(const train::Standardizer& s, const char* what) {
  if (!s.defined() || !s.std.defined() || s.mean.dim() != 1 || s.std.sizes() != s.mean.sizes())
    throw ShapeError(std::string("waveform head system: the ") + what +
                     " normaliser must have mean and std of one shape [D]");
}

train::Standardizer read_standardizer(const std::string& prefix) {
  train::Standardizer s;
  for (const char* part : {"_mean.npy", "_std.npy"})
    if (!fs::exists(prefix + part)) throw IoError(prefix + part, "missing (a normaliser of the run)");
  s.mean = core::read_npy(prefix + "_mean.npy").to(torch::kFloat64);
  s.std = core::read_npy(prefix + "_std.npy").to(torch::kFloat64);
  if (s.mean.dim() != 1 || s.std.sizes() != s.mean.sizes())
    throw IoError(prefix + "_std.npy", "normaliser mean and std must both be [D] of one size, got " +
                                           c10::str(s.mean.sizes()) + " and " + c10::str(s.std.sizes()));
  if (!(s.std > 0).all().item<bool>()) throw IoError(prefix + "_std.npy", "normaliser std must be > 0");
  return s;
}

void write_standardizer(const std::string& prefix, const train::Standardizer& s) {
  fs::create_directories(fs::path(prefix).parent_path());
  core::write_npy(prefix + "_mean.npy", s.mean.to(torch::kFloat64));
  core::write_npy(prefix + "_std.npy", s.std.to(torch::kFloat64));
}

// A network of the architecture `model` with the weights of dir/model.pt.
std::shared_ptr<nn::NetworkImpl> load_network(const core::ConfigNode& model, const std::string& dir,
                                              const std::string& want_kind, const std::string& key) {
  auto net = nn::build_network(model);
  if (net->kind() != want_kind)
    model.fail("type", key + " must be a " + want_kind + " network, got '" + net->kind() + "'");
  const std::string weights = join(dir, "model.pt");
  if (!fs::exists(weights)) throw IoError(weights, "missing: the trained weights of the " + key);
  train::load_weights(*net, weights);  // IoError naming the file and any tensor of another shape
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

}  // namespace

std::vector<Layer> network_layers(nn::NetworkImpl& net) {
  if (auto* c = dynamic_cast<nn::CccaeImpl*>(&net)) {
    if (c->options().context() != 0)
      throw ShapeError("network_layers: a CCCAE with input context " + std::to_string(c->options().context()) +
                       " is not a per-frame encoder");
    return mlp_layers(*c->encoder());
  }
  if (auto* p = dynamic_cast<nn::PostFilterAeImpl*>(&net)) return mlp_layers(*p->network());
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
  check_standardizer(sys.wave_norm, "wave");
  check_standardizer(sys.embedding_norm, "embedding");
  check_standardizer(sys.motion_norm, "motion");
  const double hop_d = sys.sample_rate / sys.fps;
  if (!(sys.fps > 0) || !(sys.sample_rate > 0) || hop_d != std::floor(hop_d))
    throw ShapeError("waveform head system: sample_rate / fps must be a whole number of samples, got " +
                     std::to_string(sys.sample_rate) + " / " + std::to_string(sys.fps));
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
  spec.stages.push_back(Stage::framing(cccae->options().input_dim(), static_cast<int64_t>(hop_d)));
  spec.stages.push_back(Stage::normalize(stat32(sys.wave_norm.mean), stat32(sys.wave_norm.std), "wave_norm"));
  spec.stages.push_back(Stage::network(network_layers(*cccae), "encoder"));
  spec.stages.push_back(
      Stage::normalize(stat32(sys.embedding_norm.mean), stat32(sys.embedding_norm.std), "embedding_norm"));
  spec.stages.push_back(Stage::context(ro.context(), ro.context()));
  spec.stages.push_back(Stage::network(network_layers(*regressor), "regressor"));
  // nn::overlap_add's weights: w[n] = sin^2(pi (n + 1/2) / N).
  const int64_t n = po.window();
  auto w = torch::sin((torch::arange(n, torch::kDouble) + 0.5) * (M_PI / static_cast<double>(n)))
               .pow(2)
               .to(torch::kFloat32);
  spec.stages.push_back(Stage::window_filter(n, po.hop(), network_layers(*post), w, "postfilter"));
  spec.stages.push_back(
      Stage::denormalize(stat32(sys.motion_norm.mean), stat32(sys.motion_norm.std), "motion_denorm"));
  spec.channels = sys.channels;
  spec.representation = sys.representation;
  spec.info = sys.info;
  spec.validate();
  return spec;
}

void write_run_manifest(const std::string& run_dir, const RunManifest& m,
                        const train::Standardizer& wave_norm, const train::Standardizer& embedding_norm,
                        const train::Standardizer& motion_norm) {
  for (const auto* d : {&m.encoder_dir, &m.regressor_dir, &m.postfilter_dir}) {
    const std::string weights = join(join(run_dir, *d), "model.pt");
    if (!fs::exists(weights)) throw IoError(weights, "missing: train the network before writing the manifest");
  }
  check_standardizer(wave_norm, "wave");
  check_standardizer(embedding_norm, "embedding");
  check_standardizer(motion_norm, "motion");
  write_standardizer(join(run_dir, m.wave_norm), wave_norm);
  write_standardizer(join(run_dir, m.embedding_norm), embedding_norm);
  write_standardizer(join(run_dir, m.motion_norm), motion_norm);

  YAML::Node root(YAML::NodeType::Map);
  root["format"] = kRunFormatName;
  root["format_version"] = kRunFormatVersion;
  root["system"] = "waveform_head";
  root["sample_rate"] = m.sample_rate;
  root["fps"] = m.fps;
  root["channels"] = m.channels;
  root["representation"] = m.representation;
  auto net = [](const std::string& dir, const core::ConfigNode& model) {
    YAML::Node n(YAML::NodeType::Map);
    n["dir"] = dir;
    n["model"] = YAML::Clone(model.raw());
    return n;
  };
  root["encoder"] = net(m.encoder_dir, m.encoder_model);
  root["regressor"] = net(m.regressor_dir, m.regressor_model);
  root["postfilter"] = net(m.postfilter_dir, m.postfilter_model);
  YAML::Node norms(YAML::NodeType::Map);
  norms["wave"] = m.wave_norm;
  norms["embedding"] = m.embedding_norm;
  norms["motion"] = m.motion_norm;
  root["normalizers"] = norms;
  // info as JSON text parsed by YAML (JSON is YAML).
  root["info"] = YAML::Load(m.info.dump());
  YAML::Emitter e;
  e << root;
  core::write_file_atomic(join(run_dir, kRunManifest), [&](std::ostream& o) {
    o << "# The trained system of this run directory for `motion export --run` (docs/export.md).\n"
      << e.c_str() << "\n";
  });
}

RunManifest read_run_manifest(const std::string& run_dir) {
  if (!fs::is_directory(run_dir)) throw IoError(run_dir, "not a directory");
  const std::string path = join(run_dir, kRunManifest);
  if (!fs::exists(path))
    throw IoError(run_dir, std::string("no ") + kRunManifest +
                               ": not an exportable run directory (a recipe's export stage writes it "
                               "beside the trained networks; docs/export.md)");
  const auto cfg = core::ConfigNode::load_file(path);
  cfg.check_keys({"format", "format_version", "system", "sample_rate", "fps", "channels", "representation",
                  "encoder", "regressor", "postfilter", "normalizers", "info"});
  if (cfg.required<std::string>("format") != kRunFormatName)
    cfg.fail("format", std::string("expected '") + kRunFormatName + "'");
  const auto version = cfg.required<int64_t>("format_version");
  if (version != kRunFormatVersion)
    cfg.fail("format_version", "unknown version " + std::to_string(version) + " (this libmotion reads " +
                                   std::to_string(kRunFormatVersion) + ")");
  if (cfg.required<std::string>("system") != "waveform_head")
    cfg.fail("system", "unknown system (this libmotion exports: waveform_head)");
  RunManifest m;
  m.sample_rate = cfg.required<double>("sample_rate");
  m.fps = cfg.required<double>("fps");
  m.channels = cfg.required<std::vector<std::string>>("channels");
  m.representation = cfg.required<std::string>("representation");
  auto net = [&](const char* key, std::string& dir, core::ConfigNode& model) {
    const auto n = cfg.child(key);
    if (!n.defined()) cfg.fail(key, "required key is missing");
    n.check_keys({"dir", "model"});
    dir = n.required<std::string>("dir");
    model = n.child("model");
    if (!model.defined()) n.fail("model", "required key is missing");
  };
  net("encoder", m.encoder_dir, m.encoder_model);
  net("regressor", m.regressor_dir, m.regressor_model);
  net("postfilter", m.postfilter_dir, m.postfilter_model);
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
  s.wave_norm = read_standardizer(join(run_dir, m.wave_norm));
  s.embedding_norm = read_standardizer(join(run_dir, m.embedding_norm));
  s.motion_norm = read_standardizer(join(run_dir, m.motion_norm));
  s.sample_rate = m.sample_rate;
  s.fps = m.fps;
  s.channels = m.channels;
  s.representation = m.representation;
  s.info = m.info;
  s.info["run_dir"] = fs::absolute(run_dir).lexically_normal().string();
  return s;
}

nlohmann::json export_run(const std::string& run_dir, const std::string& out_path) {
  const WaveformHeadSystem sys = load_run(run_dir);
  PipelineSpec spec;
  try {
    spec = waveform_head_pipeline(sys);
  } catch (const ShapeError& e) {
    throw ShapeError(join(run_dir, kRunManifest) + ": " + e.what());
  }
  export_model(spec, out_path);
  // The saved file against the C++ reference evaluation on 5 s of a test signal.
  auto gen = at::detail::createCPUGenerator(0);
  const auto n = static_cast<int64_t>(5 * spec.sample_rate);
  auto x = (torch::randn({n}, gen, torch::kFloat32) * 0.1).to(torch::kFloat32);
  auto ref = run_reference(spec, x);
  auto got = Model::load(out_path).forward(x);
  return {{"model", out_path},
          {"latency_s", spec.latency_seconds()},
          {"frames_checked", ref.size(0)},
          {"max_abs_diff_vs_reference", (got - ref).abs().max().item<double>()}};
}

}  // namespace motion::exporting
