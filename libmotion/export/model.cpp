#include "libmotion/export/model.h"

#include <ATen/core/dispatch/Dispatcher.h>
#include <caffe2/serialize/inline_container.h>
#include <torch/csrc/jit/frontend/resolver.h>
#include <torch/torch.h>

#include <algorithm>
#include <cmath>
#include <fstream>
#include <optional>
#include <sstream>

#include "libmotion/core/atomic_file.h"
#include "libmotion/core/error.h"
#include "libmotion/core/version.h"
#include "libmotion/export/skeleton.h"

namespace motion::exporting {

namespace {

// Every class in the file needs its own qualified name.
c10::QualifiedName class_name(const std::string& name) {
  return c10::QualifiedName("__torch__.libmotion." + name);
}

std::string num(double v) {
  std::ostringstream s;
  s.precision(17);
  s << v;
  std::string out = s.str();
  if (out.find_first_of(".eEn") == std::string::npos) out += ".0";
  return out;
}

torch::Tensor f32(const torch::Tensor& t) { return t.detach().to(torch::kFloat32).contiguous().clone(); }

// The quantized-op engine a name in meta.json stands for (lower-case c10::toString).
std::string engine_name(at::QEngine e) {
  std::string n = c10::toString(e);
  std::transform(n.begin(), n.end(), n.begin(), [](unsigned char c) { return std::tolower(c); });
  return n;
}

std::string supported_engine_names() {
  std::string out;
  for (at::QEngine e : at::globalContext().supportedQEngines())
    if (e != at::QEngine::NoQEngine) out += (out.empty() ? "" : ", ") + engine_name(e);
  return out.empty() ? "none" : out;
}

// Packed int8 weights are made for, and on loading re-packed by, the process's current
// quantized engine; the scope selects one and restores the previous one.
class EngineScope {
 public:
  explicit EngineScope(at::QEngine e) : prev_(at::globalContext().qEngine()) { at::globalContext().setQEngine(e); }
  ~EngineScope() { at::globalContext().setQEngine(prev_); }
  EngineScope(const EngineScope&) = delete;
  EngineScope& operator=(const EngineScope&) = delete;

 private:
  at::QEngine prev_;
};

// The engine named `name` if this LibTorch has it.
std::optional<at::QEngine> find_engine(const std::string& name) {
  for (at::QEngine e : at::globalContext().supportedQEngines())
    if (e != at::QEngine::NoQEngine && engine_name(e) == name) return e;
  return std::nullopt;
}

// Names in define()'d source: `torch.X` (aten::X, as the native resolver) and `quantized.X`
// (quantized::X: the C++ compiler has no `torch.ops`; the saved code reads
// `ops.quantized.X`, which torch.jit.load resolves in C++ and Python alike).
struct QuantizedResolver : torch::jit::Resolver {
  std::shared_ptr<torch::jit::SugaredValue> resolveValue(const std::string& name, torch::jit::GraphFunction&,
                                                         const torch::jit::SourceRange&) override {
    if (name == "torch") return std::make_shared<torch::jit::BuiltinModule>("aten");
    if (name == "quantized") return std::make_shared<torch::jit::BuiltinModule>("quantized");
    return nullptr;
  }
};

// quantized::linear_prepack through the dispatcher (the C++ API has no wrapper for it): the
// packed-parameters object that quantized::linear_dynamic takes.
c10::IValue prepack_linear(const torch::Tensor& weight_q, const torch::Tensor& bias) {
  static const c10::OperatorHandle op = c10::Dispatcher::singleton().findSchemaOrThrow("quantized::linear_prepack", "");
  torch::jit::Stack stack{weight_q, bias.defined() ? c10::IValue(bias) : c10::IValue()};
  op.callBoxed(&stack);
  return stack.at(0);
}

std::string activation_call(const std::string& a, const std::string& x) {
  if (a == "identity") return x;
  if (a == "leaky_relu") return "torch.leaky_relu(" + x + ", 0.01)";
  return "torch." + a + "(" + x + ")";
}

// A network stage: forward over a whole [T, D] sequence; with LSTM layers also
// initial_state() and forward_state(x, state) carrying (h, c) per LSTM layer.
torch::jit::Module build_network(const std::vector<Layer>& layers, const std::string& cls) {
  torch::jit::Module m(class_name(cls));
  std::ostringstream body, body_state, init;
  int64_t n_state = 0;
  for (size_t j = 0; j < layers.size(); ++j) {
    const Layer& l = layers[j];
    const std::string p = "l" + std::to_string(j) + "_";
    if (l.kind == Layer::Kind::kDense && l.int8) {
      // Input clamped to the layer's fixed range, one extra row [lo, hi, hi, ...] appended so
      // that quantized::linear_dynamic, which takes its input's minimum and maximum, always
      // quantizes with the same parameters (int8_input_quant): every row's output depends on
      // that row alone, so streaming equals batch synthesis; the row is dropped after.
      const auto lo = static_cast<float>(l.input_lo), hi = static_cast<float>(l.input_hi);
      torch::Tensor range = torch::full({1, l.in_features()}, hi);
      range[0][0] = lo;
      m.register_buffer(p + "range", range);
      const torch::Tensor wq = torch::quantize_per_tensor(f32(l.weight), int8_weight_scale(l.weight), 0, torch::kQInt8);
      const c10::IValue packed = prepack_linear(wq, l.bias.defined() ? f32(l.bias) : torch::Tensor());
      m.register_attribute(p + "packed", packed.type(), packed);
      const std::string line = "    y = quantized.linear_dynamic(torch.cat([torch.clamp(x, " + num(lo) + ", " +
                               num(hi) + "), self." + p + "range]), self." + p + "packed, True)\n    x = " +
                               activation_call(l.activation, "y.narrow(0, 0, x.size(0))") + "\n";
      body << line;
      body_state << line;
    } else if (l.kind == Layer::Kind::kDense) {
      m.register_parameter(p + "weight", f32(l.weight), false);
      const bool has_bias = l.bias.defined();
      if (has_bias) m.register_parameter(p + "bias", f32(l.bias), false);
      const std::string line = "    x = " +
          activation_call(l.activation, "torch.linear(x, self." + p + "weight" +
                                           (has_bias ? ", self." + p + "bias" : std::string(", None")) + ")") + "\n";
      body << line;
      body_state << line;
    } else {
      m.register_parameter(p + "w_ih", f32(l.w_ih), false);
      m.register_parameter(p + "w_hh", f32(l.w_hh), false);
      m.register_parameter(p + "b_ih", f32(l.b_ih), false);
      m.register_parameter(p + "b_hh", f32(l.b_hh), false);
      const int64_t h = l.w_hh.size(1);
      const std::string params = "[self." + p + "w_ih, self." + p + "w_hh, self." + p + "b_ih, self." + p + "b_hh]";
      body << "    z = torch.zeros([1, 1, " << h << "], dtype=x.dtype)\n"
           << "    r = torch.lstm(x.unsqueeze(1), [z, z], " << params << ", True, 1, 0.0, False, False, False)\n"
           << "    x = r[0].squeeze(1)\n";
      body_state << "    r = torch.lstm(x.unsqueeze(1), [state[" << n_state << "], state[" << n_state + 1 << "]], "
                 << params << ", True, 1, 0.0, False, False, False)\n"
                 << "    x = r[0].squeeze(1)\n"
                 << "    new_state.append(r[1])\n    new_state.append(r[2])\n";
      init << "    s.append(torch.zeros([1, 1, " << h << "]))\n    s.append(torch.zeros([1, 1, " << h << "]))\n";
      n_state += 2;
    }
  }
  std::ostringstream src;
  src << "def forward(self, x: Tensor) -> Tensor:\n" << body.str() << "    return x\n";
  if (n_state > 0) {
    src << "def initial_state(self) -> List[Tensor]:\n    s: List[Tensor] = []\n" << init.str() << "    return s\n"
        << "def forward_state(self, x: Tensor, state: List[Tensor]) -> Tuple[Tensor, List[Tensor]]:\n"
        << "    assert len(state) == " << n_state << ", \"libmotion model: forward_state needs " << n_state << " state tensors\"\n"
        << "    new_state: List[Tensor] = []\n" << body_state.str() << "    return x, new_state\n";
  }
  m.define(src.str(), std::make_shared<QuantizedResolver>());
  return m;
}

torch::jit::Module build_stage(const PipelineSpec& spec, const Stage& s, size_t index) {
  const std::string cls = "Stage" + std::to_string(index) + "_" + s.kind_name();
  switch (s.kind) {
    case Stage::Kind::kFraming: {
      torch::jit::Module m(class_name(cls));
      const int64_t half = s.window / 2;
      std::ostringstream src;
      src << "def forward(self, x: Tensor) -> Tensor:\n"
          << "    assert x.dim() == 1, \"libmotion model: the waveform must be 1-D (mono samples)\"\n"
          << "    x = x.float()\n"
          << "    n = x.size(0)\n"
          << "    t = int(n * " << num(spec.fps) << " / " << num(spec.sample_rate) << " + 1e-06)\n"
          << "    assert t >= 1, \"libmotion model: audio too short: \" + str(n) + \" samples give no frame (need at least "
          << s.hop << " at " << num(spec.sample_rate) << " Hz)\"\n"
          << "    right = (t - 1) * " << s.hop << " + " << s.window << " - " << half << " - n\n"
          << "    if right < 0:\n        right = 0\n"
          << "    xp = torch.cat([torch.zeros([" << half << "], dtype=x.dtype), x, torch.zeros([right], dtype=x.dtype)])\n"
          << "    return xp.unfold(0, " << s.window << ", " << s.hop << ").narrow(0, 0, t)\n";
      m.define(src.str());
      return m;
    }
    case Stage::Kind::kNormalize:
    case Stage::Kind::kDenormalize: {
      torch::jit::Module m(class_name(cls));
      m.register_buffer("mean", f32(s.mean));
      m.register_buffer("std", f32(s.std));
      m.define(s.kind == Stage::Kind::kNormalize
                   ? "def forward(self, x: Tensor) -> Tensor:\n    return (x - self.mean) / self.std\n"
                   : "def forward(self, x: Tensor) -> Tensor:\n    return x * self.std + self.mean\n");
      return m;
    }
    case Stage::Kind::kNetwork:
      return build_network(s.layers, cls);
    case Stage::Kind::kContext: {
      torch::jit::Module m(class_name(cls));
      const int64_t k = s.left + s.right + 1;
      std::ostringstream src;
      src << "def forward(self, x: Tensor) -> Tensor:\n"
          << "    t = x.size(0)\n    d = x.size(1)\n";
      if (s.zero_pad)
        src << "    xp = torch.cat([torch.zeros([" << s.left << ", d], dtype=x.dtype), x, torch.zeros([" << s.right
            << ", d], dtype=x.dtype)])\n";
      else
        src << "    xp = torch.cat([x.narrow(0, 0, 1).expand(" << s.left << ", d), x, x.narrow(0, t - 1, 1).expand("
            << s.right << ", d)])\n";
      src << "    return xp.unfold(0, " << k << ", 1).transpose(1, 2).reshape(t, " << k << " * d)\n";
      m.define(src.str());
      return m;
    }
    case Stage::Kind::kWindowFilter: {
      torch::jit::Module m(class_name(cls));
      m.register_module("net", build_network(s.layers, cls + "_net"));
      m.register_buffer("weights", f32(s.weights));
      const int64_t nw = s.window, hop = s.hop;
      std::ostringstream src;
      src << "def filter_windows(self, w: Tensor) -> Tensor:\n"
          << "    k = w.size(0)\n    d = w.size(2)\n"
          << "    return self.net.forward(w.reshape(k, " << nw << " * d)).reshape(k, " << nw << ", d)\n"
          << "def forward(self, y: Tensor) -> Tensor:\n"
          << "    t = y.size(0)\n    d = y.size(1)\n"
          << "    k = 1\n"
          << "    if t > " << nw << ":\n        k = 1 + (t - " << nw << " + " << hop - 1 << ") // " << hop << "\n"
          << "    total = (k - 1) * " << hop << " + " << nw << "\n"
          << "    yp = torch.cat([y, y.narrow(0, t - 1, 1).expand(total - t, d)])\n"
          << "    f = self.filter_windows(yp.unfold(0, " << nw << ", " << hop << ").transpose(1, 2))\n"
          << "    f = f * self.weights.view(1, " << nw << ", 1)\n"
          << "    idx = (torch.arange(k) * " << hop << ").unsqueeze(1) + torch.arange(" << nw << ").unsqueeze(0)\n"
          << "    idx = idx.reshape(-1)\n"
          << "    acc = torch.zeros([total, d], dtype=y.dtype).index_add_(0, idx, f.reshape(k * " << nw << ", d))\n"
          << "    wsum = torch.zeros([total], dtype=y.dtype).index_add_(0, idx, self.weights.repeat(k))\n"
          << "    return (acc / wsum.unsqueeze(1)).narrow(0, 0, t)\n";
      m.define(src.str());
      return m;
    }
    case Stage::Kind::kBlockOverlap: {
      // Frame j of block t lands on frame t + j - left; accumulate into T + F - 1 rows
      // starting at frame -left, divide by how many block frames fell on each row.
      torch::jit::Module m(class_name(cls));
      const int64_t nb = s.window;
      std::ostringstream src;
      src << "def forward(self, x: Tensor) -> Tensor:\n"
          << "    t = x.size(0)\n    d = x.size(1) // " << nb << "\n"
          << "    idx = (torch.arange(t).unsqueeze(1) + torch.arange(" << nb << ").unsqueeze(0)).reshape(-1)\n"
          << "    acc = torch.zeros([t + " << nb - 1 << ", d], dtype=x.dtype).index_add_(0, idx, x.reshape(t * " << nb << ", d))\n"
          << "    cnt = torch.zeros([t + " << nb - 1 << "], dtype=x.dtype).index_add_(0, idx, torch.ones([t * " << nb << "], dtype=x.dtype))\n"
          << "    return (acc / cnt.unsqueeze(1)).narrow(0, " << s.left << ", t)\n";
      m.define(src.str());
      return m;
    }
    case Stage::Kind::kFillColumns: {
      torch::jit::Module m(class_name(cls));
      m.register_buffer("columns", s.columns.to(torch::kLong).contiguous().clone());
      m.register_buffer("values", f32(s.values));
      m.define("def forward(self, x: Tensor) -> Tensor:\n"
               "    y = self.values.unsqueeze(0).repeat(x.size(0), 1)\n"
               "    return y.index_copy_(1, self.columns, x)\n");
      return m;
    }
  }
  throw ShapeError("unknown stage kind");
}

nlohmann::json layers_meta(const std::vector<Layer>& layers) {
  nlohmann::json out = nlohmann::json::array();
  for (const Layer& l : layers) {
    nlohmann::json j = l.kind == Layer::Kind::kDense
                           ? nlohmann::json{{"type", "dense"}, {"in", l.in_features()}, {"out", l.out_features()}, {"activation", l.activation}}
                           : nlohmann::json{{"type", "lstm"}, {"in", l.in_features()}, {"hidden", l.out_features()}};
    if (l.int8) {
      j["int8"] = true;
      j["input_range"] = {static_cast<float>(l.input_lo), static_cast<float>(l.input_hi)};
      j["weight_scale"] = int8_weight_scale(l.weight);
    }
    out.push_back(j);
  }
  return out;
}

nlohmann::json stage_meta(const Stage& s) {
  nlohmann::json j;
  j["kind"] = s.kind_name();
  j["name"] = s.name;
  switch (s.kind) {
    case Stage::Kind::kFraming:
      j["window"] = s.window;
      j["hop"] = s.hop;
      break;
    case Stage::Kind::kNormalize:
    case Stage::Kind::kDenormalize:
      j["dim"] = s.mean.size(0);
      break;
    case Stage::Kind::kNetwork: {
      j["stateful"] = s.stateful();
      nlohmann::json layers = nlohmann::json::array();
      j["layers"] = layers_meta(s.layers);
      break;
    }
    case Stage::Kind::kContext:
      j["left"] = s.left;
      j["right"] = s.right;
      j["pad"] = s.zero_pad ? "zero" : "edge";
      break;
    case Stage::Kind::kWindowFilter:
      j["window"] = s.window;
      j["hop"] = s.hop;
      j["pad"] = "edge";
      if (std::any_of(s.layers.begin(), s.layers.end(), [](const Layer& l) { return l.int8; }))
        j["layers"] = layers_meta(s.layers);
      break;
    case Stage::Kind::kBlockOverlap:
      j["before"] = s.left;
      j["after"] = s.right;
      j["window"] = s.window;
      break;
    case Stage::Kind::kFillColumns:
      j["in"] = s.columns.size(0);
      j["out"] = s.values.size(0);
      break;
  }
  return j;
}

}  // namespace

torch::jit::Module build_module(const PipelineSpec& spec) {
  spec.validate();
  std::optional<EngineScope> engine;
  if (has_int8(spec)) {
    const auto e = find_engine(kInt8Engine);
    if (!e)
      throw UsageError(std::string("int8: this LibTorch has no '") + kInt8Engine + "' quantized engine (it has: " +
                       supported_engine_names() + ")");
    engine.emplace(*e);
  }
  torch::jit::Module root(class_name("MotionPipeline"));
  std::ostringstream src;
  src << "def forward(self, waveform: Tensor) -> Tensor:\n    x = waveform\n";
  for (size_t i = 0; i < spec.stages.size(); ++i) {
    const std::string name = "stage" + std::to_string(i);
    root.register_module(name, build_stage(spec, spec.stages[i], i));
    src << "    x = self." << name << ".forward(x)\n";
  }
  src << "    return x\n";
  root.define(src.str());
  root.eval();
  return root;
}

nlohmann::json make_meta(const PipelineSpec& spec) {
  spec.validate();
  nlohmann::json j;
  j["format"] = kFormatName;
  const bool int8 = has_int8(spec);
  j["format_version"] = int8 ? kFormatVersionInt8 : kFormatVersion;
  j["libmotion"] = ::motion::kVersion;
  j["torch"] = TORCH_VERSION;
  j["sample_rate"] = spec.sample_rate;
  j["fps"] = spec.fps;
  const int64_t dim = spec.output_dim();
  std::vector<std::string> channels = spec.channels;
  if (channels.empty())
    for (int64_t i = 0; i < dim; ++i) channels.push_back("c" + std::to_string(i));
  j["channels"] = channels;
  j["representation"] = spec.representation;
  j["output_dim"] = dim;
  j["latency_frames"] = spec.latency_frames();
  j["latency_s"] = spec.latency_seconds();
  // The shortest waveform that gives one frame: n * fps / sample_rate + 1e-6 >= 1.
  j["min_samples"] = static_cast<int64_t>(std::ceil((1.0 - 1e-6) * spec.sample_rate / spec.fps));
  nlohmann::json stages = nlohmann::json::array();
  for (const Stage& s : spec.stages) stages.push_back(stage_meta(s));
  j["stages"] = stages;
  j["info"] = spec.info;
  if (!spec.skeleton.empty()) {
    // Checked as a reader checks it: it parses and has every joint the channels drive.
    check_skeleton_joints(motion::parse_bvh(spec.skeleton, "<skeleton>"), rotvec_joints(channels, "<skeleton>"),
                          "<skeleton>");
    j["skeleton"] = {{"format", "bvh"}, {"format_version", kSkeletonFormatVersion}, {"bvh", spec.skeleton}};
  }
  if (int8)
    j["quantization"] = {{"scheme", "int8"},
                         {"engine", kInt8Engine},
                         {"op", "quantized::linear_dynamic"},
                         {"weights", "int8, symmetric, per tensor"},
                         {"activations", "uint8 in 0..127 (reduce_range), one fixed range per layer"}};
  return j;
}

void export_model(const PipelineSpec& spec, const std::string& path) {
  torch::jit::Module module = build_module(spec);
  const nlohmann::json meta = make_meta(spec);
  // A probe of a little over one post-filter window, exercising the edges of every stage.
  const int64_t hop = spec.stages[0].hop;
  const int64_t n = hop * (spec.latency_frames() + 7) + hop / 3;
  torch::Tensor probe = torch::sin(torch::arange(n, torch::kFloat32) * 0.05) * 0.3 +
                        torch::cos(torch::arange(n, torch::kFloat32) * 0.011) * 0.2;
  torch::NoGradGuard no_grad;
  const torch::Tensor expect = run_reference(spec, probe);
  const torch::Tensor got = module.forward({probe}).toTensor();
  // int8: the op may round an input within an ulp of a grid tie the other way than the
  // emulation, one grid step on one input; saturated or wrong products are far above this.
  const double atol = has_int8(spec) ? 1e-4 + 1e-3 * expect.abs().max().item<double>() : 1e-5;
  if (!got.sizes().equals(expect.sizes()) || !torch::allclose(got, expect, 1e-4, atol))
    throw ShapeError(std::string("export: the TorchScript module does not reproduce the C++ pipeline") +
                     (has_int8(spec) ? " (int8 layers emulated)" : "") + " (max difference " +
                     std::to_string((got - expect).abs().max().item<double>()) + ")");
  core::AtomicOutput out(path);
  torch::jit::ExtraFilesMap extra{{"meta.json", meta.dump(2)}};
  module.save(out.temp_path(), extra);
  out.commit();
}

Model Model::load(const std::string& path) {
  Model m;
  m.path_ = path;
  {
    std::ifstream probe(path, std::ios::binary);
    if (!probe) throw IoError(path, "cannot open the model file");
  }
  // meta.json first: an int8 model's weights are re-packed while the file loads, by the
  // engine its meta.json names, which must therefore be selected before.
  std::string text;
  try {
    caffe2::serialize::PyTorchStreamReader reader(path);
    if (reader.hasRecord("extra/meta.json")) {
      auto [data, size] = reader.getRecord("extra/meta.json");
      text.assign(static_cast<const char*>(data.get()), size);
    }
  } catch (const c10::Error& e) {
    std::string what = e.what_without_backtrace();
    if (auto nl = what.find('\n'); nl != std::string::npos) what = what.substr(0, nl);
    throw IoError(path, "not a TorchScript model file (" + what + ")");
  }
  if (text.empty()) throw IoError(path, "no meta.json in the model: not a libmotion model");
  try {
    m.meta_ = nlohmann::json::parse(text);
  } catch (const nlohmann::json::exception& e) {
    throw IoError(path, std::string("meta.json is not valid JSON: ") + e.what());
  }
  const nlohmann::json& j = m.meta_;
  if (!j.is_object() || !j.contains("format") || j["format"] != kFormatName)
    throw IoError(path, std::string("meta.json: format is not '") + kFormatName + "'");
  if (!j.contains("format_version") || !j["format_version"].is_number_integer())
    throw IoError(path, "meta.json: format_version is missing");
  const int version = j["format_version"].get<int>();
  if (version != kFormatVersion && version != kFormatVersionInt8)
    throw IoError(path, "meta.json: unknown format_version " + std::to_string(version) + " (libmotion " +
                            ::motion::kVersion + " reads versions " + std::to_string(kFormatVersion) + " and " +
                            std::to_string(kFormatVersionInt8) + ")");
  for (const char* key : {"sample_rate", "fps", "output_dim", "latency_frames"})
    if (!j.contains(key) || !j[key].is_number()) throw IoError(path, std::string("meta.json: '") + key + "' is missing or not a number");
  for (const char* key : {"channels", "stages"})
    if (!j.contains(key) || !j[key].is_array()) throw IoError(path, std::string("meta.json: '") + key + "' is missing or not a list");
  if (!j.contains("representation") || !j["representation"].is_string())
    throw IoError(path, "meta.json: 'representation' is missing");
  if (!(m.sample_rate() > 0) || !(m.fps() > 0) || !std::isfinite(m.sample_rate()) || !std::isfinite(m.fps()))
    throw IoError(path, "meta.json: sample_rate and fps must be positive and finite");
  // Whole numbers of a sane size, read as int64 by the accessors and the streamer.
  for (const char* key : {"output_dim", "latency_frames"})
    if (!j[key].is_number_integer() || j[key].get<int64_t>() < 0 || j[key].get<int64_t>() > (int64_t{1} << 24))
      throw IoError(path, std::string("meta.json: '") + key + "' must be a whole number in [0, 2^24]");
  if (static_cast<int64_t>(j["channels"].size()) != m.output_dim())
    throw IoError(path, "meta.json: channels do not match output_dim");
  for (const auto& c : j["channels"])
    if (!c.is_string()) throw IoError(path, "meta.json: every channel name must be a string");
  for (const auto& st : j["stages"])
    if (!st.is_object() || !st.contains("kind") || !st["kind"].is_string())
      throw IoError(path, "meta.json: every stage must be an object with a 'kind'");
  if (j.contains("skeleton")) {
    const nlohmann::json& k = j["skeleton"];
    if (!k.is_object() || k.value("format", "") != "bvh" || !k.contains("format_version") ||
        !k["format_version"].is_number_integer() || !k.contains("bvh") || !k["bvh"].is_string())
      throw IoError(path, "meta.json: 'skeleton' must be {\"format\": \"bvh\", \"format_version\", \"bvh\"}");
    if (k["format_version"].get<int>() != kSkeletonFormatVersion)
      throw IoError(path, "meta.json: unknown skeleton format_version " + std::to_string(k["format_version"].get<int>()) +
                              " (libmotion " + ::motion::kVersion + " reads version " +
                              std::to_string(kSkeletonFormatVersion) + ")");
    try {
      check_skeleton_joints(model_skeleton(m), rotvec_joints(m.channels(), path), path + " (meta.json skeleton)");
    } catch (const IoError&) {
      throw;
    } catch (const Error& e) {
      throw IoError(path, std::string("meta.json: bad skeleton: ") + e.what());
    }
  }
  std::optional<EngineScope> engine;
  if (version == kFormatVersionInt8) {
    if (!j.contains("quantization") || !j["quantization"].is_object() || !j["quantization"].contains("engine") ||
        !j["quantization"]["engine"].is_string())
      throw IoError(path, "meta.json: format_version 2 (int8) without 'quantization.engine'");
    const std::string name = j["quantization"]["engine"].get<std::string>();
    const auto e = find_engine(name);
    if (!e)
      throw IoError(path, "meta.json: the model is quantized for the '" + name +
                              "' engine, which this LibTorch lacks (it has: " + supported_engine_names() +
                              "); export the fp32 model with --quantize int8 again on this machine");
    if (name != kInt8Engine)
      throw IoError(path, "meta.json: the model is quantized for the '" + name + "' engine; libmotion " +
                              ::motion::kVersion + " makes and runs int8 models for '" + kInt8Engine +
                              "' (its weight and activation ranges are chosen for it)");
    engine.emplace(*e);
  } else if (j.contains("quantization")) {
    throw IoError(path, "meta.json: 'quantization' in a format_version 1 (float) model");
  }
  torch::jit::ExtraFilesMap extra;
  try {
    m.module_ = torch::jit::load(path, torch::kCPU, extra);
  } catch (const c10::Error& e) {
    std::string what = e.what_without_backtrace();
    if (auto nl = what.find('\n'); nl != std::string::npos) what = what.substr(0, nl);
    throw IoError(path, "not a TorchScript model file (" + what + ")");
  }
  m.module_.eval();
  return m;
}

std::vector<std::string> Model::channels() const { return meta_.at("channels").get<std::vector<std::string>>(); }

torch::Tensor Model::forward(const torch::Tensor& waveform) const {
  if (!waveform.defined() || waveform.dim() != 1)
    throw ShapeError(path_ + ": the waveform must be 1-D (mono samples)");
  torch::NoGradGuard no_grad;
  try {
    torch::Tensor out = const_cast<torch::jit::Module&>(module_).forward({waveform.to(torch::kFloat32)}).toTensor();
    if (out.dim() != 2 || out.size(1) != output_dim())
      throw IoError(path_, "the file's module gives frames of shape " + c10::str(out.sizes()) +
                               ", its meta.json output_dim is " + std::to_string(output_dim()));
    return out;
  } catch (const std::exception& e) {
    // TorchScript raises our asserts as "...AssertionError: libmotion model: <message>".
    std::string what = e.what();
    const auto pos = what.rfind("libmotion model: ");
    if (pos != std::string::npos) {
      what = what.substr(pos + 17);
      if (auto nl = what.find('\n'); nl != std::string::npos) what = what.substr(0, nl);
      throw ShapeError(path_ + ": " + what);
    }
    throw;
  }
}

}  // namespace motion::exporting
