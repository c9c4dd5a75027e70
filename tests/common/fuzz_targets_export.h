#pragma once
// What the libFuzzer harnesses of the exported-model loader and the serve protocol
// (fuzz/model.cpp, fuzz/serve.cpp; docs/fuzzing.md) do with one input, shared with the default
// tests that replay their seeds and regression inputs (tests/fuzz/replay_test.cpp, inputs in
// tests/fixtures/fuzz/{model,serve}/). The rules are those of common/fuzz_targets.h: only a
// ::motion::Error may reject an input.
#include <caffe2/serialize/inline_container.h>
#include <torch/torch.h>

#include <nlohmann/json.hpp>

#include <cstdint>
#include <string>
#include <utility>
#include <vector>

#include "common/fuzz_targets.h"
#include "export/test_specs.h"
#include "libmotion/core/error.h"
#include "libmotion/core/config.h"
#include "libmotion/core/normalizer.h"
#include "libmotion/export/from_run.h"
#include "libmotion/export/model.h"
#include "libmotion/export/skeleton.h"
#include "libmotion/export/spec_io.h"
#include "libmotion/export/stream.h"
#include "libmotion/serve/client.h"
#include "libmotion/serve/session.h"
#include "libmotion/nn/factory.h"
#include "libmotion/nn/weights.h"

namespace motion::fuzz {

// A small head model of the thesis's shape (tests/export/test_specs.h), exported once per
// process into `scratch`, and its archive's records (all but meta.json and the version record,
// which the writer adds), to be written again around a fuzzed meta.json.
struct BaseModel {
  std::string path;
  uint64_t version = 0;
  std::vector<std::pair<std::string, std::string>> records;
};

inline const BaseModel& base_model(const std::string& scratch) {
  static const BaseModel base = [&] {
    BaseModel b;
    b.path = scratch + "/base.pt";
    torch::manual_seed(5);
    ::motion::exporting::export_model(::motion::test::small_spec(false, 3, 4), b.path);
    caffe2::serialize::PyTorchStreamReader reader(b.path);
    b.version = reader.version();
    for (const std::string& name : reader.getAllRecords()) {
      if (name == "extra/meta.json" || name == "version" || name == ".data/version") continue;
      auto [data, size] = reader.getRecord(name);
      b.records.emplace_back(name, std::string(static_cast<const char*>(data.get()), size));
    }
    return b;
  }();
  return base;
}

// A model that loaded: every accessor answers, the skeleton (if any) parses, and the file
// streams 0.3 s of a test signal into frames of output_dim() values.
inline void exercise_model(const ::motion::exporting::Model& m) {
  const auto channels = m.channels();
  if (static_cast<int64_t>(channels.size()) != m.output_dim())
    throw Finding("a loaded model's channels and output_dim differ");
  (void)m.sample_rate();
  (void)m.fps();
  (void)m.representation();
  if (m.has_skeleton()) (void)::motion::exporting::model_skeleton(m);
  ::motion::exporting::Streamer s(m);
  const torch::Tensor probe = ::motion::test::test_waveform(1200);
  torch::Tensor a = s.push(probe.slice(0, 0, 700));
  torch::Tensor b = s.push(probe.slice(0, 700));
  torch::Tensor c = s.finish();
  for (const auto& t : {a, b, c})
    if (t.dim() != 2 || t.size(1) != m.output_dim())
      throw Finding("a loaded model streamed frames of another width than its output_dim");
}

// The base model's archive written to `path` with `meta` as its meta.json.
inline void write_model_with_meta(const std::string& path, const uint8_t* meta, size_t size, const std::string& scratch) {
  const BaseModel& base = base_model(scratch);
  caffe2::serialize::PyTorchStreamWriter writer(path);
  writer.setMinVersion(base.version);
  for (const auto& [name, bytes] : base.records) writer.writeRecord(name, bytes.data(), bytes.size());
  writer.writeRecord("extra/meta.json", meta, size);
  writer.writeEndOfFile();
}

// meta.json of an exported model: the base model's archive written again with the input as its
// meta.json, then loaded with exporting::Model::load as a user's file would be.
inline void model_meta(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string path = scratch + "/input.pt";
  write_model_with_meta(path, data, size, scratch);
  ::motion::exporting::Model m;
  try {
    m = ::motion::exporting::Model::load(path);
  } catch (const ::motion::Error&) {
    return;
  }
  try {
    exercise_model(m);
  } catch (const ::motion::Error&) {
  }
}

// The models a fuzzed session may ask for: the base model under the name "m".
inline const std::vector<::motion::serve::ModelEntry>& serve_models(const std::string& scratch) {
  static const std::vector<::motion::serve::ModelEntry> models =
      ::motion::serve::load_models({"m=" + base_model(scratch).path});
  return models;
}

// Every message a session sends must be one its clients read: frames through the client's
// parser (serve/client.h), the others as JSON objects with a "type".
inline void check_outgoing(const ::motion::serve::Message& m) {
  if (m.binary) {
    (void)::motion::serve::parse_frames(m);
    return;
  }
  const auto j = nlohmann::json::parse(m.payload);  // a parse error here is a finding
  if (!j.is_object() || !j.contains("type") || !j["type"].is_string())
    throw Finding("a session sent a text message without a type: " + m.payload.substr(0, 200));
  if (j["type"] == "frames") (void)::motion::serve::parse_frames(m);
}

// The serve protocol (serve/session.h): the input is a connection's messages, each one byte
// (even: text, odd: binary PCM), a 16-bit little-endian length and that many bytes (cut short at
// the input's end). They go to one Session as the server hands them over; a ProtocolError
// ends the connection, as the server closes it. Then the session is finished (what a drain or
// a disconnect does). Finally the whole input goes to the client's frame parser as a server's
// binary message and as a text one (a client reads what a stranger's server sends).
inline void serve_session(const uint8_t* data, size_t size, const std::string& scratch) {
  const auto& models = serve_models(scratch);
  {
    ::motion::serve::SessionLimits limits;
    ::motion::serve::Session s(models, 1, limits);
    size_t pos = 0;
    try {
      while (pos + 3 <= size) {
        const bool binary = (data[pos] & 1) != 0;
        const size_t len = std::min<size_t>(data[pos + 1] | (static_cast<size_t>(data[pos + 2]) << 8), size - pos - 3);
        const uint8_t* payload = data + pos + 3;
        pos += 3 + len;
        if (binary) {
          check_outgoing(s.on_audio(payload, len));
        } else {
          for (const auto& m : s.on_text(std::string(reinterpret_cast<const char*>(payload), len))) check_outgoing(m);
        }
      }
      for (const auto& m : s.finish("fuzz")) check_outgoing(m);
    } catch (const ::motion::serve::ProtocolError&) {
      (void)::motion::serve::error_message("closing");
    }
  }
  for (bool binary : {true, false}) {
    try {
      (void)::motion::serve::parse_frames({binary, std::string(reinterpret_cast<const char*>(data), size)});
    } catch (const ::motion::Error&) {
    }
  }
}

// A run directory of small untrained networks (the recipes' architectures at smaller sizes,
// as tests/export/from_run_test.cpp lays them down), made once per process in `scratch`:
// cccae6/, M_CCCAE/, MR_CCCAE/ and postfilter/ with model.pt, and the three normalisers.
inline const std::string& head_run_dir(const std::string& scratch) {
  static const std::string dir = [&] {
    namespace ex = ::motion::exporting;
    const std::string d = scratch + "/run";
    std::filesystem::create_directories(d);
    torch::manual_seed(10);
    const auto node = [](const char* text) { return ::motion::core::ConfigNode::load_string(text, "architecture"); };
    const std::pair<const char*, const char*> nets[] = {
        {"cccae6", "{type: cccae, input_dim: 100, hidden: [16], bottleneck: 6, activation: tanh, "
                   "bottleneck_activation: linear, alpha: 1.0}"},
        {"M_CCCAE", "{type: regressor, feature_dim: 6, context: 3, output_dim: 3, hidden: [12, 8], activation: relu}"},
        {"MR_CCCAE", "{type: regressor, feature_dim: 6, context: 3, output_dim: 3, hidden: [lstm12, 8], activation: tanh}"},
        {"postfilter", "{type: postfilter, window: 10, hop: 5, dim: 3, hidden: [16], bottleneck: 8, activation: tanh}"}};
    for (const auto& [sub, arch] : nets) {
      std::filesystem::create_directories(d + "/" + sub);
      ::motion::nn::save_weights(*::motion::nn::build_network(node(arch)), d + "/" + sub + "/model.pt");
    }
    const auto norm = [](int64_t n) {
      return ::motion::core::Normalizer(torch::randn({n}, torch::kFloat64) * 0.1, torch::rand({n}, torch::kFloat64) + 0.5);
    };
    ex::RunManifest m;
    m.encoder_dir = "cccae6";
    m.regressor_dir = "M_CCCAE";
    m.postfilter_dir = "postfilter";
    m.encoder_model = node(nets[0].second);
    m.regressor_model = node(nets[1].second);
    m.postfilter_model = node(nets[3].second);
    ex::write_run_manifest(d, m, norm(100), norm(6), norm(3));
    return d;
  }();
  return dir;
}

// A pipeline a reader accepted runs (run_reference on 0.3 s of a test signal) into frames of
// one value per channel (of output_dim() values when it names none: the export then names them
// c0, c1, ...), or refuses the signal with a ::motion::Error.
inline void check_runs(const ::motion::exporting::PipelineSpec& spec, const std::string& what) {
  torch::Tensor out;
  try {
    out = ::motion::exporting::run_reference(spec, ::motion::test::test_waveform(1200));
  } catch (const ::motion::Error&) {
    return;
  }
  const int64_t width = spec.channels.empty() ? spec.output_dim() : static_cast<int64_t>(spec.channels.size());
  if (out.dim() != 2 || out.size(1) != width)
    throw Finding(what + " gave frames of another width than its channels");
}

// A run directory's export.yaml (export/from_run.h): the input replaces the manifest of the
// run directory above, which exporting::run_pipeline then loads as `motion export --run` does;
// a pipeline it accepts must run (run_reference on 0.3 s of a test signal) into frames of one
// value per channel.
inline void run_manifest(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string& dir = head_run_dir(scratch);
  write_bytes(dir + "/" + ::motion::exporting::kRunManifest, data, size);
  ::motion::exporting::PipelineSpec spec;
  try {
    spec = ::motion::exporting::run_pipeline(dir);
  } catch (const ::motion::Error&) {
    return;
  }
  check_runs(spec, "a run directory's pipeline");
}

// A pipeline file (`motion export --pipeline`, export/spec_io.h): the input is the YAML, read
// with exporting::read_pipeline_file from a folder of small NPY tensors made once per process
// (pipeline_dir below); it may refuse only with a ::motion::Error, and a pipeline it accepts
// must run (run_reference on 0.3 s of a test signal) into frames of one value per channel.
inline const std::string& pipeline_dir(const std::string& scratch) {
  static const std::string dir = [&] {
    const std::string d = scratch + "/pipeline";
    std::filesystem::create_directories(d);
    torch::manual_seed(11);
    // name -> shape: the head pipeline of tests/export/make_pipeline.py at its sizes (100-sample
    // frames, a 5-value embedding, +-25 frames of context, a 50/25 post-filter over 3 channels),
    // with an LSTM regressor's tensors beside the dense one's.
    const std::pair<const char*, std::vector<int64_t>> tensors[] = {
        {"in_mean", {100}},   {"in_std", {100}},      {"enc0_w", {16, 100}},  {"enc0_b", {16}},
        {"enc1_w", {5, 16}},  {"enc1_b", {5}},        {"emb_mean", {5}},      {"emb_std", {5}},
        {"reg0_w", {24, 255}}, {"reg0_b", {24}},      {"reg1_w", {8, 24}},    {"reg1_b", {8}},
        {"lstm_w_ih", {48, 255}}, {"lstm_w_hh", {48, 12}}, {"lstm_b_ih", {48}}, {"lstm_b_hh", {48}},
        {"lreg1_w", {8, 12}}, {"reg2_w", {3, 8}},     {"reg2_b", {3}},        {"pf0_w", {16, 150}},
        {"pf0_b", {16}},      {"pf1_w", {150, 16}},   {"pf1_b", {150}},       {"out_mean", {3}},
        {"out_std", {3}},     {"win50", {50}}};
    for (const auto& [name, shape] : tensors) {
      torch::Tensor t = torch::randn(shape, torch::kFloat32) * 0.2;
      const std::string n = name;
      if (n.find("std") != std::string::npos || n == "win50") t = t.abs() + 0.1;
      ::motion::core::write_npy(d + "/" + n + ".npy", t);
    }
    return d;
  }();
  return dir;
}

inline void pipeline_file(const uint8_t* data, size_t size, const std::string& scratch) {
  const std::string path = pipeline_dir(scratch) + "/pipeline.yaml";
  write_bytes(path, data, size);
  ::motion::exporting::PipelineSpec spec;
  try {
    spec = ::motion::exporting::read_pipeline_file(path);
  } catch (const ::motion::Error&) {
    return;
  }
  check_runs(spec, "a pipeline file's pipeline");
}

}  // namespace motion::fuzz
