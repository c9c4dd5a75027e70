#pragma once
// Packaging a trained chapter-3 system (CCCAE encoder -> FNN regressor -> post-filter) as an
// exportable run directory (libmotion/export/from_run.h) and exporting it, and synthesising
// audio files with an exported model.
#include <nlohmann/json.hpp>
#include <string>

#include "libmotion/core/config.h"
#include "libmotion/core/normalizer.h"
#include "libmotion/export/pipeline.h"
#include "libmotion/nn/network.h"

namespace motion::recipes {

struct ExportInputs {
  // Run folders holding model.pt; all three in one parent folder, the run directory.
  std::string cccae_dir, regressor_dir, postfilter_dir;
  core::ConfigNode cccae_model, regressor_model, postfilter_model;  // their architectures
  core::Normalizer wave_norm, embedding_norm, motion_norm;
  double fps = 100;
  double sample_rate = 4000;
};

// Writes the run directory's export.yaml and normalisers (exporting::write_run_manifest; the
// run directory is the networks' common parent folder, so `motion export --run` can export it
// again) and exports it to `path` (exporting::export_run: waveform(4 kHz) -> frames ->
// normalise -> encoder -> normalise -> context ±C -> regressor -> post-filter overlap-add ->
// de-normalise, checked against the C++ reference evaluation on a test signal).
// Returns export_run's JSON plus "run_dir". UsageError if the folders have different parents.
nlohmann::json export_head_pipeline(const ExportInputs& in, const std::string& path);

// Runs an exported model over an audio file (target channel 0, resampled to the model's rate)
// and writes the motion as CSV with the model's channel names.
nlohmann::json synthesise_file(const std::string& model_path, const std::string& audio_path,
                               const std::string& out_path);

}  // namespace motion::recipes
