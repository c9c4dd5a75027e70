#include "libmotion/nn/factory.h"

#include <torch/torch.h>

#include "libmotion/nn/cccae.h"
#include "libmotion/nn/double_dcccae.h"
#include "libmotion/nn/frame_to_sequence.h"
#include "libmotion/nn/postfilter.h"
#include "libmotion/nn/regressor.h"

namespace motion::nn {
namespace {

Activation activation_at(const core::ConfigNode& n, const std::string& key, Activation dflt) {
  std::string s;
  if (!n.get(key, s)) return dflt;
  try {
    return parse_activation(s);
  } catch (const UsageError& e) {
    n.fail(key, e.what());
  }
}

Reconstruction reconstruction_at(const core::ConfigNode& n, const std::string& key,
                                 Reconstruction dflt) {
  std::string s;
  if (!n.get(key, s)) return dflt;
  try {
    return reconstruction_from_string(s);
  } catch (const UsageError& e) {
    n.fail(key, e.what());
  }
}

WaveView wave_view_at(const core::ConfigNode& n, const std::string& key, WaveView dflt) {
  std::string s;
  if (!n.get(key, s)) return dflt;
  try {
    return wave_view_from_string(s);
  } catch (const UsageError& e) {
    n.fail(key, e.what());
  }
}

CcaLossOptions cca_at(const core::ConfigNode& n, const std::string& key) {
  CcaLossOptions o;
  auto c = n.child(key);
  if (!c.defined()) return o;
  c.check_keys({"k", "r1", "r2"});
  c.get("k", o.k);
  c.get("r1", o.r1);
  c.get("r2", o.r2);
  if (o.k < 0) c.fail("k", "must be >= 0");
  if (o.r1 < 0 || o.r2 < 0) c.fail("r1", "regularisers must be >= 0");
  return o;
}

template <class T>
void set_if(const core::ConfigNode& n, const std::string& key, T& field) {
  n.get(key, field);
}

std::vector<LayerSpec> layers_at(const core::ConfigNode& n, const std::string& key,
                                 std::vector<LayerSpec> dflt) {
  auto c = n.child(key);
  if (!c.defined()) return dflt;
  if (!c.is_sequence()) n.fail(key, "expected a sequence of layer sizes");
  std::vector<LayerSpec> out;
  for (const auto& e : c.elements()) {
    auto s = e.as<std::string>();
    try {
      if (s.rfind("lstm", 0) == 0) {
        size_t pos = 0;
        auto v = std::stoll(s.substr(4), &pos);
        if (pos != s.size() - 4 || v <= 0) throw std::invalid_argument(s);
        out.push_back(LayerSpec::lstm(v));
      } else {
        size_t pos = 0;
        auto v = std::stoll(s, &pos);
        if (pos != s.size() || v <= 0) throw std::invalid_argument(s);
        out.push_back(LayerSpec::linear(v));
      }
    } catch (const std::exception&) {
      e.fail("", "expected a positive layer size or lstmN, got '" + s + "'");
    }
  }
  return out;
}

std::shared_ptr<NetworkImpl> build_cccae(const core::ConfigNode& n) {
  n.check_keys({"type", "input_dim", "hidden", "bottleneck", "activation",
                "bottleneck_activation", "alpha", "reconstruction", "cca", "dropout", "context",
                "target_context"});
  CccaeOptions o(n.required<int64_t>("input_dim"));
  set_if(n, "hidden", o.hidden());
  set_if(n, "bottleneck", o.bottleneck());
  o.activation(activation_at(n, "activation", o.activation()));
  o.bottleneck_activation(activation_at(n, "bottleneck_activation", o.bottleneck_activation()));
  set_if(n, "alpha", o.alpha());
  o.reconstruction(reconstruction_at(n, "reconstruction", o.reconstruction()));
  o.cca(cca_at(n, "cca"));
  set_if(n, "dropout", o.dropout());
  set_if(n, "context", o.context());
  set_if(n, "target_context", o.target_context());
  return std::make_shared<CccaeImpl>(o);
}

std::shared_ptr<NetworkImpl> build_dcccae(const core::ConfigNode& n) {
  n.check_keys({"type", "wave_frame_dim", "wave_context", "wave_hidden", "wave_embedding",
                "motion_dim", "motion_frames", "motion_hidden", "motion_embedding", "activation",
                "alpha_wave", "alpha_motion", "beta_embedding", "cca", "reconstruction",
                "wave_view"});
  DoubleDcccaeOptions o;
  set_if(n, "wave_frame_dim", o.wave_frame_dim());
  set_if(n, "wave_context", o.wave_context());
  set_if(n, "wave_hidden", o.wave_hidden());
  set_if(n, "wave_embedding", o.wave_embedding());
  set_if(n, "motion_dim", o.motion_dim());
  set_if(n, "motion_frames", o.motion_frames());
  set_if(n, "motion_hidden", o.motion_hidden());
  set_if(n, "motion_embedding", o.motion_embedding());
  o.activation(activation_at(n, "activation", o.activation()));
  set_if(n, "alpha_wave", o.alpha_wave());
  set_if(n, "alpha_motion", o.alpha_motion());
  set_if(n, "beta_embedding", o.beta_embedding());
  o.cca(cca_at(n, "cca"));
  o.reconstruction(reconstruction_at(n, "reconstruction", o.reconstruction()));
  o.wave_view(wave_view_at(n, "wave_view", o.wave_view()));
  return std::make_shared<DoubleDcccaeImpl>(o);
}

std::shared_ptr<NetworkImpl> build_regressor(const core::ConfigNode& n) {
  n.check_keys({"type", "feature_dim", "context", "output_dim", "output_context", "hidden", "activation",
                "dropout", "sequence_length"});
  RegressorOptions o(n.required<int64_t>("feature_dim"));
  set_if(n, "context", o.context());
  set_if(n, "output_dim", o.output_dim());
  set_if(n, "output_context", o.output_context());
  o.hidden(layers_at(n, "hidden", o.hidden()));
  o.activation(activation_at(n, "activation", o.activation()));
  set_if(n, "dropout", o.dropout());
  set_if(n, "sequence_length", o.sequence_length());
  return std::make_shared<RegressorImpl>(o);
}

std::shared_ptr<NetworkImpl> build_f2s(const core::ConfigNode& n) {
  n.check_keys({"type", "wave_embedding", "hidden", "motion_embedding", "decoder_hidden",
                "motion_dim", "motion_frames", "activation", "train_decoder"});
  FrameToSequenceOptions o;
  set_if(n, "wave_embedding", o.wave_embedding());
  set_if(n, "hidden", o.hidden());
  set_if(n, "motion_embedding", o.motion_embedding());
  set_if(n, "decoder_hidden", o.decoder_hidden());
  set_if(n, "motion_dim", o.motion_dim());
  set_if(n, "motion_frames", o.motion_frames());
  o.activation(activation_at(n, "activation", o.activation()));
  set_if(n, "train_decoder", o.train_decoder());
  return std::make_shared<FrameToSequenceImpl>(o);
}

std::shared_ptr<NetworkImpl> build_postfilter(const core::ConfigNode& n) {
  n.check_keys({"type", "window", "hop", "dim", "hidden", "bottleneck", "activation",
                "input_noise"});
  PostFilterOptions o;
  set_if(n, "window", o.window());
  set_if(n, "hop", o.hop());
  set_if(n, "dim", o.dim());
  set_if(n, "hidden", o.hidden());
  set_if(n, "bottleneck", o.bottleneck());
  o.activation(activation_at(n, "activation", o.activation()));
  set_if(n, "input_noise", o.input_noise());
  return std::make_shared<PostFilterAeImpl>(o);
}

}  // namespace

std::shared_ptr<NetworkImpl> build_network(const core::ConfigNode& node) {
  if (!node.is_map()) node.fail("", "a model definition must be a map with a 'type'");
  const auto type = node.required<std::string>("type");
  try {
    if (type == "cccae") return build_cccae(node);
    if (type == "double_dcccae") return build_dcccae(node);
    if (type == "regressor") return build_regressor(node);
    if (type == "frame_to_sequence") return build_f2s(node);
    if (type == "postfilter") return build_postfilter(node);
  } catch (const ConfigError&) {
    throw;
  } catch (const Error& e) {
    node.fail("", e.what());  // option validation: locate it at the model node
  }
  node.fail("type", "unknown network type '" + type +
                        "' (expected cccae, double_dcccae, regressor, frame_to_sequence or "
                        "postfilter)");
}

std::shared_ptr<NetworkImpl> build_network_file(const std::string& path) {
  return build_network(core::ConfigNode::load_file(path));
}

}  // namespace motion::nn
