#pragma once
// From trained networks of libmotion to an exported pipeline (pipeline.h), and from a run
// directory to a model file (`motion export --run`, docs/export.md "Run directories").
//
// The waveform head-motion system of thesis ch. 3 and 4: raw 4 kHz waveform frames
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
//   <dir>/model.pt               final weights of each network (nn::save_weights)
//   <prefix>_mean.npy, <prefix>_std.npy   each normaliser's statistics ([D] float64; std > 0)
// Paths are relative to the run directory.
//
// The chapter-5 body system (thesis ch. 5, the D-DCCCAE "7to7" system; `system: body_ddcccae`):
// waveform frames -> standardise -> stack t-c .. t+c (edge frames repeated) -> the double
// DCCCAE's wave encoder -> standardise the embedding -> frame-to-sequence FNN and motion decoder
// (a block of F frames per frame) -> overlap-add of the blocks -> learned post-filter ->
// de-standardise the modelled columns -> every motion column (unmodelled ones keep their
// training value). Its manifest has the keys above with
//     system: body_ddcccae
//     channels: [Spine_rx, Spine_ry, ...]            # every motion column, "<joint>_rx/_ry/_rz"
//     encoder:    {dir: ..., model: {type: double_dcccae, ...}}
//     regressor:  {dir: ..., model: {type: frame_to_sequence, ...}}
//     postfilter: {dir: ..., model: {type: postfilter, ...}}
//     columns: {modelled: [Spine_rx, ...], values: normalizers/columns.npy}
//     skeleton: skeleton.bvh                          # optional: the BVH the channels drive
// where `modelled` lists the columns the networks predict (in their order, a subset of
// channels) and `values` ([D] float64, one per channel) the value of every other column;
// `skeleton` (relative to the run directory) is recorded in the exported file's meta.json
// (skeleton_text of model.h: hierarchy and first frame), so that the file alone can write BVH
// and drive the live page (docs/serve.md).
#include <torch/types.h>

#include <nlohmann/json.hpp>

#include <string>
#include <vector>

#include "libmotion/core/config.h"
#include "libmotion/core/normalizer.h"
#include "libmotion/export/pipeline.h"
#include "libmotion/nn/network.h"

namespace motion::exporting {

inline constexpr const char* kRunManifest = "export.yaml";
inline constexpr const char* kRunFormatName = "libmotion-export-run";
inline constexpr int kRunFormatVersion = 1;
inline constexpr const char* kHeadSystem = "waveform_head";
inline constexpr const char* kBodySystem = "body_ddcccae";

// The layers of a trained network in the pipeline's form (weights copied, eval semantics):
//   CCCAE (nn/cccae.h)      its encoder's dense layers (hidden activation, then the
//                           bottleneck activation); context must be 0;
//   post-filter AE          the dense layers of its window network [N * D] -> [N * D];
//   regressor M / MR / MR2  hidden dense or LSTM layers in order (dense ones with the
//                           regressor's activation, LSTM ones without), then the linear output
//                           layer; pre-training heads are left out;
//   double DCCCAE           its wave encoder (input: the stacked frames, wave_input_dim values);
//   frame-to-sequence       its FNN and then its motion decoder ([E] -> [F * D], frame-major).
// ShapeError naming the network kind for anything else.
std::vector<Layer> network_layers(nn::NetworkImpl& net);

// The trained pieces of a waveform head-motion system.
struct WaveformHeadSystem {
  std::shared_ptr<nn::NetworkImpl> encoder, regressor, postfilter;  // cccae, regressor, postfilter
  core::Normalizer wave_norm, embedding_norm, motion_norm;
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

// The trained pieces of a chapter-5 body system (`system: body_ddcccae`).
struct BodySystem {
  std::shared_ptr<nn::NetworkImpl> encoder, regressor, postfilter;  // double_dcccae, frame_to_sequence, postfilter
  core::Normalizer wave_norm, embedding_norm, motion_norm;       // motion_norm: modelled columns only
  double sample_rate = 4000;  // Hz of the waveform frames (wave_frame_dim samples each)
  double fps = 20;
  std::vector<std::string> channels;  // every motion column, "<joint>_rx/_ry/_rz"
  torch::Tensor modelled;             // [Dm] int64: channel index of each modelled column
  torch::Tensor values;               // [D] float64: the value of the unmodelled columns
  std::string representation = "rotvec";
  std::string skeleton;  // skeleton_text (model.h) of the run's skeleton; "" for none
  nlohmann::json info = nlohmann::json::object();
};

// The pipeline of a body system (validated): framing (W = wave_frame_dim, hop = sample_rate /
// fps) -> wave_norm -> context +-wave_context (edge) -> wave encoder -> embedding_norm ->
// frame-to-sequence -> block_overlap (before = F / 2, after = F - 1 - F / 2, the training
// layout's target_before / target_after) -> post-filter (sin^2 overlap-add) -> motion_denorm ->
// fill_columns. ShapeError naming what does not chain; UsageError for a wrong network kind.
PipelineSpec body_pipeline(const BodySystem& system);

// What write_body_run_manifest needs beyond the networks' folders.
struct BodyRunManifest {
  std::string encoder_dir, regressor_dir, postfilter_dir;            // relative to the run dir
  core::ConfigNode encoder_model, regressor_model, postfilter_model;  // architectures
  double sample_rate = 4000, fps = 20;
  std::vector<std::string> channels;           // every motion column
  std::vector<std::string> modelled;           // the networks' columns (a subset of channels)
  std::string representation = "rotvec";
  std::string skeleton;  // BVH file relative to the run dir ("" for none), e.g. skeleton.bvh
  nlohmann::json info = nlohmann::json::object();
};

// Writes export.yaml (system: body_ddcccae) and normalizers/{wave,embedding,motion}_{mean,std}.npy
// and normalizers/columns.npy ([D] values of the unmodelled columns) into `run_dir`. IoError
// for a missing network folder or skeleton file (or one without a joint the channels drive);
// ShapeError when sizes disagree (modelled not a subset of
// channels, values not [D], motion_norm not [Dm]).
void write_body_run_manifest(const std::string& run_dir, const BodyRunManifest& manifest,
                             const core::Normalizer& wave_norm,
                             const core::Normalizer& embedding_norm,
                             const core::Normalizer& motion_norm, const torch::Tensor& values);

// Loads the body system a run directory's export.yaml describes (ConfigError / IoError as
// read_run_manifest).
BodySystem load_body_run(const std::string& run_dir);

// The `system` of a run directory's export.yaml (format and format_version checked; ConfigError
// for an unknown system, IoError when there is no manifest).
std::string run_system(const std::string& run_dir);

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
                        const core::Normalizer& wave_norm,
                        const core::Normalizer& embedding_norm,
                        const core::Normalizer& motion_norm);

// Reads export.yaml of `run_dir` (ConfigError with file, line and key for a bad manifest;
// IoError naming the run dir when there is none) and loads every piece it names (IoError
// naming the missing or unreadable file).
RunManifest read_run_manifest(const std::string& run_dir);
WaveformHeadSystem load_run(const std::string& run_dir);

// load_run + waveform_head_pipeline (or load_body_run + body_pipeline for a body_ddcccae run
// directory); ShapeError naming export.yaml when the pieces do not chain.
PipelineSpec run_pipeline(const std::string& run_dir);

// run_pipeline (+ quantize_int8 when `int8` is given) + export_model(spec, out_path). The
// file's meta.json info gets the run dir and the manifest's info. Returns {"model",
// "latency_s", "frames_checked", "max_abs_diff_vs_reference"}: the saved file reloaded and
// compared with run_reference (int8 layers emulated) on 5 s of a test signal; for int8 also
// "int8_max_abs_diff_vs_fp32", the same file against the float pipeline; "skeleton": whether
// the file records one. `skeleton_path` (a BVH) replaces the run's skeleton.
nlohmann::json export_run(const std::string& run_dir, const std::string& out_path,
                          const Int8Options* int8 = nullptr, const std::string& skeleton_path = "");

}  // namespace motion::exporting
