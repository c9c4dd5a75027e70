#pragma once
// From trained networks of libmotion to an exported pipeline (pipeline.h), and from a run
// directory to a model file (`motion export --run`, docs/export.md "Run directories").
//
// The waveform head-motion system of SPEC §3 (thesis ch. 3 and 4): raw 4 kHz waveform frames
// -> standardise -> CCCAE encoder -> standardise the embedding -> context +-C (edge frames
// repeated, as in training) -> regressor M / MR / MR2 -> learned post-filter with sin^2
// overlap-add -> de-standardise to the dataset's units.
//
// A run directory holding such a system (a recipe's per-subject folder, e.g.
// RUN/models/<subject>/) contains
//   export.yaml                  the manifest written by write_run_manifest():
//     format: libmotion-export-run      format_version: 1
//     system: waveform_head
//     sample_rate: 4000   fps: 100   channels: [rx, ry, rz]   representation: rotvec
//     encoder:    {dir: cccae30,    model: {type: cccae, ...}}      # architecture (nn/factory.h)
//     regressor:  {dir: M_CCCAE,    model: {type: regressor, ...}}
//     postfilter: {dir: postfilter, model: {type: postfilter, ...}}
//     normalizers: {wave: normalizers/wave, embedding: normalizers/embedding,
//                   motion: normalizers/motion}
//     info: {...}                       # free provenance, copied to meta.json
//   <dir>/model.pt               final weights of each network (train::save_weights)
//   <prefix>_mean.npy, <prefix>_std.npy   each normaliser's statistics ([D] float64)
// Paths are relative to the run directory.
#include <torch/types.h>

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/export/pipeline.h"
#include "libmotion/nn/network.h"
#include "libmotion/train/dataset.h"

namespace motion::exporting {

inline constexpr const char* kRunManifest = "export.yaml";
inline constexpr const char* kRunFormatName = "libmotion-export-run";
inline constexpr int kRunFormatVersion = 1;

// The layers of a trained network in the pipeline's form (weights copied, eval semantics):
//   CCCAE (nn/cccae.h)      its encoder's dense layers (hidden activation, then the
//                           bottleneck activation); context must be 0;
//   post-filter AE          the dense layers of its window network [N * D] -> [N * D];
//   regressor M / MR / MR2  hidden dense or LSTM layers in order (dense ones with the
//                           regressor's activation, LSTM ones without), then the linear output
//                           layer; pre-training heads are left out.
// ShapeError naming the network kind for anything else.
std::vector<Layer> network_layers(nn::NetworkImpl& net);

// The trained pieces of a waveform head-motion system.
struct WaveformHeadSystem {
  std::shared_ptr<nn::NetworkImpl> encoder, regressor, postfilter;  // cccae, regressor, postfilter
  train::Standardizer wave_norm, embedding_norm, motion_norm;
  double sample_rate = 4000;  // Hz of the waveform frames (the encoder's input_dim samples each)
  double fps = 100;
  std::vector<std::string> channels{"rx", "ry", "rz"};
  std::string representation = "rotvec";
  nlohmann::json info = nlohmann::json::object();
};

// The pipeline of such a system (validated). ShapeError when the pieces do not chain
// (normaliser sizes, encoder width vs regressor feature_dim, regressor output vs post-filter
// dim, channel count); UsageError for a wrong network kind.
PipelineSpec waveform_head_pipeline(const WaveformHeadSystem& system);

// The description of a run directory's system, as in export.yaml.
struct RunManifest {
  std::string encoder_dir, regressor_dir, postfilter_dir;            // relative to the run dir
  core::ConfigNode encoder_model, regressor_model, postfilter_model;  // architectures
  std::string wave_norm = "normalizers/wave", embedding_norm = "normalizers/embedding",
              motion_norm = "normalizers/motion";  // prefixes of <prefix>_mean/_std.npy
  double sample_rate = 4000, fps = 100;
  std::vector<std::string> channels{"rx", "ry", "rz"};
  std::string representation = "rotvec";
  nlohmann::json info = nlohmann::json::object();
};

// Writes export.yaml and the three normalisers into `run_dir` (atomically, each file). The
// network folders (with model.pt) must exist already: IoError naming the missing file.
void write_run_manifest(const std::string& run_dir, const RunManifest& manifest,
                        const train::Standardizer& wave_norm,
                        const train::Standardizer& embedding_norm,
                        const train::Standardizer& motion_norm);

// Reads export.yaml of `run_dir` (ConfigError with file, line and key for a bad manifest;
// IoError naming the run dir when there is none) and loads every piece it names (IoError
// naming the missing or unreadable file).
RunManifest read_run_manifest(const std::string& run_dir);
WaveformHeadSystem load_run(const std::string& run_dir);

// load_run + waveform_head_pipeline + export_model(spec, out_path). The file's meta.json info
// gets the run dir and the manifest's info. Returns {"model", "latency_s", "frames_checked",
// "max_abs_diff_vs_reference"}: the saved file reloaded and compared with run_reference on
// 5 s of a test signal.
nlohmann::json export_run(const std::string& run_dir, const std::string& out_path);

}  // namespace motion::exporting
