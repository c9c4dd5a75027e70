#include "libmotion/export/spec_io.h"

#include <torch/torch.h>

#include <cmath>
#include <filesystem>
#include <system_error>

#include "libmotion/core/config.h"
#include "libmotion/core/error.h"
#include "libmotion/core/tensor_io.h"

namespace motion::exporting {

namespace {

struct Reader {
  std::filesystem::path dir;

  torch::Tensor tensor(const core::ConfigNode& node, const std::string& key) const {
    const std::string rel = node.required<std::string>(key);
    const std::filesystem::path p = dir / rel;
    std::error_code ec;  // a name the system refuses (too long, no access) as well
    if (!std::filesystem::exists(p, ec)) node.fail(key, "no such file: " + p.string());
    try {
      return core::read_npy(p.string()).to(torch::kFloat32);
    } catch (const Error& e) {
      node.fail(key, e.what());
    }
  }

  std::vector<Layer> layers(const core::ConfigNode& node) const {
    const core::ConfigNode list = node.child("layers");
    if (!list.defined() || !list.is_sequence()) node.fail("layers", "a list of layers is required");
    std::vector<Layer> out;
    for (const core::ConfigNode& l : list.elements()) {
      const std::string type = l.required<std::string>("type");
      if (type == "dense") {
        l.check_keys({"type", "weight", "bias", "activation"});
        std::string act = "identity";
        l.get("activation", act);
        if (act == "linear") act = "identity";
        out.push_back(Layer::dense(tensor(l, "weight"), l.has("bias") ? tensor(l, "bias") : torch::Tensor(), act));
      } else if (type == "lstm") {
        l.check_keys({"type", "w_ih", "w_hh", "b_ih", "b_hh"});
        out.push_back(Layer::lstm(tensor(l, "w_ih"), tensor(l, "w_hh"), tensor(l, "b_ih"), tensor(l, "b_hh")));
      } else {
        l.fail("type", "unknown layer type '" + type + "' (dense, lstm)");
      }
    }
    return out;
  }
};

}  // namespace

torch::Tensor sine2_weights(int64_t window) {
  return torch::sin((torch::arange(window, torch::kFloat64) + 0.5) * (M_PI / static_cast<double>(window)))
      .pow(2)
      .to(torch::kFloat32);
}

PipelineSpec read_pipeline_file(const std::string& yaml_path) {
  const core::ConfigNode root = core::ConfigNode::load_file(yaml_path);
  root.check_keys({"sample_rate", "fps", "channels", "representation", "info", "stages"});
  Reader r{std::filesystem::path(yaml_path).parent_path()};
  PipelineSpec spec;
  spec.sample_rate = root.required<double>("sample_rate");
  spec.fps = root.required<double>("fps");
  root.get("channels", spec.channels);  // none: the export names them c0, c1, ... (model.cpp)
  root.get("representation", spec.representation);
  if (root.has("info")) {
    // The info block is free YAML; store it as text-valued JSON.
    spec.info = nlohmann::json{{"yaml", root.child("info").dump()}};
  }
  const core::ConfigNode stages = root.child("stages");
  if (!stages.defined() || !stages.is_sequence()) root.fail("stages", "a list of stages is required");
  for (const core::ConfigNode& s : stages.elements()) {
    const std::string kind = s.required<std::string>("kind");
    std::string name;
    s.get("name", name);
    if (kind == "framing") {
      s.check_keys({"kind", "name", "window"});
      const double hop = spec.sample_rate / spec.fps;
      if (std::abs(hop - std::round(hop)) > 1e-9) s.fail("kind", "sample_rate / fps must be an integer hop");
      spec.stages.push_back(Stage::framing(s.required<int64_t>("window"), std::llround(hop)));
    } else if (kind == "normalize" || kind == "denormalize") {
      s.check_keys({"kind", "name", "mean", "std"});
      if (name.empty()) name = kind;
      spec.stages.push_back(kind == "normalize" ? Stage::normalize(r.tensor(s, "mean"), r.tensor(s, "std"), name)
                                                : Stage::denormalize(r.tensor(s, "mean"), r.tensor(s, "std"), name));
    } else if (kind == "network") {
      s.check_keys({"kind", "name", "layers"});
      spec.stages.push_back(Stage::network(r.layers(s), name.empty() ? "network" : name));
    } else if (kind == "context") {
      s.check_keys({"kind", "name", "left", "right", "pad"});
      std::string pad = "edge";
      s.get("pad", pad);
      if (pad != "edge" && pad != "zero") s.fail("pad", "must be edge or zero");
      spec.stages.push_back(Stage::context(s.required<int64_t>("left"), s.required<int64_t>("right"), pad == "zero"));
    } else if (kind == "window_filter") {
      s.check_keys({"kind", "name", "window", "hop", "weights", "layers"});
      const int64_t window = s.required<int64_t>("window");
      // Bounded before the weights are made from it (the streamer's bound on a stage size).
      if (window < 1 || window > (int64_t{1} << 24)) s.fail("window", "must be a whole number in [1, 2^24]");
      std::string weights = "sine2";
      s.get("weights", weights);
      torch::Tensor w;
      if (weights == "sine2") w = sine2_weights(window);
      else if (weights == "uniform") w = torch::ones({window});
      else w = r.tensor(s, "weights");
      spec.stages.push_back(Stage::window_filter(window, s.required<int64_t>("hop"), r.layers(s), w,
                                                 name.empty() ? "postfilter" : name));
    } else {
      s.fail("kind", "unknown stage kind '" + kind + "' (framing, normalize, denormalize, network, context, window_filter)");
    }
  }
  try {
    spec.validate();
  } catch (const ShapeError& e) {
    throw ConfigError(yaml_path, 0, "stages", e.what());
  }
  return spec;
}

}  // namespace motion::exporting
